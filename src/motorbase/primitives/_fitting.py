"""Least-squares machinery shared by the primitives' ``fit`` methods.

* :func:`ridge_factor` / :func:`solve_factored` -- ridge regression
  ``argmin ||A c - b||^2 + lam ||c||^2`` with ``lam = ridge * trace(A^T A) / N`` through a
  Cholesky factor that can be reused for many right-hand sides.
* :func:`position_design` -- the exact discrete position responses of a DMP's basis inputs
  on one time grid (kernels on windows, band-limited filtering, Gram of rows with leading
  zeros), their ridge factor and the free-response bases.
* A small LRU cache of fit designs, so fitting many demonstrations recorded on the same grid
  builds the design once. :func:`clear_caches` empties it (and the discretisation cache).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, Callable

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs

from ..core.lti import discretize

__all__ = ["ridge_factor", "solve_factored", "cached_design", "clear_caches", "leading_zero_gram",
           "position_design"]

_DESIGN_CACHE: "OrderedDict[tuple, tuple]" = OrderedDict()
_DESIGN_CACHE_ENTRIES = 8
_DESIGN_CACHE_MAX_SIZE = 2_000_000  # floats per cached response matrix


def clear_caches() -> None:
    """Empty the memoised fit designs and discretisations (e.g. to time a cold fit)."""
    _DESIGN_CACHE.clear()
    discretize.cache_clear()


def leading_zero_gram(rows: np.ndarray, starts: np.ndarray, chunks: int = 6) -> np.ndarray:
    """``rows @ rows.T`` for rows that are exactly 0 before ``starts`` (non-decreasing).

    The columns are cut into ``chunks`` ranges; a range only multiplies the rows that have
    started before its end, which skips the known zeros (about half the products for
    evenly spread starts).
    """
    n_rows, n = rows.shape
    gram = np.zeros((n_rows, n_rows))
    edges = np.linspace(0, n, chunks + 1).astype(int)
    active = np.searchsorted(starts, edges[1:], side="left")
    for lo, hi, r in zip(edges[:-1], edges[1:], active):
        if r:
            block = rows[:r, lo:hi]
            gram[:r, :r] += block @ block.T
    return gram


def ridge_factor(design: np.ndarray, ridge: float, gram: np.ndarray | None = None):
    """Upper Cholesky factor of ``design^T design + lam I`` (``None`` when ridge = 0, or the
    matrix is not numerically positive definite: :func:`solve_factored` then uses lstsq).

    ``lam = ridge * trace(design^T design) / N`` (LAPACK ``dpotrf`` called directly: the
    SciPy wrappers' argument checks cost as much as the 50 x 50 factorisation). ``gram``:
    ``design^T design`` if already known (e.g. from :func:`leading_zero_gram`).
    """
    if ridge <= 0:
        return None
    gram = design.T @ design if gram is None else gram.copy()
    lam = ridge * np.trace(gram) / design.shape[1]
    gram.flat[::design.shape[1] + 1] += lam
    factor, info = dpotrf(gram, lower=0, clean=0, overwrite_a=1)
    if info != 0:
        return None
    return factor


def solve_factored(design: np.ndarray, factor, target: np.ndarray) -> np.ndarray:
    """``argmin ||design c - target||^2 + lam ||c||^2`` from :func:`ridge_factor`'s factor."""
    if factor is None:
        return np.linalg.lstsq(design, target, rcond=None)[0]
    coef, info = dpotrs(factor, design.T @ target, lower=0)
    if info != 0:  # pragma: no cover - dpotrs only fails on invalid arguments
        raise np.linalg.LinAlgError(f"dpotrs failed with info = {info}")
    return coef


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


def position_design(dmp: Any, t: np.ndarray, tau: float, dt: float):
    """Design of ``DMP._fit_positions``: ``(R (T, N), factor, F (T, 3 or 4))``.

    ``R[:, i]`` is the exact discrete position response (zero start) to the basis input
    ``Phi_i = x phi_i(x)`` with derivative ``dPhi_i/dt``; ``factor`` is R's ridge factor;
    ``F`` holds the responses to a unit ``y0``, a unit ``z0``, a unit constant input and, for
    ``scaling="pastor"``, the input ``x``. When the kernels are local enough, they are
    evaluated on windows (:meth:`GaussianBasis.windowed_normalized_with_slope`), filtered
    there (:meth:`SpringDamperDiscretization.windowed_positions`), and the Gram skips the
    responses' leading zeros; otherwise the dense path runs. Both equal the straightforward
    computation to rounding (tests hold them to 1e-12 of an extended-precision reference).
    """
    disc = dmp.discretization(tau, dt)
    phase = dmp.phase_system
    x = phase.value(t, tau)
    windows = dmp.basis.windowed_normalized_with_slope(x)
    gram = None
    if windows is None:
        _, _, big_phi, big_phi_dt = dmp._regressors(t, tau)
        responses = disc.positions(np.zeros((2, dmp.n_basis)), big_phi, big_phi_dt)
    else:
        xw, phi, slope = windows.x, windows.phi, windows.slope
        slope *= xw                                        # x dphi/dx
        slope += phi
        slope *= phase.rate(xw, tau)                       # dPhi/dt = (phi + x phi') dx/dt
        phi *= xw                                          # Phi = x phi
        rows = disc.windowed_positions(windows.starts, phi, slope, t.shape[0])
        if dmp.ridge > 0 and np.all(np.diff(windows.starts) >= 0):
            gram = leading_zero_gram(rows, windows.starts)   # rows are 0 before windows
        responses = rows.T
    bases = disc.unit_responses(t.shape[0])
    if dmp.scaling == "pastor":
        phase_response = disc.positions(np.zeros(2), x, phase.rate(x, tau))
        bases = np.column_stack([bases, phase_response])
    return responses, ridge_factor(responses, dmp.ridge, gram), bases
