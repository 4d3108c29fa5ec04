"""Two-dimensional canonical system with a stable limit cycle of radius 1, in closed form.

Polar coordinates ``(rho, phi)``, Cartesian state ``xi = rho [cos phi, sin phi]``. The angle
advances uniformly, the radius is attracted to 1 by one of two radial laws (spec section 4.1,
reconstruction of Ernesti et al. 2012, Humanoids -- every constant configurable)::

    tau dphi/dt = 1                                          (both laws)
    "hopf":    tau drho/dt = gamma rho (1 - rho^2)           (Hopf normal form, Righetti 2006)
               rho(t)^2 = 1 / (1 + (1/rho0^2 - 1) exp(-2 gamma t / tau)),   rho0 > 0
    "linear":  tau drho/dt = gamma (1 - rho)                 ([DES] no singular origin)
               rho(t) = 1 - (1 - rho0) exp(-gamma t / tau),                 rho0 >= 0

The Hopf law in Cartesian form is ``tau dxi1/dt = gamma (1 - rho^2) xi1 - xi2``,
``tau dxi2/dt = gamma (1 - rho^2) xi2 + xi1``; ``rho = 0`` is an unstable fixed point, so the
Hopf canonical start must have ``rho0 > 0``.

Documented settling time: from any ``rho0`` in ``[0.01, 2]`` the radius error
``|rho - 1|`` is below ``1e-3`` for all ``t >= 8 tau / gamma`` (both laws;
:meth:`LimitCycle.nominal_settling_time`). Hopf from 0.01 needs ``2 gamma t / tau > 15.4``,
the linear law needs ``gamma t / tau > 6.9``. :meth:`LimitCycle.settling_time` gives the
exact time for any range and tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from .validation import as_positive

__all__ = ["LimitCycle", "RADIAL_LAWS", "SETTLING_FACTOR"]

RADIAL_LAWS = ("hopf", "linear")
#: ``t_settle = SETTLING_FACTOR * tau / gamma`` (see module docstring).
SETTLING_FACTOR = 8.0



@dataclass(frozen=True)
class LimitCycle:
    """Closed-form 2-D canonical system ``(rho, phi)`` with a stable unit cycle.

    Parameters
    ----------
    gamma : float, default 1
        Radial convergence rate (dimensionless, > 0), in units of ``1/tau``.
    radial : {"hopf", "linear"}
        Radial law (module docstring).
    """

    gamma: float = 1.0
    radial: str = "hopf"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gamma", as_positive(self.gamma, "gamma"))
        if not isinstance(self.radial, str) or self.radial not in RADIAL_LAWS:
            raise ParameterError(f"radial must be one of {RADIAL_LAWS}, got {self.radial!r}")

    # ------------------------------------------------------------ validation
    def check_start(self, rho0: float) -> float:
        """``rho0`` as float, or ``ParameterError`` if the radial law cannot start there."""
        try:
            rho0 = float(rho0)
        except (TypeError, ValueError):
            raise ParameterError(f"canonical start radius must be a number, got {rho0!r}") from None
        low_ok = rho0 > 0.0 if self.radial == "hopf" else rho0 >= 0.0
        if not np.isfinite(rho0) or not low_ok:
            need = "> 0 (rho = 0 is the unstable fixed point of the Hopf law)" \
                if self.radial == "hopf" else ">= 0"
            raise ParameterError(f"canonical start radius must be finite and {need}, got {rho0!r}")
        return rho0

    # ----------------------------------------------------------- closed form
    def radius(self, t: ArrayLike, tau: float, rho0: float) -> np.ndarray:
        """``rho(t)`` from ``rho(0) = rho0`` (closed form of the radial law), shape of ``t``."""
        t = np.asarray(t, dtype=float)
        rho0 = self.check_start(rho0)
        if self.radial == "hopf":
            c = 1.0 / rho0**2 - 1.0
            return 1.0 / np.sqrt(1.0 + c * np.exp(-2.0 * self.gamma * t / tau))
        return 1.0 - (1.0 - rho0) * np.exp(-self.gamma * t / tau)

    def radius_rate(self, rho: ArrayLike, tau: float) -> np.ndarray:
        """``drho/dt`` (1/s): ``gamma rho (1 - rho^2) / tau`` or ``gamma (1 - rho) / tau``."""
        rho = np.asarray(rho, dtype=float)
        if self.radial == "hopf":
            return self.gamma * rho * (1.0 - rho**2) / tau
        return self.gamma * (1.0 - rho) / tau

    @staticmethod
    def phase(t: ArrayLike, tau: float, phi0: float = 0.0) -> np.ndarray:
        """``phi(t) = phi0 + t / tau`` (rad, not wrapped)."""
        return phi0 + np.asarray(t, dtype=float) / tau

    def state(self, t: ArrayLike, tau: float, rho0: float, phi0: float = 0.0
              ) -> tuple[np.ndarray, np.ndarray]:
        """``(rho(t), phi(t))``, each the shape of ``t``."""
        return self.radius(t, tau, rho0), self.phase(t, tau, phi0)

    @staticmethod
    def cartesian(rho: ArrayLike, phi: ArrayLike) -> np.ndarray:
        """``xi = rho [cos phi, sin phi]``, shape ``rho.shape + (2,)``."""
        rho = np.asarray(rho, dtype=float)
        phi = np.asarray(phi, dtype=float)
        return np.stack([rho * np.cos(phi), rho * np.sin(phi)], axis=-1)

    def rhs_cartesian(self, xi: ArrayLike, tau: float) -> np.ndarray:
        """``dxi/dt`` of the Cartesian ODE (for reference integrators), shape of ``xi`` (..., 2).

        ``dxi/dt = (drho/dt / rho) xi + [-xi2, xi1] / tau``; for ``"hopf"`` this is
        ``(gamma (1 - rho^2) xi + [-xi2, xi1]) / tau``. The linear law is singular at ``xi = 0``.
        """
        xi = np.asarray(xi, dtype=float)
        rho = np.linalg.norm(xi, axis=-1, keepdims=True)
        if self.radial == "hopf":
            radial = self.gamma * (1.0 - rho**2) / tau
        else:
            radial = self.gamma * (1.0 - rho) / (tau * rho)
        rot = np.stack([-xi[..., 1], xi[..., 0]], axis=-1) / tau
        return radial * xi + rot

    # ----------------------------------------------------------------- times
    def time_to_radius(self, rho0: float, rho1: float, tau: float) -> float:
        """Time (s) from ``rho0`` to ``rho1``; ``rho1`` must lie between ``rho0`` and 1 (or equal rho0)."""
        rho0 = self.check_start(rho0)
        rho1 = float(rho1)
        if rho1 == rho0:
            return 0.0
        if not (min(rho0, 1.0) <= rho1 <= max(rho0, 1.0)) or rho1 == 1.0:
            raise ParameterError(
                f"radius {rho1} is not reached from {rho0}: it must lie strictly between the "
                "start and the cycle radius 1"
            )
        if self.radial == "hopf":
            s = np.log((1.0 / rho0**2 - 1.0) / (1.0 / rho1**2 - 1.0))
            return float(tau * s / (2.0 * self.gamma))
        return float(tau / self.gamma * np.log((1.0 - rho0) / (1.0 - rho1)))

    def settling_time(self, tau: float, tol: float = 1e-3,
                      rho_range: tuple[float, float] = (0.01, 2.0)) -> float:
        """Exact time (s) after which ``|rho - 1| < tol`` for every start in ``rho_range``.

        The approach to 1 is monotone, so the worst starts are the ends of the range.
        """
        worst = 0.0
        for rho0 in rho_range:
            rho0 = self.check_start(rho0)
            if abs(rho0 - 1.0) < tol:
                continue
            target = 1.0 - tol if rho0 < 1.0 else 1.0 + tol
            worst = max(worst, self.time_to_radius(rho0, target, tau))
        return worst

    def nominal_settling_time(self, tau: float) -> float:
        """The documented settling time ``8 tau / gamma`` (s): radius error < 1e-3 from [0.01, 2]."""
        return SETTLING_FACTOR * tau / self.gamma

    @staticmethod
    def gamma_for(t_reach: float, tau: float, rho0: float, rho_reach: float = 0.99,
                  radial: str = "hopf") -> float:
        """``gamma`` such that the radius goes from ``rho0`` to ``rho_reach`` in ``t_reach`` s.

        Hopf (spec section 4.2 step 3): ``gamma = tau/(2 t) ln((1/rho0^2 - 1)/(1/rho_reach^2 - 1))``;
        linear: ``gamma = tau/t ln((1 - rho0)/(1 - rho_reach))``.
        """
        t_reach = as_positive(t_reach, "t_reach")
        unit = LimitCycle(1.0, radial)
        return unit.time_to_radius(rho0, rho_reach, tau) / t_reach
