"""Normalised radial basis functions over a scalar phase variable.

``GaussianBasis``: ``psi_i(x) = exp(-h_i (x - c_i)^2)`` and the normalised form
``phi_i(x) = psi_i(x) / sum_j psi_j(x)`` used by the forcing term of discrete DMPs
(Ijspeert et al. 2013, eq. 2.3). Normalisation is done in log space (log-sum-exp), so it
never divides by an underflowed zero.

Width rules (``h_i`` from the spacing ``dc_i = |c_{i+1} - c_i|``, last width copied):

* ``"reference"`` -- ``h_i = 0.5 / (0.55 dc_i)^2`` (Schaal's reference ``dcp.m``),
* ``"jsi"`` -- ``h_i = 1 / dc_i^2`` (the Ude/Gams/Nemec convention),
* ``"overlap"`` -- neighbours intersect at height 0.7: ``sigma = 0.59 dc``, ``h = 1/(2 sigma^2)``
  (dmpbbo's default, used for the linear phase of the modified DMP).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError

__all__ = ["GaussianBasis", "WIDTH_RULES", "widths_from_centers", "normalize_log_activations",
           "normalized_slope", "KernelWindows", "WINDOW_LOG_CUT"]

WIDTH_RULES = ("reference", "jsi", "overlap")


def _float_array(value: object, name: str) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a numeric array, got {value!r:.60}") from None


def widths_from_centers(centers: np.ndarray, rule: str = "reference") -> np.ndarray:
    """Inverse squared widths ``h_i`` from centre spacing by a named rule (see module doc)."""
    centers = _float_array(centers, "centers")
    if not isinstance(rule, str):
        raise ParameterError(f"unknown width rule {rule!r:.60}; choose one of {WIDTH_RULES}")
    if centers.ndim != 1 or centers.size < 2:
        raise ParameterError(f"need at least 2 basis centres, got shape {centers.shape}")
    spacing = np.abs(np.diff(centers))
    if np.any(spacing <= 0):
        raise ParameterError("basis centres must be distinct")
    spacing = np.append(spacing, spacing[-1])
    with np.errstate(over="ignore", divide="ignore"):
        widths = _widths(spacing, rule)
    if not np.all(np.isfinite(widths)) or widths.max() > 1e150:
        raise ParameterError(
            f"basis centres {float(spacing.min()):.3g} apart give widths beyond floating point "
            "(h_i ~ 1/spacing^2); the phase range is too small: for a DMP use a larger x_end "
            "(e.g. >= 1e-8) or fewer basis functions")
    return widths


def _widths(spacing: np.ndarray, rule: str) -> np.ndarray:
    if rule == "reference":
        widths = 0.5 / (0.55 * spacing) ** 2
    elif rule == "jsi":
        widths = 1.0 / spacing**2
    elif rule == "overlap":
        sigma = 0.5 * spacing / np.sqrt(-2.0 * np.log(0.7))
        widths = 1.0 / (2.0 * sigma**2)
    else:
        raise ParameterError(f"unknown width rule {rule!r}; choose one of {WIDTH_RULES}")
    return widths


_LOG_FLOOR = -700.0   # exp(-700) = 9.9e-305: still a normal double
WINDOW_LOG_CUT = 41.5  # windowed kernels: psi_i < exp(-41.5) = 9.5e-19 count as exactly 0
_WINDOW_MIN_SUM = 1e-3  # ... provided every sample's kernel sum is at least this


class KernelWindows(NamedTuple):
    """Normalised kernels stored only on a window of samples around each centre.

    Kernel ``i`` occupies samples ``starts[i] .. starts[i] + W - 1`` of the grid and is exactly 0
    elsewhere (see :meth:`GaussianBasis.windowed_normalized_with_slope`).
    """

    starts: np.ndarray   # (N,) int, first sample of each window
    index: np.ndarray    # (N, W) int, the grid sample of each window entry
    x: np.ndarray        # (N, W) phase at those samples
    phi: np.ndarray      # (N, W) normalised kernels phi_i
    slope: np.ndarray    # (N, W) d phi_i / dx


def normalize_log_activations(log_a: np.ndarray) -> np.ndarray:
    """``exp(log_a)`` normalised over the last axis, by log-sum-exp (never divides by 0).

    Works in place on ``log_a`` and returns it, rows summing to 1. Activations whose shifted
    log is below -700 are set to exactly 0 (a change below 1e-304 relative to the row's
    largest, 1) without calling ``exp`` on them: ``exp``'s underflow path is about 9x slower
    (measured on a (4248, 100) array: 3.2 ms against 0.37 ms), and exact zeros, unlike tiny
    values, keep later products (Gram matrices, filters) off the subnormal path too.
    """
    log_a -= log_a.max(axis=-1, keepdims=True)
    low = log_a < _LOG_FLOOR
    np.maximum(log_a, _LOG_FLOOR, out=log_a)
    a = np.exp(log_a, out=log_a)
    np.copyto(a, 0.0, where=low)
    a /= a.sum(axis=-1, keepdims=True)
    return a


def normalized_slope(phi: np.ndarray, log_slope: np.ndarray) -> np.ndarray:
    """Derivative of normalised kernels: ``d phi_i = phi_i (g_i - sum_j phi_j g_j)``.

    ``log_slope`` holds ``g_i``, the derivative of ``log psi_i`` with respect to the phase;
    it is overwritten with the result, which is returned.
    """
    log_slope -= np.einsum("...i,...i->...", phi, log_slope)[..., None]
    log_slope *= phi
    return log_slope


def set_kernel_arrays(basis: object, what: str) -> None:
    """Validate ``basis.centers`` / ``basis.widths`` and store read-only float copies.

    Shared by the frozen basis dataclasses (Gaussian here, von Mises in :mod:`.vonmises`).
    """
    c = _float_array(basis.centers, "centers")
    h = _float_array(basis.widths, "widths")
    if c.ndim != 1 or c.shape != h.shape or c.size == 0:
        raise ParameterError(f"centers {c.shape} and widths {h.shape} must be equal 1-D shapes")
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(h)) and np.all(h > 0)):
        raise ParameterError(f"{what} centres must be finite and widths finite and positive")
    c.setflags(write=False)
    h.setflags(write=False)
    object.__setattr__(basis, "centers", c)
    object.__setattr__(basis, "widths", h)


@dataclass(frozen=True)
class GaussianBasis:
    """Gaussian kernels ``psi_i(x) = exp(-h_i (x - c_i)^2)`` over a scalar phase.

    Parameters
    ----------
    centers : array-like, shape (N,)
        Kernel centres ``c_i`` in phase units.
    widths : array-like, shape (N,)
        Inverse squared widths ``h_i`` (> 0).
    """

    centers: np.ndarray
    widths: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        set_kernel_arrays(self, "basis")

    @classmethod
    def from_centers(cls, centers: ArrayLike, rule: str = "reference") -> "GaussianBasis":
        """Basis with widths from the centre spacing by ``rule`` (``WIDTH_RULES``)."""
        centers = np.asarray(centers, dtype=float)
        return cls(centers, widths_from_centers(centers, rule))

    @classmethod
    def _trusted(cls, centers: np.ndarray, widths: np.ndarray) -> "GaussianBasis":
        """Basis from arrays known to be valid (finite centres, positive widths): no checks.

        For callers that build centres and widths themselves (e.g. ``DMP.basis``, which
        rebuilds its basis on every fit); the arrays are made read-only, not copied.
        """
        basis = object.__new__(cls)
        for name, value in (("centers", centers), ("widths", widths)):
            value = np.asarray(value, dtype=float)
            value.setflags(write=False)
            object.__setattr__(basis, name, value)
        return basis

    @property
    def n_basis(self) -> int:
        """Number of kernels N."""
        return int(self.centers.size)

    def _log_activations(self, x: np.ndarray) -> np.ndarray:
        log_a = np.subtract.outer(x, self.centers)      # one array, updated in place
        np.square(log_a, out=log_a)
        log_a *= -self.widths
        return log_a

    def activations(self, x: ArrayLike) -> np.ndarray:
        """Unnormalised ``psi_i(x)``, shape ``x.shape + (N,)``."""
        return np.exp(self._log_activations(np.asarray(x, dtype=float)))

    def normalized(self, x: ArrayLike) -> np.ndarray:
        """``phi_i(x) = psi_i(x) / sum_j psi_j(x)``, shape ``x.shape + (N,)``; rows sum to 1."""
        return normalize_log_activations(self._log_activations(np.asarray(x, dtype=float)))

    def normalized_with_slope(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``phi(x)`` and ``d phi / dx``, each shape ``x.shape + (N,)``.

        Uses ``d phi_i/dx = phi_i (g_i - sum_j phi_j g_j)`` with ``g_i = -2 h_i (x - c_i)``.
        """
        x = np.asarray(x, dtype=float)
        phi = self.normalized(x)
        log_slope = np.subtract.outer(x, self.centers)
        log_slope *= -2.0 * self.widths
        return phi, normalized_slope(phi, log_slope)

    def windowed_normalized_with_slope(self, x: ArrayLike,
                                       cut: float = WINDOW_LOG_CUT) -> KernelWindows | None:
        """``phi`` and ``d phi/dx`` on a monotone phase grid, each kernel on its own window.

        A Gaussian is negligible far from its centre: ``psi_i(x) < exp(-cut)`` when
        ``h_i (x - c_i)^2 > cut``. Every kernel is evaluated on one window of ``W`` consecutive
        samples (``W`` = the widest such band) and is exactly 0 outside it, so the cost is
        ``N W`` instead of ``N T``. The kernel sum of each sample is accumulated over the
        windows that cover it; as long as it is at least 1e-3 the dropped terms change
        ``phi`` by less than ``N exp(-cut) / 1e-3 ~ 5e-14`` of a row (which sums to 1), i.e.
        below the rounding of the dense evaluation.

        Parameters
        ----------
        x : array-like, shape (T,)
            Phase samples, strictly monotone (increasing or decreasing).
        cut : float
            Log threshold below which a kernel counts as 0.

        Returns
        -------
        KernelWindows or None
            ``None`` when windows would not save work (``2 (W + 2) > T``) or some sample's
            kernel sum is below the floor; use :meth:`normalized_with_slope` then.
        """
        x = np.asarray(x, dtype=float)
        n = x.shape[0]
        c, h = self.centers, self.widths
        half = np.sqrt(cut / h)
        grid = -x if n > 1 and x[0] > x[-1] else x      # increasing copy for searchsorted
        sign = -1.0 if grid is not x else 1.0
        lo = np.searchsorted(grid, np.minimum(sign * (c - half), sign * (c + half)), side="left")
        hi = np.searchsorted(grid, np.maximum(sign * (c - half), sign * (c + half)), side="right")
        width = int((hi - lo).max())
        if width < 1 or 2 * (width + 2) > n:
            return None
        starts = np.minimum(lo, n - width)
        index = starts[:, None] + np.arange(width)
        xw = x[index]
        dist = xw - c[:, None]
        psi = np.square(dist)
        psi *= -h[:, None]
        if psi.min() < _LOG_FLOOR:                     # only on odd grids: keep exact zeros
            low = psi < _LOG_FLOOR
            np.maximum(psi, _LOG_FLOOR, out=psi)
            np.exp(psi, out=psi)
            np.copyto(psi, 0.0, where=low)
        else:
            np.exp(psi, out=psi)
        flat = index.ravel()
        total = np.bincount(flat, psi.ravel(), minlength=n)
        if total.min() < _WINDOW_MIN_SUM:
            return None
        psi /= total[index]                             # now phi
        dist *= -2.0 * h[:, None]                       # g_i = d log psi_i / dx
        mean = np.bincount(flat, (psi * dist).ravel(), minlength=n)
        dist -= mean[index]
        dist *= psi                                     # d phi_i/dx = phi_i (g_i - sum phi_j g_j)
        return KernelWindows(starts, index, xw, psi, dist)
