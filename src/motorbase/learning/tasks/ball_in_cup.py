"""Ball-in-cup (Kober & Peters 2009) in MuJoCo as a cost on cup reference movements.

A rollout ``y`` (T, 2) is the cup's reference position ``(x, z)`` (m, relative to the start)
every ``dt``; :func:`motorbase.sim.ball_in_cup.simulate_ball_in_cup` runs it and the cost is
(after Kober & Peters 2009, "Policy search for motor primitives in robotics", NIPS, sec. 4.3,
who use the ball-to-rim distance when the ball passes the rim downwards)::

    J = ||b(T) - c(T) - [0, r]|| + min_t ||b(t) - c(t) - [0, h]|| + w_e mean_t ||ydd(t)||^2

with ``b`` the ball and ``c`` the cup position, ``r`` the ball radius (the target is the
ball resting on the bottom), ``h`` the rim height (the closest approach of the ball to the
cup opening shapes the cost for rollouts that miss) and ``w_e`` the effort weight on the
commanded accelerations (central differences). ``success(t, y)`` says whether the ball is in
the cup at the end. Needs the ``sim`` extra.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ...errors import ParameterError
from ...sim.ball_in_cup import CUP, ball_in_cup_success, simulate_ball_in_cup

__all__ = ["BallInCupTask"]


class BallInCupTask:
    """Cost of a cup movement in the MuJoCo ball-in-cup model (module docstring).

    Parameters
    ----------
    effort_weight : float, default 1e-5
        Weight ``w_e`` of the mean squared commanded acceleration ((m/s^2)^2).
    string : float, default ``CUP["string"]``
        String length (m).
    """

    def __init__(self, effort_weight: float = 1e-5, string: float = CUP["string"]) -> None:
        if not np.isfinite(effort_weight) or effort_weight < 0:
            raise ParameterError(f"effort_weight must be >= 0, got {effort_weight!r}")
        if not np.isfinite(string) or string <= 0:
            raise ParameterError(f"string must be a positive length (m), got {string!r}")
        self.effort_weight, self.string = float(effort_weight), float(string)

    def simulate(self, t: ArrayLike, ys: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Cup and ball positions (K, T, 2) for cup references ``ys`` (K, T, 2) at ``t`` (T,)."""
        t, ys = np.asarray(t, dtype=float), np.asarray(ys, dtype=float)
        if ys.ndim != 3 or ys.shape[2] != 2:
            raise ParameterError(f"ball-in-cup rollouts must have shape (K, T, 2) (cup x, z), "
                                 f"got {ys.shape}")
        return simulate_ball_in_cup(ys - ys[:, :1], float(t[1] - t[0]), string=self.string)

    def batch(self, t: ArrayLike, ys: ArrayLike) -> np.ndarray:
        """Costs of rollouts ``ys`` (K, T, 2) sampled at ``t`` (T,), shape (K,)."""
        t, ys = np.asarray(t, dtype=float), np.asarray(ys, dtype=float)
        cup, ball = self.simulate(t, ys)
        rel = ball - cup
        end = np.linalg.norm(rel[:, -1] - [0.0, CUP["ball_radius"]], axis=-1)
        rim = np.linalg.norm(rel - [0.0, CUP["height"]], axis=-1).min(axis=1)
        ydd = np.gradient(np.gradient(ys, t, axis=1), t, axis=1)
        effort = np.square(ydd).sum(axis=-1).mean(axis=1)
        return end + rim + self.effort_weight * effort

    def __call__(self, t: ArrayLike, y: ArrayLike) -> float:
        """Cost of one cup movement ``y`` (T, 2)."""
        return float(self.batch(t, np.asarray(y, dtype=float)[None])[0])

    def success(self, t: ArrayLike, ys: ArrayLike) -> np.ndarray:
        """Whether the ball ends in the cup, for rollouts (K, T, 2) (or one (T, 2)), (K,)."""
        ys = np.asarray(ys, dtype=float)
        single = ys.ndim == 2
        cup, ball = self.simulate(t, ys[None] if single else ys)
        ok = ball_in_cup_success(cup[:, -1], ball[:, -1])
        return ok[0] if single else ok
