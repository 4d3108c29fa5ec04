"""Argument validation shared by every layer: one place, one wording of the errors."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError

__all__ = ["as_positive", "as_vector"]


def as_positive(value: Any, name: str) -> float:
    """A positive finite float, else ``ParameterError`` naming ``name``."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(value) or value <= 0.0:
        raise ParameterError(f"{name} must be positive and finite, got {value!r}")
    return value


def as_vector(value: ArrayLike, n_dims: int, name: str) -> np.ndarray:
    """A finite float vector of shape ``(n_dims,)`` (a scalar is broadcast)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be numeric, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(n_dims, float(arr))
    if arr.shape != (n_dims,):
        raise ParameterError(f"{name} must have shape ({n_dims},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} contains non-finite values: {arr}")
    return arr.copy()
