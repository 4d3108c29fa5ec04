"""Two spring-coupled point-mass agents, each driven by its own (modified) DMP plan.

Model (seed report D2.2.1 sec. 2.5, eqs. 2.1-2.5; Kulvicius et al. 2013, RAS 61(12)). Agents
``a = 1, 2`` with position ``y_a`` (m, 2-D or 3-D), velocity ``z_a = dy_a/dt`` and mass ``m``::

    m dz_a/dt = F^S_a + F^D_a,        dy_a/dt = z_a                              (2.1, 2.4, 2.5)
    F^S_1 = -k (y_1 - (y_2 + d (y_1 - y_2)/|y_1 - y_2|)) = -F^S_2                  (2.2)
    F^D_a = m (alpha (beta (r_a - y_a) - z_a) + f_a + u^A_a + u^I_a)                (2.3)

``r_a(t)`` is the agent's moving target and ``f_a(t)`` its forcing (an :class:`AgentPlan`),
``u^A_a(y_a)`` obstacle avoidance (:class:`~motorbase.agents.PotentialField`), and
``u^I_a = rho_a F^S_a / m + c_a`` the learned interaction term (a gain on the felt force and/or a
feed-forward acceleration, :mod:`motorbase.agents.interaction`), held constant over each step. The velocities are physical (no tau in this form); a
modified DMP ``tau dz/dt = a_z (b_z (r - y) - z) + f`` maps to it with ``alpha = a_z/tau``,
``beta = b_z/tau`` and ``f_phys = f / tau^2``.

Integration
-----------
Split ``dx/dt = A x + b (u(t) + N(y))`` with the linear DMP part ``A = [[0, 1], [-alpha beta,
-alpha]]`` and known input ``u = alpha beta r + f``, and the coupling
``N = (1 + rho) F^S/m + c + u^A`` (nonlinear in ``y`` through the unit vector of eq. 2.2).

* The linear part with its known input is integrated **exactly**, by the same cubic-hold
  discretisation as every DMP (:mod:`motorbase.core.lti`); half steps use the cubic Hermite
  interpolant's mid-step value and slope, so they integrate the very same input.
* ``N`` enters by the exponential Runge-Kutta scheme ETDRK4 (Cox & Matthews 2002, J. Comput.
  Phys. 176, eqs. 26-29), whose weights ``h phi_j(A h) b`` come from the Van Loan matrix
  exponential. Local error O(h^5), global O(h^4) (measured order 3.9-4.0); against
  ``solve_ivp`` (DOP853, rtol 1e-12) the position error at 1 kHz is 2e-12 to 7e-12 m for a
  1.2 s movement with k = 100 N/m (1e-11 m with finite-difference plan rates;
  tests/test_spring_pair.py, benchmarks/bench_agents.py). A plan's slope jumps (a modified
  DMP past ``tau``: ``AgentPlan.kinks``) are crossed by splitting the step's input increments
  there (:mod:`motorbase.agents._kinks`), which keeps the order 4 past ``tau``.
* With ``k = 0`` and no ``u^A``/``u^I``, ``N = 0`` and each step *is* the exact DMP recurrence:
  the pair reproduces two independent DMP rollouts to rounding error.

Everything is vectorised over a batch of ``B`` pairs; only time steps are looped. Plans live in
:mod:`motorbase.agents._plan`, the ETDRK4 kernel in :mod:`motorbase.agents._etdrk4`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits, check_limits_argument, refuse_outside
from ..errors import ParameterError, TrajectoryError
from ..primitives._base import as_positive
from ._etdrk4 import _etd_weights, _integrate
from ._plan import AgentPlan, plan_gains

__all__ = ["AgentPlan", "ForceField", "InteractionTerm", "PairRollout", "SpringPair", "plan_gains"]

_COINCIDENT = 1e-12


class ForceField(Protocol):
    """Position-dependent acceleration ``u^A(y)``, e.g. :class:`~motorbase.agents.PotentialField`."""

    def force(self, y: np.ndarray) -> np.ndarray:
        """Acceleration (m/s^2), shape of ``y`` (``(..., n)``)."""
        ...


class InteractionTerm(Protocol):
    """Interaction term ``u^I_a = rho_a F^S_a / m + c_a``, held over each step; may learn in-trial."""

    def coefficients(self, k: int) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(rho, c)`` over step ``k``, each broadcastable to ``(B, 2, n)`` or ``None``."""
        ...

    def observe(self, k: int, y: np.ndarray, spring: np.ndarray) -> None:
        """Called after step ``k`` with ``y`` (B, 2, n) and spring force on agent 1 (B, n) at t_{k+1}."""
        ...


@dataclass(frozen=True)
class PairRollout:
    """Result of :meth:`SpringPair.simulate`; leading ``B`` axis only for batched input.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Time (s).
    y, yd : ndarray, shape ([B,] T, 2, n)
        Positions (m) and velocities (m/s) of agents 1 and 2.
    spring : ndarray, shape ([B,] T, n)
        Spring force on agent 1, ``F^S_1`` (N); agent 2 feels ``-spring``.
    avoidance, interaction : ndarray, shape ([B,] T, 2, n)
        ``u^A`` and ``u^I`` (m/s^2) at the grid points (zeros when absent).
    rest_length : ndarray, shape ([B,])
        Rest length ``d`` used (m).
    """

    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    spring: np.ndarray
    avoidance: np.ndarray
    interaction: np.ndarray
    rest_length: np.ndarray

    @property
    def separation(self) -> np.ndarray:
        """``|y_1 - y_2|`` (m), shape ([B,] T)."""
        return np.linalg.norm(self.y[..., 0, :] - self.y[..., 1, :], axis=-1)

    @property
    def deformation(self) -> np.ndarray:
        """Spring deformation ``|y_1 - y_2| - d`` (m), shape ([B,] T)."""
        return self.separation - np.asarray(self.rest_length)[..., None]


def _schedule(value: ArrayLike | None, name: str, n_steps: int, n_dims: int):
    """A fixed (2, n), (T, 2, n) or (B, T, 2, n) array as a function of the step index."""
    if value is None:
        return lambda k: None
    arr = np.asarray(value, dtype=float)
    ok = (arr.ndim in (0, 2, 3, 4) and (arr.ndim == 0 or arr.shape[-2:] == (2, n_dims))
          and (arr.ndim < 3 or arr.shape[-3] == n_steps) and np.all(np.isfinite(arr)))
    if not ok:
        raise ParameterError(f"{name} must be finite with shape (2, {n_dims}), ({n_steps}, 2, "
                             f"{n_dims}) or (B, {n_steps}, 2, {n_dims}); got {arr.shape}")
    if arr.ndim < 3:
        return lambda k: arr
    timed = np.moveaxis(arr, -3, 0)
    return lambda k: timed[k]


class _FixedTerm:
    """``u^I = rho F^S/m + c`` from fixed arrays (no learning during the trial)."""

    def __init__(self, rho, offset, n_steps: int, n_dims: int) -> None:
        self._rho = _schedule(rho, "rho", n_steps, n_dims)
        self._offset = _schedule(offset, "feedforward", n_steps, n_dims)

    def coefficients(self, k: int):
        return self._rho(k), self._offset(k)

    def observe(self, k: int, y: np.ndarray, spring: np.ndarray) -> None:
        return None


class SpringPair:
    """Two agents coupled by a spring (seed eqs. 2.1-2.5), integrated by exact-linear ETDRK4.

    Parameters
    ----------
    k : float or array-like, shape (B,), default 100
        Spring stiffness (N/m), ``k >= 0``.
    d : float, array-like (B,) or None, default None
        Rest length (m), ``d >= 0``; ``None`` takes each pair's initial separation.
    m : float, default 1
        Mass of each agent (kg), ``> 0``.
    alpha, beta : float, default 25 and alpha/4
        DMP gains (1/s); ``beta = alpha/4`` is critical damping of each agent alone.
    dt : float, default 1e-3
        Integration step (s); plans must be sampled with the same step.

    Raises
    ------
    ParameterError
        For negative ``k`` or ``d``, non-positive ``m``, ``alpha``, ``beta`` or ``dt``.
    """

    def __init__(self, k: ArrayLike = 100.0, d: ArrayLike | None = None, m: float = 1.0,
                 alpha: float = 25.0, beta: float | None = None, dt: float = 1e-3) -> None:
        self.k = _nonnegative(k, "k")
        self.d = None if d is None else _nonnegative(d, "d")
        self.m = as_positive(m, "m")
        self.alpha = as_positive(alpha, "alpha")
        self.beta = self.alpha / 4.0 if beta is None else as_positive(beta, "beta")
        self.dt = as_positive(dt, "dt")
        with np.errstate(over="raise", invalid="raise"):
            try:
                self._weights = _etd_weights(self.alpha, self.beta, self.dt)
            except (FloatingPointError, OverflowError):
                raise ParameterError(
                    f"alpha = {self.alpha:g}, beta = {self.beta:g} 1/s and dt = {self.dt:g} s "
                    "overflow the integrator's weights; use physical gains (alpha dt <~ 1e3)"
                ) from None

    def __repr__(self) -> str:
        return (f"SpringPair(k={self.k!r}, d={self.d!r}, m={self.m}, alpha={self.alpha}, "
                f"beta={self.beta}, dt={self.dt})")

    # ------------------------------------------------------------------ forces
    def spring_force(self, y: np.ndarray, d: ArrayLike | None = None) -> np.ndarray:
        """Spring force on agent 1, eq. 2.2: ``-k (|D| - d) D/|D|``, ``D = y_1 - y_2``.

        Parameters
        ----------
        y : ndarray, shape (B, 2, n)
            Positions (m).
        d : float or ndarray (B,), optional
            Rest length (m); default ``self.d``.

        Returns
        -------
        ndarray, shape (B, n)
            Force (N). Raises ``TrajectoryError`` where the agents coincide and ``k d > 0``.
        """
        y = np.asarray(y, dtype=float)
        bsz = y.shape[0]
        d = np.zeros(1) if d is None and self.d is None else (self.d if d is None else d)
        k = np.broadcast_to(np.asarray(self.k, dtype=float), (bsz,))
        return _SpringLaw(k, np.broadcast_to(np.asarray(d, dtype=float), (bsz,)), self.dt)(y, 0.0)

    # -------------------------------------------------------------- simulation
    def simulate(self, plans: Sequence[AgentPlan], y0: ArrayLike | None = None,
                 yd0: ArrayLike | None = None,
                 avoidance: Sequence[ForceField | None] | None = None,
                 rho: ArrayLike | None = None, feedforward: ArrayLike | None = None,
                 interaction: InteractionTerm | None = None,
                 limits: Limits | None = None) -> PairRollout:
        """Simulate ``B`` pairs over the plans' grid (no Python loop over the batch).

        Parameters
        ----------
        plans : (AgentPlan, AgentPlan)
            Plans of agents 1 and 2 (same ``T``, ``n`` and ``dt == self.dt``; each unbatched
            or with batch ``B``).
        y0, yd0 : array-like, shape ([B,] 2, n), optional
            Start positions (default ``r(0)``, the modified DMP's ``r(0) = y_0``) and velocities
            (default 0), m and m/s.
        avoidance : (ForceField or None, ForceField or None), optional
            ``u^A`` per agent (only an agent that perceives the obstacle gets one).
        rho, feedforward : array-like, optional
            Fixed interaction term ``u^I_a = rho_a F^S_a / m + c_a`` (``rho`` dimensionless,
            ``c`` = ``feedforward`` in m/s^2), each of shape (2, n) (constant), (T, 2, n)
            (time-indexed) or (B, T, 2, n).
        interaction : InteractionTerm, optional
            Instead of ``rho``/``feedforward``: a term that may change during the trial.
        limits : Limits, optional
            Bounds each agent's executed path must respect (per dimension n; derivatives by
            finite differences of the positions, :meth:`~motorbase.Limits.check_batch`).
            The coupled pair is not self-similar under a time stretch (spring ``k``, mass
            ``m`` and the obstacle fields keep their time constants), so a violating
            rollout is refused, not scaled: :class:`~motorbase.errors.InfeasibleMovementError`
            names the agent (and member) and the stretch ``k`` its path alone would need --
            plan slower (``tau`` times ``k``) and simulate again. ``None``: no check.

        Returns
        -------
        PairRollout

        Raises
        ------
        ParameterError
            Inconsistent shapes, an agent starting inside an obstacle, or coincident agents
            at the start with ``k d > 0`` (eq. 2.2 has no direction there).
        TrajectoryError
            If the agents come to coincide during the simulation.
        InfeasibleMovementError
            With ``limits``: an agent's path breaks them.
        """
        p1, p2 = _check_plans(plans, self.dt)
        n_steps, n = p1.n_steps, p1.n_dims
        y, z, batched = self._start_state(p1, p2, y0, yd0)
        bsz = y.shape[0]
        k = _per_member(self.k, bsz)
        d = (np.linalg.norm(y[:, 0] - y[:, 1], axis=-1) if self.d is None
             else _per_member(self.d, bsz))
        check = (k * d > 0)
        if check.any() and np.any(np.linalg.norm(y[check, 0] - y[check, 1], axis=-1) <= _COINCIDENT):
            raise ParameterError("the two agents start at the same position, where the spring "
                                 "direction of eq. 2.2 is undefined; separate them or use d = 0")
        fields = _check_fields(avoidance, y)
        if interaction is not None and (rho is not None or feedforward is not None):
            raise ParameterError("give either interaction or rho/feedforward, not both")
        term = interaction
        if term is None and (rho is not None or feedforward is not None):
            term = _FixedTerm(rho, feedforward, n_steps, n)
        coupling = _Coupling(_SpringLaw(k, d, self.dt), self.m, fields, term, self.dt)
        out = _integrate(self._weights, p1, p2, self.alpha, self.beta, y, z, coupling, n_steps)
        t = self.dt * np.arange(n_steps)
        arrays = [np.moveaxis(a, 0, 1) for a in out]          # (B, T, ...)
        if limits is not None:
            paths = np.moveaxis(arrays[0], 2, 1).reshape(-1, n_steps, n)   # (B * 2, T, n)
            refuse_outside(check_limits_argument(limits), paths, np.full(paths.shape[0], self.dt),
                           "agent path (member * 2 + agent)")
        if not batched:
            arrays, d = [a[0] for a in arrays], d[0]
        return PairRollout(t, *arrays, rest_length=d)

    def _start_state(self, p1: AgentPlan, p2: AgentPlan, y0, yd0):
        r0 = np.stack(np.broadcast_arrays(p1.r[..., 0, :], p2.r[..., 0, :]), axis=-2)
        y = r0 if y0 is None else _finite(y0, "y0")
        z = np.zeros_like(y) if yd0 is None else _finite(yd0, "yd0")
        sizes = [a.shape[0] for a in (p1.r, p2.r) if a.ndim == 3]
        sizes += [a.shape[0] for a in (y, z) if a.ndim == 3]
        sizes += [np.size(v) for v in (self.k, self.d) if v is not None and np.ndim(v) == 1]
        bsz = max(sizes, default=1)
        if any(s not in (1, bsz) for s in sizes):
            raise ParameterError(f"batch sizes of plans, y0, yd0, k and d disagree: {sizes}")
        n = p1.n_dims
        for name, a in (("y0", y), ("yd0", z)):
            if a.shape[-2:] != (2, n):
                raise ParameterError(f"{name} must have shape ([B,] 2, {n}), got {a.shape}")
        shape = (bsz, 2, n)
        return (np.broadcast_to(y, shape).copy(), np.broadcast_to(z, shape).copy(),
                bool(sizes))


# ---------------------------------------------- validation, spring law, coupling
def _nonnegative(value: ArrayLike, name: str) -> float | np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be numeric, got {value!r}") from None
    if arr.ndim > 1 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ParameterError(f"{name} must be a finite number >= 0 or a (B,) array of them, "
                             f"got {value!r}")
    return float(arr) if arr.ndim == 0 else arr.copy()


def _finite(value: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} contains non-finite values")
    return arr


def _per_member(value: float | np.ndarray, bsz: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (bsz,)).copy()


def _check_plans(plans: Sequence[AgentPlan], dt: float) -> tuple[AgentPlan, AgentPlan]:
    if len(plans) != 2 or not all(isinstance(p, AgentPlan) for p in plans):
        raise ParameterError("plans must be a pair (AgentPlan, AgentPlan)")
    p1, p2 = plans
    if (p1.n_steps, p1.n_dims) != (p2.n_steps, p2.n_dims):
        raise ParameterError(f"the plans differ in (T, n): {(p1.n_steps, p1.n_dims)} vs "
                             f"{(p2.n_steps, p2.n_dims)}")
    for i, p in enumerate(plans, 1):
        if abs(p.dt - dt) > 1e-12 * dt:
            raise ParameterError(f"plan {i} is sampled at dt = {p.dt} s but the pair steps "
                                 f"dt = {dt} s; resample the plan or change SpringPair.dt")
    return p1, p2


def _check_fields(avoidance, y: np.ndarray) -> list:
    if avoidance is None:
        return [None, None]
    if len(avoidance) != 2:
        raise ParameterError("avoidance must be a pair (field or None, field or None)")
    for a, field in enumerate(avoidance):
        if field is not None and hasattr(field, "check_clear"):
            field.check_clear(y[:, a], where=f"start of agent {a + 1}")
    return list(avoidance)


class _SpringLaw:
    """Eq. 2.2 for a batch: ``F^S_1 = -k (1 - d/|D|) D``, with the coincidence checks."""

    def __init__(self, k: np.ndarray, d: np.ndarray, dt: float) -> None:
        self.k, self.d, self.dt = k, d, dt
        self.check = (k * d > 0)
        self.any_check, self.all_check = bool(self.check.any()), bool(self.check.all())
        self.any_d = bool(np.any(d > 0))
        self.neg_k = -k[:, None]

    def __call__(self, y: np.ndarray, t: float) -> np.ndarray:
        delta = y[:, 0] - y[:, 1]
        if not self.any_d:
            return self.neg_k * delta
        dist = np.sqrt((delta * delta).sum(axis=1))
        if self.any_check and dist.min() <= _COINCIDENT:
            near = (dist <= _COINCIDENT) & self.check
            if near.any():
                raise TrajectoryError(f"pair {int(np.flatnonzero(near)[0])}: the agents coincide at "
                                      f"t = {t:.4g} s, where the spring direction of eq. 2.2 is "
                                      "undefined (d > 0)")
        factor = self.d / np.maximum(dist, 1e-300)
        factor -= 1.0
        factor *= self.k
        return factor[:, None] * delta

    def check_step(self, y_old: np.ndarray, y_new: np.ndarray, t: float) -> None:
        """Raise if the line between the agents turned by 90 degrees or more within one step.

        That happens only when they pass through (or very near) each other, where eq. 2.2
        has no direction; a coincidence between grid points is caught this way.
        """
        if not self.any_check:
            return
        turn = np.einsum("bi,bi->b", y_old[:, 0] - y_old[:, 1], y_new[:, 0] - y_new[:, 1]) <= 0
        if (turn if self.all_check else turn & self.check).any():
            b = int(np.flatnonzero(turn & self.check)[0])
            raise TrajectoryError(
                f"pair {b}: the agents passed through each other between t = {t:.4g} s and "
                f"t = {t + self.dt:.4g} s; eq. 2.2 has no direction where they coincide (d > 0). "
                "Keep them apart (stiffer spring, other plans) or use d = 0")


class _Coupling:
    """``N(y) = (1 + rho) F^S/m + c + u^A``; also returns the parts for recording."""

    def __init__(self, law: _SpringLaw, m, fields, term, dt) -> None:
        self.spring, self.check_step, self.m = law, law.check_step, m
        self.fields, self.term, self.dt = fields, term, dt

    def coefficients(self, k: int):
        return (None, None) if self.term is None else self.term.coefficients(k)

    def __call__(self, y: np.ndarray, coef, t: float):
        f1 = self.spring(y, t)
        acc = np.empty(y.shape)
        np.multiply(f1, 1.0 / self.m, out=acc[:, 0])
        np.negative(acc[:, 0], out=acc[:, 1])
        rho, offset = coef
        total = acc if rho is None else acc * (1.0 + rho)
        if offset is not None:
            total = total + offset
        ua = None
        if self.fields[0] is not None or self.fields[1] is not None:
            ua = np.zeros_like(y)
            for a, field in enumerate(self.fields):
                if field is not None:
                    ua[:, a] = field.force(y[:, a])
            total = total + ua
        return total, f1, ua, acc
