"""Periodic (von Mises) basis functions over an angle, for rhythmic forcing terms.

``psi_i(phi) = exp(h_i (cos(phi - c_i) - 1))`` (Ijspeert et al. 2013, Neural Computation
25(2), eq. 2.8), and the normalised form ``phi_i = psi_i / sum_j psi_j`` used by the rhythmic
DMP's forcing term ``f = r sum_i phi_i w_i``. The kernels are 2 pi-periodic, so the phase need
never be wrapped. Normalisation is done in log space, so it never divides by an underflowed 0.

Default layout: ``c_i = 2 pi (i - 1) / N`` and ``h_i = N`` (``width_factor = 1``).

Why ``h = N`` and not the ``2.5 N`` of 0.1.0: near its centre a kernel is a Gaussian of angular
variance ``1/h``, and equally spaced Gaussians (spacing ``2 pi / N``) normalise to a partition of
unity whose kernels carry a ripple at ``N`` times the movement frequency of relative size
``~ exp(-N^2 / (2 h)) = exp(-N / (2 width_factor))`` (Poisson summation of the Gaussian). The
spring-damper filters that ripple out of the positions, but each time derivative multiplies it by
about ``N``: with ``h = 2.5 N`` (``N = 25``) a 4-harmonic signal comes back with 0.17 % position,
2.6 % velocity and 27 % acceleration RMS error; with ``h = N``: 1e-5, 1.6e-4 and 1.6e-3. Keep
``N / (2 width_factor) >= 12`` when choosing fewer kernels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from .basis import normalize_log_activations, normalized_slope, set_kernel_arrays

__all__ = ["VonMisesBasis", "DEFAULT_WIDTH_FACTOR"]

#: ``h_i = DEFAULT_WIDTH_FACTOR * N`` (module docstring: the ripple ``exp(-N / (2 factor))``).
DEFAULT_WIDTH_FACTOR = 1.0


@dataclass(frozen=True)
class VonMisesBasis:
    """Von Mises kernels ``psi_i(phi) = exp(h_i (cos(phi - c_i) - 1))`` over an angle (rad).

    Parameters
    ----------
    centers : array-like, shape (N,)
        Kernel centres ``c_i`` (rad).
    widths : array-like, shape (N,)
        Concentrations ``h_i`` (> 0, dimensionless); ``1/sqrt(h_i)`` is roughly the kernel's
        angular standard deviation.

    See Also
    --------
    motorbase.core.basis.GaussianBasis : the non-periodic counterpart for discrete DMPs.
    """

    centers: np.ndarray
    widths: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        set_kernel_arrays(self, "von Mises")

    @classmethod
    def uniform(cls, n_basis: int, width_factor: float = DEFAULT_WIDTH_FACTOR) -> "VonMisesBasis":
        """``N`` kernels with ``c_i = 2 pi (i-1)/N`` and ``h_i = width_factor * N``."""
        if isinstance(n_basis, bool) or not isinstance(n_basis, (int, np.integer)) or n_basis < 1:
            raise ParameterError(f"n_basis must be an integer >= 1, got {n_basis!r}")
        width_factor = float(width_factor)
        if not np.isfinite(width_factor) or width_factor <= 0:
            raise ParameterError(f"width_factor must be positive and finite, got {width_factor!r}")
        centers = 2.0 * np.pi * np.arange(n_basis) / n_basis
        return cls(centers, np.full(n_basis, width_factor * n_basis))

    @property
    def n_basis(self) -> int:
        """Number of kernels N."""
        return int(self.centers.size)

    def _log_activations(self, phi: np.ndarray) -> np.ndarray:
        return self.widths * (np.cos(phi[..., None] - self.centers) - 1.0)

    def activations(self, phi: ArrayLike) -> np.ndarray:
        """Unnormalised ``psi_i(phi)`` in (0, 1], shape ``phi.shape + (N,)``."""
        return np.exp(self._log_activations(np.asarray(phi, dtype=float)))

    def normalized(self, phi: ArrayLike) -> np.ndarray:
        """``phi_i = psi_i / sum_j psi_j``, shape ``phi.shape + (N,)``; rows sum to 1."""
        return normalize_log_activations(self._log_activations(np.asarray(phi, dtype=float)))

    def normalized_with_slope(self, phi: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Normalised kernels and their derivative with respect to the angle.

        ``d phi_i / d phi = phi_i (g_i - sum_j phi_j g_j)`` with ``g_i = -h_i sin(phi - c_i)``
        (the derivative of ``log psi_i``).

        Returns
        -------
        values, slope : ndarray, each shape ``phi.shape + (N,)``
            ``slope`` in 1/rad.
        """
        phi = np.asarray(phi, dtype=float)
        values = self.normalized(phi)
        log_slope = -self.widths * np.sin(phi[..., None] - self.centers)
        return values, normalized_slope(values, log_slope)
