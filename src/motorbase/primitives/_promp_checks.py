"""Shared by ProMP and ProDMP: checks of demonstrations, via-point times and values; copies."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import CHECK_RTOL, check_limits_argument, refuse_outside
from ..core.trajectory import Trajectory
from ..errors import ParameterError, TrajectoryError

__all__ = [
    "check_demos",
    "check_phase_times",
    "check_prior",
    "copy_with",
    "obs_array",
    "stretched_samples",
]

_TIME_TOL = 1e-9


def check_demos(demos: Sequence[Trajectory], n_basis: int, who: str) -> int:
    """Check ``demos`` (>= 2 Trajectories, same D, more samples than basis functions); return D."""
    if isinstance(demos, Trajectory) or not isinstance(demos, Sequence):
        raise TrajectoryError(f"{who}.fit expects a list of Trajectory demonstrations, "
                              f"got {type(demos).__name__}")
    if len(demos) < 2:
        raise TrajectoryError(f"{who}.fit needs at least 2 demonstrations to learn a "
                              f"distribution, got {len(demos)}; for one demonstration use DMP")
    dims = []
    for i, demo in enumerate(demos):
        if not isinstance(demo, Trajectory):
            raise TrajectoryError(f"demonstration {i} is a {type(demo).__name__}, not a Trajectory")
        if demo.n_steps <= n_basis:
            raise TrajectoryError(f"demonstration {i} has {demo.n_steps} samples but n_basis = "
                                  f"{n_basis}; it needs more samples than basis functions")
        dims.append(demo.n_dims)
    if len(set(dims)) != 1:
        first_bad = next(i for i, d in enumerate(dims) if d != dims[0])
        raise TrajectoryError(f"demonstrations have different dimensions: demonstration 0 has "
                              f"{dims[0]}, demonstration {first_bad} has {dims[first_bad]}; "
                              "give demonstrations of one dimension")
    return dims[0]


def check_phase_times(t: ArrayLike, duration: float, name: str) -> np.ndarray:
    """Times (K,) inside [0, duration] (rounding tolerance), else ``ParameterError``."""
    try:
        arr = np.array(t, dtype=float, ndmin=1)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be numeric times (s), got {t!r}") from None
    if arr.ndim != 1 or arr.size == 0:
        raise ParameterError(f"{name} must be a non-empty 1-D array of finite times (s)")
    lo, hi = arr.min(), arr.max()
    tol = _TIME_TOL * max(duration, 1.0)
    if not (lo >= -tol and hi <= duration + tol):          # also catches NaN
        bad = ~((arr >= -tol) & (arr <= duration + tol))
        i = int(np.argmax(bad))
        raise ParameterError(f"{name}[{i}] = {arr[i]!r} s lies outside the phase range "
                             f"[0, {duration!r}] s of the primitive; give finite times within it")
    if lo < 0.0 or hi > duration:
        np.clip(arr, 0.0, duration, out=arr)
    return arr


def check_prior(value: Any) -> float:
    """``prior_strength`` as a finite float >= 0."""
    try:
        kappa = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"prior_strength must be a number >= 0, got {value!r}") from None
    if not np.isfinite(kappa) or kappa < 0:
        raise ParameterError(f"prior_strength must be a finite number >= 0, got {value!r}")
    return kappa


def obs_array(value: ArrayLike, n_obs: int, n_dims: int, name: str) -> np.ndarray:
    """Observed values as (K, D) finite floats (a (D,) vector is accepted for K = 1)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be numeric, got {value!r}") from None
    if arr.shape != (n_obs, n_dims):
        if arr.shape == (n_dims,) and n_obs == 1:
            arr = arr[None, :]
        else:
            raise ParameterError(f"{name} must have shape ({n_obs}, {n_dims}) (one row per "
                                 f"time), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ParameterError(f"{name} contains non-finite values")
    return arr


def copy_with(prim: Any, learned: dict[str, Any]) -> Any:
    """A copy of a fitted primitive with some learned attributes replaced (e.g. a conditioned
    weight distribution); the hyper-parameters were checked already, so no re-validation.
    The demonstrations' weights do not describe the new distribution and are dropped."""
    new = object.__new__(type(prim))
    new.__dict__.update(prim.__dict__)
    new.__dict__.update(learned)
    new.weights_ = np.empty((0, prim.mean_w_.size))
    return new


def stretched_samples(generate: Any, step: Any, limits: Any, policy: str, what: str,
                      max_rounds: int = 8) -> tuple[np.ndarray, float]:
    """Samples ``generate(k)`` (n, T, D), sampled every ``step(k)`` s, within ``limits``.

    All samples share one time grid, so they get one common stretch ``k >= 1`` (the worst
    member's, :meth:`motorbase.Limits.check_batch`), grown by ``1 + 10^(r - 5)`` in round
    ``r`` until every member passes (as :func:`motorbase.core.limits.time_scaled`). A
    workspace violation, or any violation with ``policy="raise"``, raises
    :class:`~motorbase.errors.InfeasibleMovementError` naming the worst member.
    """
    if policy not in ("scale", "raise"):
        raise ParameterError(f"policy must be 'scale' or 'raise', got {policy!r}")
    limits = check_limits_argument(limits)
    y = generate(1.0)
    if limits is None:
        return y, 1.0
    k = 1.0
    for round_ in range(max_rounds + 1):
        steps = np.full(y.shape[0], float(step(k)))
        factors, excess = limits.check_batch(y, steps)
        if not (np.any(excess > 0) or np.any(factors > 1.0 + CHECK_RTOL)):
            return y, k
        if policy == "raise" or round_ == max_rounds or np.any(excess > 0):
            refuse_outside(limits, y, steps, what, factors, excess)
        k *= float(factors.max()) * (1.0 + 10.0 ** (round_ - 5))
        y = generate(k)
    return y, k   # pragma: no cover - the loop returns or raises
