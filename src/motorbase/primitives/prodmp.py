"""Probabilistic dynamic movement primitive (ProDMP; Li, Celik, Blessing, Neumann et al. 2023).

The DMP transformation system (Ijspeert et al. 2013, eq. 2.1; forcing without a goal-start
scale, goal treated as one more weight)::

    tau dz/dt = alpha_z (beta_z (g - y) - z) + x sum_i phi_i(x) w_i,     tau dy/dt = z

is linear, so its solution from a start state ``(y_b, z_b)`` at time ``t_b`` is
(Li et al. 2023, IEEE RA-L 8(4):2325-2332, eqs. 9-13)::

    y(t) = [y_1(t) y_2(t)] c(y_b, z_b) + Phi_p(t)^T w_g,       w_g = [w_1 .. w_N, g]

with homogeneous solutions ``y_1, y_2`` (critically damped: ``e^{-a t}``, ``t e^{-a t}``,
``a = alpha_z / (2 tau)``) and *position basis functions* ``Phi_p`` -- the zero-state
responses to each forcing kernel and to the goal input. Here they are not integrated
numerically but come from the exact discretisation of :mod:`motorbase.core.lti`
(matrix-exponential, cubic-Hermite input): the state responses ``X_j(t) = [y_j, z_j]`` of the
``N + 1`` inputs and the free responses ``e^{A (t - t_b)}`` on the rollout grid, computed once
per grid. Then a rollout, the mean and every sample are matrix products, and a Gaussian
``w_g ~ N(mu, Sigma)`` (learned from the demonstrations' DMP weights and end points) is a
Gaussian over trajectories: conditioning and sampling work as for a ProMP.

Replanning from the current state ``(y_b, yd_b)`` at any ``t_b`` (``replan``) restarts the
responses at ``t_b`` with that state, so position and velocity are continuous there by
construction (Li et al. 2023, sec. IV-C).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.basis import WIDTH_RULES
from ..core.limits import Limits
from ..core.lti import HOLDS
from ..core.serialization import array_from_json
from ..core.trajectory import Trajectory
from ..errors import ParameterError
from ._base import Primitive, as_positive, as_vector, within_limits
from ._gaussian import condition_on_observations, fit_weight_gaussian, sample_gaussian
from ._promp_checks import check_demos, check_phase_times, check_prior, copy_with, stretched_samples
from .dmp import DMP

__all__ = ["ProDMP"]


class ProDMP(Primitive):
    """ProDMP: DMP closed-form position basis with a Gaussian over weights and goal.

    Parameters
    ----------
    n_basis, alpha_z, x_end, width_rule, ridge, hold
        As for :class:`motorbase.DMP` (critical damping, ``beta_z = alpha_z / 4``,
        forcing scaling ``"none"``).
    prior_strength : float, default 1.0
        Covariance prior pseudo-count (see :func:`motorbase.primitives._gaussian.fit_weight_gaussian`).

    Attributes
    ----------
    mean_w_ : ndarray, shape (D (N + 1),)
        Mean of ``w_g`` per dimension ``[w_1 .. w_N, g]``, dimension-major.
    cov_w_ : ndarray, shape (D (N + 1), D (N + 1))
    t0_, y0_, yd0_ : float, ndarray (D,)
        Start time (s) and state of the default rollout (the demonstrations' mean start).
    tau_, dt_ : float
        Mean demonstration duration and median step (s).

    Examples
    --------
    >>> import numpy as np
    >>> from motorbase import ProDMP, Trajectory
    >>> t = np.linspace(0.0, 1.0, 200)
    >>> demos = [Trajectory(t, np.c_[a * (10 * t**3 - 15 * t**4 + 6 * t**5)]) for a in (0.9, 1.1)]
    >>> pd = ProDMP(n_basis=10).fit(demos)
    >>> later = pd.replan(0.5, [0.6], [1.0])
    >>> start = later.rollout()
    >>> float(start.y[0, 0]), float(start.yd[0, 0])
    (0.6, 1.0)
    """

    _fitted_attr = "mean_w_"

    def __init__(self, n_basis: int = 20, alpha_z: float = 25.0, x_end: float = 0.01,
                 width_rule: str = "reference", ridge: float = 1e-10,
                 prior_strength: float = 1.0, hold: str = "cubic") -> None:
        for name, value, allowed in (("width_rule", width_rule, WIDTH_RULES), ("hold", hold, HOLDS)):
            if not isinstance(value, str) or value not in allowed:
                raise ParameterError(f"{name} must be one of {allowed}, got {value!r}")
        self.n_basis, self.alpha_z, self.x_end = n_basis, alpha_z, x_end
        self.width_rule, self.ridge, self.hold = width_rule, ridge, hold
        self.prior_strength = check_prior(prior_strength)
        self._dmp = DMP(n_basis=n_basis, alpha_z=alpha_z, x_end=x_end, width_rule=width_rule,
                        scaling="none", fit_method="positions", ridge=ridge, hold=hold)
        self.n_basis, self.alpha_z, self.x_end = (self._dmp.n_basis, self._dmp.alpha_z,
                                                  self._dmp.x_end)

    @property
    def dmp(self) -> DMP:
        """The underlying (unfitted) DMP whose transformation system the basis integrates."""
        return self._dmp

    @property
    def n_dims_(self) -> int:
        """Number of dimensions D."""
        self._check_fitted()
        return int(self.y0_.size)

    # ------------------------------------------------------------------- fit
    def fit(self, demos: Sequence[Trajectory]) -> ProDMP:
        """Learn ``N(mu, Sigma)`` over ``w_g`` from >= 2 demonstrations of one dimension.

        Each demonstration gets its own DMP fit (exact positions least squares, ``tau`` = its
        duration, ``g`` = its end point); the weight vectors ``[w; g]`` are pooled into a
        Gaussian (Li et al. 2023, sec. IV-A; prior as :class:`motorbase.ProMP`).
        """
        n_dims = check_demos(demos, self.n_basis, "ProDMP")
        m = self.n_basis + 1
        weights = np.empty((len(demos), n_dims * m))
        starts, velocities = [], []
        for i, demo in enumerate(demos):
            fitted = DMP(**self._dmp.get_params()).fit(demo)
            weights[i] = np.vstack([fitted.weights_, fitted.goal_[None, :]]).T.ravel()
            starts.append(fitted.y0_)
            velocities.append(fitted.yd0_)
        self.mean_w_, self.cov_w_ = fit_weight_gaussian(weights, self.prior_strength, n_dims)
        self.weights_ = weights
        self.t0_ = 0.0
        self.y0_ = np.mean(starts, axis=0)
        self.yd0_ = np.mean(velocities, axis=0)
        self.tau_ = float(np.mean([d.duration for d in demos]))
        self.dt_ = float(np.median(np.concatenate([np.diff(d.t) for d in demos])))
        return self

    # ----------------------------------------------------------------- basis
    def state_basis(self, tau: float | None = None, dt: float | None = None,
                    t0: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Grid and response matrices of a rollout from ``t0`` to ``tau``.

        Returns
        -------
        t : ndarray, shape (T,)
            ``t0 + k dt`` (s), ending at or before ``tau``.
        basis : ndarray, shape (T, 2, N + 1)
            Zero-state responses ``[y, z]`` from ``t0`` to each kernel input ``x phi_i(x)``
            and to the goal input ``alpha_z beta_z`` (``Phi_p`` of Li et al. 2023, eq. 13).
        free : ndarray, shape (T, 2, 2)
            ``e^{A (t - t0)}``: responses to a unit start ``y`` and a unit start ``z``.
        """
        self._check_fitted()
        tau = self.tau_ if tau is None else as_positive(tau, "tau")
        dt = self.dt_ if dt is None else as_positive(dt, "dt")
        t0 = self.t0_ if t0 is None else float(check_phase_times(t0, tau, "t0")[0])
        key = (tau, dt, t0)
        cached = self.__dict__.get("_basis_cache")
        if cached is not None and cached[0] == key:
            return cached[1]
        n = int(np.floor((tau - t0) / dt + 1e-9)) + 1
        if n < 2:
            raise ParameterError(f"t0 = {t0} s leaves less than one step dt = {dt} s before tau")
        t = t0 + dt * np.arange(n)
        dmp = self._dmp
        disc = dmp.discretization(tau, dt)
        _, _, big_phi, big_phi_dt = dmp._compute_regressors(t, tau)
        k = dmp.alpha_z * dmp.beta
        u = np.column_stack([big_phi, np.full(n, k)])
        du = np.column_stack([big_phi_dt, np.zeros(n)])
        basis = disc.simulate(np.zeros((2, u.shape[1])), disc.input_terms(u, du))
        value = (t, basis, disc.state_transition_powers(n))
        self.__dict__["_basis_cache"] = (key, value)
        return value

    def _start(self, y0, yd0, tau) -> np.ndarray:
        d = self.n_dims_
        y0 = self.y0_ if y0 is None else as_vector(y0, d, "y0")
        yd0 = self.yd0_ * (self.tau_ / tau) if yd0 is None else as_vector(yd0, d, "yd0")
        return np.stack([y0, tau * yd0])                                  # (2, D): [y, z]

    def _weights(self) -> np.ndarray:
        return self.mean_w_.reshape(self.n_dims_, self.n_basis + 1)       # (D, N + 1)

    # ------------------------------------------------------------- execution
    def rollout(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                tau: float | None = None, dt: float | None = None,
                limits: Limits | None = None, policy: str = "scale") -> Trajectory:
        """Mean trajectory from the start state ``(t0_, y0, yd0)`` to ``tau`` (matrix products).

        Parameters
        ----------
        y0, yd0 : array-like, shape (D,), optional
            Start position and velocity (units/s) at ``t0_``; default the stored start.
        tau, dt : float, optional
            Temporal scaling (= duration, s) and step (s); default the demonstrations'.
        limits : Limits, optional
            If the mean breaks a derivative bound, ``tau`` grows by the smallest ``k`` that
            brings it within (``meta["time_scale"] = k``; a given start state is kept, the
            default one is the demonstrations' scaled by ``tau_ / tau``); ``policy="raise"``
            refuses instead (:class:`~motorbase.errors.InfeasibleMovementError`).
        """
        tau = self.tau_ if tau is None else as_positive(tau, "tau")

        def make(k: float) -> Trajectory:
            t, basis, free = self.state_basis(k * tau, dt)
            start = self._start(y0, yd0, k * tau)
            x = (np.einsum("tcm,dm->tcd", basis, self._weights())
                 + np.einsum("tcs,sd->tcd", free, start))
            return Trajectory(t, x[:, 0], x[:, 1] / (k * tau), meta={"primitive": "ProDMP"})

        return within_limits(self, make(1.0), limits, policy, make)

    def sample(self, n: int = 1, seed: int | np.random.Generator | None = None,
               y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
               tau: float | None = None, dt: float | None = None,
               velocities: bool = False, limits: Limits | None = None,
               policy: str = "scale") -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """``n`` sampled rollouts from the start state, shape (n, T, D) (one matrix product).

        With ``velocities=True`` also their velocities (n, T, D) in units/s. With ``limits``
        all samples share one stretch of ``tau`` (the worst member's, found as for
        :meth:`rollout`); the stretched ``tau`` is ``T`` samples of ``dt`` long.
        """
        tau = self.tau_ if tau is None else as_positive(tau, "tau")
        w = sample_gaussian(self.mean_w_, self.cov_w_, n, seed).reshape(-1, self.n_dims_,
                                                                       self.n_basis + 1)
        found = {}

        def make(k: float) -> np.ndarray:
            _t, basis, free = self.state_basis(k * tau, dt)
            start = self._start(y0, yd0, k * tau)
            found.clear()                       # keep only the latest round's arrays
            found[k] = []
            for c in ((0, 1) if velocities else (0,)):
                x = np.einsum("tm,sdm->std", basis[:, c], w, optimize=True)
                x += (free[:, c] @ start)[None]
                found[k].append(x if c == 0 else x / (k * tau))
            return found[k][0]

        step = self.dt_ if dt is None else as_positive(dt, "dt")
        _y, k = stretched_samples(make, lambda k: step, limits, policy, "ProDMP sample")
        return tuple(found[k]) if velocities else found[k][0]

    def replan(self, t: float, y: ArrayLike, yd: ArrayLike, tau: float | None = None) -> ProDMP:
        """The same distribution restarted from the state ``(y, yd)`` at time ``t`` (s).

        ``tau`` (s) is the duration of the movement being executed (default ``tau_``); it
        becomes the new default, so the new primitive's rollouts and samples start at ``t``
        exactly in ``(y, yd)``: replanning from where the robot is is continuous in position
        and velocity (Li et al. 2023, sec. IV-C).
        """
        self._check_fitted()
        tau = self.tau_ if tau is None else as_positive(tau, "tau")
        t0 = float(check_phase_times(t, tau, "t")[0])
        new = self._with(tau_=tau)
        new.t0_ = t0
        new.y0_, new.yd0_ = as_vector(y, self.n_dims_, "y"), as_vector(yd, self.n_dims_, "yd")
        return new

    def observation_design(self, t: ArrayLike, derivative: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``H`` (K D, D (N + 1)) and offsets (K D,) of positions (0) or velocities (1)
        at times ``t`` for the stored start: ``y(t) = H w_g + offset``.

        Between grid samples the responses are interpolated by cubic Hermite polynomials
        through their positions and velocities (error O(dt^4) in position).
        """
        t_grid, basis, free = self.state_basis()
        times = check_phase_times(t, self.tau_, "t")
        if np.any(times < t_grid[0] - 1e-12) or np.any(times > t_grid[-1] + 1e-12):
            raise ParameterError(f"t must lie in [{t_grid[0]}, {t_grid[-1]}] s (from the start "
                                 "time of this primitive to its last sample)")
        rows = _hermite_rows(t_grid, np.concatenate([basis, free], axis=2), times, self.tau_,
                             derivative)                                     # (K, N + 3)
        start = self._start(None, None, self.tau_)                          # (2, D)
        d, m = self.n_dims_, self.n_basis + 1
        design = np.zeros((times.size, d, d, m))
        for k in range(d):
            design[:, k, k, :] = rows[:, :m]
        offset = rows[:, m:] @ start                                          # (K, D)
        return design.reshape(times.size * d, d * m), offset.ravel()

    def condition(self, t: ArrayLike, y: ArrayLike | None = None, cov: ArrayLike | None = None,
                  yd: ArrayLike | None = None, yd_cov: ArrayLike | None = None) -> ProDMP:
        """A new ProDMP conditioned on via-points for the stored start state.

        Same arguments and Gaussian update as :meth:`motorbase.ProMP.condition`
        (Paraschos et al. 2013, eqs. 5-7), with ``y(t) = H w_g + offset``.
        """
        self._check_fitted()
        times = np.atleast_1d(np.asarray(t, dtype=float))
        observations = [(*self.observation_design(times, derivative), value, value_cov, name)
                        for derivative, value, value_cov, name in ((0, y, cov, "y"), (1, yd, yd_cov, "yd"))
                        if value is not None]
        mean, covw = condition_on_observations(self.mean_w_, self.cov_w_, observations,
                                               times.size, self.n_dims_)
        return self._with(mean_w_=mean, cov_w_=covw)

    def _with(self, **learned: Any) -> ProDMP:
        return copy_with(self, learned)

    # ---------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:
        return {"mean_w": self.mean_w_.tolist(), "cov_w": self.cov_w_.tolist(),
                "t0": self.t0_, "y0": self.y0_.tolist(), "yd0": self.yd0_.tolist(),
                "tau": self.tau_, "dt": self.dt_}

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:
        self.y0_ = array_from_json(learned["y0"], "y0", (None,))
        d = self.y0_.size
        p = d * (self.n_basis + 1)
        self.yd0_ = array_from_json(learned["yd0"], "yd0", (d,))
        self.mean_w_ = array_from_json(learned["mean_w"], "mean_w", (p,))
        self.cov_w_ = array_from_json(learned["cov_w"], "cov_w", (p, p))
        self.tau_ = as_positive(learned["tau"], "tau")
        self.dt_ = as_positive(learned["dt"], "dt")
        self.t0_ = float(learned["t0"])
        self.weights_ = np.empty((0, p))


def _hermite_rows(t_grid: np.ndarray, states: np.ndarray, times: np.ndarray, tau: float,
                  derivative: int) -> np.ndarray:
    """Cubic Hermite interpolation of responses ``states`` (T, 2, M) (``[y, z = tau dy/dt]``)
    at ``times`` (K,): positions (``derivative=0``) or velocities (1), shape (K, M)."""
    k = np.clip(np.searchsorted(t_grid, times, side="right") - 1, 0, t_grid.size - 2)
    h = t_grid[k + 1] - t_grid[k]
    s = ((times - t_grid[k]) / h)[:, None]
    y0, y1 = states[k, 0], states[k + 1, 0]
    v0, v1 = states[k, 1] / tau * h[:, None], states[k + 1, 1] / tau * h[:, None]
    if derivative == 0:
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * y0 + h10 * v0 + h01 * y1 + h11 * v1
    d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    return (d00 * y0 + d10 * v0 + d01 * y1 + d11 * v1) / h[:, None]
