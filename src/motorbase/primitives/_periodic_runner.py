"""Step-wise execution of periodic primitives: input schedule and ``PeriodicRunner``.

``_PeriodicSource`` gives the known input ``u = alpha_z beta_z g + r f(phi)`` of a periodic
primitive from a canonical start, with the closed-form goal / amplitude filters
``tau dg/dt = alpha_g (g_new - g)``; ``PeriodicRunner`` steps it with the exact
discretisation (cubic input hold) of :mod:`motorbase.core.lti` through :class:`Runner`.
Used by :class:`~motorbase.RhythmicDMP` and :class:`~motorbase.TransientRhythmicDMP`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ._base import as_positive, as_vector
from ._runner import Runner

if TYPE_CHECKING:  # pragma: no cover
    from ._periodic_base import _PeriodicPrimitive

__all__ = ["PeriodicRunner", "Start"]

Start = tuple[float, float]          # canonical start (rho0, phi0); the rhythmic DMP has rho = 1


class _PeriodicSource:
    """Input schedule from a canonical start, with closed-form goal / amplitude filters."""

    def __init__(self, prim: "_PeriodicPrimitive", start: Start, tau: float,
                 goal: tuple[np.ndarray, np.ndarray], amp: tuple[np.ndarray, np.ndarray]) -> None:
        self.prim, self.start, self.tau = prim, start, tau
        (self.g_from, self.g_to), (self.r_from, self.r_to) = goal, amp
        self.rate = 0.0 if prim.alpha_g is None else prim.alpha_g / tau
        if prim.alpha_g is None:          # no filter: a change acts at once
            self.g_from, self.r_from = self.g_to, self.r_to
        self.settled = bool(np.array_equal(self.g_from, self.g_to)
                            and np.array_equal(self.r_from, self.r_to))

    def filtered(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """``g, dg/dt, r, dr/dt`` at local times ``t`` (T,), each shape (T, D)."""
        if self.settled:
            zero = np.zeros((np.size(t), self.g_to.size))
            return self.g_to[None], zero, self.r_to[None], zero
        decay = np.exp(-self.rate * np.asarray(t, dtype=float))[:, None]
        g = self.g_to + (self.g_from - self.g_to) * decay
        r = self.r_to + (self.r_from - self.r_to) * decay
        return g, -self.rate * (g - self.g_to), r, -self.rate * (r - self.r_to)

    def inputs(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        forcing, forcing_dt = self.prim._forcing(t, self.start, self.tau)
        g, gd, r, rd = self.filtered(t)
        k = self.prim.alpha_z * self.prim.beta
        return k * g + r * forcing, k * gd + rd * forcing + r * forcing_dt

    def phase(self, t: float) -> float:
        return float(self.prim._advance(self.start, t, self.tau)[1] % (2.0 * math.pi))


class PeriodicRunner(Runner):
    """Step-by-step execution of a periodic primitive; ``goal``, ``tau``, ``amplitude`` settable.

    A new ``goal`` or ``amplitude`` is approached by the closed-form filter
    ``tau dg/dt = alpha_g (g_new - g)`` (instantly when ``alpha_g`` is None); a new ``tau``
    keeps the canonical state and the physical velocity continuous. :meth:`step_at` steps at an
    externally given phase and ``tau`` (e.g. from an adaptive oscillator).
    """

    def __init__(self, prim: "_PeriodicPrimitive", y0: np.ndarray, yd0: np.ndarray,
                 goal: np.ndarray, amplitude: np.ndarray, tau: float, dt: float,
                 start: Start) -> None:
        self._prim = prim
        source = _PeriodicSource(prim, start, tau, (goal, goal), (amplitude, amplitude))
        super().__init__(prim.discretization(tau, dt), source, y0, tau * yd0)

    def _local_t(self) -> float:
        return (self._k - self._source_k0) * self._dt

    @property
    def canonical_state(self) -> Start:
        """Current canonical state ``(rho, phi)`` (phi unwrapped, rad)."""
        src = self._source
        return self._prim._advance(src.start, self._local_t(), src.tau)

    def _restart(self, tau: float, goal: np.ndarray, amp: np.ndarray,
                 start: Start | None = None) -> None:
        src, t = self._source, self._local_t()
        g, _, r, _ = src.filtered(np.array([t]))
        start = self.canonical_state if start is None else start
        new = _PeriodicSource(self._prim, start, tau, (g[0], goal), (r[0], amp))
        self._rebase(self._prim.discretization(tau, self._dt), new, tau / src.tau)

    @property
    def goal(self) -> np.ndarray:
        """Target centre of the oscillation, shape (D,)."""
        return self._source.g_to.copy()

    @goal.setter
    def goal(self, value: ArrayLike) -> None:
        self._restart(self.tau, as_vector(value, self._x.shape[1], "goal"), self._source.r_to)

    @property
    def amplitude(self) -> np.ndarray:
        """Target amplitude factor r, shape (D,)."""
        return self._source.r_to.copy()

    @amplitude.setter
    def amplitude(self, value: ArrayLike) -> None:
        self._restart(self.tau, self._source.g_to, as_vector(value, self._x.shape[1], "amplitude"))

    @property
    def tau(self) -> float:
        """Current temporal scaling (s); period = 2 pi tau."""
        return self._source.tau

    @tau.setter
    def tau(self, value: float) -> None:
        self._restart(as_positive(value, "tau"), self._source.g_to, self._source.r_to)

    def step_at(self, phase: float, tau: float, coupling: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """One step starting from canonical angle ``phase`` (rad) with temporal scaling ``tau`` (s).

        ``tau`` is rounded to a relative grid of 2e-3 so that discretisations are reused
        (the canonical angle is the given one; only the spring-damper sees the rounding).
        """
        tau = math.exp(round(math.log(as_positive(tau, "tau")) * 500.0) / 500.0)
        rho = self.canonical_state[0]
        self._restart(tau, self._source.g_to, self._source.r_to, start=(rho, float(phase)))
        self._load_inputs(1)
        return self.step(coupling)


