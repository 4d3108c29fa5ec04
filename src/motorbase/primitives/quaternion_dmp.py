"""Unit-quaternion (orientation) DMP (Ude, Nemec, Petric, Morimoto 2014, ICRA) and its runner.

Model, with orientation ``q`` (unit quaternion ``[w, x, y, z]``, :mod:`motorbase.core.quaternion`),
scaled world-frame angular velocity ``eta = tau omega`` and the phase ``x`` of :class:`~motorbase.DMP`::

    tau deta/dt = alpha_z (beta_z e - eta) + f_o(x) + c_a,   e = 2 log(g * conj(q))  (shortest)
    tau dq/dt   = 1/2 (eta + c_v) * q
    f_o(x)      = D_o x sum_i phi_i(x) w_i / sum_i phi_i(x),  w_i in R^3
    D_o         = diag(2 log(g * conj(q0)))  (scaling="goal-start")   or   I  (scaling="none")

Goal chart: in ``r = 2 log(q * conj(g)) = -e`` the attractor is the linear spring
``alpha_z beta_z (0 - r)``, so phase, basis, forcing input and exact step matrices are those of a
composed 3-D :class:`~motorbase.DMP` with goal 0 and start ``-e0`` (its ``_input`` gives
``D_o x Phi w``, its ``discretization`` the matrices). Only the kinematics is nonlinear.

Integrator (exact for a fixed axis; global order 2)
----------------------------------------------------
From ``(q_k, eta_k)``: ``e_k = 2 log(g conj(q_k))``, chart position ``y = -e_k``, DMP matrices
``Ad`` and input increments ``v_k`` (cubic input hold)::

    [y + rho, eta_{k+1}] = Ad [y, eta_k] + v_k + w_ramp U_k,    q_{k+1} = exp(rho/2) * q_k
    U_k = -alpha_z beta_z (h/tau) (J_r(e_k)^-1 - I) eta_k,      w_ramp = g1 + (h0 + h1)/h

``rho`` is the rotation increment in the local chart at ``q_k``; the chart state is reset to the
true ``e_{k+1}`` each step and ``q`` moves only by the exponential map, so ``|q| = 1`` to rounding
by construction. Within a step the true error is ``e_k - J_r(e_k)^-1 rho(s) + O(h^2)`` (BCH);
the linear model uses ``e_k - rho(s)``, and ``U_k`` adds the difference as a ramp input,
integrated exactly. The kinematic defect ``tau drho/dt - eta = -1/2 rho x eta + ...`` is O(h^2)
since ``rho`` is parallel to ``eta`` to first order. Local error O(h^3), global O(h^2)
(measured in tests/test_quaternion.py). About a fixed axis every cross product vanishes and
``log``/``exp`` commute, so the recurrence *is* the scalar DMP's exact discretisation:
``q(t) = exp(theta_DMP(t)/2 n)``. A single rollout and :class:`QuaternionDMPRunner` run one
scalar kernel (``_scalar_step``); batches run the numpy kernel :func:`chart_step` (both in
:mod:`motorbase.primitives._quaternion_integrator`; the runner in ``_quaternion_runner``).

Fitting
-------
The demonstration (T, 4) is validated (``| |q| - 1 | <= unit_tol``, then normalised), made
sign-continuous, and resampled (cubic spline in the goal chart) when not uniform. Angular
velocity: :func:`motorbase.core.quaternion.sampled_angular_velocity` (local-chart differences);
its derivative by ``numpy.gradient``. ``fit_method``:

``"forcing-ls"`` (default) ridge regression on the target (Ude et al. 2014, spec 1.3(b))
                 ``f_j = tau^2 domega_j/dt - alpha_z (beta_z e_j - tau omega_j)``, divided by D_o;
``"forcing-lwr"`` the same target, locally weighted regression per kernel;
``"positions"``  least squares on goal-chart rotation vectors ``2 log(q_j g^*)``: the linear
                 chart model's exact fit (exact for a fixed axis), then ``refine`` Gauss-Newton
                 steps on the true rollout (Jacobian by forward differences, one batched rollout).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits, pose_view
from ..core.quaternion import (
    as_unit_quaternions,
    make_continuous,
    quat_error,
    quat_from_rotvec,
    quat_multiply,
    sampled_angular_velocity,
)
from ..core.serialization import array_from_json
from ..core.trajectory import Trajectory
from ..errors import ParameterError, TrajectoryError
from ..core.validation import n_samples
from ._base import Primitive, as_positive, as_vector, planned_stretch, within_limits
from ._quaternion_integrator import _chart_rollout, chart_step, chart_step_constants
from ._quaternion_runner import QuaternionDMPRunner
from .dmp import DMP
from .dmp import PRESETS as DMP_PRESETS

__all__ = [
    "QUATERNION_FIT_METHODS",
    "QUATERNION_PRESETS",
    "QUATERNION_SCALINGS",
    "QuaternionDMP",
    "QuaternionDMPRunner",
    "chart_step",
    "chart_step_constants",
]

QUATERNION_SCALINGS = ("goal-start", "none")
QUATERNION_FIT_METHODS = ("forcing-ls", "forcing-lwr", "positions")
# dynamics and basis of the DMP presets; D_o = diag(2 log(g q0^*)) as in Ude et al. 2014
QUATERNION_PRESETS: dict[str, dict[str, Any]] = {
    name: {k: v for k, v in p.items() if k != "scaling"} for name, p in DMP_PRESETS.items()}
_TINY_ANGLE = 1e-8   # rad: a D_o component below this cannot scale a forcing term


def _resample_in_goal_chart(t: np.ndarray, q: np.ndarray, dt: float):
    """Uniform resampling (step ``dt``, grid of ``Trajectory.resample``) by a cubic spline of
    the goal-chart rotation vectors ``2 log(q g^*)``, ``g = q[-1]``."""
    from scipy.interpolate import CubicSpline

    t_new = dt * np.arange(int(np.floor(t[-1] / dt + 1e-9)) + 1)
    r = CubicSpline(t, -quat_error(q[-1], q), axis=0)(t_new)
    return t_new, make_continuous(quat_multiply(quat_from_rotvec(r), q[-1]))


def _pure(v: np.ndarray) -> np.ndarray:
    """The pure quaternion ``(0, v)``, shape (..., 4)."""
    return np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)


class QuaternionDMP(Primitive):
    """Orientation DMP on unit quaternions with a Lie-group integrator (module docstring).

    Parameters
    ----------
    n_basis, alpha_z, beta_z, x_end, width_rule, ridge, hold
        As for :class:`motorbase.DMP` (same phase system, basis and discretisation).
    scaling : {"goal-start", "none"}
        ``D_o = diag(2 log(g q0^*))`` (Ude et al. 2014) or ``D_o = I``. The diagonal is
        ill-conditioned when a start-to-goal rotation-vector component is ~0; ``fit`` then
        raises and names ``scaling="none"``.
    fit_method : {"forcing-ls", "forcing-lwr", "positions"}
        See the module docstring.
    refine : int, default 3
        Most Gauss-Newton steps after the linear ``"positions"`` fit (0: chart fit only);
        stops early once a step changes the coefficients by less than 1e-6 (relative).
    unit_tol : float, default 1e-3
        Demonstration, start and goal quaternions need ``| |q| - 1 | <= unit_tol`` and are
        then normalised; a larger deviation raises (a wrong column order or parameterisation,
        not rounding).

    Attributes
    ----------
    weights_ : ndarray, shape (N, 3)
    q0_, goal_ : ndarray, shape (4,)
        Start and goal orientation of the demonstration (unit, sign-continuous).
    omega0_ : ndarray, shape (3,)
        Start angular velocity (rad/s, world frame).
    tau_, dt_ : float
        Duration and sampling step of the demonstration (s).
    """

    def __init__(self, n_basis: int = 30, alpha_z: float = 25.0, beta_z: float | None = None,
                 x_end: float = 0.01, width_rule: str = "reference", scaling: str = "goal-start",
                 fit_method: str = "forcing-ls", ridge: float = 1e-10, hold: str = "cubic",
                 refine: int = 3, unit_tol: float = 1e-3) -> None:
        for name, value, allowed in (("scaling", scaling, QUATERNION_SCALINGS),
                                     ("fit_method", fit_method, QUATERNION_FIT_METHODS)):
            if not isinstance(value, str) or value not in allowed:
                raise ParameterError(f"{name} must be one of {allowed}, got {value!r}")
        if isinstance(refine, bool) or not isinstance(refine, (int, np.integer)) or refine < 0:
            raise ParameterError(f"refine must be an integer >= 0, got {refine!r}")
        self._chart = DMP(n_basis=n_basis, alpha_z=alpha_z, beta_z=beta_z, x_end=x_end,
                          width_rule=width_rule, scaling=scaling, fit_method=fit_method,
                          ridge=ridge, hold=hold)
        for name in ("n_basis", "alpha_z", "beta_z", "x_end", "width_rule", "ridge", "hold"):
            setattr(self, name, getattr(self._chart, name))
        self.scaling, self.fit_method, self.refine = scaling, fit_method, int(refine)
        self.unit_tol = as_positive(unit_tol, "unit_tol")

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> QuaternionDMP:
        """A QuaternionDMP with the constants of a DMP preset ("ijspeert", "jsi")."""
        if not isinstance(name, str) or name not in QUATERNION_PRESETS:
            raise ParameterError(f"unknown preset {name!r}; choose one of {sorted(QUATERNION_PRESETS)}")
        return cls(**{**QUATERNION_PRESETS[name], **overrides})

    @property
    def chart_dmp(self) -> DMP:
        """The composed 3-D goal-chart :class:`DMP` (phase, basis, regressors, discretisation)."""
        return self._chart

    @property
    def phase_system(self):
        """The canonical system, that of :attr:`chart_dmp`."""
        return self._chart.phase_system

    @property
    def basis(self):
        """The kernels over the phase, those of :attr:`chart_dmp`."""
        return self._chart.basis

    # ------------------------------------------------------------------- fit
    def fit(self, traj: Trajectory) -> QuaternionDMP:
        """Learn weights, start orientation and angular velocity, goal and duration.

        Parameters
        ----------
        traj : Trajectory
            ``y`` shape (T, 4): quaternions ``[w, x, y, z]`` (``yd``/``ydd`` are not used).

        Returns
        -------
        self

        Raises
        ------
        TrajectoryError
            Not a Trajectory, width not 4, a sample of non-unit norm, too few samples.
        ParameterError
            ``scaling="goal-start"`` while a start-to-goal rotation-vector component is ~0.
        """
        if not isinstance(traj, Trajectory):
            raise TrajectoryError(f"fit expects a Trajectory, got {type(traj).__name__}")
        if traj.n_dims != 4:
            raise TrajectoryError("a QuaternionDMP demonstration has y of shape (T, 4) "
                                  f"(quaternions [w, x, y, z]), got {traj.y.shape}")
        if traj.n_steps <= max(self.n_basis, 2):
            raise TrajectoryError(f"the demonstration has {traj.n_steps} samples but n_basis = "
                                  f"{self.n_basis}; it needs more samples than basis functions")
        q = make_continuous(as_unit_quaternions(traj.y, "demonstration y", self.unit_tol,
                                                TrajectoryError))
        t = traj.t - traj.t[0]
        if traj.dt is None:
            t, q = _resample_in_goal_chart(t, q, float(np.median(np.diff(t))))
        goal = q[-1].copy()
        r = -quat_error(goal, q)
        r[-1] = 0.0
        self._check_scale(-r[0])
        omega = sampled_angular_velocity(t, q)
        self._chart.fit(Trajectory(t, r, omega, np.gradient(omega, t, axis=0, edge_order=2)))
        self.q0_, self.omega0_, self.goal_ = q[0].copy(), omega[0].copy(), goal
        self.tau_, self.dt_ = self._chart.tau_, self._chart.dt_
        # C order, as after loading, so saved and fitted copies run bit-identical matmuls
        self.weights_ = self._chart.weights_ = np.ascontiguousarray(self._chart.weights_)
        if self.fit_method == "positions":
            for _ in range(self.refine):
                if self._gauss_newton_step(r) < 1e-6:     # relative step: converged
                    break
        return self

    def _check_scale(self, e0: np.ndarray) -> None:
        small = np.abs(e0) < _TINY_ANGLE
        if self.scaling == "goal-start" and np.any(small):
            raise ParameterError(
                f"component {int(np.argmax(small))} of the start-to-goal rotation vector "
                f"2 log(g q0^*) = {e0} is ~0 (< {_TINY_ANGLE:g} rad), so the forcing scale "
                "D_o = diag(2 log(g q0^*)) vanishes; use scaling='none' (D_o = I)")

    def _gauss_newton_step(self, r_demo: np.ndarray) -> float:
        """One Gauss-Newton step on ``|r_roll(c) - r_demo|^2 + lam |c|^2`` over ``c = D_o w``.

        ``r`` = goal-chart rotation vectors; ``lam`` is the chart DMP's position-fit lambda, so
        a problem the linear chart model solves exactly (a fixed axis) is already optimal. The
        Jacobian by forward differences from one batched rollout of ``3N + 1`` members.
        Returns the relative step size ``|dc| / |c|``.
        """
        n_w = 3 * self.n_basis
        scale = self._chart._scale(r_demo[0], np.zeros(3))           # D_o (or ones)
        coef = self.weights_ * scale
        eps = 1e-6 * max(1.0, float(np.abs(coef).max()))
        trial = np.repeat(self.weights_[None], n_w + 1, axis=0)      # member 0: current
        idx = np.arange(n_w)
        trial[1 + idx, idx // 3, idx % 3] += eps / scale[idx % 3]
        batch = [np.broadcast_to(a, (n_w + 1, a.size)) for a in
                 (self.q0_, self.tau_ * self.omega0_, self.goal_)]
        q = self._integrate(*batch, self.tau_, self.dt_, r_demo.shape[0], trial)[0]
        r = -quat_error(self.goal_, q)                               # (T, n_w + 1, 3)
        jac = np.swapaxes((r[:, 1:] - r[:, :1]) / eps, 1, 2).reshape(-1, n_w)
        res = (r_demo - r[:, 0]).ravel()
        if self.ridge > 0:
            gram = jac.T @ jac
            design = self._chart._position_design(self.dt_ * np.arange(r_demo.shape[0]),
                                                  self.tau_, self.dt_)[0]
            lam = self.ridge * np.sum(design**2) / self.n_basis     # the chart fit's lambda
            step = np.linalg.solve(gram + lam * np.eye(n_w), jac.T @ res - lam * coef.ravel())
        else:
            step = np.linalg.lstsq(jac, res, rcond=None)[0]
        self.weights_ = (coef + step.reshape(self.n_basis, 3)) / scale
        self._chart.weights_ = self.weights_
        return float(np.linalg.norm(step) / max(np.linalg.norm(coef), 1e-300))

    # -------------------------------------------------------------- execution
    def _quat(self, value: ArrayLike | None, default: np.ndarray, name: str) -> np.ndarray:
        if value is None:
            return default.copy()
        return as_unit_quaternions(as_vector(value, 4, name), name, self.unit_tol)

    def _defaults(self, y0, yd0, goal, tau, dt):
        self._check_fitted()
        q0 = self._quat(y0, self.q0_, "y0")
        goal = self._quat(goal, self.goal_, "goal")
        tau = self.tau_ if tau is None else as_positive(tau, "tau")
        # default start velocity: the demonstration's, temporally scaled (eta0 = tau_ omega0_)
        omega0 = self.omega0_ * (self.tau_ / tau) if yd0 is None else as_vector(yd0, 3, "yd0")
        dt = self.dt_ if dt is None else as_positive(dt, "dt")
        return q0, omega0, goal, tau, dt

    def _n_steps(self, tau: float, dt: float, duration: float | None) -> int:
        if duration is None:
            return n_samples(tau, dt, "tau")
        return n_samples(as_positive(duration, "duration"), dt)

    def _inputs(self, q0: np.ndarray, goal: np.ndarray, tau: float, dt: float, n: int,
                weights: np.ndarray | None = None):
        """Forcing input ``u = D_o x Phi w`` and ``du/dt`` of the chart DMP, each (n, B, 3)."""
        e0 = quat_error(goal, q0)
        w = self.weights_ if weights is None else weights
        u, du, _ = self._chart._input(dt * np.arange(n), tau, -e0[:, None, :],
                                      np.zeros_like(e0)[:, None], w)
        return np.swapaxes(u, 0, 1), np.swapaxes(du, 0, 1)

    def _integrate(self, q0, eta0, goal, tau, dt, n, weights=None):
        """Batch rollout (loop over time, numpy over B): ``q`` (n, B, 4) and ``eta`` (n, B, 3).

        ``q0``, ``goal`` (B, 4); ``eta0 = tau omega0`` (B, 3); ``weights`` (N, 3) or (B, N, 3).
        """
        disc = self._chart.discretization(tau, dt)
        v = disc.input_terms(*self._inputs(q0, goal, tau, dt, n, weights))
        consts = chart_step_constants(disc, self.alpha_z * self._chart.beta)
        return _chart_rollout(consts, q0, eta0, goal, v, n)

    def rollout(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                goal: ArrayLike | None = None, tau: float | None = None, dt: float | None = None,
                duration: float | None = None, coupling: Any = None,
                limits: Limits | None = None, policy: str = "scale") -> Trajectory:
        """Execute the primitive; return the orientation path sampled every ``dt`` from t = 0.

        Parameters
        ----------
        y0, goal : array-like, shape (4,), optional
            Start and goal quaternions [w, x, y, z]; default the demonstration's.
        yd0 : array-like, shape (3,), optional
            Start angular velocity (rad/s, world frame); default the demonstration's, scaled
            by ``tau_ / tau`` (so a new ``tau`` alone is a pure temporal scaling).
        tau, dt, duration : float, optional
            Temporal scaling, step and length (s), as for :meth:`motorbase.DMP.rollout`.
        coupling : None, (c_v, c_a) or CouplingTerm, optional
            ``c_v`` (rad) is added to ``eta``, ``c_a`` to ``tau deta/dt``, shapes (3,); a
            CouplingTerm is called as ``term(t, phase, q (4,), omega (3,))``.
        limits : Limits, optional
            Bounds on the angular motion, 3 columns (:func:`~motorbase.core.limits.pose_view`):
            ``velocity`` / ``speed`` on ``omega`` (rad/s), ``acceleration`` on its rate
            (rad/s^2), ``jerk`` (rad/s^3); no workspace box (orientations have none -- a box
            raises ParameterError). Broken bounds: ``tau' = k tau``, re-checked, as for
            :meth:`motorbase.DMP.rollout`. ``None``: no check.
        policy : {"scale", "raise"}

        Returns
        -------
        Trajectory
            ``y`` (T, 4) unit quaternions, ``yd = dq/dt``, ``ydd = d2q/dt2`` (T, 4) from the
            state (``motorbase.core.quaternion.angular_velocity(y, yd)`` gives omega).
        """
        q0, omega0, goal, tau, dt = self._defaults(y0, yd0, goal, tau, dt)
        if limits is not None:
            if limits.lower is not None or limits.upper is not None:
                raise ParameterError("limits for a QuaternionDMP bound the angular motion; "
                                     "an orientation has no workspace box (lower/upper None)")
            traj = self.rollout(q0, omega0, goal, tau, dt, duration, coupling)
            return within_limits(self, traj, limits, policy, lambda k: self.rollout(
                q0, omega0 / k, goal, k * tau, dt, None if duration is None else k * duration,
                coupling), view=pose_view)
        n = self._n_steps(tau, dt, duration)
        runner = self.runner(q0, goal, dt, yd0=omega0, tau=tau)
        q, omega = np.empty((n, 4)), np.empty((n, 3))
        q[0], omega[0] = q0, omega0
        for k in range(1, n):
            q[k], omega[k] = runner.step(coupling)
        qd = 0.5 * quat_multiply(_pure(omega), q)
        meta = {"primitive": "QuaternionDMP"}
        if coupling is not None:
            return Trajectory(dt * np.arange(n), q, qd, meta={**meta, "coupled": True})
        u = self._inputs(q0[None], goal[None], tau, dt, n)[0][:, 0]
        omega_dot = (self.alpha_z * (self._chart.beta * quat_error(goal, q) - tau * omega)
                     + u) / tau**2
        qdd = 0.5 * (quat_multiply(_pure(omega_dot), q) + quat_multiply(_pure(omega), qd))
        return Trajectory(dt * np.arange(n), q, qd, qdd, meta)

    def rollout_batch(self, goals: ArrayLike | None = None, y0s: ArrayLike | None = None,
                      yd0s: ArrayLike | None = None, taus: ArrayLike | None = None,
                      dt: float | None = None, duration: float | None = None) -> np.ndarray:
        """Roll out a batch of goal / start orientations at once (loop over time only).

        Parameters
        ----------
        goals, y0s : array-like, shape (B, 4), optional
            Goal and start quaternions per member (default: the demonstration's).
        yd0s : array-like, shape (B, 3), optional
            Start angular velocities (rad/s); default the demonstration's times ``tau_/tau_b``.
        taus : array-like, shape (B,), optional
            Temporal scalings (s); member b is sampled at ``t = k dt tau_b / tau_`` as in
            :meth:`motorbase.DMP.rollout_batch`.
        dt, duration : float, optional
            Step and length (s) for ``tau = tau_``.

        Returns
        -------
        ndarray, shape (B, T, 4)
            Unit quaternions.
        """
        self._check_fitted()
        arrays = {k: np.asarray(v, dtype=float) for k, v in
                  (("goals", goals), ("y0s", y0s), ("yd0s", yd0s)) if v is not None}
        batch = next((a.shape[0] for a in arrays.values() if a.ndim == 2), None)
        if taus is not None:
            batch = np.asarray(taus, dtype=float).ravel().size
        if batch is None:
            raise ParameterError("rollout_batch needs goals or y0s (B, 4), yd0s (B, 3) or taus (B,)")

        def member(name, default):
            width = default.shape[-1]
            if name not in arrays:
                return np.broadcast_to(default, (batch, width)).copy()
            a = arrays[name]
            if a.shape != (batch, width):
                raise ParameterError(f"{name} must have shape ({batch}, {width}), got {a.shape}")
            if width == 3:
                return as_vector(a.ravel(), a.size, name).reshape(a.shape)
            return as_unit_quaternions(a, name, self.unit_tol)

        taus_arr = np.full(batch, self.tau_) if taus is None else np.asarray(taus, float).ravel()
        if not np.all(np.isfinite(taus_arr)) or np.any(taus_arr <= 0):
            raise ParameterError(f"taus must be positive and finite, got {taus_arr}")
        dt = self.dt_ if dt is None else as_positive(dt, "dt")
        eta0 = taus_arr[:, None] * member("yd0s", self.omega0_ * (self.tau_ / taus_arr[:, None]))
        q = self._integrate(member("y0s", self.q0_), eta0, member("goals", self.goal_),
                            self.tau_, dt, self._n_steps(self.tau_, dt, duration))[0]
        return np.swapaxes(q, 0, 1)

    def runner(self, y0: ArrayLike | None = None, goal: ArrayLike | None = None,
               dt: float | None = None, yd0: ArrayLike | None = None,
               tau: float | None = None, limits: Limits | None = None,
               policy: str = "scale") -> QuaternionDMPRunner:
        """A :class:`QuaternionDMPRunner`; ``step(coupling)`` returns ``(q (4,), omega (3,))``.

        ``limits``: the planned rollout is checked at construction, ``tau`` stretched (or
        the runner refused), as for :meth:`motorbase.DMP.runner`.
        """
        q0, omega0, goal, tau, dt = self._defaults(y0, yd0, goal, tau, dt)
        if limits is not None:
            tau, omega0 = planned_stretch(self, q0, omega0, goal, tau, dt, limits, policy)
        return QuaternionDMPRunner(self._chart, q0, omega0, goal, tau, dt, self.unit_tol)

    # ---------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:
        return {"weights": self.weights_.tolist(), "q0": self.q0_.tolist(),
                "omega0": self.omega0_.tolist(), "goal": self.goal_.tolist(),
                "tau": self.tau_, "dt": self.dt_}

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:
        w = array_from_json(learned["weights"], "weights", (self.n_basis, 3))
        self.q0_ = array_from_json(learned["q0"], "q0", (4,))
        self.omega0_ = array_from_json(learned["omega0"], "omega0", (3,))
        self.goal_ = array_from_json(learned["goal"], "goal", (4,))
        self.tau_ = as_positive(learned["tau"], "tau")
        self.dt_ = as_positive(learned["dt"], "dt")
        self._chart.weights_ = self.weights_ = w
