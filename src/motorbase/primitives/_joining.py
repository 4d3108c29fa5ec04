"""Joining modified DMPs into one movement through via-goals (Kulvicius et al. 2012).

A sequence of K fitted :class:`~motorbase.primitives.modified_dmp.ModifiedDMP` segments with
via-goals ``g_1 .. g_K`` and durations ``tau_1 .. tau_K`` runs as **one** transformation system
(Kulvicius, Ning, Tamosiunaite, Woergoetter 2012, IEEE T-RO 28(1):145-157; the joining scheme
follows the paper's idea, its details are the design choices of spec section 6.1)::

    during segment k, local time t' = t - T_{k-1} in [0, tau_k),  T_k = tau_1 + .. + tau_k:
    tau_k dz/dt = alpha_z (beta_z (r - y) - z) + sigma_k v_k(t'/tau_k) f_k(t'/tau_k)
    tau_k dy/dt = z
    r(t)        = r_k + (g_k - r_k) rho(t'/tau_k),   r_k = r(T_{k-1})   (r continuous)
    at T_k:       y and the velocity dy/dt = z / tau are carried over, z -> z tau_{k+1} / tau_k

so the velocity is continuous and, for segments learned from one continuous demonstration, stays
non-zero at the junctions: the movement does not stop at the via-goals. ``sigma_k =
seg.forcing_scale(g_{k-1}, g_k)`` (``g_0 = y0``). Gating: :func:`fit_segments` gates only
the final segment by default (``v_k = 1`` before it: the movement goes on, and a gate that
squashes every segment's forcing at its end needs large, badly represented weights there); a
sequence runs each segment gated as it was fitted (``seg.gated_``). The last segment runs until
the end of the rollout (its gate decays, so the system converges to ``g_K``). Junctions sit on
the sample grid: ``T_k`` is rounded to a multiple of ``dt`` (``meta["junction_times"]``).

Learning from one demonstration cut at via points (:func:`fit_segments`): the joined rollout is
linear in the weights of all segments, ``y = y_free + sum_k R_k (sigma_k w_k)``, where ``R_k`` is
the exact response of the joined system to segment k's kernels (it starts at ``T_{k-1}`` and
propagates through the later segments). Ridge least squares on the demonstrated positions fits
all segments at once, under the linear constraints that the acceleration is continuous at every
junction (the left and right accelerations are affine in the weights too).
``fit_method="forcing-ls"`` instead regresses each segment on ``f_target = tau_k^2 ydd +
alpha_z tau_k yd - alpha_z beta_z (r(t) - y)`` with the known ``r(t)`` of the joined demo.
New sequences (new words from learned letters) are composed by passing learned segments and new
via-goals to :class:`JoinedModifiedDMP` (or :meth:`ModifiedDMP.join`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits, batch_time_scaled, check_limits_argument
from ..core.serialization import array_from_json, check_header, read_json, write_json_atomic
from ..core.trajectory import Trajectory
from ..errors import ParameterError, SerializationError
from ..core.validation import n_samples
from ._base import as_positive, as_vector, within_limits
from ._moving_target import (
    ModifiedDMPRunner,
    as_batch,
    check_gating,
    constrained_ridge,
    is_gated,
    junction_steps,
    propagate,
    ridge_solve,
    target_starts,
)
from .modified_dmp import ModifiedDMP

__all__ = ["JOINED_FORMAT", "JoinedModifiedDMP", "fit_segments"]

JOINED_FORMAT = "motorbase.joined_primitive"
_VERSION = 1


# ------------------------------------------------------------------------ the sequence
class JoinedModifiedDMP:
    """Fitted modified-DMP segments run through via-goals without stopping (module docstring).

    Parameters
    ----------
    segments : sequence of fitted ModifiedDMP, length K
        The segments, in order; all with the same number of dimensions D.
    via_goals : array-like, shape (K, D), optional
        Via-goal of each segment (the last is the final goal); default each segment's goal.
    y0, yd0 : array-like, shape (D,), optional
        Start position and velocity (units/s); default the first segment's.
    gating : {None, "last", "each"}, default None
        None: each segment's forcing is gated as it was fitted (``seg.gated_``: True after
        ``ModifiedDMP.fit``, set by :func:`fit_segments`); ``"last"``: only the final segment's;
        ``"each"``: every segment's. The final segment is always gated.

    Attributes
    ----------
    segments : list of ModifiedDMP
    via_goals : ndarray, shape (K, D)
    y0, yd0 : ndarray, shape (D,)
    durations : ndarray, shape (K,)
        Segment durations ``tau_k`` (s).
    junction_times : ndarray, shape (K - 1,)
        Nominal junction times ``T_k`` (s) from the start.
    """

    def __init__(self, segments: Sequence[Any], via_goals: ArrayLike | None = None,
                 y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                 gating: str | None = None) -> None:
        self.gating = check_gating(gating)
        segments = list(segments)
        if not segments or not all(isinstance(s, ModifiedDMP) for s in segments):
            raise ParameterError("JoinedModifiedDMP needs a non-empty sequence of ModifiedDMP "
                                 "segments")
        for k, seg in enumerate(segments):
            if not seg.is_fitted:
                raise ParameterError(f"segment {k} is not fitted; fit it (or use fit_segments)")
        n_dims = segments[0].n_dims_
        if any(s.n_dims_ != n_dims for s in segments):
            raise ParameterError(f"all segments need {n_dims} dimensions, got "
                                 f"{[s.n_dims_ for s in segments]}")
        self.segments = segments
        self.via_goals = self._check_goals(
            np.stack([s.goal_ for s in segments]) if via_goals is None else via_goals)
        self.y0 = segments[0].y0_.copy() if y0 is None else as_vector(y0, n_dims, "y0")
        self.yd0 = segments[0].yd0_.copy() if yd0 is None else as_vector(yd0, n_dims, "yd0")

    def _check_goals(self, goals: ArrayLike, batch: bool = False) -> np.ndarray:
        shape = (len(self.segments), self.n_dims)
        g = np.asarray(goals, dtype=float)
        want = (g.shape[0],) + shape if batch and g.ndim == 3 else shape
        if g.shape != want:
            raise ParameterError(f"via_goals must have shape {('B',) * batch + shape}, "
                                 f"got {g.shape}")
        if not np.all(np.isfinite(g)):
            raise ParameterError("via_goals contains non-finite values")
        return g.copy()

    @property
    def n_dims(self) -> int:
        """Number of dimensions D."""
        return self.segments[0].n_dims_

    @property
    def durations(self) -> np.ndarray:
        """Segment durations ``tau_k`` (s), shape (K,)."""
        return np.array([s.tau_ for s in self.segments])

    @property
    def junction_times(self) -> np.ndarray:
        """Nominal junction times (s), shape (K - 1,)."""
        return np.cumsum(self.durations)[:-1]

    def _schedule(self, durations, dt, duration):
        taus = self.durations if durations is None else np.asarray(durations, dtype=float)
        if taus.shape != (len(self.segments),) or not np.all(np.isfinite(taus)) \
                or np.any(taus <= 0):
            raise ParameterError(f"durations must be {len(self.segments)} positive finite "
                                 f"numbers (s), got {durations!r}")
        dt = self.segments[0].dt_ if dt is None else as_positive(dt, "dt")
        total = float(np.sum(taus)) if duration is None else as_positive(duration, "duration")
        starts = junction_steps(taus, dt)
        return taus, starts, dt, n_samples(total, dt, "the total duration") - 1

    def _simulate(self, taus, starts, dt, n, y0, yd0, goals):
        r0s, scales = target_starts(self.segments, taus, starts, dt, y0, goals)

        def inputs(k, t, side="left"):
            return self.segments[k].inputs(t, taus[k], r0s[k], goals[..., k, :], scales[k],
                                           gated=is_gated(self.gating, k, self.segments),
                                           side=side)

        return propagate(self.segments, taus, starts, dt, n, np.stack([y0, taus[0] * yd0]),
                          inputs)[:3]

    def _meta(self, starts, dt, n) -> dict[str, Any]:
        inside = [int(s) for s in starts[1:] if s < n]
        return {"primitive": "JoinedModifiedDMP", "junction_indices": inside,
                "junction_times": [dt * s for s in inside]}

    def rollout(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                via_goals: ArrayLike | None = None, durations: ArrayLike | None = None,
                dt: float | None = None, duration: float | None = None,
                coupling: Any = None, limits: Limits | None = None,
                policy: str = "scale") -> Trajectory:
        """Run the joined sequence; return the trajectory sampled every ``dt`` from t = 0.

        Parameters
        ----------
        y0, yd0 : array-like, shape (D,), optional
            Start position and velocity (units/s); the default velocity is scaled by
            ``durations[0] / tau_1`` (pure temporal scaling when all durations scale alike).
        via_goals : array-like, shape (K, D), optional
            New via-goals (composition of new sequences from learned segments).
        durations : array-like, shape (K,), optional
            Segment durations (s); default the learned ones.
        dt : float, optional
            Step (s); default the first segment's sampling step.
        duration : float, optional
            Length of the rollout (s); default the sum of the durations.
        coupling : None, (c_v, c_a) or CouplingTerm, optional
            Coupling (:mod:`motorbase.core.coupling`); runs the :meth:`runner` loop.
        limits : Limits, optional
            Uniform time scaling of the whole sequence: every segment duration (and
            ``duration``) times ``k``, ``yd0 / k``, re-checked (as
            :meth:`motorbase.DMP.rollout`); workspace violations raise. ``None``: no check.
        policy : {"scale", "raise"}

        Returns
        -------
        Trajectory
            ``y, yd, ydd`` of shape (T, D); ``meta["junction_times"]`` (s) and
            ``meta["junction_indices"]`` give the junctions inside the rollout.
        """
        taus, starts, dt, n = self._schedule(durations, dt, duration)
        y0, yd0, goals = self._start(y0, yd0, via_goals, taus)
        meta = self._meta(starts, dt, n)
        if coupling is not None:
            runner = ModifiedDMPRunner(self.segments, taus, starts, dt, y0, yd0, goals,
                                       self.gating)
            traj = runner.run(n + 1, coupling, {**meta, "coupled": True})
        else:
            y, yd, ydd = self._simulate(taus, starts, dt, n, y0, yd0, goals)
            traj = Trajectory(dt * np.arange(n + 1), y, yd, ydd, meta)
        if limits is None:
            return traj
        return within_limits(self, traj, limits, policy, lambda k: self.rollout(
            y0, yd0 / k, goals, k * taus, dt, None if duration is None else k * duration,
            coupling))

    def _start(self, y0, yd0, via_goals, taus):
        n = self.n_dims
        y0 = self.y0 if y0 is None else as_vector(y0, n, "y0")
        yd0 = self.yd0 * (self.durations[0] / taus[0]) if yd0 is None else as_vector(yd0, n, "yd0")
        goals = self.via_goals if via_goals is None else self._check_goals(via_goals)
        return y0, yd0, goals

    def rollout_batch(self, via_goals: ArrayLike | None = None, y0s: ArrayLike | None = None,
                      yd0s: ArrayLike | None = None, durations: ArrayLike | None = None,
                      dt: float | None = None, duration: float | None = None,
                      limits: Limits | None = None, policy: str = "scale") -> np.ndarray:
        """Roll out a batch of via-goal sets and starts at once (no Python loop over B).

        Parameters
        ----------
        via_goals : array-like, shape (B, K, D), optional
        y0s, yd0s : array-like, shape (B, D), optional
        durations, dt, duration : as in :meth:`rollout`, shared by all members.
        limits, policy : optional
            The members share one schedule, so one stretch ``k = max_b k_b``
            (:meth:`~motorbase.Limits.check_batch`) scales every duration; ``meta`` is not
            available on an array: call :meth:`rollout` on a member to see the schedule.

        Returns
        -------
        ndarray, shape (B, T, D)
            Positions.
        """
        taus, starts, dt, n = self._schedule(durations, dt, duration)
        sizes = {np.shape(a)[0] for a in (via_goals, y0s, yd0s) if a is not None}
        if len(sizes) != 1:
            raise ParameterError("rollout_batch needs via_goals (B, K, D), y0s or yd0s (B, D) "
                                 f"with one common B; got batch sizes {sorted(sizes)}")
        b = sizes.pop()
        y0, yd0, goals = self._start(None, None, None, taus)
        goals = np.broadcast_to(goals, (b,) + goals.shape) if via_goals is None \
            else self._check_goals(via_goals, batch=True)
        y0s = as_batch(y0s, y0, b, self.n_dims, "y0s")
        yd0s = as_batch(yd0s, yd0, b, self.n_dims, "yd0s")
        y = np.moveaxis(self._simulate(taus, starts, dt, n, y0s, yd0s, goals)[0], 0, 1)
        if limits is None:
            return y
        b_goals = goals

        def rerun(new_taus: np.ndarray, k: np.ndarray) -> np.ndarray:
            common = float(k.max())
            return self.rollout_batch(b_goals, y0s, yd0s / common, common * taus, dt,
                                      None if duration is None else common * duration)

        return batch_time_scaled(y, np.ones(b), lambda tt: np.full(b, dt), rerun,
                                 check_limits_argument(limits), policy)[0]

    def runner(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
               via_goals: ArrayLike | None = None, durations: ArrayLike | None = None,
               dt: float | None = None, limits: Limits | None = None,
               policy: str = "scale") -> ModifiedDMPRunner:
        """A :class:`ModifiedDMPRunner` that switches segments at the junction steps.

        ``limits``: the planned rollout is checked at construction; the durations are
        stretched by its ``k`` (or the runner refused), as for :meth:`motorbase.DMP.runner`.
        """
        taus, starts, dt, _ = self._schedule(durations, dt, None)
        y0, yd0, goals = self._start(y0, yd0, via_goals, taus)
        if limits is not None:
            plan = self.rollout(y0, yd0, goals, taus, dt, limits=limits, policy=policy)
            k = float(plan.meta.get("time_scale", 1.0))
            taus, yd0 = k * taus, yd0 / k
            starts = junction_steps(taus, dt)
        return ModifiedDMPRunner(self.segments, taus, starts, dt, y0, yd0, goals, self.gating)

    # ---------------------------------------------------------------- serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict: format, version, the segments' dicts, via-goals, start."""
        return {"format": JOINED_FORMAT, "version": _VERSION, "class": type(self).__name__,
                "segments": [s.to_dict() for s in self.segments],
                "via_goals": self.via_goals.tolist(), "y0": self.y0.tolist(),
                "yd0": self.yd0.tolist(), "gating": self.gating}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> JoinedModifiedDMP:
        """Rebuild from :meth:`to_dict` output (exact round trip)."""
        if not isinstance(data, dict):
            raise SerializationError(f"expected a dict, got {type(data).__name__}")
        check_header(data, JOINED_FORMAT, _VERSION, where="JoinedModifiedDMP data")
        try:
            segments = [ModifiedDMP.from_dict(s) for s in data["segments"]]
            d = segments[0].n_dims_
            goals = array_from_json(data["via_goals"], "via_goals", (len(segments), d))
            y0 = array_from_json(data["y0"], "y0", (d,))
            yd0 = array_from_json(data["yd0"], "yd0", (d,))
            return cls(segments, goals, y0, yd0, data.get("gating"))
        except (KeyError, TypeError, IndexError, ParameterError) as exc:
            raise SerializationError(f"invalid JoinedModifiedDMP data: {exc!r}") from None

    def save(self, path: str | Path) -> Path:
        """Write as versioned JSON (atomic); return the path."""
        return write_json_atomic(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> JoinedModifiedDMP:
        """Read a file written by :meth:`save`."""
        try:
            return cls.from_dict(read_json(path))
        except SerializationError as exc:
            raise SerializationError(f"{path}: {exc}") from None

    @classmethod
    def from_demonstration(cls, demo: Trajectory, cut_times: ArrayLike, template: Any = None,
                           gating: str = "last",
                           continuous_acceleration: bool = True) -> JoinedModifiedDMP:
        """Fit the segments of one demonstration cut at ``cut_times`` and join them.

        See :func:`fit_segments`; the result reproduces ``demo`` (start state and via-goals
        taken from it).
        """
        return cls(fit_segments(demo, cut_times, template, gating, continuous_acceleration))


# ------------------------------------------------------------------------------ fitting
def _cut_indices(demo: Trajectory, cut_times: ArrayLike) -> np.ndarray:
    cuts = np.atleast_1d(np.asarray(cut_times, dtype=float))
    if cuts.ndim != 1 or not np.all(np.isfinite(cuts)):
        raise ParameterError(f"cut_times must be a finite 1-D array (s), got {cut_times!r}")
    t0, t1 = demo.t[0], demo.t[-1]
    if np.any(cuts <= t0) or np.any(cuts >= t1) or np.any(np.diff(cuts) <= 0):
        raise ParameterError(f"cut_times must increase strictly inside ({t0}, {t1}) s, "
                             f"got {cuts.tolist()}")
    idx = np.rint((cuts - t0) / demo.dt).astype(int)
    return np.concatenate([[0], idx, [demo.n_steps - 1]])


def fit_segments(demo: Trajectory, cut_times: ArrayLike, template: Any = None,
                 gating: str = "last", continuous_acceleration: bool = True) -> list[Any]:
    """Learn K = len(cut_times) + 1 modified-DMP segments from one demonstration.

    Parameters
    ----------
    demo : Trajectory, shape (T, D)
        One continuous demonstration (non-uniform sampling is resampled to the median step).
    cut_times : array-like, shape (K - 1,)
        Times (s) of the via points, strictly inside the demonstration; rounded to samples.
    template : ModifiedDMP, optional
        Hyper-parameters of every segment (``template.get_params()``); default ``ModifiedDMP()``.
    gating : {"last", "each"}, default "last"
        Gating of the joined system the weights are fitted in (module docstring); recorded in
        each segment's ``gated_``, which a :class:`JoinedModifiedDMP` follows by default.
    continuous_acceleration : bool, default True
        With ``fit_method="positions"``: constrain the fit so that the acceleration of the
        reproduced sequence is continuous at every junction (equality-constrained least
        squares; the left and right accelerations are affine in the weights). With
        ``gating="last"``, ``scaling="none"`` and equal durations of neighbouring segments the
        constraint reads ``f_k(1) = f_{k+1}(0)``, so it then also holds for new via-goals.

    Returns
    -------
    list of ModifiedDMP
        Segment k has ``y0_, yd0_`` = the demo state at its cut, ``goal_`` = the demo position at
        the next cut, ``tau_`` = its duration; its weights are fitted **jointly** in the joined
        system (module docstring), so ``JoinedModifiedDMP(segments).rollout()`` reproduces ``demo``.
    """
    template = ModifiedDMP() if template is None else template
    if check_gating(gating) is None:
        raise ParameterError("fit_segments: gating must be 'last' or 'each'")
    if not isinstance(template, ModifiedDMP):
        raise ParameterError(f"template must be a ModifiedDMP, got {type(template).__name__}")
    demo = template._check_demo(demo, "fit_segments")
    idx = _cut_indices(demo, cut_times)
    segments = []
    for k in range(idx.size - 1):
        a, b = idx[k], idx[k + 1]
        seg = ModifiedDMP(**template.get_params())
        part = Trajectory(demo.t[a:b + 1], demo.y[a:b + 1], demo.yd[a:b + 1], demo.ydd[a:b + 1])
        seg._set_demo_state(seg._check_demo(part, f"fit_segments: segment {k}"))
        segments.append(seg)
    taus, starts = np.array([s.tau_ for s in segments]), idx[:-1]
    dt, n = float(demo.dt), demo.n_steps - 1
    goals, y0 = np.stack([s.goal_ for s in segments]), demo.y[0]
    r0s, scales = target_starts(segments, taus, starts, dt, y0, goals)
    zero = np.zeros((template.n_basis, demo.n_dims))
    gated = [is_gated(gating, k, segments) for k in range(len(segments))]
    if template.fit_method == "positions":
        free = propagate(segments, taus, starts, dt, n, np.stack([y0, taus[0] * demo.yd[0]]),
                          lambda k, t, side="left": segments[k].inputs(
                              t, taus[k], r0s[k], goals[k], scales[k], zero, gated[k], side))
        resp = [_basis_response(segments, taus, starts, dt, n, j, gated[j])
                for j in range(len(segments))]
        design = np.hstack([r[0] for r in resp])
        jumps = None
        if continuous_acceleration:
            at = starts[1:]
            jumps = (np.hstack([r[2][at] - r[3] for r in resp]), free[3] - free[2][at])
        coef = np.split(constrained_ridge(design, demo.y - free[0], template.ridge, jumps),
                        len(segments))
    else:
        coef = [_forcing_fit(seg, demo, idx[k], idx[k + 1], taus[k], r0s[k], goals[k], gated[k])
                for k, seg in enumerate(segments)]
    for seg, c, s, g in zip(segments, coef, scales, gated):
        seg.weights_, seg.gated_ = c / s, g
    return segments


def _ridge(template):
    return lambda design, target: ridge_solve(design, target, template.ridge)


def _basis_response(segments, taus, starts, dt, n, j, gated) -> np.ndarray:
    """Response ``(y, yd, ydd, ydd_left)`` of the joined system to segment j's kernels only."""
    def inputs(k, t, side="left"):
        return segments[j].forcing_regressors(t, taus[j], gated, side) if k == j else None

    return propagate(segments, taus, starts, dt, n, np.zeros((2, segments[j].n_basis)), inputs)


def _forcing_fit(seg, demo, a, b, tau, r0, goal, gated) -> np.ndarray:
    """Ridge fit of ``f_target = tau^2 ydd + alpha_z tau yd - alpha_z beta_z (r - y)`` on [a, b]."""
    t = demo.t[a:b + 1] - demo.t[a]
    rho = seg.target_system.profile(t, tau)[0][:, None]
    y, yd, ydd = demo.y[a:b + 1], demo.yd[a:b + 1], demo.ydd[a:b + 1]
    r = r0 + (goal - r0) * rho
    target = tau**2 * ydd + seg.alpha_z * tau * yd - seg.alpha_z * seg.beta * (r - y)
    return _ridge(seg)(seg.forcing_regressors(t, tau, gated)[0], target)
