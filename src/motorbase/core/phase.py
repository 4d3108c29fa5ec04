"""Phase (canonical) systems and gates that drive the forcing term of a primitive.

All phase systems are autonomous and have closed-form solutions, so a phase value at
any time is computed exactly, never integrated.

* :class:`ExponentialPhase` -- ``tau * dx/dt = -alpha_x * x``, ``x(0) = 1``
  (Ijspeert et al. 2013, Neural Computation 25(2), eq. 2.2).
* :class:`LinearPhase` -- ``s = t / tau`` clipped to ``[0, 1]`` (Kulvicius et al. 2012,
  IEEE T-RO 28(1); the linear phase of the "modified" DMP).
* :class:`SigmoidGate` -- ``tau * dv/dt = -alpha_v * v * (1 - v / v_max)``, ``v(0) = 1``: a
  logistic decay that stays near 1 and drops near the end (Kulvicius et al. 2012).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from .validation import as_float, as_positive

__all__ = ["ExponentialPhase", "LinearPhase", "SigmoidGate"]



@dataclass(frozen=True)
class ExponentialPhase:
    """Exponentially decaying phase ``x(t) = x0 * exp(-alpha_x * t / tau)``.

    Solves ``tau * dx/dt = -alpha_x * x`` exactly (Ijspeert et al. 2013, eq. 2.2).
    With the library convention ``tau = T`` (movement duration) the phase reaches
    ``x_end = exp(-alpha_x)`` at ``t = T``.

    Parameters
    ----------
    alpha_x : float
        Decay rate (dimensionless, > 0). ``ExponentialPhase.from_end(0.01)`` gives
        ``alpha_x = ln 100 ~ 4.605``.
    """

    alpha_x: float = float(np.log(100.0))

    def __post_init__(self) -> None:
        as_positive(self.alpha_x, "alpha_x")

    @classmethod
    def from_end(cls, x_end: float) -> "ExponentialPhase":
        """Phase that reaches ``x_end`` (in (0, 1)) at ``t = tau``."""
        x_end = float(x_end)
        if not 0.0 < x_end < 1.0:
            raise ParameterError(f"x_end must lie in (0, 1), got {x_end!r}")
        return cls(alpha_x=float(-np.log(x_end)))

    @property
    def x_end(self) -> float:
        """Phase value at ``t = tau``."""
        return float(np.exp(-self.alpha_x))

    def value(self, t: ArrayLike, tau: float, x0: float = 1.0) -> np.ndarray:
        """Phase ``x(t)``, array of the shape of ``t`` (``t`` in seconds from the start)."""
        return x0 * np.exp(-self.alpha_x * np.asarray(t, dtype=float) / tau)

    def rate(self, x: ArrayLike, tau: float) -> np.ndarray:
        """Time derivative ``dx/dt = -alpha_x * x / tau`` (1/s)."""
        return -self.alpha_x * np.asarray(x, dtype=float) / tau


@dataclass(frozen=True)
class LinearPhase:
    """Phase linear in time, ``s(t) = min(t / tau, 1)`` (Kulvicius et al. 2012)."""

    def value(self, t: ArrayLike, tau: float, s0: float = 0.0) -> np.ndarray:
        """Phase ``s(t) = clip(s0 + t / tau, 0, 1)``."""
        return np.clip(s0 + np.asarray(t, dtype=float) / tau, 0.0, 1.0)

    def rate(self, s: ArrayLike, tau: float) -> np.ndarray:
        """``ds/dt = 1/tau`` while ``s < 1``, else 0."""
        s = np.asarray(s, dtype=float)
        return np.where(s < 1.0, 1.0 / tau, 0.0)


@dataclass(frozen=True)
class SigmoidGate:
    """Logistic gate ``v(s) = v_max / (1 + (v_max - 1) * exp(alpha_v * s))`` with ``s = t/tau``.

    The exact solution of ``tau * dv/dt = -alpha_v * v * (1 - v/v_max)``, ``v(0) = 1``
    (Kulvicius et al. 2012). It stays close to 1 for most of the movement and drops
    near its end, so the forcing term is not squashed early.

    Parameters
    ----------
    alpha_v : float
        Rate (> 0).
    v_max : float
        Upper equilibrium (> 1); ``v_max - 1`` is the head-room.

    See Also
    --------
    SigmoidGate.from_end_value : choose ``alpha_v`` from ``v(tau)``.
    """

    alpha_v: float = float(np.log(9.0 / 1e-6))
    v_max: float = 1.0 + 1e-6

    def __post_init__(self) -> None:
        as_positive(self.alpha_v, "alpha_v")
        if not isinstance(self.v_max, (int, float, np.integer, np.floating)) \
                or isinstance(self.v_max, bool) or not np.isfinite(float(self.v_max)) \
                or self.v_max <= 1.0:
            raise ParameterError(f"v_max must be finite and > 1, got {self.v_max!r}")

    @classmethod
    def from_end_value(cls, v_end: float = 0.1, headroom: float = 1e-6) -> "SigmoidGate":
        """Gate with ``v(tau) = v_end`` and ``v_max = 1 + headroom`` (dmpbbo's parameterisation)."""
        headroom = as_positive(headroom, "headroom")
        if not 1e-15 <= headroom <= 1e6:
            raise ParameterError(f"headroom must lie in [1e-15, 1e6] (v_max = 1 + headroom must "
                                 f"differ from 1 in floating point), got {headroom:g}")
        v_max = 1.0 + headroom
        v_end = as_float(v_end, "v_end")
        if not 0.0 < v_end < 1.0:
            raise ParameterError(f"v_end must lie in (0, 1), got {v_end!r}")
        alpha_v = np.log((v_max / v_end - 1.0) / (v_max - 1.0))
        return cls(alpha_v=float(alpha_v), v_max=v_max)

    def value(self, s: ArrayLike) -> np.ndarray:
        """Gate value at normalised time ``s = t/tau`` (array like ``s``)."""
        s = np.asarray(s, dtype=float)
        return self.v_max / (1.0 + (self.v_max - 1.0) * np.exp(self.alpha_v * s))

    def slope(self, s: ArrayLike) -> np.ndarray:
        """``dv/ds = -alpha_v * v * (1 - v / v_max)``."""
        v = self.value(s)
        return -self.alpha_v * v * (1.0 - v / self.v_max)
