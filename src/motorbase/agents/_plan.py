"""An agent's plan for :class:`~motorbase.agents.SpringPair`: :class:`AgentPlan` and :func:`plan_gains`.

A plan is the moving target ``r(t)`` and forcing ``f(t)`` (physical units) on the pair's uniform
grid, built from arrays, a sampling function, a fitted DMP or a fitted modified DMP
(Kulvicius et al. 2013, RAS 61(12); seed report D2.2.1 sec. 2.5, eq. 2.3).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..primitives._base import as_positive
from ._kinks import PlanKink

__all__ = ["AgentPlan", "plan_gains"]


def _check_plan_array(a: np.ndarray, name: str) -> np.ndarray:
    if a.ndim not in (2, 3) or a.shape[-2] < 2 or a.shape[-1] not in (2, 3):
        raise ParameterError(f"AgentPlan.{name} must have shape (T, n) or (B, T, n) with T >= 2 and "
                             f"n in (2, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"AgentPlan.{name} contains non-finite values")
    return a


@dataclass(frozen=True)
class AgentPlan:
    """An agent's plan on the uniform grid ``t_k = k dt``: moving target and forcing.

    Parameters
    ----------
    r : ndarray, shape (T, n) or (B, T, n)
        Moving target ``r(t)`` (m).
    f : ndarray, same shape
        Forcing ``f(t)`` (m/s^2), physical units (see the module docstring for DMP units).
    dt : float
        Grid step (s).
    r_rate, f_rate : ndarray, same shape, optional
        Time derivatives (for the cubic input hold); default ``numpy.gradient`` with
        ``edge_order=2`` (exact for quadratic signals). At a kink, the left-hand ones.
    kinks : tuple of PlanKink
        Times where the input's slope jumps, with the one-sided data the integrator needs
        to keep its order across them (:mod:`motorbase.agents._kinks`); set by
        :meth:`from_modified_dmp`.
    """

    r: np.ndarray
    f: np.ndarray
    dt: float
    r_rate: np.ndarray | None = None
    f_rate: np.ndarray | None = None
    kinks: tuple[PlanKink, ...] = ()

    def __post_init__(self) -> None:
        as_positive(self.dt, "AgentPlan.dt")
        r = _check_plan_array(np.asarray(self.r, dtype=float), "r")
        f = _check_plan_array(np.asarray(self.f, dtype=float), "f")
        if f.shape != r.shape:
            raise ParameterError(f"AgentPlan.f has shape {f.shape} but r has {r.shape}")
        fields = {"r": r, "f": f}
        for name, base in (("r_rate", r), ("f_rate", f)):
            value = getattr(self, name)
            rate = (np.gradient(base, self.dt, axis=-2, edge_order=2) if value is None
                    else _check_plan_array(np.asarray(value, dtype=float), name))
            if rate.shape != r.shape:
                raise ParameterError(f"AgentPlan.{name} has shape {rate.shape}, expected {r.shape}")
            fields[name] = rate
        for name, value in fields.items():
            value = np.array(value, dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def from_function(cls, sample: Callable[[np.ndarray], tuple], n_steps: int,
                      dt: float) -> AgentPlan:
        """Plan from ``sample(t) -> (r, f)`` or ``(r, f, r_rate, f_rate)`` on ``t = dt * arange(n_steps)``.

        This is how a fitted modified DMP becomes a plan (it samples its moving target and
        gated forcing in physical units on the simulation grid).
        """
        t = as_positive(dt, "dt") * np.arange(int(n_steps))
        out = tuple(sample(t))
        if len(out) not in (2, 4):
            raise ParameterError(f"sample(t) must return (r, f) or (r, f, r_rate, f_rate), got "
                                 f"{len(out)} arrays")
        return cls(*out[:2], dt, *out[2:])

    @classmethod
    def constant(cls, goal: ArrayLike, n_steps: int, dt: float) -> AgentPlan:
        """Fixed target ``r = goal`` and no forcing (the end-of-movement system)."""
        g = np.asarray(goal, dtype=float)
        r = np.broadcast_to(g[..., None, :], g.shape[:-1] + (int(n_steps), g.shape[-1]))
        return cls(r, np.zeros_like(r), dt, np.zeros_like(r), np.zeros_like(r))

    @classmethod
    def from_dmp(cls, dmp: Any, n_steps: int, y0: ArrayLike | None = None,
                 goal: ArrayLike | None = None, tau: float | None = None,
                 dt: float | None = None) -> AgentPlan:
        """Exact plan of a fitted :class:`~motorbase.primitives.DMP` (``r = g``, ``f = s x sum phi w``).

        Simulate it with ``alpha = dmp.alpha_z / tau`` and ``beta = dmp.beta / tau``
        (:func:`plan_gains`).
        """
        y0, _, goal, tau, dt = dmp._defaults(y0, None, goal, tau, dt)
        t = dt * np.arange(int(n_steps))
        u, du = dmp.inputs(t, tau=tau, y0=y0, goal=goal)
        stiff = dmp.alpha_z * dmp.beta
        r = np.broadcast_to(goal, u.shape)
        return cls(r, (u - stiff * goal) / tau**2, dt, np.zeros_like(u), du / tau**2)

    @classmethod
    def from_modified_dmp(cls, dmp: Any, n_steps: int, y0: ArrayLike | None = None,
                          goal: ArrayLike | None = None, tau: float | None = None,
                          dt: float | None = None) -> AgentPlan:
        """Exact plan of a fitted :class:`~motorbase.primitives.modified_dmp.ModifiedDMP`.

        Samples its moving target ``r(t) = y0 + (g - y0) rho(t/tau)`` and gated forcing on
        ``t = dt * arange(n_steps)`` and converts them to physical units: ``f = sigma v f(s) /
        tau^2``. Simulate with ``alpha = dmp.alpha_z / tau`` and ``beta = dmp.beta / tau``
        (see :func:`plan_gains`); then ``k = 0`` reproduces ``dmp.rollout`` to rounding error.
        The kinks of the input (``dmp.kinks(tau)``: the phase stopping at ``tau``, a linear
        target's ramp end) inside the grid become :class:`PlanKink` entries, so a plan that
        runs past ``tau`` keeps the O(h^4) accuracy (0.1.0: O(h^2) after ``tau``).
        """
        dmp._check_fitted()
        tau = dmp.tau_ if tau is None else as_positive(tau, "tau")
        dt = dmp.dt_ if dt is None else as_positive(dt, "dt")
        y0 = dmp.y0_ if y0 is None else np.asarray(y0, dtype=float)
        goal = dmp.goal_ if goal is None else np.asarray(goal, dtype=float)
        t = dt * np.arange(int(n_steps))
        scale = dmp.forcing_scale(y0, goal)
        stiff = dmp.alpha_z * dmp.beta

        def parts(times: np.ndarray, side: str = "left") -> tuple[np.ndarray, ...]:
            u, du = dmp.inputs(times, tau, y0, goal, scale, side=side)
            rho, drho = dmp.target_system.profile(times, tau, side)
            r, r_rate = y0 + (goal - y0) * rho[:, None], (goal - y0) * drho[:, None]
            return r, (u - stiff * r) / tau**2, r_rate, (du - stiff * r_rate) / tau**2

        kinks = []
        for kappa in dmp.kinks(tau):
            j = kappa / dt
            k = int(np.floor(j + 1e-9))
            if not 0 <= k < int(n_steps) - 1:
                continue
            at = np.array([kappa])
            r_k, f_k, r_left, f_left = (a[0] for a in parts(at, "left"))
            _, _, r_right, f_right = (a[0] for a in parts(at, "right"))
            mid = [a[0] for a in parts(np.array([(k + 0.5) * dt]))]
            kinks.append(PlanKink(float(kappa), k, j - k <= 1e-9, r_k, f_k, r_left, f_left,
                                  r_right, f_right, *mid))
        return cls(*parts(t)[:2], dt, *parts(t)[2:], kinks=tuple(kinks))

    @property
    def n_steps(self) -> int:
        """Number of grid points T."""
        return int(self.r.shape[-2])

    @property
    def n_dims(self) -> int:
        """Spatial dimension n (2 or 3)."""
        return int(self.r.shape[-1])

    def inputs(self, alpha: float, beta: float) -> tuple[np.ndarray, np.ndarray]:
        """Known input ``u = alpha beta r + f`` (m/s^2) and ``du/dt``, time axis first: (T, [B,] n)."""
        u = alpha * beta * self.r + self.f
        du = alpha * beta * self.r_rate + self.f_rate
        return np.moveaxis(u, -2, 0), np.moveaxis(du, -2, 0)


def plan_gains(dmp: Any, tau: float | None = None) -> tuple[float, float]:
    """Physical ``(alpha, beta)`` (1/s) of a DMP's ``tau dz/dt = alpha_z (beta_z (g - y) - z)``.

    ``alpha = alpha_z / tau``, ``beta = beta_z / tau``; ``tau`` defaults to the demonstration's.
    """
    tau = dmp.tau_ if tau is None else as_positive(tau, "tau")
    return dmp.alpha_z / tau, dmp.beta / tau
