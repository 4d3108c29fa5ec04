"""Rhythmic DMP (Ijspeert, Nakanishi, Hoffmann, Pastor, Schaal 2013) and the periodic machinery.

Per degree of freedom (Ijspeert et al. 2013, Neural Computation 25(2), eqs. 2.1, 2.7, 2.8)::

    tau dz/dt = alpha_z (beta_z (g - y) - z) + r f(phi) + c_a
    tau dy/dt = z + c_v
    tau dphi/dt = 1                                  (phi(t) = phi0 + t / tau, never wrapped)
    f(phi)    = sum_i psi_i(phi) w_i / sum_i psi_i(phi),   psi_i = exp(h_i (cos(phi - c_i) - 1))

``g`` is the centre of the oscillation, ``tau = period / (2 pi)``, ``r`` the amplitude factor
(``r = 1`` at learning time). The phase has a closed form, so the input
``u = alpha_z beta_z g + r f`` is known in advance and the exact discretisation of
:mod:`motorbase.core.lti` (cubic input hold) integrates the system -- rollout, batch and runner
alike. Online changes of ``g`` and ``r`` are low-pass filtered in closed form,
``tau dg/dt = alpha_g (g_new - g)`` (same for ``r``), so they stay exactly integrable.

:class:`~._periodic_base._PeriodicPrimitive` (module ``_periodic_base``) holds what the
rhythmic and the transient-rhythmic DMP share: fitting through the linear-in-weights
rollout, rollout, superposition batches, the runner and files; a subclass supplies the
canonical state and the forcing features. The step-wise runner is in ``_periodic_runner``.
"""


from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits
from ..core.trajectory import Trajectory, as_finite_array
from ..core.vonmises import DEFAULT_WIDTH_FACTOR, VonMisesBasis
from ..errors import ParameterError, TrajectoryError
from ._base import as_positive
from ._periodic_base import _PeriodicPrimitive
from ._periodic_runner import PeriodicRunner, Start

__all__ = ["RhythmicDMP", "PeriodicRunner", "RHYTHMIC_FIT_METHODS", "orbital_distance"]

RHYTHMIC_FIT_METHODS = ("positions", "forcing-ls", "forcing-lwr")


def orbital_distance(points: ArrayLike, cycle: ArrayLike) -> np.ndarray:
    """Distance of each point to the closed polyline through the cycle samples.

    Parameters
    ----------
    points : array-like, shape (T, k)
    cycle : array-like, shape (M, k)
        Samples of one period (the polyline is closed from the last sample to the first).

    Returns
    -------
    ndarray, shape (T,)
    """
    p = np.atleast_2d(as_finite_array(points, "points"))
    a = as_finite_array(cycle, "cycle")
    if p.ndim != 2 or a.ndim != 2 or a.shape[0] < 2 or p.shape[1] != a.shape[1]:
        raise TrajectoryError(f"points (T, k) and cycle (M >= 2, k) must share k, got shapes "
                              f"{p.shape} and {a.shape}")
    seg = np.roll(a, -1, axis=0) - a
    seg2 = np.maximum(np.sum(seg * seg, axis=1), 1e-300)
    out = np.empty(p.shape[0])
    for i in range(0, p.shape[0], 256):
        d = p[i:i + 256, None, :] - a[None]
        s = np.clip(np.sum(d * seg, axis=2) / seg2, 0.0, 1.0)
        out[i:i + 256] = np.sqrt(np.min(np.sum((d - s[..., None] * seg) ** 2, axis=2), axis=1))
    return out


class RhythmicDMP(_PeriodicPrimitive):
    """Rhythmic DMP with von Mises bases and exact integration (module docstring).

    Parameters
    ----------
    n_basis : int, default 25
        Number of von Mises kernels N, ``c_i = 2 pi (i-1)/N``.
    alpha_z : float, default 25
    beta_z : float, optional
        Defaults to ``alpha_z / 4`` (critical damping).
    width_factor : float, default 1.0
        ``h_i = width_factor * N``. Narrower kernels leave a ripple of relative size
        ``exp(-N / (2 width_factor))`` at N x the movement frequency, amplified ~N times per
        derivative (:mod:`motorbase.core.vonmises`); 2.5 (the 0.1.0 default) gave 27 % RMS
        acceleration error on a 4-harmonic signal, 1.0 gives 0.16 %.
    fit_method : {"positions", "forcing-ls", "forcing-lwr"}
        ``"positions"``: ridge least squares of the exact discrete rollout (linear in the
        weights) on the demonstrated positions; ``"forcing-ls"``: ridge regression on
        ``f_target = tau^2 ydd - alpha_z (beta_z (g - y) - tau yd)``; ``"forcing-lwr"``:
        ``w_i = sum_j psi_ij f_j / sum_j psi_ij`` (Ijspeert et al. 2013, r = 1).
    alpha_g : float or None, default 12.5
        Rate of the goal / amplitude filter of the runner (None: changes act at once).
    ridge : float, default 1e-10
        Ridge regularisation relative to the mean squared regressor norm.
    hold : {"cubic", "linear"}

    Attributes
    ----------
    weights_ : ndarray, shape (N, D)
    goal_ : ndarray, shape (D,)
        Centre: mean of the demonstration over its whole periods.
    y0_, yd0_ : ndarray, shape (D,)
        Start state of the demonstration. ``amplitude_`` (D,): half its peak-to-peak range.
    tau_ : float
        ``period / (2 pi)`` (s); ``period_`` the period. ``dt_``, ``duration_`` (s).
    """

    def __init__(self, n_basis: int = 25, alpha_z: float = 25.0, beta_z: float | None = None,
                 width_factor: float = DEFAULT_WIDTH_FACTOR, fit_method: str = "positions",
                 alpha_g: float | None = 12.5, ridge: float = 1e-10, hold: str = "cubic") -> None:
        if isinstance(n_basis, bool) or not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
            raise ParameterError(f"n_basis must be an integer >= 2, got {n_basis!r}")
        self.n_basis = int(n_basis)
        self.width_factor = as_positive(width_factor, "width_factor")
        if not isinstance(fit_method, str) or fit_method not in RHYTHMIC_FIT_METHODS:
            raise ParameterError(f"fit_method must be one of {RHYTHMIC_FIT_METHODS}, got {fit_method!r}")
        self.fit_method = fit_method
        self._init_dynamics(alpha_z, beta_z, alpha_g, ridge, hold)

    @property
    def basis(self) -> VonMisesBasis:
        """The von Mises kernels over the phase (memoised per hyper-parameters)."""
        key = (self.n_basis, self.width_factor)
        hit = self.__dict__.get("_basis_cache")
        if hit is None or hit[0] != key:
            hit = (key, VonMisesBasis.uniform(self.n_basis, self.width_factor))
            self.__dict__["_basis_cache"] = hit
        return hit[1]

    def _n_features(self) -> int:
        return self.n_basis

    def _advance(self, start: Start, t, tau: float):
        return 1.0, start[1] + np.asarray(t, dtype=float) / tau

    def _features(self, t, start, tau):
        values, slope = self.basis.normalized_with_slope(start[1] + t / tau)
        return values, slope / tau

    def fit(self, traj: Trajectory, period: float | None = None) -> "RhythmicDMP":
        """Learn weights, centre, period and start state from a periodic demonstration.

        Parameters
        ----------
        traj : Trajectory
            Demonstration, shape (T, D); resampled to its median step if not uniform.
        period : float, optional
            Period (s). Estimated by :func:`motorbase.primitives.frequency.estimate_period`
            when not given. The fit uses the longest whole number of periods from the start.

        Returns
        -------
        self
        """
        traj = self._uniform(traj)
        period = self._period(traj, period)
        part = self._whole_periods(traj, period)
        if part.n_steps <= self.n_basis:
            raise TrajectoryError(f"the demonstration has {part.n_steps} samples over its whole "
                                  f"periods but n_basis = {self.n_basis}; it needs more samples")
        tau = period / (2 * math.pi)
        goal = self._centre(part, period)
        rows = [{"t": part.t - part.t[0], "dt": float(traj.dt), "traj": part, "start": (1.0, 0.0)}]
        self.weights_ = self._fit_rows(rows, tau, goal, self.fit_method)
        self.goal_, self.y0_, self.yd0_ = goal, part.y[0].copy(), part.yd[0].copy()
        self.amplitude_ = 0.5 * np.ptp(part.y, axis=0)
        self.tau_, self.dt_, self.duration_ = tau, float(traj.dt), float(part.duration)
        return self

    def rollout(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                goal: ArrayLike | None = None, tau: float | None = None,
                amplitude: ArrayLike | None = None, phase0: float = 0.0, dt: float | None = None,
                duration: float | None = None, coupling: Any = None,
                limits: Limits | None = None, policy: str = "scale") -> Trajectory:
        """Execute the primitive; return the trajectory sampled every ``dt`` from t = 0.

        Parameters
        ----------
        y0, yd0 : array-like, shape (D,), optional
            Start position and velocity (units/s); default the demonstration's (velocity
            scaled by ``tau_ / tau``).
        goal : array-like, shape (D,), optional
            Centre of the oscillation. ``amplitude`` (D,) or scalar: factor r (default 1).
        tau : float, optional
            ``period / (2 pi)`` (s). ``phase0``: phase at t = 0 (rad).
        dt, duration : float, optional
            Step and length (s); default the demonstration's step and fitted duration
            (scaled with ``tau``).
        coupling : None, (c_v, c_a) or CouplingTerm, optional
            Runs the runner loop (:mod:`motorbase.core.coupling`).
        limits : Limits, optional
            Bounds the rollout must respect; a rollout that breaks one has its period
            stretched, ``tau' = k tau`` (``yd0 / k``, ``duration k``), re-checked
            (``meta["time_scale"] = k``); workspace violations raise. ``None``: no check.
        policy : {"scale", "raise"}

        Returns
        -------
        Trajectory
        """
        return self._execute(y0, yd0, goal, tau, amplitude, dt, duration, coupling,
                             (1.0, float(phase0)), limits, policy)
