"""Periodic Cartesian motion: position + unit-quaternion orientation for both rhythmic DMPs.

A pose trajectory has 7 columns ``[x, y, z, qw, qx, qy, qz]`` (quaternion scalar first, the
convention of :mod:`motorbase.core.quaternion`, whose ``exp``/``log`` maps are used here).
Orientation is encoded in the tangent space at a fixed chart orientation ``qc`` (the chordal mean
of the demonstration, Markley et al. 2007): ``e(t) = 2 log(q(t) * conj(qc))`` (rotation vector,
world frame), ``q(t) = exp(e(t)/2) * qc``. Position and ``e`` form one 6-D periodic primitive
(:class:`RhythmicDMP` or :class:`TransientRhythmicDMP`) with one shared canonical system, so
position and orientation stay in phase and the exact linear integrator applies to both::

    tau dz/dt = alpha_z (beta_z (g - s) - z) + r f,   tau ds/dt = z,   s = [p, e] in R^6

Angular velocity (world frame) ``omega = J_l(e) de/dt`` with the SO(3) left Jacobian
``J_l(e) = I + (1 - cos a)/a^2 [e]x + (a - sin a)/a^3 [e]x^2``, ``a = |e|`` (Sola et al. 2018,
arXiv:1812.01537, eq. 145). A new centre orientation ``q_new`` rotates the learned orientation
pattern rigidly: ``q -> q_new * conj(q_centre) * q`` (world frame).

Difference from Ude et al. 2014's quaternion DMP [DES]: the spring acts on the chart
coordinates around ``qc``, not on ``2 log(g * conj(q))`` along the path; the two agree to first
order, and the chart makes the system linear and exactly integrable. Valid while the orientation
stays within ``0.9 pi`` of ``qc`` (checked at fit time).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits, pose_view
from ..core.quaternion import (
    as_unit_quaternions,
    canonicalize,
    cross,
    make_continuous,
    quat_conjugate,
    quat_from_rotvec,
    quat_multiply,
    right_jacobian_inv,
    rotvec_from_quat,
)
from ..core.trajectory import Trajectory
from ..errors import ParameterError, TrajectoryError
from ._base import Primitive, as_vector, within_limits
from .rhythmic_dmp import PeriodicRunner, RhythmicDMP
from .transient_rhythmic_dmp import TransientRhythmicDMP

__all__ = ["PeriodicCartesianDMP", "PeriodicCartesianRunner", "PERIODIC_KINDS", "left_jacobian",
           "pose_trajectory"]

PERIODIC_KINDS = {"rhythmic": RhythmicDMP, "transient": TransientRhythmicDMP}
_MAX_ANGLE = 0.9 * np.pi


def left_jacobian(e: ArrayLike, v: ArrayLike) -> np.ndarray:
    """``J_l(e) v`` for rotation vectors ``e`` (..., 3) and vectors ``v`` (..., 3) (module doc).

    Series ``1/2 - a^2/24`` and ``1/6 - a^2/120`` for ``a < 1e-3``.
    """
    e = np.asarray(e, dtype=float)
    v = np.asarray(v, dtype=float)
    a2 = np.sum(e * e, axis=-1, keepdims=True)
    a = np.sqrt(a2)
    small = a < 1e-3
    a_s = np.where(small, 1.0, a)
    c1 = np.where(small, 0.5 - a2 / 24.0, (1.0 - np.cos(a_s)) / a_s**2)
    c2 = np.where(small, 1.0 / 6.0 - a2 / 120.0, (a_s - np.sin(a_s)) / a_s**3)
    ev = cross(e, v)
    return v + c1 * ev + c2 * cross(e, ev)


def chordal_mean(q: np.ndarray) -> np.ndarray:
    """Unit quaternion maximising ``sum_j (q_j . m)^2`` (principal eigenvector; Markley 2007)."""
    _, vecs = np.linalg.eigh(q.T @ q)
    return canonicalize(vecs[:, -1])


def pose_trajectory(t: ArrayLike, position: ArrayLike, quaternion: ArrayLike,
                    meta: dict[str, Any] | None = None) -> Trajectory:
    """A 7-column pose :class:`Trajectory` from positions (T, 3) and quaternions (T, 4)."""
    q = make_continuous(as_unit_quaternions(quaternion, "quaternion", error=TrajectoryError))
    return Trajectory(t, np.column_stack([np.asarray(position, float), q]), meta=meta)


class PeriodicCartesianDMP(Primitive):
    """Rhythmic or transient-rhythmic DMP over position and orientation (module docstring).

    Parameters
    ----------
    kind : {"rhythmic", "transient"}
        :class:`RhythmicDMP` or :class:`TransientRhythmicDMP` for the 6-D chart signal.
    primitive_params : dict, optional
        Hyper-parameters of that class (JSON-serialisable).

    Attributes
    ----------
    primitive_ : RhythmicDMP or TransientRhythmicDMP
        The fitted 6-D primitive over ``[p, e]``.
    chart_ : ndarray, shape (4,)
        Chart orientation ``qc``.
    """

    _fitted_attr = "primitive_"

    def __init__(self, kind: str = "rhythmic", primitive_params: dict[str, Any] | None = None) -> None:
        if not isinstance(kind, str) or kind not in PERIODIC_KINDS:
            raise ParameterError(f"kind must be one of {sorted(PERIODIC_KINDS)}, got {kind!r}")
        self.kind = kind
        if primitive_params is not None and not isinstance(primitive_params, dict):
            raise ParameterError(f"primitive_params must be a dict of {kind} hyper-parameters, got "
                                 f"{type(primitive_params).__name__}")
        self.primitive_params = dict(primitive_params or {})
        PERIODIC_KINDS[kind](**self.primitive_params)      # validate early

    # --------------------------------------------------------------- mapping
    def _to_chart(self, pose: np.ndarray) -> np.ndarray:
        e = rotvec_from_quat(quat_multiply(pose[..., 3:], quat_conjugate(self.chart_)))
        return np.concatenate([pose[..., :3], e], axis=-1)

    def _from_chart(self, s: np.ndarray, sd: np.ndarray | None, rotate: np.ndarray):
        q = quat_multiply(rotate, quat_multiply(quat_from_rotvec(s[..., 3:]), self.chart_))
        pose = np.concatenate([s[..., :3], q], axis=-1)
        if sd is None:
            return pose, None
        omega = _rotate(rotate, left_jacobian(s[..., 3:], sd[..., 3:]))
        qd = 0.5 * quat_multiply(np.concatenate([np.zeros(omega.shape[:-1] + (1,)), omega], -1), q)
        return pose, np.concatenate([sd[..., :3], qd], axis=-1)

    def _rotation(self, centre: ArrayLike | None) -> np.ndarray:
        """``q_new * conj(q_centre)`` for a requested centre orientation (identity if None)."""
        if centre is None:
            return np.array([1.0, 0.0, 0.0, 0.0])
        q_new = as_unit_quaternions(centre, "orientation centre")
        return quat_multiply(q_new, quat_conjugate(self.orientation_centre_))

    @property
    def orientation_centre_(self) -> np.ndarray:
        """Centre of the learned orientation oscillation, ``exp(g_e/2) * qc``, shape (4,)."""
        self._check_fitted()
        return quat_multiply(quat_from_rotvec(self.primitive_.goal_[3:]), self.chart_)

    @property
    def period_(self) -> float:
        """Learned period (s)."""
        self._check_fitted()
        return self.primitive_.period_

    # ------------------------------------------------------------------- fit
    def fit(self, traj: Trajectory, period: float | None = None, **fit_kwargs: Any
            ) -> "PeriodicCartesianDMP":
        """Learn from a pose trajectory (T, 7) ``[x, y, z, qw, qx, qy, qz]``.

        ``period`` and ``fit_kwargs`` (e.g. ``transient_ends``) go to the 6-D primitive's ``fit``.
        """
        if not isinstance(traj, Trajectory) or traj.n_dims != 7:
            raise TrajectoryError("fit expects a Trajectory with 7 columns [x, y, z, qw, qx, qy, qz], "
                                  f"got {getattr(traj, 'n_dims', type(traj).__name__)}")
        q = make_continuous(as_unit_quaternions(traj.y[:, 3:], "demonstration quaternions",
                                                error=TrajectoryError))
        half = q[q.shape[0] // 2:] if self.kind == "transient" else q
        self.chart_ = chordal_mean(half)
        s = self._to_chart(np.column_stack([traj.y[:, :3], q]))
        angle = np.linalg.norm(s[:, 3:], axis=1)
        if angle.max() > _MAX_ANGLE:
            j = int(np.argmax(angle))
            raise TrajectoryError(
                f"sample {j}: the orientation is {np.degrees(angle[j]):.0f} deg from the mean "
                f"orientation; the periodic chart holds up to {np.degrees(_MAX_ANGLE):.0f} deg")
        chart_traj = Trajectory(traj.t, s, meta=traj.meta)
        self.primitive_ = PERIODIC_KINDS[self.kind](**self.primitive_params).fit(
            chart_traj, period=period, **fit_kwargs)
        return self

    # -------------------------------------------------------------- execution
    def _start(self, y0, yd0, rotate):
        """Chart start state ``(s0 (6,), ds0/dt (6,))`` from a pose and ``[v, omega]``."""
        if y0 is None:
            s0 = None if yd0 is None else self.primitive_.y0_
        else:
            pose = np.asarray(y0, dtype=float)
            if pose.shape != (7,):
                raise ParameterError(f"y0 must be a pose [x, y, z, qw, qx, qy, qz], got shape "
                                     f"{pose.shape}")
            q = quat_multiply(quat_conjugate(rotate), as_unit_quaternions(pose[3:], "y0 quaternion"))
            s0 = self._to_chart(np.concatenate([pose[:3], q]))
        if yd0 is None:
            return s0, None
        v = as_vector(yd0, 6, "yd0 [v, omega]")
        omega = _rotate(quat_conjugate(rotate), v[3:])
        return s0, np.concatenate([v[:3], right_jacobian_inv(-s0[3:], omega)])

    def rollout(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                goal: ArrayLike | None = None, orientation_centre: ArrayLike | None = None,
                tau: float | None = None, amplitude: ArrayLike | None = None,
                dt: float | None = None, duration: float | None = None,
                limits: Limits | None = None, policy: str = "scale", **kwargs: Any) -> Trajectory:
        """Execute; return a 7-column pose Trajectory (``yd`` = ``[dp/dt, dq/dt]``).

        Parameters
        ----------
        y0 : array-like, shape (7,), optional
            Start pose. ``yd0`` shape (6,): start ``[v (units/s), omega (rad/s, world)]``.
        goal : array-like, shape (3,), optional
            Centre of the position oscillation. ``orientation_centre`` (4,): centre orientation
            (the orientation pattern is rotated rigidly onto it).
        tau, amplitude, dt, duration
            As for the 6-D primitive; ``amplitude`` scalar or (6,) ``[position (3), rotation (3)]``.
        limits : Limits, optional
            Six columns ``[position (3), angular (3)]`` as for :meth:`CartesianDMP.rollout`
            (:func:`~motorbase.core.limits.pose_view`); broken bounds stretch the period
            (``tau' = k tau``), re-checked; workspace violations raise. ``None``: no check.
        policy : {"scale", "raise"}
        **kwargs
            Passed on (``phase0`` or ``canonical_start``, ``coupling`` in chart coordinates).
        """
        self._check_fitted()
        if limits is not None:
            tau = self.primitive_.tau_ if tau is None else tau
            yd0 = None if yd0 is None else as_vector(yd0, 6, "yd0 [v, omega]")
            traj = self.rollout(y0, yd0, goal, orientation_centre, tau, amplitude, dt, duration,
                                **kwargs)
            return within_limits(self, traj, limits, policy, lambda k: self.rollout(
                y0, None if yd0 is None else yd0 / k, goal, orientation_centre, k * tau,
                amplitude, dt, None if duration is None else k * duration, **kwargs),
                view=lambda tr: pose_view(tr, 3))
        rotate = self._rotation(orientation_centre)
        s0, sd0 = self._start(y0, yd0, rotate)
        g = None if goal is None else np.concatenate([as_vector(goal, 3, "goal"),
                                                      self.primitive_.goal_[3:]])
        out = self.primitive_.rollout(y0=s0, yd0=sd0, goal=g, tau=tau, amplitude=amplitude,
                                      dt=dt, duration=duration, **kwargs)
        pose, vel = self._from_chart(out.y, out.yd, rotate)
        return Trajectory(out.t, pose, vel, meta={"primitive": "PeriodicCartesianDMP",
                                                  "columns": "x y z qw qx qy qz"})

    def rollout_batch(self, goals: ArrayLike | None = None, amplitudes: ArrayLike | None = None,
                      taus: ArrayLike | None = None, dt: float | None = None,
                      duration: float | None = None) -> np.ndarray:
        """Poses (B, T, 7) for position centres ``goals`` (B, 3), ``amplitudes`` (B, 6), ``taus`` (B,)."""
        self._check_fitted()
        g6 = None
        if goals is not None:
            goals = np.asarray(goals, dtype=float)
            if goals.ndim != 2 or goals.shape[1] != 3:
                raise ParameterError(f"goals must have shape (B, 3), got {goals.shape}")
            g6 = np.column_stack([goals, np.tile(self.primitive_.goal_[3:], (goals.shape[0], 1))])
        s = self.primitive_.rollout_batch(goals=g6, amplitudes=amplitudes, taus=taus, dt=dt,
                                          duration=duration)
        return self._from_chart(s, None, np.array([1.0, 0.0, 0.0, 0.0]))[0]

    def runner(self, y0: ArrayLike | None = None, dt: float | None = None,
               yd0: ArrayLike | None = None, tau: float | None = None) -> "PeriodicCartesianRunner":
        """A :class:`PeriodicCartesianRunner` (defaults: the demonstration's start)."""
        self._check_fitted()
        rotate = self._rotation(None)
        s0, sd0 = self._start(y0, yd0, rotate)
        return PeriodicCartesianRunner(self, self.primitive_.runner(y0=s0, yd0=sd0, dt=dt, tau=tau))

    # ---------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:
        return {"chart": self.chart_.tolist(), "primitive": self.primitive_.to_dict()}

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:
        self.chart_ = as_unit_quaternions(learned["chart"], "chart")
        self.primitive_ = PERIODIC_KINDS[self.kind].from_dict(learned["primitive"])


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4): ``q (0, v) conj(q)``."""
    pure = np.concatenate([np.zeros(np.shape(v)[:-1] + (1,)), v], axis=-1)
    return quat_multiply(quat_multiply(q, pure), quat_conjugate(q))[..., 1:]


class PeriodicCartesianRunner:
    """Step a :class:`PeriodicCartesianDMP`; ``tau``, ``amplitude`` and ``goal`` are settable.

    ``step(coupling=None) -> (pose (7,), [v, dq/dt] (7,))``; ``inner`` is the 6-D runner.
    """

    def __init__(self, prim: PeriodicCartesianDMP, inner: PeriodicRunner) -> None:
        self.prim, self.inner = prim, inner
        self._rotate = np.array([1.0, 0.0, 0.0, 0.0])

    @property
    def pose(self) -> np.ndarray:
        """Current pose (7,)."""
        return self.prim._from_chart(self.inner.y, None, self._rotate)[0]

    @property
    def tau(self) -> float:
        """Temporal scaling (s)."""
        return self.inner.tau

    @tau.setter
    def tau(self, value: float) -> None:
        self.inner.tau = value

    @property
    def amplitude(self) -> np.ndarray:
        """Amplitude factors (6,)."""
        return self.inner.amplitude

    @amplitude.setter
    def amplitude(self, value: ArrayLike) -> None:
        self.inner.amplitude = value

    @property
    def goal(self) -> np.ndarray:
        """Centre of the position oscillation (3,)."""
        return self.inner.goal[:3]

    @goal.setter
    def goal(self, value: ArrayLike) -> None:
        self.inner.goal = np.concatenate([as_vector(value, 3, "goal"), self.inner.goal[3:]])

    def step(self, coupling: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance one step (coupling in chart coordinates, shape (6,))."""
        s, sd = self.inner.step(coupling)
        pose, vel = self.prim._from_chart(s, sd, self._rotate)
        return pose, vel
