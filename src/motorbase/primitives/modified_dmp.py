"""Modified DMP with a moving target (Kulvicius, Ning, Tamosiunaite, Woergoetter 2012).

Per degree of freedom, with position ``y``, scaled velocity ``z = tau dy/dt``, linear phase ``s``
and sigmoid gate ``v`` (Kulvicius et al. 2012, IEEE T-RO 28(1):145-157; structure and constants
as in dmpbbo's ``KULVICIUS_2012_JOINING`` variant, the paper's text could not be checked)::

    tau dz/dt = alpha_z (beta_z (r - y) - z) + sigma v(t/tau) f(s) + c_a
    tau dy/dt = z + c_v
    r(t)      = r0 + (g - r0) rho(t/tau)                     moving target, r(0) = r0 = y0
    s         = min(t/tau, 1)                                 linear phase
    v(q)      = v_max / (1 + (v_max - 1) exp(alpha_v q))      logistic gate, v(0) = 1
    f(s)      = sum_i phi_i(s) w_i,   phi_i = psi_i / sum_j psi_j,   psi_i = exp(-h_i (s - c_i)^2)

Because the target starts at the start position, ``r(0) = y0``, the unforced system starts with
zero acceleration (the standard DMP jumps to ``alpha_z beta_z (g - y0) / tau^2``) and has a single,
bell-shaped speed peak. Target shapes ``rho`` (``target_shape=``; the paper's shape could not be
checked, so all three are offered):

``"exponential"`` (default)  ``tau dr/dt = alpha_r (g - r)``: ``rho = 1 - exp(-alpha_r q)``
                             (dmpbbo's delayed goal, ``alpha_r = 15``).
``"linear"``                 ``rho = min(q / F, 1)``: a ramp over the fraction ``F`` of tau.
``"sigmoid"``                ``rho = (S(q) - S(0)) / (1 - S(0))``,
                             ``S(q) = 1/(1 + exp(-a (q - b)))``, so that ``rho(0) = 0`` exactly.

The forcing scale ``sigma`` (``scaling=``) is ``1`` (``"none"``, default: a joined sequence
re-uses learned strokes with new via-goals, and a ``(g - y0)`` factor would blow up or mirror a
stroke whose ends lie close together), ``g - y0`` (``"goal-start"``: exact spatial scaling) or
the demonstration range (``"amplitude"``); see ``docs/modified_dmp.md``.

The gate is evaluated at the unclipped ``q = t / tau`` so that ``v -> 0`` after ``tau`` and the
system converges to ``g`` while ``f`` stays at ``f(1)``. Everything is closed-form in time, so
the input ``u = alpha_z beta_z r + sigma v f`` is known in advance and the rollout uses the exact
discretisation of :mod:`motorbase.core.lti`. Sequences joined without stopping are in
:mod:`motorbase.primitives._joining`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.basis import WIDTH_RULES, GaussianBasis
from ..core.limits import Limits
from ..core.lti import HOLDS
from ..core.phase import LinearPhase, SigmoidGate
from ..core.serialization import array_from_json
from ..core.trajectory import Trajectory
from ..errors import ParameterError, TrajectoryError
from ..core.validation import as_float, n_samples
from ._base import (SpringDamperPrimitive, as_positive, batch_within_limits, planned_stretch,
                    within_limits)
from ._moving_target import (
    ExponentialTarget,
    LinearTarget,
    ModifiedDMPRunner,
    SigmoidTarget,
    batch_members,
    ridge_solve,
)

if TYPE_CHECKING:
    from ._joining import JoinedModifiedDMP

__all__ = ["MODIFIED_FIT_METHODS", "MODIFIED_SCALINGS", "TARGET_SHAPES", "ExponentialTarget",
           "LinearTarget", "ModifiedDMP", "SigmoidTarget"]

TARGET_SHAPES = ("exponential", "linear", "sigmoid")
MODIFIED_SCALINGS = ("none", "goal-start", "amplitude")
MODIFIED_FIT_METHODS = ("positions", "forcing-ls")
_TINY_SCALE = 1e-10
_GATE_Q_MAX = 600.0  # alpha_v * q beyond this: v is 0 in double precision (avoids overflow)


# --------------------------------------------------------------------------- the primitive
class ModifiedDMP(SpringDamperPrimitive):
    """Kulvicius et al. (2012) modified DMP with exact integration (module docstring: equations).

    Parameters
    ----------
    n_basis : int, default 20
        Number of Gaussian kernels N, centres ``c_i = (i-1)/(N-1)`` in the linear phase.
    alpha_z : float, default 20
        Spring-damper gain (dmpbbo's value).
    beta_z : float, optional
        Defaults to ``alpha_z / 4`` (= 5, critical damping).
    target_shape : {"exponential", "linear", "sigmoid"}
        Shape of the moving target ``r(t)``.
    alpha_r : float, default 15
        Rate of the exponential target.
    ramp_fraction : float, default 0.3
        Linear target: fraction of tau over which ``r`` ramps from ``y0`` to ``g`` (in (0, 1]).
    sigmoid_slope, sigmoid_center : float, default 20, 0.25
        Sigmoid target ``a`` and ``b`` (``b`` in units of tau).
    gate_end : float, default 0.1
        Gate value ``v(1)`` at ``t = tau`` (dmpbbo's ``v(tau) = 0.1``).
    gate_headroom : float, default 1e-6
        ``v_max - 1`` of the logistic gate.
    width_rule : {"overlap", "reference", "jsi"}
        Kernel widths (:mod:`motorbase.core.basis`); "overlap": neighbours cross at 0.7.
    scaling : {"none", "goal-start", "amplitude"}
        Forcing scale ``sigma`` (module docstring).
    fit_method : {"positions", "forcing-ls"}
        ``"positions"``: ridge least squares on positions through the exact rollout, which is
        linear in the weights; ``"forcing-ls"``: global ridge regression on
        ``f_target = tau^2 ydd + alpha_z tau yd - alpha_z beta_z (r - y)``.
    ridge : float, default 1e-10
        Ridge regularisation relative to the mean squared regressor norm.
    hold : {"cubic", "linear"}
        Input representation within a step of the exact discretisation.

    Attributes
    ----------
    weights_ : ndarray, shape (N, D)
    y0_, yd0_, goal_ : ndarray, shape (D,)
        Start position, start velocity (units/s) and goal of the demonstration.
    tau_, dt_ : float
        Demonstration duration and sampling step (s).
    amplitude_ : ndarray, shape (D,)
        Demonstration range per dimension (``scaling="amplitude"``).
    gated_ : bool
        Whether the weights were fitted with the gate (False for a segment fitted inside a
        joined sequence with ``gating="last"``); a standalone rollout always applies the gate.

    Examples
    --------
    >>> import numpy as np
    >>> from motorbase import Trajectory
    >>> t = np.linspace(0, 1, 1001)
    >>> demo = Trajectory(t, np.c_[10 * t**3 - 15 * t**4 + 6 * t**5])
    >>> out = ModifiedDMP().fit(demo).rollout(goal=[2.0], duration=2.0)
    >>> round(float(out.y[-1, 0]), 3)
    2.0
    """

    def __init__(self, n_basis: int = 20, alpha_z: float = 20.0, beta_z: float | None = None,
                 target_shape: str = "exponential", alpha_r: float = 15.0,
                 ramp_fraction: float = 0.3, sigmoid_slope: float = 20.0,
                 sigmoid_center: float = 0.25, gate_end: float = 0.1,
                 gate_headroom: float = 1e-6, width_rule: str = "overlap",
                 scaling: str = "none", fit_method: str = "positions", ridge: float = 1e-10,
                 hold: str = "cubic") -> None:
        if isinstance(n_basis, bool) or not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
            raise ParameterError(f"n_basis must be an integer >= 2, got {n_basis!r}")
        self.n_basis = int(n_basis)
        self.beta_z = None if beta_z is None else as_positive(beta_z, "beta_z")
        for name, value in (("alpha_z", alpha_z), ("alpha_r", alpha_r),
                            ("ramp_fraction", ramp_fraction), ("sigmoid_slope", sigmoid_slope),
                            ("gate_headroom", gate_headroom)):
            setattr(self, name, as_positive(value, name))
        for name, value, allowed in (("target_shape", target_shape, TARGET_SHAPES),
                                     ("width_rule", width_rule, WIDTH_RULES),
                                     ("scaling", scaling, MODIFIED_SCALINGS),
                                     ("fit_method", fit_method, MODIFIED_FIT_METHODS),
                                     ("hold", hold, HOLDS)):
            if not isinstance(value, str) or value not in allowed:
                raise ParameterError(f"ModifiedDMP: {name} must be one of {allowed}, "
                                     f"got {value!r}")
            setattr(self, name, value)
        if self.ramp_fraction > 1.0:
            raise ParameterError(f"ramp_fraction must lie in (0, 1], got {ramp_fraction!r}")
        self.sigmoid_center, self.gate_end, self.ridge = (
            as_float(sigmoid_center, "sigmoid_center"), as_float(gate_end, "gate_end"),
            as_float(ridge, "ridge"))
        if not np.isfinite(self.sigmoid_center):
            raise ParameterError(f"sigmoid_center must be finite, got {sigmoid_center!r}")
        SigmoidGate.from_end_value(self.gate_end, self.gate_headroom)  # gate_end in (0, 1)
        if not np.isfinite(self.ridge) or self.ridge < 0:
            raise ParameterError(f"ridge must be >= 0, got {ridge!r}")

    # ------------------------------------------------------------------ components

    @property
    def phase_system(self) -> LinearPhase:
        """The linear phase ``s = min(t/tau, 1)``."""
        return LinearPhase()

    @property
    def gate(self) -> SigmoidGate:
        """The logistic gate with ``v(1) = gate_end``."""
        return SigmoidGate.from_end_value(self.gate_end, self.gate_headroom)

    @property
    def target_system(self) -> ExponentialTarget | LinearTarget | SigmoidTarget:
        """The moving-target shape ``rho``."""
        if self.target_shape == "exponential":
            return ExponentialTarget(self.alpha_r)
        if self.target_shape == "linear":
            return LinearTarget(self.ramp_fraction)
        return SigmoidTarget(self.sigmoid_slope, self.sigmoid_center)

    @property
    def basis(self) -> GaussianBasis:
        """Kernels equally spaced in the linear phase."""
        return GaussianBasis.from_centers(np.linspace(0.0, 1.0, self.n_basis), self.width_rule)



    def forcing_regressors(self, t: np.ndarray, tau: float, gated: bool = True,
                           side: str = "left") -> tuple[np.ndarray, np.ndarray]:
        """Regressors ``Phi = v(t/tau) phi(s)`` and ``dPhi/dt``, each shape (T, N).

        ``gated=False`` gives ``v = 1`` (a segment inside a joined sequence). At the phase's kink
        ``t = tau`` the left derivative ``ds/dt = 1/tau`` is used, so a rollout (or a joined
        segment) that ends at ``s = 1`` keeps the O(h^4) accuracy of the cubic input hold;
        ``side="right"`` gives ``ds/dt = 0`` there (for the step after the kink,
        :meth:`input_terms`). The last grid's values are memoised (key: grid, tau, gating,
        side, basis and gate parameters).
        """
        key = (t.shape[0], float(t[0]), float(t[-1]), float(tau), gated, side, self.n_basis,
               self.width_rule, self.gate_end, self.gate_headroom)
        cached = self.__dict__.get("_regressor_cache")
        if cached is not None and cached[0] == key:
            return cached[1]
        s = self.phase_system.value(t, tau)
        phi, slope = self.basis.normalized_with_slope(s)
        if gated:
            gate = self.gate
            q = np.minimum(t / tau, _GATE_Q_MAX / gate.alpha_v)
            v, dv = gate.value(q), gate.slope(q) / tau
        else:
            v, dv = np.ones_like(t), np.zeros_like(t)
        inside = (t <= tau * (1.0 + 1e-9)) if side == "left" else (t < tau * (1.0 - 1e-9))
        s_rate = np.where(inside, 1.0 / tau, 0.0)                  # rounding-safe at s = 1
        value = (v[:, None] * phi, dv[:, None] * phi + (v * s_rate)[:, None] * slope)
        self.__dict__["_regressor_cache"] = (key, value)
        return value

    def forcing_scale(self, y0: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Forcing scale ``sigma`` per dimension, shape of ``goal``."""
        if self.scaling == "goal-start":
            return np.asarray(goal - y0, dtype=float)
        if self.scaling == "amplitude":
            return np.broadcast_to(self.amplitude_, np.shape(goal)).copy()
        return np.ones(np.shape(goal))

    def inputs(self, t: np.ndarray, tau: float, r0: np.ndarray, goal: np.ndarray,
               scale: np.ndarray, weights: np.ndarray | None = None,
               gated: bool = True, side: str = "left") -> tuple[np.ndarray, np.ndarray]:
        """Known input ``u = alpha_z beta_z r + sigma v f`` and ``du/dt``.

        Parameters
        ----------
        t : ndarray, shape (T,)
            Local time (s) from the start of the primitive.
        r0, goal, scale : ndarray, shape (..., D)
            Target start, goal and forcing scale (leading batch axes allowed).
        weights : ndarray, shape (N, D), optional
            Default: the fitted weights.
        gated : bool, default True
            Apply the gate ``v``; ``False`` inside a joined sequence (``gating="last"``).
        side : {"left", "right"}
            Which one-sided ``du/dt`` at the kinks (:meth:`kinks`).

        Returns
        -------
        u, du : ndarray, shape (T, ..., D)
        """
        w = self.weights_ if weights is None else weights
        k = self.alpha_z * self.beta
        rho, drho = self.target_system.profile(t, tau, side)
        big_phi, big_phi_dt = self.forcing_regressors(t, tau, gated, side)
        lead = (1,) * (np.ndim(goal) - 1)
        col = (t.shape[0],) + (1,) * np.ndim(goal)
        f = (big_phi @ w).reshape((t.shape[0],) + lead + (w.shape[1],))
        fd = (big_phi_dt @ w).reshape(f.shape)
        u = k * (r0 + (goal - r0) * rho.reshape(col)) + scale * f
        du = k * (goal - r0) * drho.reshape(col) + scale * fd
        return u, du

    def kinks(self, tau: float) -> tuple[float, ...]:
        """Times (s) where ``du/dt`` jumps: ``tau`` (the phase stops) and the target's."""
        return tuple(sorted({float(tau), *self.target_system.kinks(tau)}))

    def input_terms(self, t: np.ndarray, tau: float, r0: np.ndarray, goal: np.ndarray,
                    scale: np.ndarray, gated: bool = True) -> np.ndarray:
        """Per-step input terms of the exact discretisation on the uniform grid ``t``.

        Steps across the kinks (:meth:`kinks`) are split there
        (:meth:`~motorbase.primitives._base.SpringDamperPrimitive.kinked_input_terms`), so a
        rollout past ``tau`` keeps the O(h^4) global error of the cubic hold (0.1.0 dropped to
        O(h^2) after ``tau``).
        """
        u, du = self.inputs(t, tau, r0, goal, scale, gated=gated)
        return self.kinked_input_terms(
            tau, t, u, du, self.kinks(tau),
            lambda times, side: self.inputs(times, tau, r0, goal, scale, gated=gated, side=side))

    # -------------------------------------------------------------------------- fit
    def fit(self, traj: Trajectory) -> ModifiedDMP:
        """Learn weights, start state, goal and duration from one demonstration.

        Parameters
        ----------
        traj : Trajectory
            Demonstration, shape (T, D); non-uniform sampling is resampled to the median step.
            Needs more samples than basis functions.

        Returns
        -------
        self
        """
        traj = self._check_demo(traj, "fit")
        t, y = traj.t - traj.t[0], traj.y
        self._set_demo_state(traj)
        scale = self.forcing_scale(self.y0_, self.goal_)
        tau, k = self.tau_, self.alpha_z * self.beta
        if self.fit_method == "positions":
            disc = self.discretization(tau, self.dt_)
            zero = np.zeros((self.n_basis, y.shape[1]))
            u0, du0 = self.inputs(t, tau, self.y0_, self.goal_, scale, zero)
            free = disc.simulate(np.stack([self.y0_, tau * self.yd0_]),
                                 disc.input_terms(u0, du0))[:, 0]
            big_phi, big_phi_dt = self.forcing_regressors(t, tau)
            resp = disc.simulate(np.zeros((2, self.n_basis)),
                                 disc.input_terms(big_phi, big_phi_dt))[:, 0]
            coef = ridge_solve(resp, y - free, self.ridge)
        else:
            rho = self.target_system.profile(t, tau)[0][:, None]
            r = self.y0_ + (self.goal_ - self.y0_) * rho
            target = tau**2 * traj.ydd + self.alpha_z * tau * traj.yd - k * (r - y)
            coef = ridge_solve(self.forcing_regressors(t, tau)[0], target, self.ridge)
        self.weights_, self.gated_ = coef / scale, True
        return self

    def _check_demo(self, traj: Any, where: str) -> Trajectory:
        if not isinstance(traj, Trajectory):
            raise TrajectoryError(f"{where} expects a Trajectory, got {type(traj).__name__}")
        if traj.dt is None:
            traj = traj.resample(float(np.median(np.diff(traj.t))))
        if traj.n_steps <= self.n_basis:
            raise TrajectoryError(
                f"{where}: the demonstration has {traj.n_steps} samples but n_basis = "
                f"{self.n_basis}; it needs more samples than basis functions")
        return traj

    def _set_demo_state(self, traj: Trajectory) -> None:
        """Start state, goal, duration, step and range of a (uniform) demonstration."""
        y = traj.y
        self.y0_, self.yd0_, self.goal_ = y[0].copy(), traj.yd[0].copy(), y[-1].copy()
        self.tau_, self.dt_ = float(traj.duration), float(traj.dt)
        self.amplitude_ = np.ptp(y, axis=0)
        self.amplitude_[self.amplitude_ <= 0] = 1.0
        if self.scaling == "goal-start":
            gap = np.abs(self.goal_ - self.y0_)
            small = gap <= _TINY_SCALE * np.maximum(np.ptp(y, axis=0), np.abs(self.y0_))
            if np.any(small):
                d = int(np.argmax(small))
                raise ParameterError(
                    f"dimension {d}: the goal equals the start (g - y0 = {gap[d]:.3g}), so the "
                    "'goal-start' forcing scale vanishes; use scaling='none' or 'amplitude'")

    # -------------------------------------------------------------------- execution
    @staticmethod
    def _n_steps(tau: float, dt: float, duration: float | None) -> int:
        if duration is None:
            return n_samples(tau, dt, "tau")
        return n_samples(as_positive(duration, "duration"), dt)

    def rollout(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                goal: ArrayLike | None = None, tau: float | None = None,
                dt: float | None = None, duration: float | None = None,
                coupling: Any = None, limits: Limits | None = None,
                policy: str = "scale") -> Trajectory:
        """Execute the primitive; return the trajectory sampled every ``dt`` from t = 0.

        Parameters
        ----------
        y0, yd0, goal : array-like, shape (D,), optional
            Start position, start velocity (units/s) and goal; default: the demonstration's
            (the default start velocity is scaled by ``tau_ / tau``, a pure time scaling).
        tau : float, optional
            Temporal scaling (s); ``tau = k tau_`` gives ``y(t) = y_demo(t / k)``.
        dt : float, optional
            Sampling step (s); default the demonstration's.
        duration : float, optional
            Length of the rollout (s); default ``tau``.
        coupling : None, (c_v, c_a) or CouplingTerm, optional
            Coupling (:mod:`motorbase.core.coupling`); runs the :meth:`runner` loop.
        limits : Limits, optional
            As for :meth:`motorbase.DMP.rollout`: uniform ``tau`` scaling (``tau' = k tau``,
            ``yd0 / k``), re-checked; workspace violations raise. ``None``: no check.
        policy : {"scale", "raise"}

        Returns
        -------
        Trajectory
            ``t`` shape (T,), ``y``, ``yd``, ``ydd`` shape (T, D); ``ydd`` is the model's
            acceleration ``(u - alpha_z beta_z y - alpha_z z) / tau^2`` at each sample.
        """
        y0, yd0, goal, tau, dt = self._defaults(y0, yd0, goal, tau, dt)
        n = self._n_steps(tau, dt, duration)
        t = dt * np.arange(n)
        if coupling is not None:
            runner = self.runner(y0, goal, dt, yd0=yd0, tau=tau)
            traj = runner.run(n, coupling, {"primitive": "ModifiedDMP", "coupled": True})
        else:
            disc = self.discretization(tau, dt)
            scale = self.forcing_scale(y0, goal)
            u, _ = self.inputs(t, tau, y0, goal, scale)
            x = disc.simulate(np.stack([y0, tau * yd0]), self.input_terms(t, tau, y0, goal, scale))
            y, z = x[:, 0], x[:, 1]
            ydd = (u - self.alpha_z * (self.beta * y + z)) / tau**2
            traj = Trajectory(t, y, z / tau, ydd, {"primitive": "ModifiedDMP"})
        if limits is None:
            return traj
        return within_limits(self, traj, limits, policy, lambda k: self.rollout(
            y0, yd0 / k, goal, k * tau, dt, None if duration is None else k * duration, coupling))

    def rollout_batch(self, goals: ArrayLike | None = None, y0s: ArrayLike | None = None,
                      yd0s: ArrayLike | None = None, taus: ArrayLike | None = None,
                      dt: float | None = None, duration: float | None = None,
                      limits: Limits | None = None, policy: str = "scale",
                      return_taus: bool = False) -> np.ndarray:
        """Roll out a batch of goals / starts / time scalings at once (no Python loop).

        Parameters
        ----------
        goals, y0s, yd0s : array-like, shape (B, D), optional
            Per-member goal, start and start velocity (units/s); default the demonstration's.
        taus : array-like, shape (B,), optional
            Per-member temporal scaling (s); member b is sampled at ``t = k dt tau_b / tau_``.
        dt, duration : float, optional
            Step and duration (s) for a member with ``tau = tau_``.
        limits, policy, return_taus
            As for :meth:`motorbase.DMP.rollout_batch` (each member stretched alone).

        Returns
        -------
        ndarray, shape (B, T, D)
            Positions (and the taus used, with ``return_taus``).

        Notes
        -----
        In normalised time ``t / tau`` every member obeys the same discrete system, so the
        batch is one exact recurrence over a trailing batch axis (``z0 = tau_b yd0_b``).
        """
        self._check_fitted()
        g, y0, yd0, taus_arr = batch_members(self, goals, y0s, yd0s, taus)
        dt = self.dt_ if dt is None else as_positive(dt, "dt")
        n = self._n_steps(self.tau_, dt, duration)
        t = dt * np.arange(n)
        disc = self.discretization(self.tau_, dt)
        x0 = np.stack([y0, taus_arr[:, None] * yd0])
        terms = self.input_terms(t, self.tau_, y0, g, self.forcing_scale(y0, g))
        y = np.moveaxis(disc.simulate(x0, terms)[:, 0], 0, 1)
        if limits is None and not return_taus:
            return y
        return batch_within_limits(self, y, taus_arr, dt, limits, policy, lambda tt, k: (
            self.rollout_batch(goals, y0s, None if yd0s is None else yd0 / k[:, None], tt, dt,
                               duration)), return_taus)

    def runner(self, y0: ArrayLike | None = None, goal: ArrayLike | None = None,
               dt: float | None = None, yd0: ArrayLike | None = None,
               tau: float | None = None, limits: Limits | None = None,
               policy: str = "scale") -> ModifiedDMPRunner:
        """A :class:`~motorbase.primitives._moving_target.ModifiedDMPRunner` (one segment).

        Defaults are the demonstration's. ``runner.step(coupling=None) -> (y, yd)`` advances
        the same discrete system as :meth:`rollout` (they agree to rounding error).
        ``limits``: the planned rollout is checked at construction and ``tau`` stretched
        (or the runner refused), as for :meth:`motorbase.DMP.runner`.
        """
        y0, yd0, goal, tau, dt = self._defaults(y0, yd0, goal, tau, dt)
        if limits is not None:
            tau, yd0 = planned_stretch(self, y0, yd0, goal, tau, dt, limits, policy)
        return ModifiedDMPRunner([self], [tau], [0], dt, y0, yd0, goal[None, :])

    @classmethod
    def join(cls, segments: Sequence[ModifiedDMP], via_goals: ArrayLike | None = None,
             y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
             gating: str | None = None) -> JoinedModifiedDMP:
        """Join fitted segments into one movement through ``via_goals`` without stopping.

        Returns a :class:`~motorbase.primitives._joining.JoinedModifiedDMP` (Kulvicius et al.
        2012, joining); ``via_goals`` shape (K, D), ``y0``/``yd0`` shape (D,).
        """
        from ._joining import JoinedModifiedDMP

        return JoinedModifiedDMP(segments, via_goals=via_goals, y0=y0, yd0=yd0, gating=gating)

    # ---------------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:
        return {"weights": self.weights_.tolist(), "y0": self.y0_.tolist(),
                "yd0": self.yd0_.tolist(), "goal": self.goal_.tolist(), "tau": self.tau_,
                "dt": self.dt_, "amplitude": self.amplitude_.tolist(), "gated": self.gated_}

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:
        w = array_from_json(learned["weights"], "weights", (self.n_basis, None))
        d = w.shape[1]
        self.y0_ = array_from_json(learned["y0"], "y0", (d,))
        self.yd0_ = array_from_json(learned["yd0"], "yd0", (d,))
        self.goal_ = array_from_json(learned["goal"], "goal", (d,))
        self.amplitude_ = array_from_json(learned["amplitude"], "amplitude", (d,))
        self.tau_ = as_positive(learned["tau"], "tau")
        self.dt_ = as_positive(learned["dt"], "dt")
        self.gated_ = bool(learned.get("gated", True))
        self.weights_ = w
