"""Moving targets and the exact piecewise engine shared by modified DMPs and joined sequences.

* Target shapes ``rho`` of the moving target ``r(t) = r0 + (g - r0) rho(t/tau)`` of the modified
  DMP (Kulvicius, Ning, Tamosiunaite, Woergoetter 2012, IEEE T-RO 28(1):145-157).
* :func:`propagate`: the exact (matrix-exponential) rollout of a sequence of segments, one
  recurrence per segment, with ``y`` and the physical velocity carried across junctions.
* :class:`ModifiedDMPRunner`: the same system one step at a time (``Runner`` subclass).
* Ridge solvers (plain and equality-constrained) used by the fits, and batch-argument checks.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.trajectory import Trajectory
from ..errors import ParameterError
from ._fitting import ridge_factor, solve_factored
from ._runner import Runner

__all__ = [
    "GATINGS",
    "ExponentialTarget",
    "LinearTarget",
    "ModifiedDMPRunner",
    "SigmoidTarget",
    "as_batch",
    "batch_members",
    "constrained_ridge",
    "junction_steps",
    "propagate",
    "ridge_solve",
    "target_starts",
]


def as_batch(value: Any, default: np.ndarray, batch: int, n_dims: int, name: str) -> np.ndarray:
    """A finite ``(batch, n_dims)`` array; ``default`` (broadcast) when ``value`` is None."""
    arr = np.broadcast_to(default, (batch, n_dims)) if value is None else np.asarray(value, float)
    if arr.shape != (batch, n_dims) or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite with shape ({batch}, {n_dims}), "
                             f"got shape {arr.shape}")
    return arr


def batch_members(dmp: Any, goals: Any, y0s: Any, yd0s: Any, taus: Any):
    """Validated per-member ``(goals, y0s, yd0s, taus)``, shapes (B, D) x 3 and (B,)."""
    sizes = {np.shape(a)[0] for a in (goals, y0s, yd0s, taus)
             if a is not None and np.ndim(a) >= 1}
    if len(sizes) != 1:
        raise ParameterError("rollout_batch needs goals, y0s, yd0s (B, D) or taus (B,) with one "
                             f"common batch size B; got sizes {sorted(sizes)}")
    b = sizes.pop()
    taus = np.full(b, dmp.tau_) if taus is None else np.asarray(taus, dtype=float)
    if taus.shape != (b,) or not np.all(np.isfinite(taus)) or np.any(taus <= 0):
        raise ParameterError(f"rollout_batch: taus must be {b} positive finite numbers (s)")
    yd0_default = dmp.yd0_ * dmp.tau_ / taus[:, None]
    return (as_batch(goals, dmp.goal_, b, dmp.n_dims_, "goals"),
            as_batch(y0s, dmp.y0_, b, dmp.n_dims_, "y0s"),
            as_batch(yd0s, yd0_default, b, dmp.n_dims_, "yd0s"), taus)


# ---------------------------------------------------------------------------- moving targets
@dataclass(frozen=True)
class ExponentialTarget:
    """``tau dr/dt = alpha_r (g - r)``: ``rho(q) = 1 - exp(-alpha_r q)`` (dmpbbo, alpha_r = 15)."""

    alpha_r: float = 15.0

    def kinks(self, tau: float) -> tuple[float, ...]:
        """Times (s) where ``d rho/dt`` jumps: none."""
        return ()

    def profile(self, t: np.ndarray, tau: float, side: str = "left"
                ) -> tuple[np.ndarray, np.ndarray]:
        """``rho(t/tau)`` and ``d rho/dt`` (1/s), each shape of ``t``."""
        e = np.exp(-self.alpha_r * t / tau)
        return 1.0 - e, (self.alpha_r / tau) * e


@dataclass(frozen=True)
class LinearTarget:
    """Linear ramp ``rho(q) = min(q / fraction, 1)``; ``r`` reaches ``g`` at ``fraction * tau``."""

    fraction: float = 0.3

    def kinks(self, tau: float) -> tuple[float, ...]:
        """Times (s) where ``d rho/dt`` jumps: the ramp's end ``fraction * tau``."""
        return (self.fraction * tau,)

    def profile(self, t: np.ndarray, tau: float, side: str = "left"
                ) -> tuple[np.ndarray, np.ndarray]:
        """``rho(t/tau)`` and ``d rho/dt`` (1/s; at the ramp's end the ``side`` derivative)."""
        t_ramp = self.fraction * tau
        inside = (t <= t_ramp * (1 + 1e-9)) if side == "left" else (t < t_ramp * (1 - 1e-9))
        return np.minimum(t / t_ramp, 1.0), np.where(inside, 1.0 / t_ramp, 0.0)


@dataclass(frozen=True)
class SigmoidTarget:
    """``rho(q) = (S(q) - S(0)) / (1 - S(0))``, ``S(q) = 1/(1 + exp(-slope (q - center)))``."""

    slope: float = 20.0
    center: float = 0.25

    def kinks(self, tau: float) -> tuple[float, ...]:
        """Times (s) where ``d rho/dt`` jumps: none."""
        return ()

    def profile(self, t: np.ndarray, tau: float, side: str = "left"
                ) -> tuple[np.ndarray, np.ndarray]:
        """``rho(t/tau)`` and ``d rho/dt`` (1/s), each shape of ``t``; ``rho(0) = 0`` exactly."""
        s0 = 1.0 / (1.0 + np.exp(self.slope * self.center))
        sig = 1.0 / (1.0 + np.exp(np.minimum(-self.slope * (t / tau - self.center), 700.0)))
        norm = 1.0 - s0
        return (sig - s0) / norm, self.slope * sig * (1.0 - sig) / (tau * norm)


def ridge_solve(design: np.ndarray, target: np.ndarray, ridge: float) -> np.ndarray:
    """``argmin |X c - Y|^2 + lam |c|^2``, ``lam = ridge trace(X^T X) / n`` (:mod:`._fitting`)."""
    return solve_factored(design, ridge_factor(design, ridge), target)


def constrained_ridge(design: np.ndarray, target: np.ndarray, ridge: float,
                       constraint: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    """``min |X c - Y|^2 + lam |c|^2`` subject to ``C c = d`` (KKT); ``constraint = (C, d)``."""
    from scipy.linalg import solve

    if constraint is None or constraint[0].shape[0] == 0:
        return ridge_solve(design, target, ridge)
    c_mat, d = constraint
    gram = design.T @ design
    n, j = gram.shape[0], c_mat.shape[0]
    kkt = np.zeros((n + j, n + j))
    kkt[:n, :n] = gram + ridge * np.trace(gram) / n * np.eye(n)
    kkt[:n, n:], kkt[n:, :n] = c_mat.T, c_mat
    return solve(kkt, np.vstack([design.T @ target, d]), assume_a="sym")[:n]


GATINGS = (None, "last", "each")


def check_gating(gating: str | None) -> str | None:
    """``gating`` if it is one of ``GATINGS``, else ``ParameterError``."""
    if (gating is not None and not isinstance(gating, str)) or gating not in GATINGS:
        raise ParameterError(f"gating must be one of {GATINGS}, got {gating!r}")
    return gating


def is_gated(gating: str | None, k: int, segments: Sequence[Any]) -> bool:
    """Whether segment k's forcing is gated inside a sequence of ``segments``.

    The last segment always is (so the sequence converges to its final goal); the others when
    ``gating="each"``, never when ``"last"``, and as they were fitted (``seg.gated_``) when None.
    """
    if k == len(segments) - 1 or gating == "each":
        return True
    return gating is None and bool(getattr(segments[k], "gated_", True))


# ----------------------------------------------------------------------------- schedules
def junction_steps(taus: np.ndarray, dt: float) -> np.ndarray:
    """Start step of each segment: ``[0, round(T_1/dt), .., round(T_{K-1}/dt)]``, shape (K,)."""
    starts = np.concatenate([[0], np.rint(np.cumsum(taus)[:-1] / dt)]).astype(int)
    if np.any(np.diff(starts) < 1):
        k = int(np.argmax(np.diff(starts) < 1))
        raise ParameterError(f"segment {k} (duration {taus[k]} s) is shorter than one step "
                             f"dt = {dt} s; use a smaller dt")
    return starts


def target_starts(segments, taus, starts, dt, y0, goals):
    """Target start ``r_k`` and forcing scale ``sigma_k`` of each segment (lists of (..., D)).

    ``r_{k+1} = r_k + (g_k - r_k) rho_k(n_k dt / tau_k)`` with ``n_k`` the steps of segment k,
    so ``r`` is continuous at the junctions. ``goals`` has shape (..., K, D).
    """
    r, prev, r0s, scales = y0, y0, [], []
    for k, seg in enumerate(segments):
        g = goals[..., k, :]
        r0s.append(r)
        scales.append(seg.forcing_scale(prev, g))
        if k + 1 < len(segments):
            n_k = float(starts[k + 1] - starts[k])
            rho = seg.target_system.profile(np.array([dt * n_k]), taus[k])[0][0]
            r = r + (g - r) * rho
        prev = g
    return r0s, scales


def propagate(segments, taus, starts, dt, n_steps, x0,
               inputs: Callable[..., tuple[np.ndarray, np.ndarray] | None]):
    """Run the joined system exactly, segment by segment; no loop over samples or batch.

    Segment k runs from step ``starts[k]`` with ``seg.discretization(taus[k], dt)``; at its start
    ``z`` is rescaled by ``taus[k] / taus[k-1]`` so ``dy/dt = z / tau`` is continuous. The last
    segment that starts before ``n_steps`` runs to ``n_steps``.

    Parameters
    ----------
    segments : sequence of ModifiedDMP, length K
    taus : ndarray, shape (K,)
        Segment durations (s).
    starts : ndarray of int, shape (K,)
        Start step of each segment (:func:`junction_steps`).
    dt : float
        Step (s).
    n_steps : int
        Number of steps; the output has ``n_steps + 1`` samples.
    x0 : ndarray, shape (2, ...)
        Start state ``[y, z]`` with ``z = tau_1 dy/dt``.
    inputs : callable
        ``inputs(k, t_local, side="left") -> (u, du)`` of shape ``(len(t_local),) +
        x0.shape[1:]``, or ``None`` for a zero input during segment k; ``side`` picks the
        one-sided ``du`` at the segment's kinks (``seg.kinks(tau)``), where steps are split
        (:meth:`~motorbase.primitives._base.SpringDamperPrimitive.kinked_input_terms`).

    Returns
    -------
    y, yd, ydd : ndarray, shape ``(n_steps + 1,) + x0.shape[1:]``
        At a junction the sample belongs to the segment that starts there.
    ydd_left : ndarray, shape ``(J,) + x0.shape[1:]``
        Left-limit accelerations (end of the segment before) at the J junctions inside.
    """
    shape = (n_steps + 1,) + x0.shape[1:]
    y, yd, ydd = np.empty(shape), np.empty(shape), np.empty(shape)
    ydd_left = []
    ends = np.append(starts[1:], n_steps)
    active = max(1, int(np.sum(starts < n_steps)))
    x = x0
    for k in range(active):
        seg, tau = segments[k], taus[k]
        n = int((ends[k] if k + 1 < active else n_steps) - starts[k])
        if k > 0:
            x = np.stack([x[0], x[1] * (tau / taus[k - 1])])
        disc = seg.discretization(tau, dt)
        t_local = dt * np.arange(n + 1)
        inp = inputs(k, t_local)
        if inp is None:
            u = np.zeros((n + 1,) + x.shape[1:])
            terms = disc.input_terms(u, u)
        else:
            u, du = inp
            terms = seg.kinked_input_terms(tau, t_local, u, du, seg.kinks(tau),
                                           lambda times, side, k=k: inputs(k, times, side))
        states = disc.simulate(x, terms)
        acc = (u - seg.alpha_z * (seg.beta * states[:, 0] + states[:, 1])) / tau**2
        m = n + 1 if k + 1 == active else n
        a = starts[k]
        y[a:a + m] = states[:m, 0]
        yd[a:a + m] = states[:m, 1] / tau
        ydd[a:a + m] = acc[:m]
        if k + 1 < active:
            ydd_left.append(acc[-1])
        x = states[-1]
    return y, yd, ydd, np.array(ydd_left).reshape((len(ydd_left),) + x0.shape[1:])


# ------------------------------------------------------------------------------ runner
class _TargetSource:
    """Input schedule of one segment: target from ``r0`` to ``goal`` over local time."""

    def __init__(self, seg, tau: float, r0: np.ndarray, goal: np.ndarray,
                 scale: np.ndarray, gated: bool = True) -> None:
        self.seg, self.tau, self.r0, self.goal, self.scale = seg, tau, r0, goal, scale
        self.gated = gated

    def inputs(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.seg.inputs(t, self.tau, self.r0, self.goal, self.scale, gated=self.gated)

    def input_terms(self, disc: Any, t: np.ndarray) -> np.ndarray:
        """Per-step input terms, split at the primitive's kinks (same as its rollout)."""
        return self.seg.input_terms(t, self.tau, self.r0, self.goal, self.scale, self.gated)

    def phase(self, t: float) -> float:
        return float(self.seg.phase_system.value(t, self.tau))

    def target(self, t: float) -> np.ndarray:
        rho = self.seg.target_system.profile(np.asarray(t, dtype=float), self.tau)[0]
        return self.r0 + (self.goal - self.r0) * rho


class ModifiedDMPRunner(Runner):
    """Step-by-step execution of a modified DMP or of a joined sequence of them.

    At a junction step the runner switches to the next segment's discretisation and input,
    keeping ``y``, the physical velocity and the target ``r`` continuous; inputs come from the
    same function as the vectorised rollout, so ``step`` and ``rollout`` agree to rounding.
    """

    def __init__(self, segments: Sequence[Any], taus: Sequence[float], starts: Sequence[int],
                 dt: float, y0: np.ndarray, yd0: np.ndarray, goals: np.ndarray,
                 gating: str | None = None) -> None:
        self._segments = list(segments)
        self._gating = check_gating(gating)
        self._taus = np.asarray(taus, dtype=float)
        self._starts = np.asarray(starts, dtype=int)
        self._goals = goals
        self._r0s, self._scales = target_starts(self._segments, self._taus, self._starts,
                                                 dt, y0, goals)
        self._segment = 0
        super().__init__(self._segments[0].discretization(self._taus[0], dt),
                         self._segment_source(0), y0, self._taus[0] * yd0)

    def _segment_source(self, k: int) -> _TargetSource:
        return _TargetSource(self._segments[k], float(self._taus[k]), self._r0s[k],
                             self._goals[k], self._scales[k],
                             is_gated(self._gating, k, self._segments))

    @property
    def segment(self) -> int:
        """Index of the segment now running."""
        return self._segment

    @property
    def target(self) -> np.ndarray:
        """Current moving target ``r``, shape (D,)."""
        return self._source.target((self._k - self._source_k0) * self._dt)

    def step(self, coupling: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance one step of ``dt``; return ``(y, yd)``, each shape (D,) (see ``Runner.step``)."""
        k = self._segment + 1
        if k < len(self._segments) and self._k == self._starts[k]:
            tau = float(self._taus[k])
            self._rebase(self._segments[k].discretization(tau, self._dt), self._segment_source(k),
                         tau / self._taus[k - 1])
            self._segment = k
        return super().step(coupling)

    def run(self, n: int, coupling: Any, meta: dict[str, Any]) -> Trajectory:
        """Take ``n - 1`` steps with ``coupling``; the trajectory includes the start state."""
        ys = np.empty((n, self._x.shape[1]))
        yds = np.empty_like(ys)
        ys[0], yds[0] = self.y, self.yd
        for k in range(1, n):
            ys[k], yds[k] = self.step(coupling)
        return Trajectory(self.dt * np.arange(n), ys, yds, meta=meta)
