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

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError

__all__ = ["GaussianBasis", "WIDTH_RULES", "widths_from_centers", "normalize_log_activations",
           "normalized_slope"]

WIDTH_RULES = ("reference", "jsi", "overlap")


def widths_from_centers(centers: np.ndarray, rule: str = "reference") -> np.ndarray:
    """Inverse squared widths ``h_i`` from centre spacing by a named rule (see module doc)."""
    centers = np.asarray(centers, dtype=float)
    if centers.ndim != 1 or centers.size < 2:
        raise ParameterError(f"need at least 2 basis centres, got shape {centers.shape}")
    spacing = np.abs(np.diff(centers))
    if np.any(spacing <= 0):
        raise ParameterError("basis centres must be distinct")
    spacing = np.append(spacing, spacing[-1])
    if rule == "reference":
        return 0.5 / (0.55 * spacing) ** 2
    if rule == "jsi":
        return 1.0 / spacing**2
    if rule == "overlap":
        sigma = 0.5 * spacing / np.sqrt(-2.0 * np.log(0.7))
        return 1.0 / (2.0 * sigma**2)
    raise ParameterError(f"unknown width rule {rule!r}; choose one of {WIDTH_RULES}")


_LOG_FLOOR = -700.0   # exp(-700) = 9.9e-305: still a normal double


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
    c = np.array(basis.centers, dtype=float)
    h = np.array(basis.widths, dtype=float)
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
