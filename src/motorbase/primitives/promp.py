"""Probabilistic movement primitive (ProMP; Paraschos, Daniel, Peters, Neumann 2013, 2018).

Per dimension ``d`` and phase ``z = (t - t_0) / T`` in [0, 1] (Paraschos et al. 2018,
Autonomous Robots 42:529-551, eqs. 1-4)::

    y_d(z) = phi(z)^T w_d + eps_d,        eps_d ~ N(0, sigma_d^2)
    w = [w_1; ...; w_D] ~ N(mu_w, Sigma_w)          (full covariance: dimensions coupled)
    dy_d/dt = phi'(z)^T w_d dz/dt

with ``phi`` the N normalised Gaussian kernels of :class:`motorbase.core.basis.GaussianBasis`
over the phase (centres equally spaced on [0, 1]). The trajectory distribution at phase ``z``
is ``N(Psi(z)^T mu_w, Psi(z)^T Sigma_w Psi(z) + diag(sigma^2))`` with ``Psi`` block diagonal.

Learning (2018, sec. 3.1, eqs. 19-21): each demonstration is phase-normalised on its own
time grid (any length and sampling rate), its weights are ridge least squares
``w_i = (Phi^T Phi + lam I)^-1 Phi^T y_i``, and ``mu_w, Sigma_w`` their mean and covariance,
shrunk by an inverse-Wishart-style prior (:func:`_gaussian.fit_weight_gaussian`). The
observation noise ``sigma_d^2`` is the maximum-likelihood residual variance of the fits.

Conditioning on via-points ``y*`` (positions and/or velocities, several at once) at phases
``z*`` with noise ``Sigma*`` is the Gaussian update of 2013, eqs. 5-7 (one stacked solve).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.basis import WIDTH_RULES, GaussianBasis, widths_from_centers
from ..core.limits import Limits
from ..core.serialization import array_from_json
from ..core.trajectory import Trajectory
from ..errors import ParameterError, TrajectoryError
from ..core.validation import as_float
from ._base import Primitive, as_positive, within_limits
from ._fitting import ridge_factor, solve_factored
from ._gaussian import (
    condition_per_dimension,
    fit_weight_gaussian,
    gaussian_log_likelihood,
    sample_gaussian,
)
from ._promp_checks import (
    check_demos,
    check_phase_times,
    check_prior,
    copy_with,
    obs_array,
    stretched_samples,
)

__all__ = ["ProMP"]


class ProMP(Primitive):
    """Probabilistic movement primitive learned from several demonstrations.

    Parameters
    ----------
    n_basis : int, default 20
        N normalised Gaussian kernels per dimension, centres ``linspace(0, 1, N)``.
    width_rule : {"overlap", "reference", "jsi"}, default "overlap"
        Kernel width from the centre spacing (:mod:`motorbase.core.basis`).
    ridge : float, default 1e-8
        Relative ridge of the per-demonstration least squares,
        ``lam = ridge * trace(Phi^T Phi) / N``.
    prior_strength : float, default 1.0
        ``kappa`` of the covariance prior (pseudo-demonstrations; 0 = maximum likelihood).

    Attributes
    ----------
    mean_w_ : ndarray, shape (D N,)
        ``mu_w``, dimension-major (``w[d N + i]`` is kernel i of dimension d).
    cov_w_ : ndarray, shape (D N, D N)
        ``Sigma_w``.
    noise_var_ : ndarray, shape (D,)
        Observation noise ``sigma_d^2`` (units^2).
    weights_ : ndarray, shape (n_demos, D N)
        The demonstrations' weight vectors (empty after conditioning or loading).
    duration_ : float
        Mean demonstration duration (s), the default ``T``; ``dt_`` the median step (s).

    Examples
    --------
    >>> import numpy as np
    >>> from motorbase import ProMP, Trajectory
    >>> t = np.linspace(0.0, 1.0, 200)
    >>> demos = [Trajectory(t, np.c_[np.sin(np.pi * t) * a]) for a in (0.9, 1.0, 1.1)]
    >>> promp = ProMP(n_basis=10).fit(demos)
    >>> via = promp.condition([0.5], [[1.2]])
    >>> round(float(via.mean_at([0.5])[0, 0]), 3)
    1.2
    """

    _fitted_attr = "mean_w_"

    def __init__(self, n_basis: int = 20, width_rule: str = "overlap", ridge: float = 1e-8,
                 prior_strength: float = 1.0) -> None:
        if isinstance(n_basis, bool) or not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
            raise ParameterError(f"n_basis must be an integer >= 2, got {n_basis!r}")
        if not isinstance(width_rule, str) or width_rule not in WIDTH_RULES:
            raise ParameterError(f"width_rule must be one of {WIDTH_RULES}, got {width_rule!r}")
        self.n_basis = int(n_basis)
        self.width_rule = width_rule
        self.ridge = as_float(ridge, "ridge")
        if not np.isfinite(self.ridge) or self.ridge < 0:
            raise ParameterError(f"ridge must be >= 0, got {ridge!r}")
        self.prior_strength = check_prior(prior_strength)

    # ----------------------------------------------------------------- basis
    @property
    def basis(self) -> GaussianBasis:
        """The kernels over the phase [0, 1] (built once per hyper-parameter set)."""
        key = (self.n_basis, self.width_rule)
        cached = self.__dict__.get("_basis_cache")
        if cached is None or cached[0] != key:
            centers = np.linspace(0.0, 1.0, self.n_basis)
            cached = (key, GaussianBasis._trusted(centers, widths_from_centers(centers,
                                                                                self.width_rule)))
            self.__dict__["_basis_cache"] = cached
        return cached[1]

    def basis_functions(self, phase: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``phi(z)`` and ``d phi / dz`` at phases ``z`` (K,), each shape (K, N)."""
        return self.basis.normalized_with_slope(np.asarray(phase, dtype=float))

    @property
    def n_dims_(self) -> int:
        """Number of dimensions D."""
        self._check_fitted()
        return int(self.noise_var_.size)

    # ------------------------------------------------------------------- fit
    def fit(self, demos: Sequence[Trajectory]) -> ProMP:
        """Learn the weight distribution from demonstrations (Paraschos et al. 2018, eqs. 19-21).

        Parameters
        ----------
        demos : sequence of Trajectory
            At least 2 demonstrations of the same dimension D, each with more samples than
            ``n_basis``; lengths and sampling rates may differ (each is phase-normalised).

        Returns
        -------
        self
        """
        n_dims = check_demos(demos, self.n_basis, "ProMP")
        weights = np.empty((len(demos), n_dims * self.n_basis))
        sq_residual = np.zeros(n_dims)
        n_samples = 0
        design_cache: dict[int, tuple[np.ndarray, Any]] = {}
        for i, demo in enumerate(demos):
            uniform = demo.dt is not None
            if uniform and demo.n_steps in design_cache:
                phi, factor = design_cache[demo.n_steps]
            else:
                phi = self.basis_functions((demo.t - demo.t[0]) / demo.duration)[0]
                factor = ridge_factor(phi, self.ridge)
                if uniform:
                    design_cache[demo.n_steps] = (phi, factor)
            w = solve_factored(phi, factor, demo.y)                  # (N, D)
            sq_residual += ((demo.y - phi @ w) ** 2).sum(axis=0)
            n_samples += demo.n_steps
            weights[i] = w.T.ravel()
        spread = np.concatenate([d.y for d in demos]).var(axis=0)
        floor = 1e-12 * np.where(spread > 0, spread, 1.0)
        self.noise_var_ = np.maximum(sq_residual / n_samples, floor)
        self.mean_w_, self.cov_w_ = fit_weight_gaussian(weights, self.prior_strength, n_dims)
        self.weights_ = weights
        self.duration_ = float(np.mean([d.duration for d in demos]))
        self.dt_ = float(np.median(np.concatenate([np.diff(d.t) for d in demos])))
        return self

    # --------------------------------------------------------- distributions
    def _grid(self, t: ArrayLike | None, duration: float | None,
              n_points: int | None) -> tuple[np.ndarray, float]:
        self._check_fitted()
        duration = self.duration_ if duration is None else as_positive(duration, "duration")
        if t is None:
            n = int(np.floor(duration / self.dt_ + 1e-9)) + 1 if n_points is None else int(n_points)
            if n < 2:
                raise ParameterError(f"n_points must be >= 2, got {n_points!r}")
            t = np.linspace(0.0, duration, n)
        return check_phase_times(t, duration, "t"), duration

    def _mean_weights(self) -> np.ndarray:
        return self.mean_w_.reshape(self.n_dims_, self.n_basis).T          # (N, D)

    def mean_at(self, t: ArrayLike, duration: float | None = None) -> np.ndarray:
        """Mean positions ``Psi(z)^T mu_w`` at times ``t`` (K,) in [0, duration]; shape (K, D)."""
        t, duration = self._grid(t, duration, None)
        return self.basis_functions(t / duration)[0] @ self._mean_weights()

    def mean_trajectory(self, t: ArrayLike | None = None, duration: float | None = None,
                        n_points: int | None = None) -> Trajectory:
        """Mean trajectory ``y(t) = Psi(z)^T mu_w``, ``dy/dt = Psi'(z)^T mu_w / T``.

        Parameters
        ----------
        t : array-like, shape (T,), optional
            Sample times in [0, duration] (s); default: ``n_points`` (or the demonstrations'
            median step) evenly over the duration.
        duration : float, optional
            Movement duration ``T`` (s); default ``duration_``. A different duration is a
            pure time scaling (the phase ``z = t / T`` is stretched).
        """
        t, duration = self._grid(t, duration, n_points)
        phi, dphi = self.basis_functions(t / duration)
        w = self._mean_weights()
        return Trajectory(t, phi @ w, dphi @ w / duration, meta={"primitive": "ProMP"})

    def rollout(self, tau: float | None = None, dt: float | None = None,
                limits: Limits | None = None, policy: str = "scale") -> Trajectory:
        """The mean trajectory over duration ``tau`` (s) sampled every ``dt`` (s).

        With ``limits`` (:class:`motorbase.Limits`) a mean that is too fast is slowed down:
        the duration grows by the smallest ``k`` that brings it within them
        (``meta["time_scale"] = k``), or ``policy="raise"`` refuses it
        (:class:`~motorbase.errors.InfeasibleMovementError`, also for workspace violations).
        """
        self._check_fitted()
        tau = self.duration_ if tau is None else as_positive(tau, "tau")
        dt = self.dt_ if dt is None else as_positive(dt, "dt")

        def make(k: float) -> Trajectory:
            n = int(np.floor(k * tau / dt + 1e-9)) + 1
            return self.mean_trajectory(np.minimum(dt * np.arange(n), k * tau), k * tau)

        return within_limits(self, make(1.0), limits, policy, make)

    def cov_trajectory(self, t: ArrayLike | None = None, duration: float | None = None,
                       n_points: int | None = None, noise: bool = True) -> np.ndarray:
        """Covariance between dimensions at each time, shape (T, D, D).

        ``C(t) = Psi(z)^T Sigma_w Psi(z) (+ diag(sigma^2) with noise)``.
        """
        t, duration = self._grid(t, duration, n_points)
        phi = self.basis_functions(t / duration)[0]
        n, d = self.n_basis, self.n_dims_
        blocks = self.cov_w_.reshape(d, n, d, n)
        out = np.einsum("tn,dnem,tm->tde", phi, blocks, phi, optimize=True)
        if noise:
            out[:, np.arange(d), np.arange(d)] += self.noise_var_
        return out

    def var_trajectory(self, t: ArrayLike | None = None, duration: float | None = None,
                       n_points: int | None = None, noise: bool = True) -> np.ndarray:
        """Marginal variance of every dimension at each time, shape (T, D) (units^2)."""
        t, duration = self._grid(t, duration, n_points)
        phi = self.basis_functions(t / duration)[0]
        n, d = self.n_basis, self.n_dims_
        out = np.empty((t.size, d))
        for k in range(d):
            block = self.cov_w_[k * n:(k + 1) * n, k * n:(k + 1) * n]
            out[:, k] = np.einsum("tn,tn->t", phi @ block, phi)
        return out + (self.noise_var_ if noise else 0.0)

    def sample(self, n: int = 1, seed: int | np.random.Generator | None = None,
               t: ArrayLike | None = None, duration: float | None = None,
               n_points: int | None = None, limits: Limits | None = None,
               policy: str = "scale", return_duration: bool = False):
        """Draw ``n`` trajectories ``Psi^T w``, ``w ~ N(mu_w, Sigma_w)``; shape (n, T, D).

        All draws come from one batch of normals and one matrix product (no observation
        noise is added: the samples are smooth movements). With ``limits`` (evenly spaced
        samples only) every draw is checked; if one is too fast, all are stretched by the
        same factor ``k`` (the same ``T`` samples over ``k`` x the duration) -- or refused with
        ``policy="raise"``. ``return_duration``: also return the duration used (s).
        """
        t, duration = self._grid(t, duration, n_points)
        phi = self.basis_functions(t / duration)[0]
        w = sample_gaussian(self.mean_w_, self.cov_w_, n, seed).reshape(-1, self.n_dims_,
                                                                       self.n_basis)
        y = np.einsum("tn,sdn->std", phi, w, optimize=True)
        if limits is not None:
            steps = np.diff(t)
            if not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):
                raise ParameterError("limits need evenly spaced sample times t")
            # the same phases over k x the duration: positions unchanged, derivatives / k^p
            y, k = stretched_samples(lambda k: y, lambda k: k * steps[0], limits, policy,
                                     "ProMP sample")
            duration *= k
        return (y, duration) if return_duration else y

    # ----------------------------------------------------------- conditioning
    def observation_design(self, t: ArrayLike, derivative: int = 0,
                           duration: float | None = None) -> np.ndarray:
        """Rows ``H`` (K D, D N) mapping ``w`` to positions (0) or velocities (1) at times ``t``."""
        t, duration = self._grid(t, duration, None)
        return self._design(t / duration, derivative, duration)

    def _rows(self, z: np.ndarray, derivative: int, duration: float) -> np.ndarray:
        """``phi(z)`` (K, N) for positions, ``phi'(z) / T`` for velocities."""
        if derivative:
            return self.basis.normalized_with_slope(z)[1] / duration
        # z in [0, 1]: the nearest centre is within half a spacing, so the largest kernel is
        # >= exp(-h dc^2 / 4) and the plain normalisation cannot underflow
        basis = self.basis
        log_a = np.subtract.outer(z, basis.centers)
        log_a *= log_a
        log_a *= -basis.widths
        rows = np.exp(log_a, out=log_a)
        rows /= rows.sum(axis=1, keepdims=True)
        return rows

    def _design(self, z: np.ndarray, derivative: int, duration: float) -> np.ndarray:
        rows = self._rows(z, derivative, duration)
        d, n = self.n_dims_, self.n_basis
        design = np.zeros((z.size, d, d * n))
        for k in range(d):
            design[:, k, k * n:(k + 1) * n] = rows
        return design.reshape(z.size * d, d * n)

    def condition(self, t: ArrayLike, y: ArrayLike | None = None, cov: ArrayLike | None = None,
                  yd: ArrayLike | None = None, yd_cov: ArrayLike | None = None) -> ProMP:
        """A new ProMP conditioned on via-points (Paraschos et al. 2013, eqs. 5-7).

        Parameters
        ----------
        t : array-like, shape (K,)
            Times of the via-points in [0, duration_] (s).
        y : array-like, shape (K, D), optional
            Desired positions.
        cov : optional
            Their noise covariance: scalar, (D,), (D, D) or (K, D, D), positive definite;
            default ``1e-10`` x the predicted variance there (an almost exact via-point).
        yd, yd_cov : optional
            Desired velocities (units/s) at the same times and their covariance.

        Returns
        -------
        ProMP
            Same hyper-parameters, conditioned ``mu_w, Sigma_w``.
        """
        self._check_fitted()
        z = check_phase_times(t, self.duration_, "t") / self.duration_
        if y is None and yd is None:
            raise ParameterError("condition needs positions y and/or velocities yd at the times t")
        rows, targets, kinds = [], [], []
        d = self.n_dims_
        for derivative, value, value_cov, name in ((0, y, cov, "y"), (1, yd, yd_cov, "yd")):
            if value is not None:
                targets.append(obs_array(value, z.size, d, name))
                rows.append(self._rows(z, derivative, self.duration_))
                kinds.append((z.size, value_cov, f"{name} covariance"))
        if len(rows) == 1:
            rows, targets = rows[0], targets[0]
        else:
            rows, targets = np.vstack(rows), np.vstack(targets)
        mean, covw = condition_per_dimension(self.mean_w_, self.cov_w_, rows, targets, kinds)
        return self._with(mean_w_=mean, cov_w_=covw)

    def with_duration(self, duration: float) -> ProMP:
        """The same distribution over phase with another default duration (time scaling)."""
        self._check_fitted()
        duration = as_positive(duration, "duration")
        return self._with(duration_=duration, dt_=self.dt_ * duration / self.duration_)

    def _with(self, **learned: Any) -> ProMP:
        return copy_with(self, learned)

    # ------------------------------------------------------------ likelihood
    def log_likelihood(self, traj: Trajectory) -> float:
        """``log p(y_1..T)`` of a trajectory under the ProMP (nats, all samples jointly).

        The trajectory is phase-normalised on its own duration; the stacked positions are
        Gaussian, ``N(A mu_w, A Sigma_w A^T + diag(sigma^2) (x) I_T)`` (Paraschos et al.
        2018, eq. 4), evaluated with the matrix determinant lemma and Woodbury's identity
        in the D N weight space (never forming the (T D, T D) matrix).
        """
        self._check_fitted()
        if not isinstance(traj, Trajectory) or traj.n_dims != self.n_dims_:
            raise TrajectoryError(f"log_likelihood needs a Trajectory with {self.n_dims_} "
                                  f"dimensions, got {getattr(traj, 'n_dims', type(traj).__name__)}")
        phi = self.basis_functions((traj.t - traj.t[0]) / traj.duration)[0]
        return gaussian_log_likelihood(phi, traj.y, self.mean_w_, self.cov_w_, self.noise_var_)

    # ---------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:
        return {"mean_w": self.mean_w_.tolist(), "cov_w": self.cov_w_.tolist(),
                "noise_var": self.noise_var_.tolist(), "duration": self.duration_,
                "dt": self.dt_}

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:
        noise = array_from_json(learned["noise_var"], "noise_var", (None,))
        p = noise.size * self.n_basis
        self.mean_w_ = array_from_json(learned["mean_w"], "mean_w", (p,))
        self.cov_w_ = array_from_json(learned["cov_w"], "cov_w", (p, p))
        self.noise_var_ = noise
        self.duration_ = as_positive(learned["duration"], "duration")
        self.dt_ = as_positive(learned["dt"], "dt")
        self.weights_ = np.empty((0, p))
