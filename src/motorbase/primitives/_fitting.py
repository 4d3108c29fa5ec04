"""Least-squares machinery shared by the primitives' ``fit`` methods.

* :func:`ridge_factor` / :func:`solve_factored` -- ridge regression
  ``argmin ||A c - b||^2 + lam ||c||^2`` with ``lam = ridge * trace(A^T A) / N`` through a
  Cholesky factor that can be reused for many right-hand sides.
* A small LRU cache of fit designs (exact position responses of the basis functions on one
  time grid, with their factor), so fitting many demonstrations recorded on the same grid
  builds the design once. :func:`clear_caches` empties it (and the discretisation cache).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, Callable

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from ..core.lti import discretize

__all__ = ["ridge_factor", "solve_factored", "cached_design", "clear_caches"]

_DESIGN_CACHE: "OrderedDict[tuple, tuple]" = OrderedDict()
_DESIGN_CACHE_ENTRIES = 8
_DESIGN_CACHE_MAX_SIZE = 2_000_000  # floats per cached response matrix


def clear_caches() -> None:
    """Empty the memoised fit designs and discretisations (e.g. to time a cold fit)."""
    _DESIGN_CACHE.clear()
    discretize.cache_clear()


def ridge_factor(design: np.ndarray, ridge: float):
    """Cholesky factor of ``design^T design + lam I`` (``None`` when ridge = 0: use lstsq)."""
    if ridge <= 0:
        return None
    gram = design.T @ design
    lam = ridge * np.trace(gram) / design.shape[1]
    try:
        return cho_factor(gram + lam * np.eye(design.shape[1]), check_finite=False)
    except np.linalg.LinAlgError:
        return None


def solve_factored(design: np.ndarray, factor, target: np.ndarray) -> np.ndarray:
    if factor is None:
        return np.linalg.lstsq(design, target, rcond=None)[0]
    return cho_solve(factor, design.T @ target, check_finite=False)


def cached_design(key: tuple, build: Callable[[], Any], size: int) -> Any:
    """Return the cached design for ``key`` or ``build()`` it (cached when ``size`` is small)."""
    hit = _DESIGN_CACHE.get(key)
    if hit is not None:
        _DESIGN_CACHE.move_to_end(key)
        return hit
    value = build()
    if size <= _DESIGN_CACHE_MAX_SIZE:
        _DESIGN_CACHE[key] = value
        while len(_DESIGN_CACHE) > _DESIGN_CACHE_ENTRIES:
            _DESIGN_CACHE.popitem(last=False)
    return value
