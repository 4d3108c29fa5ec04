"""Cartesian DMP: a position DMP and an orientation DMP driven by one phase (Ude et al. 2014).

A pose is ``[p, q]``: position ``p`` (3,) and unit quaternion ``q = [w, x, y, z]`` (4,), so a
demonstration has ``y`` of shape (T, 7). The primitive is the composition (Ude, Nemec, Petric,
Morimoto 2014, ICRA, Sec. III)::

    position:     tau dz/dt = alpha_z (beta_z (g_p - p) - z) + f_p(x),   tau dp/dt = z
    orientation:  tau deta/dt = alpha_z (beta_z 2 log(g_o * conj(q)) - eta) + f_o(x),
                  tau dq/dt = 1/2 eta * q
    phase:        tau dx/dt = -alpha_x x          (one tau, one phase for both parts)

The position part *is* a :class:`~motorbase.DMP` on the three position columns (exact
discretisation) and the orientation part *is* a :class:`~motorbase.primitives.quaternion_dmp.
QuaternionDMP` on the quaternion columns; both are built from the same ``n_basis``,
``alpha_z``, ``beta_z``, ``x_end``, ``width_rule`` and ``hold`` and fitted on the same time grid,
so they share ``tau`` and the phase. Velocities: a rollout's ``Trajectory`` holds ``dp/dt`` and
``dq/dt`` (T, 7); start velocities and runner outputs are twists ``[v, omega]`` (6,), with
``omega`` the world-frame angular velocity (rad/s).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..core.coupling import resolve_coupling
from ..core.limits import Limits, pose_view
from ..core.quaternion import quat_multiply
from ..core.trajectory import Trajectory
from ..errors import ParameterError, SerializationError, TrajectoryError
from ._base import Primitive, as_positive, as_vector, within_limits
from .dmp import DMP
from .quaternion_dmp import QuaternionDMP

__all__ = ["CartesianDMP", "CartesianDMPRunner"]


def _split(value: ArrayLike | None, width: int, name: str) -> tuple[Any, Any]:
    """``(value[:3], value[3:])`` of a (width,) vector, or ``(None, None)``."""
    if value is None:
        return None, None
    arr = as_vector(value, width, name)
    return arr[:3], arr[3:]


class CartesianDMP(Primitive):
    """Position + orientation DMP sharing tau and phase (module docstring).

    Parameters
    ----------
    n_basis, alpha_z, beta_z, x_end, width_rule, ridge, hold
        Shared by both parts (see :class:`motorbase.DMP`).
    position_scaling, position_fit : str
        ``scaling`` (default ``"pastor"``, as :class:`~motorbase.DMP`) and ``fit_method`` of the
        position :class:`~motorbase.DMP`.
    orientation_scaling, orientation_fit : str
        ``scaling`` and ``fit_method`` of the :class:`QuaternionDMP`.
    refine, unit_tol
        Passed to the :class:`QuaternionDMP`.

    Attributes
    ----------
    position : DMP
        The position part (fitted on columns 0-2).
    orientation : QuaternionDMP
        The orientation part (fitted on columns 3-6).
    tau_, dt_ : float
        Duration and sampling step of the demonstration (s).
    """

    _fitted_attr: ClassVar[str] = "tau_"

    def __init__(self, n_basis: int = 30, alpha_z: float = 25.0, beta_z: float | None = None,
                 x_end: float = 0.01, width_rule: str = "reference", ridge: float = 1e-10,
                 hold: str = "cubic", position_scaling: str = "pastor",
                 position_fit: str = "positions", orientation_scaling: str = "goal-start",
                 orientation_fit: str = "forcing-ls", refine: int = 3,
                 unit_tol: float = 1e-3) -> None:
        shared = {"n_basis": n_basis, "alpha_z": alpha_z, "beta_z": beta_z, "x_end": x_end,
                  "width_rule": width_rule, "ridge": ridge, "hold": hold}
        self.position = DMP(**shared, scaling=position_scaling, fit_method=position_fit)
        self.orientation = QuaternionDMP(**shared, scaling=orientation_scaling,
                                         fit_method=orientation_fit, refine=refine,
                                         unit_tol=unit_tol)
        for name in shared:
            setattr(self, name, getattr(self.position, name))
        self.position_scaling, self.position_fit = position_scaling, position_fit
        self.orientation_scaling, self.orientation_fit = orientation_scaling, orientation_fit
        self.refine, self.unit_tol = self.orientation.refine, self.orientation.unit_tol

    @property
    def phase_system(self):
        """The shared canonical system."""
        return self.position.phase_system

    @property
    def basis(self):
        """The shared kernels over the phase."""
        return self.position.basis

    def fit(self, traj: Trajectory) -> CartesianDMP:
        """Fit both parts on one demonstration ``y`` (T, 7) = ``[p (3), q (4)]``.

        The position part sees ``Trajectory(t - t[0], y[:, :3], yd[:, :3], ydd[:, :3])``, the
        orientation part ``Trajectory(t - t[0], y[:, 3:])`` (non-uniform sampling: both resample
        to the median step on the same grid).

        Returns
        -------
        self
        """
        if not isinstance(traj, Trajectory):
            raise TrajectoryError(f"fit expects a Trajectory, got {type(traj).__name__}")
        if traj.n_dims != 7:
            raise TrajectoryError("a CartesianDMP demonstration has y of shape (T, 7) "
                                  f"(position xyz, quaternion wxyz), got {traj.y.shape}")
        t = traj.t - traj.t[0]          # both parts then build bit-identical time grids
        self.orientation.fit(Trajectory(t, traj.y[:, 3:]))
        self.position.fit(Trajectory(t, traj.y[:, :3], traj.yd[:, :3], traj.ydd[:, :3]))
        self.tau_, self.dt_ = self.position.tau_, self.position.dt_
        return self

    # -------------------------------------------------------------- execution
    def _parts(self, y0, yd0, goal):
        p0, q0 = _split(y0, 7, "y0")
        v0, w0 = _split(yd0, 6, "yd0")
        gp, gq = _split(goal, 7, "goal")
        return (p0, v0, gp), (q0, w0, gq)

    def rollout(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                goal: ArrayLike | None = None, tau: float | None = None, dt: float | None = None,
                duration: float | None = None, coupling: Any = None,
                limits: Limits | None = None, policy: str = "scale") -> Trajectory:
        """Execute both parts on one time grid.

        Parameters
        ----------
        y0, goal : array-like, shape (7,), optional
            Start and goal pose ``[p, q]``; default the demonstration's.
        yd0 : array-like, shape (6,), optional
            Start twist ``[v (units/s), omega (rad/s)]``.
        tau, dt, duration : float, optional
            As for :meth:`motorbase.DMP.rollout` (shared by both parts).
        coupling : None, (c_v, c_a) or CouplingTerm, optional
            6-vectors ``[position part, orientation part]``; a CouplingTerm is called as
            ``term(t, phase, pose (7,), twist (6,))``. Runs the :meth:`runner` loop.
        limits : Limits, optional
            Six columns ``[position (3), angular (3)]`` (:func:`~motorbase.core.limits.pose_view`):
            velocity (units/s, rad/s), acceleration, jerk; a box on the positions (give
            ``-inf``/``inf`` for the angular columns). Broken bounds: one ``tau' = k tau``
            for both parts, re-checked; workspace violations raise. ``None``: no check.
        policy : {"scale", "raise"}

        Returns
        -------
        Trajectory
            ``y`` (T, 7) poses; ``yd``, ``ydd`` (T, 7) their time derivatives.
        """
        self._check_fitted()
        tau = None if tau is None else as_positive(tau, "tau")
        if limits is not None:
            tau = self.tau_ if tau is None else tau
            yd0 = None if yd0 is None else as_vector(yd0, 6, "yd0")
            traj = self.rollout(y0, yd0, goal, tau, dt, duration, coupling)
            return within_limits(self, traj, limits, policy, lambda k: self.rollout(
                y0, None if yd0 is None else yd0 / k, goal, k * tau, dt,
                None if duration is None else k * duration, coupling),
                view=lambda tr: pose_view(tr, 3))
        if coupling is not None:
            return self._rollout_coupled(y0, yd0, goal, tau, dt, duration, coupling)
        (p0, v0, gp), (q0, w0, gq) = self._parts(y0, yd0, goal)
        pos = self.position.rollout(p0, v0, gp, tau, dt, duration)
        ori = self.orientation.rollout(q0, w0, gq, tau, dt, duration)
        return Trajectory(pos.t, np.hstack([pos.y, ori.y]), np.hstack([pos.yd, ori.yd]),
                          np.hstack([pos.ydd, ori.ydd]), {"primitive": "CartesianDMP"})

    def _rollout_coupled(self, y0, yd0, goal, tau, dt, duration, coupling) -> Trajectory:
        runner = self.runner(y0, goal, dt, yd0=yd0, tau=tau)
        n = self.position._n_steps(runner.tau, runner.dt, duration)
        poses, twists = np.empty((n, 7)), np.empty((n, 6))
        poses[0], twists[0] = runner.y, runner.yd
        for k in range(1, n):
            poses[k], twists[k] = runner.step(coupling)
        qd = 0.5 * _quat_times_pure(twists[:, 3:], poses[:, 3:])
        return Trajectory(runner.dt * np.arange(n), poses, np.hstack([twists[:, :3], qd]),
                          meta={"primitive": "CartesianDMP", "coupled": True})

    def rollout_batch(self, goals: ArrayLike | None = None, y0s: ArrayLike | None = None,
                      yd0s: ArrayLike | None = None, taus: ArrayLike | None = None,
                      dt: float | None = None, duration: float | None = None) -> np.ndarray:
        """Roll out a batch of goal / start poses at once.

        Parameters
        ----------
        goals, y0s : array-like, shape (B, 7), optional
        yd0s : array-like, shape (B, 6), optional
            Start twists.
        taus : array-like, shape (B,), optional
        dt, duration : float, optional
            As for :meth:`motorbase.DMP.rollout_batch`.

        Returns
        -------
        ndarray, shape (B, T, 7)
            Poses ``[p, q]``.
        """
        self._check_fitted()
        arrays = {}
        for name, value, width in (("goals", goals, 7), ("y0s", y0s, 7), ("yd0s", yd0s, 6)):
            if value is not None:
                a = np.asarray(value, dtype=float)
                if a.ndim != 2 or a.shape[1] != width:
                    raise ParameterError(f"{name} must have shape (B, {width}), got {a.shape}")
                arrays[name] = a
        sizes = {a.shape[0] for a in arrays.values()}
        if taus is not None:
            taus = np.asarray(taus, dtype=float).ravel()
            sizes.add(taus.size)
        if len(sizes) != 1:
            raise ParameterError(f"rollout_batch needs goals, y0s, yd0s or taus with one batch "
                                 f"size, got sizes {sorted(sizes)}")
        batch = sizes.pop()
        taus = np.full(batch, self.tau_) if taus is None else taus

        def part(name, cols):
            return arrays[name][:, cols] if name in arrays else None

        pos = self.position.rollout_batch(part("goals", slice(0, 3)), part("y0s", slice(0, 3)),
                                          part("yd0s", slice(0, 3)), taus, dt, duration)
        ori = self.orientation.rollout_batch(part("goals", slice(3, 7)),
                                             part("y0s", slice(3, 7)),
                                             part("yd0s", slice(3, 6)), taus, dt, duration)
        return np.concatenate([pos, ori], axis=-1)

    def runner(self, y0: ArrayLike | None = None, goal: ArrayLike | None = None,
               dt: float | None = None, yd0: ArrayLike | None = None,
               tau: float | None = None, limits: Limits | None = None,
               policy: str = "scale") -> CartesianDMPRunner:
        """A :class:`CartesianDMPRunner`; ``step(coupling)`` returns ``(pose (7,), twist (6,))``.

        ``limits``: the planned rollout is checked at construction, ``tau`` stretched (or
        the runner refused), as for :meth:`motorbase.DMP.runner`.
        """
        self._check_fitted()
        if limits is not None:
            plan = self.rollout(y0, yd0, goal, tau, dt, limits=limits, policy=policy)
            k = float(plan.meta.get("time_scale", 1.0))
            tau = k * (self.tau_ if tau is None else as_positive(tau, "tau"))
            yd0 = None if yd0 is None else as_vector(yd0, 6, "yd0") / k
        (p0, v0, gp), (q0, w0, gq) = self._parts(y0, yd0, goal)
        return CartesianDMPRunner(self.position.runner(p0, gp, dt, yd0=v0, tau=tau),
                                  self.orientation.runner(q0, gq, dt, yd0=w0, tau=tau))

    # ---------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:
        return {"position": self.position._learned_to_dict(),
                "orientation": self.orientation._learned_to_dict()}

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:
        self.position._learned_from_dict(learned["position"])
        self.orientation._learned_from_dict(learned["orientation"])
        if self.position.tau_ != self.orientation.tau_ or self.position.dt_ != self.orientation.dt_:
            raise SerializationError("the position and orientation parts of a CartesianDMP file "
                                     "have different tau or dt; they must share one time grid")
        self.tau_, self.dt_ = self.position.tau_, self.position.dt_


def _quat_times_pure(omega: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``(0, omega) * q``, shapes (..., 3) and (..., 4)."""
    return quat_multiply(np.concatenate([np.zeros(omega.shape[:-1] + (1,)), omega], -1), q)


class CartesianDMPRunner:
    """Steps a position runner and an orientation runner together (one phase, one dt).

    ``step(coupling) -> (pose (7,), twist (6,))``; ``goal`` (7,) and ``tau`` may change
    between steps, as for :class:`~motorbase.primitives.DMPRunner`.
    """

    def __init__(self, position, orientation) -> None:
        self.position, self.orientation = position, orientation

    t = property(lambda self: self.position.t, doc="Current time (s).")
    dt = property(lambda self: self.position.dt, doc="Step (s).")
    phase = property(lambda self: self.position.phase, doc="Current (shared) phase value.")
    n_steps = property(lambda self: self.position.n_steps, doc="Steps taken so far.")

    @property
    def y(self) -> np.ndarray:
        """Current pose ``[p, q]``, shape (7,)."""
        return np.concatenate([self.position.y, self.orientation.y])

    @property
    def yd(self) -> np.ndarray:
        """Current twist ``[v, omega]``, shape (6,)."""
        return np.concatenate([self.position.yd, self.orientation.yd])

    @property
    def goal(self) -> np.ndarray:
        """Current goal pose, shape (7,)."""
        return np.concatenate([self.position.goal, self.orientation.goal])

    @goal.setter
    def goal(self, value: ArrayLike) -> None:
        gp, gq = _split(value, 7, "goal")
        self.position.goal, self.orientation.goal = gp, gq

    @property
    def tau(self) -> float:
        """Current temporal scaling (s)."""
        return self.position.tau

    @tau.setter
    def tau(self, value: float) -> None:
        self.position.tau = value
        self.orientation.tau = value

    def step(self, coupling: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance both parts one step; return ``(pose (7,), twist (6,))``.

        Parameters
        ----------
        coupling : None, (c_v, c_a) or CouplingTerm, optional
            6-vectors ``[position (3), orientation (3)]`` (see :meth:`CartesianDMP.rollout`).
        """
        c_pos = c_ori = None
        if coupling is not None:
            twist = self.yd
            if callable(coupling):
                coupling = coupling(self.t, self.phase, self.y, twist)
            c_v, c_a = resolve_coupling(coupling, self.t, self.phase, twist, twist)
            c_pos = tuple(None if c is None else c[:3] for c in (c_v, c_a))
            c_ori = tuple(None if c is None else c[3:] for c in (c_v, c_a))
        p, v = self.position.step(c_pos)
        q, w = self.orientation.step(c_ori)
        return np.concatenate([p, q]), np.concatenate([v, w])
