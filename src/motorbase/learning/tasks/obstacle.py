"""Obstacle avoidance: penetration depth into spheres / boxes plus path length (3-D or any D).

For a rollout ``y`` (T, D) sampled every ``dt``::

    J = w_p sum_t depth(y_t) dt + w_l sum_t ||y_{t+1} - y_t||

``depth`` is the largest penetration over the obstacles, each inflated by ``margin``:
a sphere (centre c, radius r) ``max(0, r - ||y - c||)``; an axis-aligned box (centre c,
half extents h) ``max(0, min_i (h_i - |y_i - c_i|))`` -- the distance to the nearest face
for a point inside. The time integral (rather than the peak) gives the updater a signal
that shrinks as the path moves out of the obstacle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ...errors import ParameterError

__all__ = ["Box", "ObstacleTask", "Sphere"]


@dataclass(frozen=True)
class Sphere:
    """A ball obstacle: ``center`` (D,), ``radius`` (units of the rollout)."""

    center: tuple[float, ...]
    radius: float

    def depth(self, ys: np.ndarray, margin: float) -> np.ndarray:
        """Penetration depth of points (..., D), shape (...)."""
        gap = np.linalg.norm(ys - np.asarray(self.center, dtype=float), axis=-1)
        return np.maximum(self.radius + margin - gap, 0.0)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box obstacle: ``center`` (D,), ``half_extents`` (D,)."""

    center: tuple[float, ...]
    half_extents: tuple[float, ...]

    def depth(self, ys: np.ndarray, margin: float) -> np.ndarray:
        """Penetration depth of points (..., D) (distance to the nearest face inside), (...)."""
        inside = np.asarray(self.half_extents, dtype=float) + margin - np.abs(
            ys - np.asarray(self.center, dtype=float))
        return np.maximum(inside.min(axis=-1), 0.0)


class ObstacleTask:
    """Cost of entering obstacles plus path length (module docstring).

    Parameters
    ----------
    obstacles : list of Sphere or Box
    penetration_weight : float, default 100
    length_weight : float, default 1
    margin : float, default 0
        Clearance added to every obstacle.
    """

    def __init__(self, obstacles: list[Sphere | Box], penetration_weight: float = 100.0,
                 length_weight: float = 1.0, margin: float = 0.0) -> None:
        if not obstacles or not all(isinstance(o, (Sphere, Box)) for o in obstacles):
            raise ParameterError("obstacles must be a non-empty list of Sphere / Box")
        for name, value in (("penetration_weight", penetration_weight),
                            ("length_weight", length_weight), ("margin", margin)):
            if not np.isfinite(value) or value < 0:
                raise ParameterError(f"{name} must be >= 0, got {value!r}")
        self.obstacles = list(obstacles)
        self.penetration_weight, self.length_weight = float(penetration_weight), float(length_weight)
        self.margin = float(margin)

    def depths(self, ys: ArrayLike) -> np.ndarray:
        """Largest penetration depth per sample of rollouts (K, T, D), shape (K, T)."""
        ys = np.asarray(ys, dtype=float)
        return np.max([o.depth(ys, self.margin) for o in self.obstacles], axis=0)

    def batch(self, t: ArrayLike, ys: ArrayLike) -> np.ndarray:
        """Costs of rollouts ``ys`` (K, T, D) sampled at ``t`` (T,), shape (K,)."""
        t, ys = np.asarray(t, dtype=float), np.asarray(ys, dtype=float)
        steps = np.diff(t)
        depth = self.depths(ys)
        penetration = (0.5 * (depth[:, 1:] + depth[:, :-1]) * steps).sum(axis=1)
        length = np.linalg.norm(np.diff(ys, axis=1), axis=-1).sum(axis=1)
        return self.penetration_weight * penetration + self.length_weight * length

    def __call__(self, t: ArrayLike, y: ArrayLike) -> float:
        """Cost of one rollout ``y`` (T, D)."""
        return float(self.batch(t, np.asarray(y, dtype=float)[None])[0])
