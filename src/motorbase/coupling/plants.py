"""Learning plants: repeatable executions of coupled primitives for :class:`~motorbase.coupling.ILC`.

* :class:`CoupledArmsPlant` -- one or more DMPs (one per arm) drive simulated arms: the
  impedance-controlled point masses of :class:`motorbase.sim.PointMassArms` or the MuJoCo scene
  :class:`motorbase.sim.mujoco_arms.MujocoArms` (any env with ``n_arms``, ``n_dims``, ``dt``,
  ``surfaces`` and ``simulate(ref_p, ref_v, correction=...)``); an error source turns the record
  into the ILC error. The learned coupling table is applied through :class:`PhaseCoupling` and, the
  transformation system being linear, added by superposition
  (:func:`~motorbase.coupling.terms.coupling_response`), vectorised over a batch of couplings
  (so the lifted matrix P costs one batched simulation). An optional same-trial feedback
  ``c_v += K_fb e(t)`` (spec 5.2, step 1) closes the loop through the sensor inside a run.
* :class:`KinematicPlant` -- an ideal robot (actual = commanded) for any primitive, e.g. a
  :class:`~motorbase.primitives.quaternion_dmp.QuaternionDMP` with an orientation error; it
  runs ``primitive.rollout(coupling=PhaseCoupling)``.

A ``sensor(k, e_k) -> e_k`` hook sees the channel error (B, m) of every sample k; returning
NaN (a failing sensor) stops the repetition: with feedback the simulation stops at once,
without it the repetition is marked incomplete. Either way ILC keeps the last good coupling.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits, check_limits_argument, refuse_outside
from ..core.validation import as_float, as_gain_matrix
from ..errors import ParameterError
from .ilc import Repetition
from .terms import PhaseCoupling, coupling_response

__all__ = ["CoupledArmsPlant", "KinematicPlant", "GoalChange"]

Sensor = Callable[[int, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class GoalChange:
    """Switch an agent's goal to ``goal`` at time ``time`` (s) into the execution."""

    time: float
    goal: np.ndarray

    def __post_init__(self) -> None:
        time = as_float(self.time, "time")
        if not 0.0 <= time < np.inf:
            raise ParameterError(f"GoalChange time must be a finite time >= 0 (s), got {time:g}")
        try:
            goal = np.asarray(self.goal, dtype=float)
        except (TypeError, ValueError):
            goal = np.array([np.nan])
        if goal.ndim != 1 or goal.size == 0 or not np.all(np.isfinite(goal)):
            raise ParameterError(f"GoalChange goal must be a finite vector, got "
                                 f"{self.goal!r:.60}")
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "goal", goal)


class _Sample:
    """One sample of a point-mass record in record layout (B, 1, A, D)."""

    def __init__(self, p, v, contact, box) -> None:
        self.position, self.velocity = p[:, None], v[:, None]
        self.contact_force, self.box_force = contact[:, None], box[:, None]


def _phase_interp(grid: np.ndarray, phase: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (B, N, m) sampled at ``phase`` (N,) -> (B, M, m) at ``grid`` (M,)."""
    if phase.shape == grid.shape and np.allclose(phase, grid, rtol=1e-12, atol=0):
        return values
    order = np.argsort(phase)
    xs, vals = phase[order], values[:, order]
    idx = np.clip(np.searchsorted(xs, grid) - 1, 0, xs.size - 2)
    w = np.clip((grid - xs[idx]) / (xs[idx + 1] - xs[idx]), 0.0, 1.0)[None, :, None]
    return vals[:, idx] * (1 - w) + vals[:, idx + 1] * w


def _feedback_matrix(feedback_gain: ArrayLike, n_channels: int) -> np.ndarray:
    """``K_fb`` of shape (m, m) from a scalar, a diagonal (m,) or a matrix (m, m)."""
    return as_gain_matrix(feedback_gain, n_channels, "feedback_gain")


class CoupledArmsPlant:
    """DMP-driven simulated arms with a learned coupling (module docstring).

    Parameters
    ----------
    dmps : sequence of DMP
        One fitted position DMP per arm (a CartesianDMP contributes its ``position`` part).
    env : PointMassArms or MujocoArms
        The environment (its ``dt`` is the execution step).
    source : ErrorSource
        Error model (channels m, distribution onto the agents).
    tau : float, optional
        Execution time scaling (s); default the first DMP's demonstration duration.
    nominal_tau : float, optional
        Time scaling that defines the ILC phase grid (default ``tau``). Executing at another
        ``tau`` looks the coupling up by phase and returns errors on the nominal grid.
    goals, y0s : sequence of array-like, optional
        Per-agent goal and start (default the demonstrations').
    goal_changes : sequence of GoalChange or None, optional
        Per-agent goal switch during the execution.
    extra_couplings : sequence of CouplingTerm or None, optional
        Per-agent fixed coupling (e.g. a PotentialField); only for agents that receive no
        learned coupling (state-dependent terms do not superpose).
    mode, kappa : str, float
        :class:`PhaseCoupling` mode of the learned table.
    feedback_gain : float or array-like (m,) or (m, m)
        Same-trial feedback ``K_fb`` (coupling units per error unit); 0 disables it.
    sensor : callable, optional
        ``sensor(k, e_k) -> e_k`` hook (fault injection).
    limits, policy : Limits, {"scale", "raise"}, optional
        Bounds on the commanded (reference) paths of every arm. At construction each DMP's
        uncoupled rollout is checked (:meth:`motorbase.DMP.rollout` with ``limits``) and
        ``tau`` stretched by the largest ``k`` needed (``"raise"``: refused); the ILC phase
        grid stays ``nominal_tau``'s. During learning the coupled commands (B, T, A, D) of
        every :meth:`simulate` are checked (finite differences) and refused with
        :class:`~motorbase.errors.InfeasibleMovementError` -- a learned coupling that asks
        for more than the robot can do stops the loop instead of being clipped.
    """

    def __init__(self, dmps: Sequence[Any], env: Any, source: Any, tau: float | None = None,
                 nominal_tau: float | None = None, goals: Sequence[ArrayLike] | None = None,
                 y0s: Sequence[ArrayLike] | None = None,
                 goal_changes: Sequence[GoalChange | None] | None = None,
                 extra_couplings: Sequence[Any] | None = None, mode: str = "velocity",
                 kappa: float | None = None, feedback_gain: ArrayLike = 0.0,
                 sensor: Sensor | None = None, limits: Limits | None = None,
                 policy: str = "scale") -> None:
        self.dmps = [getattr(d, "position", d) for d in dmps]
        self.limits, self.policy = check_limits_argument(limits), policy
        n_agents = len(self.dmps)
        if n_agents != env.n_arms or source.n_agents != n_agents:
            raise ParameterError(f"{n_agents} DMPs, {env.n_arms} arms and an error source for "
                                 f"{source.n_agents} agents: they must agree")
        for d in self.dmps:
            if d.n_dims_ != env.n_dims:
                raise ParameterError(f"every DMP must have {env.n_dims} dimensions like the arms, "
                                     f"got {d.n_dims_}")
        self.env, self.source = env, source
        self.dt = float(env.dt)
        self.tau = float(self.dmps[0].tau_ if tau is None else tau)
        self.nominal_tau = float(self.tau if nominal_tau is None else nominal_tau)
        self.goals = [d.goal_ if g is None else np.asarray(g, float)
                      for d, g in zip(self.dmps, goals or [None] * n_agents)]
        self.y0s = [d.y0_ if y is None else np.asarray(y, float)
                    for d, y in zip(self.dmps, y0s or [None] * n_agents)]
        if self.limits is not None:     # stretch tau so every arm's plan is within limits
            k = max(float(d.rollout(y0=y, goal=g, tau=self.tau, dt=self.dt, limits=self.limits,
                                    policy=policy).meta.get("time_scale", 1.0))
                    for d, y, g in zip(self.dmps, self.y0s, self.goals))
            self.tau *= k
        self.goal_changes = list(goal_changes or [None] * n_agents)
        self.extra = list(extra_couplings or [None] * n_agents)
        self.mode, self.kappa = mode, kappa
        self.n_channels = int(source.n_channels)
        self.feedback = _feedback_matrix(feedback_gain, self.n_channels)
        self.sensor = sensor
        share = np.abs(source.distribute(np.ones(self.n_channels))).sum(axis=-1)
        self.learning_agents = [a for a in range(n_agents) if share[a] > 0]
        for a in self.learning_agents:
            if self.extra[a] is not None:
                raise ParameterError(f"agent {a} has an extra coupling and receives learned "
                                     "coupling; a state-dependent term does not superpose: make "
                                     "it the leader (lf = 0) or drop the extra term")
        self.sample_time = self.dt
        n_nominal = int(np.floor(self.nominal_tau / self.dt + 1e-9)) + 1
        self.phase_grid = self.dmps[0].phase_system.value(self.dt * np.arange(n_nominal),
                                                          self.nominal_tau)
        n_exec = int(np.floor(self.tau / self.dt + 1e-9)) + 1
        self.t = self.dt * np.arange(n_exec)
        self.phase = self.dmps[0].phase_system.value(self.t, self.tau)
        self.time_invariant = bool(getattr(env, "time_invariant", len(env.surfaces) == 0))
        self._base = np.stack([self._base_trajectory(a) for a in range(n_agents)], axis=1)
        self._desired = np.asarray(source.desired(self.phase), dtype=float)

    def with_tau(self, tau: float, **changes: Any) -> "CoupledArmsPlant":
        """The same plant executed at another ``tau`` (coupling looked up by phase)."""
        kwargs = dict(dmps=self.dmps, env=self.env, source=self.source, tau=tau,
                      nominal_tau=self.nominal_tau, goals=self.goals, y0s=self.y0s,
                      goal_changes=self.goal_changes, extra_couplings=self.extra,
                      mode=self.mode, kappa=self.kappa, feedback_gain=self.feedback,
                      sensor=self.sensor, limits=self.limits, policy=self.policy)
        kwargs.update(changes)
        return CoupledArmsPlant(**kwargs)

    # ----------------------------------------------------------- references
    def _base_trajectory(self, a: int) -> np.ndarray:
        """Uncoupled reference of agent a: (T, 2, D) positions and velocities."""
        dmp, change, extra = self.dmps[a], self.goal_changes[a], self.extra[a]
        n = self.t.size
        if change is None and extra is None:
            out = dmp.rollout(y0=self.y0s[a], goal=self.goals[a], tau=self.tau, dt=self.dt)
            return np.stack([out.y[:n], out.yd[:n]], axis=1)
        runner = dmp.runner(self.y0s[a], self.goals[a], self.dt, tau=self.tau)
        out = np.empty((n, 2, dmp.n_dims_))
        out[0] = runner.y, runner.yd
        switch = None if change is None else int(round(change.time / self.dt))
        for k in range(1, n):
            if switch is not None and k - 1 == switch:
                runner.goal = change.goal
            out[k] = runner.step(extra)
        return out

    def tables(self, coupling: np.ndarray) -> list[PhaseCoupling | None]:
        """Per-agent :class:`PhaseCoupling` of a channel coupling (M, m) (None: no share)."""
        per_agent = self.source.distribute(np.asarray(coupling, dtype=float))   # (M, A, D)
        out: list[PhaseCoupling | None] = [None] * len(self.dmps)
        for a in self.learning_agents:
            d = self.dmps[a]
            out[a] = PhaseCoupling(self.phase_grid, per_agent[:, a], self.mode, d.alpha_z,
                                   d.beta, self.kappa, d.phase_system)
        return out

    def references(self, couplings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Coupled references (B, T, A, D) for channel couplings (B, M, m)."""
        couplings = np.asarray(couplings, dtype=float)
        batch = couplings.shape[0]
        ref = np.repeat(self._base[None], batch, axis=0)               # (B, T, A, 2, D)
        per_agent = self.source.distribute(couplings)                  # (B, M, A, D)
        for a in self.learning_agents:
            d = self.dmps[a]
            table = PhaseCoupling(self.phase_grid, np.zeros((self.phase_grid.size, 1)), self.mode,
                                  d.alpha_z, d.beta, self.kappa, d.phase_system)
            values = np.moveaxis(per_agent[:, :, a], 0, 1).reshape(self.phase_grid.size, -1)
            c_v, c_a = table.with_values(values).evaluate(self.phase)    # (T, B*D)
            shape = (self.t.size, batch, d.n_dims_)
            dy, dyd = coupling_response(d.discretization(self.tau, self.dt), c_v.reshape(shape),
                                        None if c_a is None else c_a.reshape(shape), self.tau)
            ref[:, :, a, 0] += np.moveaxis(dy, 0, 1)
            ref[:, :, a, 1] += np.moveaxis(dyd, 0, 1)
        return ref[..., 0, :], ref[..., 1, :]

    # ------------------------------------------------------------ execution
    def _feedback(self, batch: int):
        """The in-trial correction for the simulator, and a dict that records a stop."""
        discs = {a: self.dmps[a].discretization(self.tau, self.dt) for a in self.learning_agents}
        state = {a: np.zeros((2, batch, self.env.n_dims)) for a in self.learning_agents}
        status: dict[str, Any] = {"stopped_at": None}

        def correction(k, p, v, contact, box):
            e = self.source.error(self.phase[k:k + 1], _Sample(p, v, contact, box),
                                  self._desired[k:k + 1])[:, 0]
            if self.sensor is not None:
                e = np.asarray(self.sensor(k, e), dtype=float)
            if not np.all(np.isfinite(e)):
                status["stopped_at"] = k
                return None
            c_fb = self.source.distribute(e @ self.feedback.T)          # (B, A, D)
            dp, dv = np.zeros_like(p), np.zeros_like(p)
            for a, disc in discs.items():
                x = state[a]
                x = disc.Ad @ x.reshape(2, -1)
                x = x.reshape(state[a].shape) + disc.vel_zoh[:, None, None] * c_fb[:, a]
                state[a] = x
                dp[:, a], dv[:, a] = x[0], (x[1] + c_fb[:, a]) / self.tau
            return dp, dv
        return correction, status

    def simulate(self, couplings: np.ndarray, feedback: bool = True):
        """Simulate couplings (B, M, m); return the record, errors (B, T, m) and the stop index."""
        ref_p, ref_v = self.references(couplings)
        if self.limits is not None:
            b, n, a, d = ref_p.shape
            refuse_outside(self.limits, np.moveaxis(ref_p, 2, 1).reshape(b * a, n, d),
                           np.full(b * a, self.dt), "commanded path (member * A + arm)")
        use_fb = feedback and (np.any(self.feedback != 0))
        correction, status = (self._feedback(ref_p.shape[0]) if use_fb else (None, {"stopped_at": None}))
        record = self.env.simulate(ref_p, ref_v, correction=correction)
        errors = self.source.error(self.phase, record, self._desired)
        if self.sensor is not None and not use_fb:
            for k in range(errors.shape[1]):
                errors[:, k] = self.sensor(k, errors[:, k])
                if not np.all(np.isfinite(errors[:, k])):
                    status["stopped_at"] = k
                    break
        return record, errors, status["stopped_at"]

    def run(self, coupling: ArrayLike, feedback: bool = True) -> Repetition:
        """One repetition with the channel coupling (M, m); errors on the nominal phase grid."""
        coupling = np.asarray(coupling, dtype=float)
        if coupling.shape != (self.phase_grid.size, self.n_channels):
            raise ParameterError(f"coupling must have shape ({self.phase_grid.size}, "
                                 f"{self.n_channels}), got {coupling.shape}")
        record, errors, stop = self.simulate(coupling[None], feedback)
        if stop is not None:
            errors[:, stop:] = np.nan
        grid_error = _phase_interp(self.phase_grid, self.phase, errors)[0]
        data = {"record": record, "error_samples": errors[0], "t": self.t, "phase": self.phase}
        if stop is not None:
            return Repetition(grid_error, False, stop, f"sensor returned NaN at sample {stop} "
                              f"(t = {self.t[stop]:.3f} s)", data)
        return Repetition(grid_error, True, None, "", data)

    def run_batch(self, couplings: ArrayLike) -> np.ndarray:
        """Errors (B, M, m) of a batch of couplings (B, M, m) (lifted matrix, no sensor hook)."""
        sensor, self.sensor = self.sensor, None
        try:
            _, errors, _ = self.simulate(np.asarray(couplings, dtype=float))
        finally:
            self.sensor = sensor
        return _phase_interp(self.phase_grid, self.phase, errors)


class _TrajectoryRecord:
    """A kinematic record (B = 1, T, A = 1, .) of a primitive's rollout."""

    def __init__(self, y: np.ndarray) -> None:
        arr = y[None, :, None]
        self.position = arr
        self.orientation = arr if y.shape[1] == 4 else (
            y[None, :, None, 3:] if y.shape[1] == 7 else None)


class KinematicPlant:
    """An ideal robot (actual = commanded) for any primitive with ``rollout(coupling=...)``.

    Parameters
    ----------
    primitive : DMP, QuaternionDMP or CartesianDMP (fitted)
    source : ErrorSource
        Single-agent error model (e.g. :class:`OrientationError`).
    tau, dt, nominal_tau : float, optional
        As for :class:`CoupledArmsPlant` (default the demonstration's).
    mode, kappa :
        :class:`PhaseCoupling` mode; "exact-offset" needs the primitive's ``alpha_z``/``beta``.
    rollout_kwargs : dict, optional
        Passed to ``rollout`` (``y0``, ``goal``, ...).
    limits, policy : Limits, {"scale", "raise"}, optional
        Bounds on the commanded trajectory: the uncoupled rollout is checked at
        construction and ``tau`` stretched (``"raise"``: refused); every :meth:`run` rolls
        out with ``limits`` and ``policy="raise"``, so a coupling that breaks them is
        refused with :class:`~motorbase.errors.InfeasibleMovementError`.
    """

    time_invariant = False

    def __init__(self, primitive: Any, source: Any, tau: float | None = None,
                 dt: float | None = None, nominal_tau: float | None = None,
                 mode: str = "velocity", kappa: float | None = None,
                 rollout_kwargs: dict | None = None, sensor: Sensor | None = None,
                 limits: Limits | None = None, policy: str = "scale") -> None:
        self.primitive, self.source = primitive, source
        self.tau = float(primitive.tau_ if tau is None else tau)
        self.dt = float(primitive.dt_ if dt is None else dt)
        self.limits = check_limits_argument(limits)
        if self.limits is not None:
            plan = primitive.rollout(tau=self.tau, dt=self.dt, limits=self.limits, policy=policy,
                                     **dict(rollout_kwargs or {}))
            self.tau *= float(plan.meta.get("time_scale", 1.0))
        self.nominal_tau = float(self.tau if nominal_tau is None else nominal_tau)
        self.mode, self.kappa, self.sensor = mode, kappa, sensor
        self.rollout_kwargs = dict(rollout_kwargs or {})
        self.n_channels = int(source.n_channels)
        self.sample_time = self.dt
        phase_system = primitive.phase_system
        n_nominal = int(np.floor(self.nominal_tau / self.dt + 1e-9)) + 1
        self.phase_grid = phase_system.value(self.dt * np.arange(n_nominal), self.nominal_tau)
        n_exec = int(np.floor(self.tau / self.dt + 1e-9)) + 1
        self.phase = phase_system.value(self.dt * np.arange(n_exec), self.tau)
        self.alpha_z = float(primitive.alpha_z)
        beta = getattr(primitive, "beta", None)
        if beta is None:
            beta = getattr(primitive, "beta_z", None)
        self.beta = float(self.alpha_z / 4.0 if beta is None else beta)

    def table(self, coupling: np.ndarray) -> PhaseCoupling:
        """The primitive's :class:`PhaseCoupling` for a channel coupling (M, m)."""
        values = self.source.distribute(np.asarray(coupling, dtype=float))[:, 0]
        return PhaseCoupling(self.phase_grid, values, self.mode, self.alpha_z, self.beta,
                             self.kappa, self.primitive.phase_system)

    def run(self, coupling: ArrayLike) -> Repetition:
        """One rollout with the coupling; errors on the nominal phase grid."""
        coupling = np.asarray(coupling, dtype=float)
        extra = {} if self.limits is None else {"limits": self.limits, "policy": "raise"}
        traj = self.primitive.rollout(tau=self.tau, dt=self.dt, coupling=self.table(coupling),
                                      **self.rollout_kwargs, **extra)
        n = min(traj.n_steps, self.phase.size)
        errors = self.source.error(self.phase[:n], _TrajectoryRecord(traj.y[:n]))
        stop = None
        if self.sensor is not None:
            for k in range(n):
                errors[:, k] = self.sensor(k, errors[:, k])
                if not np.all(np.isfinite(errors[:, k])):
                    stop = k
                    errors[:, k:] = np.nan
                    break
        grid_error = _phase_interp(self.phase_grid, self.phase[:n], errors)[0]
        data = {"trajectory": traj}
        if stop is not None:
            return Repetition(grid_error, False, stop, f"sensor returned NaN at sample {stop}", data)
        return Repetition(grid_error, True, None, "", data)
