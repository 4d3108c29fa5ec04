"""Argument validation shared by every layer: one place, one wording of the errors."""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError

__all__ = ["as_positive", "as_vector", "MAX_SAMPLES", "MAX_SAMPLES_ENV", "max_samples",
           "check_sample_count", "n_samples", "fmt", "as_float", "as_int", "as_choice",
           "as_path",
           "as_gain_matrix"]


def as_positive(value: Any, name: str) -> float:
    """A positive finite float, else ``ParameterError`` naming ``name``."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(value) or value <= 0.0:
        raise ParameterError(f"{name} must be positive and finite, got {value}")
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
        raise ParameterError(f"{name} contains non-finite values: {fmt(arr)}")
    return arr.copy()


# ----------------------------------------------------------- sample counts
#: Default largest number of samples a generated or resampled trajectory may have
#: (5e6: 83 min at 1 kHz, ~40 MB per dimension and array). Override it with the environment
#: variable ``MOTORBASE_MAX_SAMPLES`` (read at each call).
MAX_SAMPLES = 5_000_000
MAX_SAMPLES_ENV = "MOTORBASE_MAX_SAMPLES"


def max_samples() -> int:
    """The largest sample count allowed: ``$MOTORBASE_MAX_SAMPLES`` if set, else ``MAX_SAMPLES``."""
    text = os.environ.get(MAX_SAMPLES_ENV)
    if text is None:
        return MAX_SAMPLES
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 2:
        raise ParameterError(f"the environment variable {MAX_SAMPLES_ENV} must be an integer "
                             f">= 2, got {text!r}; unset it for the default {MAX_SAMPLES:,}")
    return value


def check_sample_count(n: float, what: str, minimum: int = 2) -> int:
    """``n`` as an int if it lies in ``minimum .. max_samples()``, else ``ParameterError``.

    Called before an allocation of ``n`` samples; ``what`` says where ``n`` came from
    (e.g. ``"duration 1e9 s at dt 0.01 s"``) so the message names the arguments to change.
    """
    limit = max_samples()
    if not n < limit + 1:      # also catches inf and nan
        raise ParameterError(
            f"{what} gives {n:.4g} samples, more than the maximum {limit:,}; use a larger dt or "
            f"a shorter duration, or raise the limit with the environment variable "
            f"{MAX_SAMPLES_ENV}")
    if n < minimum:
        raise ParameterError(f"{what} gives {int(n)} sample(s); a trajectory needs at least 2: "
                             "use a smaller dt or a longer duration")
    return int(n)


def n_samples(duration: float, dt: float, duration_name: str = "duration",
              dt_name: str = "dt") -> int:
    """Samples of a uniform grid ``0, dt, ..., <= duration``: ``floor(duration/dt + 1e-9) + 1``.

    Raises ``ParameterError`` naming ``duration_name`` and ``dt_name`` when the grid would have
    fewer than 2 samples (dt longer than the duration) or more than :func:`max_samples`.
    """
    n = math.floor(duration / dt + 1e-9) + 1 if duration / dt < 1e300 else math.inf
    return check_sample_count(n, f"{duration_name} = {duration:.6g} s with {dt_name} = "
                                 f"{dt:.6g} s")


def fmt(value: Any) -> str:
    """A number or array as plain text for messages: ``nan``, ``1.5``, ``[1, nan]`` -- never
    ``np.float64(nan)``."""
    arr = np.asarray(value)
    if arr.dtype.kind in "biuf":
        if arr.ndim == 0:
            return f"{arr.item():g}" if arr.dtype.kind == "f" else str(arr.item())
        return np.array2string(arr, separator=", ", threshold=8)
    return repr(value)


def as_float(value: Any, name: str) -> float:
    """``float(value)`` for a real number (not a string, array or bool), else ``ParameterError``.

    Non-finite values pass (the caller checks its range, which should exclude NaN)."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or np.ndim(value) != 0:
        raise ParameterError(f"{name} must be a number, got {value!r:.60}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r:.60}") from None


def as_int(value: Any, name: str, minimum: int | None = None) -> int:
    """An integer (not a bool or a float) ``>= minimum``, else ``ParameterError``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or \
            (minimum is not None and value < minimum):
        low = f" >= {minimum}" if minimum is not None else ""
        raise ParameterError(f"{name} must be an integer{low}, got {value!r:.60}")
    return int(value)


def as_choice(value: Any, allowed: Any, name: str) -> str:
    """``value`` if it is one of the strings ``allowed``, else ``ParameterError``."""
    if not isinstance(value, str) or value not in allowed:
        raise ParameterError(f"{name} must be one of {tuple(allowed)}, got {value!r:.60}")
    return value


def as_path(value: Any, name: str = "path") -> "os.PathLike[str] | str":
    """``value`` if it is a file-system path (str or os.PathLike, not empty), else
    ``ParameterError``."""
    if isinstance(value, str) and value:
        return value
    if isinstance(value, os.PathLike) and os.fspath(value):
        return value
    raise ParameterError(f"{name} must be a file path (str or pathlib.Path), got "
                         f"{value!r:.60}")


def as_gain_matrix(value: Any, n_channels: int, name: str) -> np.ndarray:
    """A finite gain matrix (m, m) from a scalar (``g I``), a diagonal (m,) or a matrix (m, m)."""
    m = n_channels
    try:
        gain = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be numeric, got {value!r:.60}") from None
    if not np.all(np.isfinite(gain)):
        raise ParameterError(f"{name} must be finite, got {fmt(gain)}")
    matrix = (gain * np.eye(m) if gain.ndim == 0 else np.diag(gain) if gain.shape == (m,)
              else gain)
    if matrix.shape != (m, m):
        raise ParameterError(f"{name} must be a scalar, ({m},) or ({m}, {m}) for {m} "
                             f"channel(s), got shape {gain.shape}")
    return matrix
