"""The via-point task of dmpbbo (Stulp): pass through a point, with a small acceleration penalty.

For a rollout ``y`` (T, D) sampled at ``t`` (T,)::

    J = w_v max(0, ||y(t_v) - v|| - r) + w_a sum_t sum_d ydd_d(t)^2 / (D T)

``t_v`` is the first sample with ``t >= time``; with ``time=None`` the distance is the
smallest over the whole rollout (dmpbbo's 2-D demo). ``r`` is the radius within which the
via-point term is 0. ``ydd`` is the second derivative by central differences
(``numpy.gradient`` twice, second order inside, first order at the ends). This is
dmpbbo's ``TaskViapoint.evaluate_rollout_local`` with ``goal_weight = 0`` and
``regularization_weight = 0`` (dmpbbo takes ``ydd`` from the DMP integration).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ...core.validation import as_vector
from ...errors import ParameterError

__all__ = ["ViaPointTask"]


class ViaPointTask:
    """Cost of missing a via-point plus a small acceleration penalty (module docstring).

    Parameters
    ----------
    viapoint : array-like, shape (D,)
        The point ``v`` to pass through (units of the rollout).
    time : float, optional
        When to be there (s); None: at any time (closest approach).
    radius : float, default 0
        Distance within which the via-point term is 0.
    viapoint_weight : float, default 1
    acceleration_weight : float, default 5e-5
        dmpbbo's demo values.
    """

    def __init__(self, viapoint: ArrayLike, time: float | None = None, radius: float = 0.0,
                 viapoint_weight: float = 1.0, acceleration_weight: float = 5e-5) -> None:
        self.viapoint = np.asarray(viapoint, dtype=float).ravel()
        if self.viapoint.size == 0 or not np.all(np.isfinite(self.viapoint)):
            raise ParameterError(f"viapoint must be a finite vector (D,), got {viapoint!r}")
        self.time = None if time is None else float(time)
        for name, value in (("radius", radius), ("viapoint_weight", viapoint_weight),
                            ("acceleration_weight", acceleration_weight)):
            if not np.isfinite(value) or value < 0:
                raise ParameterError(f"{name} must be >= 0, got {value!r}")
        self.radius = float(radius)
        self.viapoint_weight = float(viapoint_weight)
        self.acceleration_weight = float(acceleration_weight)

    def _check(self, t: np.ndarray, ys: np.ndarray) -> None:
        as_vector(self.viapoint, ys.shape[-1], "viapoint")
        if self.time is not None and not t[0] <= self.time <= t[-1]:
            raise ParameterError(f"via-point time {self.time} s lies outside the rollout "
                                 f"[{t[0]}, {t[-1]}] s")

    def distances(self, t: ArrayLike, ys: ArrayLike) -> np.ndarray:
        """Distance ``||y(t_v) - v||`` (or the closest approach) of rollouts (K, T, D), (K,)."""
        t, ys = np.asarray(t, dtype=float), np.asarray(ys, dtype=float)
        self._check(t, ys)
        gaps = np.linalg.norm(ys - self.viapoint, axis=-1)              # (K, T)
        if self.time is None:
            return gaps.min(axis=-1)
        return gaps[:, int(np.argmax(t >= self.time))]

    def batch(self, t: ArrayLike, ys: ArrayLike) -> np.ndarray:
        """Costs of rollouts ``ys`` (K, T, D) sampled at ``t`` (T,), shape (K,)."""
        t, ys = np.asarray(t, dtype=float), np.asarray(ys, dtype=float)
        via = np.maximum(self.distances(t, ys) - self.radius, 0.0)
        ydd = np.gradient(np.gradient(ys, t, axis=1), t, axis=1)
        n_steps, n_dims = ys.shape[1], ys.shape[2]
        acc = np.square(ydd).reshape(ys.shape[0], -1).sum(axis=1) / (n_dims * n_steps)
        return self.viapoint_weight * via + self.acceleration_weight * acc

    def __call__(self, t: ArrayLike, y: ArrayLike) -> float:
        """Cost of one rollout ``y`` (T, D)."""
        return float(self.batch(t, np.asarray(y, dtype=float)[None])[0])
