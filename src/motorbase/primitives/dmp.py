"""Discrete dynamic movement primitive (Ijspeert, Nakanishi, Hoffmann, Pastor, Schaal 2013).

Per degree of freedom, with position ``y``, scaled velocity ``z = tau dy/dt`` and phase ``x``
(Ijspeert et al. 2013, Neural Computation 25(2):328-373, eqs. 2.1-2.3)::

    tau dz/dt = alpha_z (beta_z (g - y) - z) + f(x) + c_a
    tau dy/dt = z + c_v
    tau dx/dt = -alpha_x x,                     x(0) = 1
    f(x)      = s * x * sum_i phi_i(x) w_i,     phi_i = psi_i / sum_j psi_j

The scale ``s`` is chosen by ``scaling`` (default ``"pastor"``):

``"goal-start"``  ``s = g - y0`` (Ijspeert et al. 2013, eq. 2.3): spatial scaling with the goal.
``"amplitude"``   ``s = A``, the demonstration's range ``max(y) - min(y)`` (Schaal's ``dcp.m``):
                  well defined when ``g = y0``; a new goal shifts, but does not stretch, the shape.
``"none"``        ``s = 1`` (the JSI convention, e.g. Ude et al. 2010).
``"pastor"``      Pastor et al. 2009 / Hoffmann et al. 2009 (ICRA), with ``K = alpha_z beta_z``,
                  ``D = alpha_z``: ``tau dz/dt = K (g - y) - D z - K (g - y0) x + K x sum phi_i w_i``.
                  The ``(g - y0)`` factor moves out of the forcing term, so the system stays
                  well behaved when the goal moves or equals the start. The default: a new goal
                  ``g'`` adds the response of the spring-damper to the input
                  ``K (g' - g)(1 - x)``, which starts at zero and only shifts the shape, so the
                  path stays near the demonstration's shape (on LASA held-out demonstrations:
                  5.5 mm mean RMSE against 21 mm for ``"goal-start"``). The price: at
                  ``t = tau`` that response still lags the goal shift by a few per cent of
                  ``|g' - g|`` (it converges after ``tau``); use ``"goal-start"`` where the
                  path must reach a new goal exactly at ``t = tau`` and ``g - y0`` is large in
                  every dimension.

Because the transformation system is linear in ``(y, z)`` and the phase has a closed form,
the input is known in advance and the rollout is computed by the exact discretisation of
:mod:`motorbase.core.lti` (no Euler, no RK4).

Fitting
-------
``fit_method="positions"`` (default) -- the discrete rollout is linear in the weights,
``y = y_free + R (s w)``, so ridge least squares on the demonstrated positions minimises the
reproduction error of *this* integrator exactly, and needs no second derivative of the
(noisy) demonstration. ``"forcing-ls"`` -- global ridge regression on the classic forcing
target ``f_target = tau^2 ydd - alpha_z (beta_z (g - y) - tau yd)`` (Ijspeert et al. 2013,
eq. 2.9). ``"forcing-lwr"`` -- the historical locally weighted regression per kernel.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.basis import WIDTH_RULES, GaussianBasis, widths_from_centers
from ..core.limits import Limits
from ..core.lti import HOLDS
from ..core.phase import ExponentialPhase
from ..core.serialization import array_from_json
from ..core.trajectory import Trajectory
from ..errors import ParameterError, TrajectoryError
from ..core.validation import as_float, n_samples
from ._base import (SpringDamperPrimitive, as_positive, batch_within_limits, planned_stretch,
                    within_limits)
from ._fitting import cached_design, clear_caches, position_design, ridge_factor, solve_factored

__all__ = ["DMP", "DMPRunner", "SCALINGS", "FIT_METHODS", "PRESETS", "clear_caches"]

SCALINGS = ("goal-start", "amplitude", "none", "pastor")
FIT_METHODS = ("positions", "forcing-ls", "forcing-lwr")
PRESETS: dict[str, dict[str, Any]] = {
    # Schaal's reference constants (Ijspeert et al. 2013, Table 1 note); x(T) = 0.01
    "ijspeert": {"alpha_z": 25.0, "beta_z": 6.25, "x_end": 0.01, "scaling": "goal-start"},
    # Ude / Gams / Nemec (JSI) constants, forcing without the (g - y0) factor
    "jsi": {"alpha_z": 48.0, "beta_z": 12.0, "x_end": float(np.exp(-2.0)), "scaling": "none",
            "width_rule": "jsi"},
}
_TINY_SCALE = 1e-10


class DMP(SpringDamperPrimitive):
    """Discrete DMP with exact integration (see module docstring for the equations).

    Parameters
    ----------
    n_basis : int, default 30
        Number of Gaussian kernels N, centres equally spaced in time:
        ``c_i = exp(-alpha_x (i-1)/(N-1))``.
    alpha_z : float, default 25
        Spring-damper gain.
    beta_z : float, optional
        Defaults to ``alpha_z / 4`` (critical damping: double pole at ``-alpha_z/(2 tau)``).
    x_end : float, default 0.01
        Phase value at ``t = tau``; sets ``alpha_x = -ln(x_end)`` (tau is the duration).
    width_rule : {"reference", "jsi", "overlap"}
        Kernel width rule (:mod:`motorbase.core.basis`).
    scaling : {"pastor", "goal-start", "amplitude", "none"}, default "pastor"
        Forcing-term scaling (module docstring). ``"goal-start"`` was the default in 0.1.0;
        with a new goal it rescales the forcing term by ``(g' - y0)/(g - y0)`` per dimension,
        which swings far off the shape when ``g - y0`` is small in some dimension.
    fit_method : {"positions", "forcing-ls", "forcing-lwr"}
        How ``fit`` learns the weights (module docstring).
    ridge : float, default 1e-10
        Ridge regularisation relative to the mean squared regressor norm.
    hold : {"cubic", "linear"}
        Input representation within a step of the exact discretisation.

    Attributes
    ----------
    weights_ : ndarray, shape (N, D)
    y0_, yd0_, goal_ : ndarray, shape (D,)
        Start position, start velocity and goal of the demonstration.
    tau_ : float
        Demonstration duration (s). ``dt_`` : its sampling step (s).
    amplitude_ : ndarray, shape (D,)
        Demonstration range per dimension (used by ``scaling="amplitude"``).

    Examples
    --------
    >>> import numpy as np
    >>> from motorbase import DMP, Trajectory
    >>> t = np.linspace(0, 1, 501)
    >>> demo = Trajectory(t, np.c_[10 * t**3 - 15 * t**4 + 6 * t**5])
    >>> dmp = DMP(n_basis=30).fit(demo)
    >>> out = dmp.rollout(goal=[2.0])
    >>> round(float(out.y[-1, 0]), 2)
    2.0
    """

    def __init__(self, n_basis: int = 30, alpha_z: float = 25.0, beta_z: float | None = None,
                 x_end: float = 0.01, width_rule: str = "reference", scaling: str = "pastor",
                 fit_method: str = "positions", ridge: float = 1e-10, hold: str = "cubic") -> None:
        if isinstance(n_basis, bool) or not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
            raise ParameterError(f"n_basis must be an integer >= 2, got {n_basis!r}")
        self.n_basis = int(n_basis)
        self.alpha_z = as_positive(alpha_z, "alpha_z")
        self.beta_z = None if beta_z is None else as_positive(beta_z, "beta_z")
        self.x_end = as_float(x_end, "x_end")
        if not 0.0 < self.x_end < 1.0:
            raise ParameterError(f"x_end must lie in (0, 1), got {x_end!r}")
        for name, value, allowed in (("width_rule", width_rule, WIDTH_RULES),
                                     ("scaling", scaling, SCALINGS),
                                     ("fit_method", fit_method, FIT_METHODS),
                                     ("hold", hold, HOLDS)):
            if not isinstance(value, str) or value not in allowed:
                raise ParameterError(f"{name} must be one of {allowed}, got {value!r}")
        self.width_rule = width_rule
        self.scaling = scaling
        self.fit_method = fit_method
        self.ridge = as_float(ridge, "ridge")
        if not np.isfinite(self.ridge) or self.ridge < 0:
            raise ParameterError(f"ridge must be >= 0, got {ridge!r}")
        self.hold = hold

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> "DMP":
        """A DMP with a named constant set (``PRESETS``: "ijspeert", "jsi") and overrides."""
        if not isinstance(name, str) or name not in PRESETS:
            raise ParameterError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")
        return cls(**{**PRESETS[name], **overrides})

    # ------------------------------------------------------------ components

    @property
    def phase_system(self) -> ExponentialPhase:
        """The canonical system."""
        return ExponentialPhase.from_end(self.x_end)

    @property
    def basis(self) -> GaussianBasis:
        """Kernels over the phase, centres equally spaced in time."""
        alpha_x = self.phase_system.alpha_x
        centers = np.exp(-alpha_x * np.linspace(0.0, 1.0, self.n_basis))
        # distinct, finite centres by construction; widths_from_centers checks the spacing
        return GaussianBasis._trusted(centers, widths_from_centers(centers, self.width_rule))



    def _regressors(self, t: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Phase ``x`` (T,), its rate (T,), ``Phi = x phi(x)`` (T, N) and ``dPhi/dt`` (T, N).

        The last grid's regressors are memoised (key: grid, tau and the basis
        hyper-parameters), so repeated rollouts on one time grid skip the kernel evaluation.
        """
        key = (t.shape[0], float(t[0]), float(t[-1]), float(tau), self.n_basis, self.x_end,
               self.width_rule)
        cached = self.__dict__.get("_regressor_cache")
        if cached is not None and cached[0] == key:
            return cached[1]
        value = self._compute_regressors(t, tau)
        self.__dict__["_regressor_cache"] = (key, value)
        return value

    def _compute_regressors(self, t: np.ndarray, tau: float):
        phase = self.phase_system
        x = phase.value(t, tau)
        xd = phase.rate(x, tau)
        phi, slope = self.basis.normalized_with_slope(x)
        big_phi = phi * x[:, None]
        big_phi_dt = (phi + x[:, None] * slope) * xd[:, None]
        return x, xd, big_phi, big_phi_dt

    def _scale(self, y0: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Forcing scale ``s`` per dimension for the chosen ``scaling``; shape of ``goal``."""
        if self.scaling == "goal-start":
            return goal - y0
        if self.scaling == "amplitude":
            return np.broadcast_to(self.amplitude_, np.shape(goal)).copy()
        if self.scaling == "pastor":
            return np.full(np.shape(goal), self.alpha_z * self.beta)
        return np.ones(np.shape(goal))

    def _input(self, t: np.ndarray, tau: float, y0: np.ndarray, goal: np.ndarray,
               weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Input ``u = K g + s f`` (+ Pastor's ``-K (g - y0) x``), ``du/dt`` and phase ``x``."""
        k = self.alpha_z * self.beta
        x, xd, big_phi, big_phi_dt = self._regressors(t, tau)
        s = self._scale(y0, goal)
        u = k * goal + s * (big_phi @ weights)
        du = s * (big_phi_dt @ weights)
        if self.scaling == "pastor":
            u = u - k * (goal - y0) * x[:, None]
            du = du - k * (goal - y0) * xd[:, None]
        return u, du, x

    def inputs(self, t: ArrayLike, tau: float | None = None, y0: ArrayLike | None = None,
               goal: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The known input of the transformation system and its time derivative.

        ``u(t) = alpha_z beta_z g + s x(t) sum_i phi_i(x(t)) w_i`` (plus Pastor's
        ``-K (g - y0) x`` with ``scaling="pastor"``), in units of ``tau dz/dt``.

        Parameters
        ----------
        t : array-like, shape (T,)
            Times since the start (s).
        tau, y0, goal : optional
            Temporal scaling (s), start and goal, shape (D,); default: the demonstration's.

        Returns
        -------
        u, du : ndarray, shape (T, D)
            Input and ``du/dt`` (per second).
        """
        y0, _, goal, tau, _ = self._defaults(y0, None, goal, tau, None)
        t = np.asarray(t, dtype=float)
        u, du, _ = self._input(t, tau, y0, goal, self.weights_)
        return u, du

    # ------------------------------------------------------------------- fit
    def fit(self, traj: Trajectory) -> "DMP":
        """Learn weights, start state, goal and duration from one demonstration.

        Parameters
        ----------
        traj : Trajectory
            Demonstration, shape (T, D). Non-uniform sampling is resampled to the median
            step. Needs more samples than basis functions.

        Returns
        -------
        self
        """
        if not isinstance(traj, Trajectory):
            raise TrajectoryError(f"fit expects a Trajectory, got {type(traj).__name__}")
        dt = traj.dt
        if dt is None:
            traj = traj.resample(float(np.median(np.diff(traj.t))))
            dt = traj.dt
        if traj.n_steps <= self.n_basis:
            raise TrajectoryError(
                f"the demonstration has {traj.n_steps} samples but n_basis = {self.n_basis}; "
                "it needs more samples than basis functions"
            )
        t = traj.t - traj.t[0]
        tau = traj.duration
        dt = float(dt)
        y = traj.y
        y0, yd0, goal = y[0].copy(), traj.start_velocity(), y[-1].copy()
        columns = y.T.copy()              # (D, T): reductions along rows are ~3x faster
        ptp = columns.max(axis=1) - columns.min(axis=1)
        self.amplitude_ = np.where(ptp > 0, ptp, 1.0)
        scale = self._scale(y0, goal)
        span = np.maximum(ptp, 1e-300)
        small = np.abs(scale) <= _TINY_SCALE * np.maximum(span, np.abs(y0))
        if self.scaling == "goal-start" and np.any(small):
            d = int(np.argmax(small))
            raise ParameterError(
                f"dimension {d}: the goal equals the start (g - y0 = {scale[d]:.3g}), so the "
                "'goal-start' forcing scale vanishes; use scaling='amplitude' or 'pastor'"
            )
        if self.fit_method == "positions":
            coef = self._fit_positions(t, tau, dt, y, y0, yd0, goal)
        else:
            coef = self._fit_forcing(traj, t, tau, y0, goal)
        self.weights_ = np.ascontiguousarray(coef / scale)  # C order: same matmul path as loaded
        self.y0_, self.yd0_, self.goal_ = y0, yd0, goal
        self.tau_, self.dt_ = float(tau), dt
        return self

    def _ridge_solve(self, design: np.ndarray, target: np.ndarray) -> np.ndarray:
        """``argmin ||design c - target||^2 + lam ||c||^2``, ``lam = ridge * mean column norm^2``."""
        factor = ridge_factor(design, self.ridge)
        return solve_factored(design, factor, target)

    def _position_design(self, t: np.ndarray, tau: float, dt: float):
        """Exact discrete position responses ``R`` (T, N) to each basis input, R's ridge factor
        and the free-response bases ``F`` (T, 3 or 4): responses to a unit ``y0``, a unit
        ``z0``, a unit constant input (and, for Pastor's scaling, the input ``x``).

        The basis inputs are evaluated on windows around their centres
        (:meth:`GaussianBasis.windowed_normalized_with_slope`) and filtered there only
        (:meth:`SpringDamperDiscretization.windowed_positions`) when that saves work; the
        result equals the dense evaluation to rounding. Memoised per time grid and
        hyper-parameters (a few entries), so fitting many demonstrations recorded on one
        grid reuses it; ``clear_caches()`` empties it.
        """
        key = (type(self).__name__, self.n_basis, self.x_end, self.width_rule, self.alpha_z,
               self.beta, self.hold, self.ridge, self.scaling, t.shape[0], float(t[-1]),
               float(tau), float(dt))

        return cached_design(key, lambda: position_design(self, t, tau, dt),
                             t.shape[0] * self.n_basis)

    def _fit_positions(self, t, tau, dt, y, y0, yd0, goal) -> np.ndarray:
        k = self.alpha_z * self.beta
        responses, factor, bases = self._position_design(t, tau, dt)
        # free response: start state plus attractor input (and Pastor's phase term)
        rows = [y0, tau * yd0, k * goal] + ([-k * (goal - y0)] if self.scaling == "pastor" else [])
        free = bases @ np.stack(rows)
        return solve_factored(responses, factor, y - free)

    def _fit_forcing(self, traj: Trajectory, t, tau, y0, goal) -> np.ndarray:
        k = self.alpha_z * self.beta
        x, _, big_phi, _ = self._regressors(t, tau)
        target = tau**2 * traj.ydd + self.alpha_z * tau * traj.yd - k * (goal - traj.y)
        if self.scaling == "pastor":
            target = target + k * (goal - y0) * x[:, None]
        if self.fit_method == "forcing-ls":
            return self._ridge_solve(big_phi, target)
        psi = self.basis.activations(x)                      # (T, N)
        num = (psi * x[:, None]).T @ target                  # sum_j psi_ij x_j f_j
        den = (psi * x[:, None] ** 2).sum(axis=0)[:, None]   # sum_j psi_ij x_j^2
        return num / (den + 1e-12 * den.max())

    # -------------------------------------------------------------- execution
    def _n_steps(self, tau: float, dt: float, duration: float | None) -> int:
        if duration is None:
            return n_samples(tau, dt, "tau")
        return n_samples(as_positive(duration, "duration"), dt)

    def rollout(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                goal: ArrayLike | None = None, tau: float | None = None, dt: float | None = None,
                duration: float | None = None, coupling: Any = None,
                limits: Limits | None = None, policy: str = "scale") -> Trajectory:
        """Execute the primitive; return the trajectory sampled every ``dt`` from t = 0.

        Parameters
        ----------
        y0, yd0, goal : array-like, shape (D,), optional
            Start position, start velocity (units/s) and goal; default: the demonstration's
            (the default start velocity is scaled by ``tau_ / tau``, so that changing ``tau``
            alone is a pure temporal scaling of the demonstration).
        tau : float, optional
            Temporal scaling (s); default the demonstration duration. ``tau = k tau_``
            gives ``y(t) = y_demo(t / k)``.
        dt : float, optional
            Sampling step (s); default the demonstration's.
        duration : float, optional
            Length of the rollout (s); default ``tau``.
        coupling : None, (c_v, c_a) or CouplingTerm, optional
            Coupling (see :mod:`motorbase.core.coupling`). Without coupling the rollout is
            one vectorised recurrence; with it, it runs the :meth:`runner` loop.
        limits : Limits, optional
            Bounds the rollout must respect (:class:`~motorbase.Limits`); ``None`` (default):
            no check, the plain rollout. A rollout that breaks a derivative bound is rolled
            out again with ``tau' = k tau`` (start velocity ``yd0 / k``, duration ``k
            duration``), ``k = max(1, r_v, sqrt(r_a), cbrt(r_j))``, and re-checked (the
            discrete rollout at a fixed ``dt`` is self-similar only to rounding of the
            sampling); ``meta["time_scale"] = k``. Workspace violations raise
            :class:`~motorbase.errors.InfeasibleMovementError` (never clipped).
        policy : {"scale", "raise"}
            ``"raise"``: refuse instead of stretching time.

        Returns
        -------
        Trajectory
            ``t`` shape (T,), ``y``, ``yd``, ``ydd`` shape (T, D).
        """
        y0, yd0, goal, tau, dt = self._defaults(y0, yd0, goal, tau, dt)
        n = self._n_steps(tau, dt, duration)
        t = dt * np.arange(n)
        if coupling is not None:
            traj = self._rollout_coupled(y0, yd0, goal, tau, dt, n, coupling)
        else:
            disc = self.discretization(tau, dt)
            u, du, _ = self._input(t, tau, y0, goal, self.weights_)
            x = disc.simulate(np.stack([y0, tau * yd0]), disc.input_terms(u, du))
            y, z = x[:, 0], x[:, 1]
            ydd = (self.alpha_z * (-self.beta * y - z) + u) / tau**2
            traj = Trajectory(t, y, z / tau, ydd, {"primitive": "DMP"})
        if limits is None:
            return traj
        return within_limits(self, traj, limits, policy, lambda k: self.rollout(
            y0, yd0 / k, goal, k * tau, dt, None if duration is None else k * duration, coupling))

    def _rollout_coupled(self, y0, yd0, goal, tau, dt, n, coupling) -> Trajectory:
        runner = self.runner(y0, goal, dt, yd0=yd0, tau=tau)
        ys = np.empty((n, y0.size))
        yds = np.empty_like(ys)
        ys[0], yds[0] = y0, yd0
        for k in range(1, n):
            ys[k], yds[k] = runner.step(coupling)
        return Trajectory(dt * np.arange(n), ys, yds, meta={"primitive": "DMP", "coupled": True})

    def rollout_batch(self, goals: ArrayLike | None = None, y0s: ArrayLike | None = None,
                      yd0s: ArrayLike | None = None, taus: ArrayLike | None = None,
                      dt: float | None = None, duration: float | None = None,
                      limits: Limits | None = None, policy: str = "scale",
                      return_taus: bool = False,
                      weights: ArrayLike | None = None) -> np.ndarray:
        """Roll out a batch of goals / starts / time scalings at once (no Python loop).

        Parameters
        ----------
        goals, y0s, yd0s : array-like, shape (B, D), optional
            Per-member goal, start and start velocity (units/s); missing ones default to
            the demonstration's.
        taus : array-like, shape (B,), optional
            Per-member temporal scaling (s).
        dt : float, optional
            Step (s) for a member with ``tau = tau_``; member b is sampled at
            ``t = k dt tau_b / tau_`` so every member has the same number of samples.
        duration : float, optional
            Duration for ``tau = tau_`` (s); scaled like ``dt``.
        limits : Limits, optional
            Per member: a member that breaks a derivative bound (finite differences of its
            positions, :meth:`~motorbase.Limits.check_batch`) is rolled out again with
            ``tau_b -> k_b tau_b`` (its start velocity ``/ k_b``), so it keeps T samples at
            the step ``dt tau_b k_b / tau_``; a workspace violation raises.
        policy : {"scale", "raise"}
        return_taus : bool
            Also return the taus used, shape (B,) (with ``limits`` they may have grown).
        weights : array-like, shape (B, D, N), optional
            Per-member forcing weights (member b, dimension d: ``weights[b, d]`` replaces
            ``weights_[:, d]``), e.g. the samples of a policy search
            (:mod:`motorbase.learning`); default: the learned ``weights_`` for every member.
            Not combined with ``limits`` (samples are scored, not executed; check the
            improved primitive's rollout with ``limits``).

        Returns
        -------
        ndarray, shape (B, T, D)
            Positions (and the taus, with ``return_taus``).

        Notes
        -----
        The discrete rollout is affine in ``(y0, z0, g, s)`` (``s`` the forcing scale), so
        every member is a superposition of a handful of responses computed once. It is also
        linear in the weights, ``y_d = y_free,d + s_d R w_d`` with ``R`` (T, N) the exact
        position responses to the basis inputs (the design of the ``"positions"`` fit), so
        ``weights=`` costs one (B, N) x (N, T) product per dimension.
        """
        self._check_fitted()
        n_dims = self.n_dims_
        if weights is not None:
            if limits is not None or return_taus:
                raise ParameterError("rollout_batch: weights= is not combined with limits= / "
                                     "return_taus (sampled rollouts are scored, not executed); "
                                     "check the improved primitive's rollout with limits=")
            return self._rollout_weights_batch(weights, goals, y0s, yd0s, taus, dt, duration)
        given = [np.asarray(a, dtype=float) for a in (goals, y0s, yd0s) if a is not None]
        if taus is not None:
            taus_arr = np.asarray(taus, dtype=float).ravel()
            batch = taus_arr.size
        else:
            taus_arr = None
            batch = given[0].shape[0] if given and given[0].ndim == 2 else None
        if batch is None:
            raise ParameterError("rollout_batch needs at least one of goals, y0s, yd0s (B, D) or taus (B,)")

        def member_array(a, default, name):
            if a is None:
                return np.broadcast_to(default, (batch, n_dims))
            a = np.asarray(a, dtype=float)
            if a.shape != (batch, n_dims):
                raise ParameterError(f"{name} must have shape ({batch}, {n_dims}), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ParameterError(f"{name} contains non-finite values")
            return a

        g = member_array(goals, self.goal_, "goals")
        y0 = member_array(y0s, self.y0_, "y0s")
        if taus_arr is None:
            taus_arr = np.full(batch, self.tau_)
        if not np.all(np.isfinite(taus_arr)) or np.any(taus_arr <= 0):
            raise ParameterError("taus must be positive and finite")
        yd0_default = self.yd0_[None, :] * (self.tau_ / taus_arr)[:, None]
        yd0 = member_array(yd0s, yd0_default, "yd0s")
        tau_ref = self.tau_
        dt = self.dt_ if dt is None else as_positive(dt, "dt")
        n = self._n_steps(tau_ref, dt, duration)
        t = dt * np.arange(n)
        disc = self.discretization(tau_ref, dt)
        k = self.alpha_z * self.beta
        x, xd, big_phi, big_phi_dt = self._regressors(t, tau_ref)
        forcing = big_phi @ self.weights_
        forcing_dt = big_phi_dt @ self.weights_
        unit = np.ones(n)
        inputs = np.column_stack([unit, x, forcing])
        dinputs = np.column_stack([np.zeros(n), xd, forcing_dt])
        resp = disc.positions(np.zeros((2, inputs.shape[1])), inputs, dinputs)
        r_const, r_x, r_forcing = resp[:, 0], resp[:, 1], resp[:, 2:]
        powers = disc.state_transition_powers(n)[:, 0]          # (T, 2): response to y0, z0
        z0 = taus_arr[:, None] * yd0
        s = self._scale(y0, g)
        pastor = -k * (g - y0) if self.scaling == "pastor" else np.zeros_like(g)
        # member b, dim d: y[b, :, d] = coef[b, d, :] @ responses[d]  (one GEMM per dimension)
        coef = np.stack([y0, z0, k * g, s, pastor], axis=-1)        # (B, D, 5)
        out = np.empty((batch, n, n_dims))
        for d in range(n_dims):                                     # loop over D, not over B
            responses = np.stack([powers[:, 0], powers[:, 1], r_const, r_forcing[:, d], r_x])
            out[:, :, d] = coef[:, d, :] @ responses
        if limits is None and not return_taus:
            return out
        return batch_within_limits(self, out, taus_arr, dt, limits, policy, lambda tt, k: (
            self.rollout_batch(goals, y0s, None if yd0s is None else yd0 / k[:, None], tt, dt,
                               duration)), return_taus)

    def _rollout_weights_batch(self, weights, goals, y0s, yd0s, taus, dt, duration) -> np.ndarray:
        """``rollout_batch(weights=(B, D, N))``: free responses plus ``s_d R w_d`` per dimension."""
        w = np.asarray(weights, dtype=float)
        n_dims = self.n_dims_
        if w.ndim != 3 or w.shape[1:] != (n_dims, self.n_basis) or w.shape[0] < 1:
            raise ParameterError(f"weights must have shape (B, {n_dims}, {self.n_basis}) "
                                 f"(member, dimension, basis), got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ParameterError("weights contains non-finite values")
        batch = w.shape[0]
        if taus is None:
            taus = np.full(batch, self.tau_)
        if np.size(taus) != batch:
            raise ParameterError(f"taus must have shape ({batch},) like weights' members, "
                                 f"got {np.shape(taus)}")
        free = self.rollout_batch(goals, y0s, yd0s, taus, dt, duration)   # learned weights
        n = free.shape[1]
        dt = self.dt_ if dt is None else as_positive(dt, "dt")
        t = dt * np.arange(n)
        responses = self._position_design(t, self.tau_, dt)[0]               # (T, N)
        g = self.goal_ if goals is None else np.asarray(goals, dtype=float)
        y0 = self.y0_ if y0s is None else np.asarray(y0s, dtype=float)
        s = np.broadcast_to(self._scale(np.broadcast_to(y0, (batch, n_dims)),
                                        np.broadcast_to(g, (batch, n_dims))), (batch, n_dims))
        delta = (w - self.weights_.T[None]) * s[:, :, None]                  # (B, D, N)
        for d in range(n_dims):                                              # loop over D
            free[:, :, d] += delta[:, d, :] @ responses.T
        return free

    def runner(self, y0: ArrayLike | None = None, goal: ArrayLike | None = None,
               dt: float | None = None, yd0: ArrayLike | None = None,
               tau: float | None = None, limits: Limits | None = None,
               policy: str = "scale") -> "DMPRunner":
        """A :class:`DMPRunner` for step-by-step execution (defaults: the demonstration's).

        With ``limits``, the planned (uncoupled) rollout is checked at construction
        (:meth:`rollout` with ``limits``): if it breaks a derivative bound the runner runs
        with ``tau' = k tau`` (start velocity ``/ k``), or raises
        :class:`~motorbase.errors.InfeasibleMovementError` with ``policy="raise"`` or on
        a workspace violation. Couplings added while stepping are not checked.
        """
        y0, yd0, goal, tau, dt = self._defaults(y0, yd0, goal, tau, dt)
        if limits is not None:
            tau, yd0 = planned_stretch(self, y0, yd0, goal, tau, dt, limits, policy)
        return DMPRunner(self, y0, yd0, goal, tau, dt)

    # ---------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:
        return {"weights": self.weights_.tolist(), "y0": self.y0_.tolist(),
                "yd0": self.yd0_.tolist(), "goal": self.goal_.tolist(),
                "tau": self.tau_, "dt": self.dt_, "amplitude": self.amplitude_.tolist()}

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:
        w = array_from_json(learned["weights"], "weights", (self.n_basis, None))
        d = w.shape[1]
        self.y0_ = array_from_json(learned["y0"], "y0", (d,))
        self.yd0_ = array_from_json(learned["yd0"], "yd0", (d,))
        self.goal_ = array_from_json(learned["goal"], "goal", (d,))
        self.amplitude_ = array_from_json(learned["amplitude"], "amplitude", (d,))
        self.tau_ = as_positive(learned["tau"], "tau")
        self.dt_ = as_positive(learned["dt"], "dt")
        self.weights_ = w


from ._dmp_runner import DMPRunner  # noqa: E402  (runner needs the DMP class)
