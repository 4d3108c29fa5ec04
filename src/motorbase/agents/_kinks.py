"""Steps of a :class:`~motorbase.agents.SpringPair` plan across a kink of its input.

A modified DMP's input ``u = alpha beta r + f`` has a slope that jumps where its phase stops
(``t = tau``) or its linear target ramp ends; a plan that runs past such a time carries a
:class:`PlanKink`. The ETDRK4 kernel (:mod:`motorbase.agents._etdrk4`) integrates the known
input of each step exactly for a cubic (Hermite) input; across a kink that is off by
O(jump h) and the global error drops from O(h^4) to O(h^2). :func:`kink_increments` gives the
input increments of such a step, full and both halves, as the exact flow over the smooth pieces:
with ``d(h)`` the cubic-hold discretisation over ``h`` and ``kappa`` inside ``[a, b]``,

    v[a, b] = Ad(b - kappa) v(kappa - a; u_a, u'_a, u_kappa, u'_kappa-)
              + v(b - kappa; u_kappa, u'_kappa+, u_b, u'_b),

and ``v_full = Ad(h/2) v_first + v_second``. A kink on a grid point only needs the right-hand
slope at the start of the step after it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.lti import discretize

__all__ = ["PlanKink", "kink_increments"]

_ON_GRID = 1e-9


@dataclass(frozen=True)
class PlanKink:
    """Where a plan's input slope jumps: time ``t`` (s), step ``k`` with ``t_k <= t < t_k+1``.

    ``r, f`` (n,) or (B, n): target and forcing at ``t``; ``*_left`` / ``*_right``: their
    one-sided rates there; ``*_mid``: values and rates at the step's midpoint
    ``t_k + dt/2`` (only used when the kink is off the grid).
    """

    t: float
    k: int
    on_grid: bool
    r: np.ndarray
    f: np.ndarray
    r_rate_left: np.ndarray
    f_rate_left: np.ndarray
    r_rate_right: np.ndarray
    f_rate_right: np.ndarray
    r_mid: np.ndarray
    f_mid: np.ndarray
    r_rate_mid: np.ndarray
    f_rate_mid: np.ndarray

    def input(self, alpha: float, beta: float, part: str) -> tuple[np.ndarray, np.ndarray]:
        """``(u, du)`` = ``alpha beta r + f`` and its rate, ``part`` in left / right / mid."""
        if part == "mid":
            return (alpha * beta * self.r_mid + self.f_mid,
                    alpha * beta * self.r_rate_mid + self.f_rate_mid)
        r_rate, f_rate = ((self.r_rate_left, self.f_rate_left) if part == "left"
                          else (self.r_rate_right, self.f_rate_right))
        return alpha * beta * self.r + self.f, alpha * beta * r_rate + f_rate


def _inc(d, ua, dua, ub, dub) -> np.ndarray:
    """Input increment (2, ...) of one cubic-hold step ``d`` from end data."""
    return (np.multiply.outer(d.g0, ua) + np.multiply.outer(d.g1, ub)
            + np.multiply.outer(d.h0, dua) + np.multiply.outer(d.h1, dub))


def _piece(alpha, beta, a, b, start, end, kink=None) -> np.ndarray:
    """Increment over ``[a, b]`` (local times, s), split at ``kink = (t, u, du-, du+)``."""
    if kink is None or not a < kink[0] < b:
        d = discretize(alpha, beta, 1.0, b - a, "cubic")
        if kink is not None and abs(kink[0] - a) <= _ON_GRID * (b - a):
            start = (start[0], kink[3])
        if kink is not None and abs(kink[0] - b) <= _ON_GRID * (b - a):
            end = (end[0], kink[2])
        return _inc(d, start[0], start[1], end[0], end[1])
    t, u, du_l, du_r = kink
    d1 = discretize(alpha, beta, 1.0, t - a, "cubic")
    d2 = discretize(alpha, beta, 1.0, b - t, "cubic")
    v1 = _inc(d1, start[0], start[1], u, du_l)
    return np.tensordot(d2.Ad, v1, axes=(1, 0)) + _inc(d2, u, du_r, end[0], end[1])


def kink_increments(kink: PlanKink, alpha: float, beta: float, h: float, u: np.ndarray,
                    du: np.ndarray) -> np.ndarray:
    """Input increments (6, ...) of the step ``kink.k`` (rows: full y, z; halves y, z each).

    ``u``, ``du`` (2, ...): the input and its rate at ``t_k`` and ``t_k+1`` from the plan's
    samples (the kink sample's rate there is the left-hand one).
    """
    at = lambda x: np.broadcast_to(x, u.shape[1:])          # kink data onto the step's shape
    u_l, du_l = map(at, kink.input(alpha, beta, "left"))
    du_r = at(kink.input(alpha, beta, "right")[1])
    start, end = (u[0], du[0]), (u[1], du[1])
    if kink.on_grid:                      # the step starts at the kink: right-hand slope
        start = (u[0], du_r)
        mid = (0.5 * (start[0] + end[0]) + h * (start[1] - end[1]) / 8,
               1.5 * (end[0] - start[0]) / h - 0.25 * (start[1] + end[1]))
        cut = None
    else:
        mid = tuple(map(at, kink.input(alpha, beta, "mid")))
        cut = (kink.t - kink.k * h, u_l, du_l, du_r)           # local time within the step
    first = _piece(alpha, beta, 0.0, h / 2, start, mid, cut)
    second = _piece(alpha, beta, h / 2, h, mid, end, cut)
    half = discretize(alpha, beta, 1.0, h / 2, "cubic")
    full = np.tensordot(half.Ad, first, axes=(1, 0)) + second
    return np.concatenate([full, first, second])
