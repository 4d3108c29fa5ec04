"""Keep the shape of a given movement (e.g. one the motion database synthesized) and pass a
new via-point.

For a rollout ``y`` (T, D) and the reference path ``p`` (T, D) on the same time grid::

    J = w_s sqrt(mean_t ||y_t - p_t||^2) + ViaPointTask(v, t_v, r)(t, y)

(the via-point term of :class:`~motorbase.learning.tasks.ViaPointTask`, with its small
acceleration penalty). The reference is compared on the first ``min(T, T_ref)`` samples.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ...errors import ParameterError
from .viapoint import ViaPointTask

__all__ = ["ShapeViaPointTask"]


class ShapeViaPointTask:
    """Distance to a reference path plus a via-point term (module docstring).

    Parameters
    ----------
    reference : array-like, shape (T_ref, D)
        The path to keep (sampled like the rollouts).
    viapoint, time, radius, acceleration_weight :
        As for :class:`ViaPointTask`.
    shape_weight : float, default 1
    """

    def __init__(self, reference: ArrayLike, viapoint: ArrayLike, time: float | None = None,
                 radius: float = 0.0, shape_weight: float = 1.0,
                 acceleration_weight: float = 5e-5) -> None:
        self.reference = np.asarray(reference, dtype=float)
        if self.reference.ndim != 2 or not np.all(np.isfinite(self.reference)):
            raise ParameterError(f"reference must be a finite (T, D) array, got shape "
                                 f"{self.reference.shape}")
        if not np.isfinite(shape_weight) or shape_weight < 0:
            raise ParameterError(f"shape_weight must be >= 0, got {shape_weight!r}")
        self.shape_weight = float(shape_weight)
        self.via = ViaPointTask(viapoint, time=time, radius=radius,
                                acceleration_weight=acceleration_weight)

    def shape_errors(self, ys: ArrayLike) -> np.ndarray:
        """RMS distance of rollouts (K, T, D) to the reference, shape (K,)."""
        ys = np.asarray(ys, dtype=float)
        n = min(ys.shape[1], self.reference.shape[0])
        gap = np.square(ys[:, :n] - self.reference[:n]).sum(axis=-1)
        return np.sqrt(gap.mean(axis=1))

    def batch(self, t: ArrayLike, ys: ArrayLike) -> np.ndarray:
        """Costs of rollouts ``ys`` (K, T, D) sampled at ``t`` (T,), shape (K,)."""
        return self.shape_weight * self.shape_errors(ys) + self.via.batch(t, ys)

    def __call__(self, t: ArrayLike, y: ArrayLike) -> float:
        """Cost of one rollout ``y`` (T, D)."""
        return float(self.batch(t, np.asarray(y, dtype=float)[None])[0])
