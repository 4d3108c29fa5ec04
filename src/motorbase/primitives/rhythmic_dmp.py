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

:class:`_PeriodicPrimitive` holds what the rhythmic and the transient-rhythmic DMP share:
fitting through the linear-in-weights rollout, rollout, superposition batches, the runner
and files; a subclass supplies the canonical state and the forcing features.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.lti import HOLDS
from ..core.serialization import array_from_json
from ..core.trajectory import Trajectory
from ..core.vonmises import DEFAULT_WIDTH_FACTOR, VonMisesBasis
from ..errors import ParameterError, TrajectoryError
from ._base import SpringDamperPrimitive, as_positive, as_vector
from ._fitting import ridge_factor, solve_factored
from ._runner import Runner
from .frequency import estimate_period

__all__ = ["RhythmicDMP", "PeriodicRunner", "RHYTHMIC_FIT_METHODS", "orbital_distance"]

RHYTHMIC_FIT_METHODS = ("positions", "forcing-ls", "forcing-lwr")
Start = tuple[float, float]          # canonical start (rho0, phi0); the rhythmic DMP has rho = 1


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
    p = np.atleast_2d(np.asarray(points, dtype=float))
    a = np.asarray(cycle, dtype=float)
    seg = np.roll(a, -1, axis=0) - a
    seg2 = np.maximum(np.sum(seg * seg, axis=1), 1e-300)
    out = np.empty(p.shape[0])
    for i in range(0, p.shape[0], 256):
        d = p[i:i + 256, None, :] - a[None]
        s = np.clip(np.sum(d * seg, axis=2) / seg2, 0.0, 1.0)
        out[i:i + 256] = np.sqrt(np.min(np.sum((d - s[..., None] * seg) ** 2, axis=2), axis=1))
    return out


class _PeriodicSource:
    """Input schedule from a canonical start, with closed-form goal / amplitude filters."""

    def __init__(self, prim: "_PeriodicPrimitive", start: Start, tau: float,
                 goal: tuple[np.ndarray, np.ndarray], amp: tuple[np.ndarray, np.ndarray]) -> None:
        self.prim, self.start, self.tau = prim, start, tau
        (self.g_from, self.g_to), (self.r_from, self.r_to) = goal, amp
        self.rate = 0.0 if prim.alpha_g is None else prim.alpha_g / tau
        if prim.alpha_g is None:          # no filter: a change acts at once
            self.g_from, self.r_from = self.g_to, self.r_to
        self.settled = bool(np.array_equal(self.g_from, self.g_to)
                            and np.array_equal(self.r_from, self.r_to))

    def filtered(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """``g, dg/dt, r, dr/dt`` at local times ``t`` (T,), each shape (T, D)."""
        if self.settled:
            zero = np.zeros((np.size(t), self.g_to.size))
            return self.g_to[None], zero, self.r_to[None], zero
        decay = np.exp(-self.rate * np.asarray(t, dtype=float))[:, None]
        g = self.g_to + (self.g_from - self.g_to) * decay
        r = self.r_to + (self.r_from - self.r_to) * decay
        return g, -self.rate * (g - self.g_to), r, -self.rate * (r - self.r_to)

    def inputs(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        forcing, forcing_dt = self.prim._forcing(t, self.start, self.tau)
        g, gd, r, rd = self.filtered(t)
        k = self.prim.alpha_z * self.prim.beta
        return k * g + r * forcing, k * gd + rd * forcing + r * forcing_dt

    def phase(self, t: float) -> float:
        return float(self.prim._advance(self.start, t, self.tau)[1] % (2.0 * math.pi))


class PeriodicRunner(Runner):
    """Step-by-step execution of a periodic primitive; ``goal``, ``tau``, ``amplitude`` settable.

    A new ``goal`` or ``amplitude`` is approached by the closed-form filter
    ``tau dg/dt = alpha_g (g_new - g)`` (instantly when ``alpha_g`` is None); a new ``tau``
    keeps the canonical state and the physical velocity continuous. :meth:`step_at` steps at an
    externally given phase and ``tau`` (e.g. from an adaptive oscillator).
    """

    def __init__(self, prim: "_PeriodicPrimitive", y0: np.ndarray, yd0: np.ndarray,
                 goal: np.ndarray, amplitude: np.ndarray, tau: float, dt: float,
                 start: Start) -> None:
        self._prim = prim
        source = _PeriodicSource(prim, start, tau, (goal, goal), (amplitude, amplitude))
        super().__init__(prim.discretization(tau, dt), source, y0, tau * yd0)

    def _local_t(self) -> float:
        return (self._k - self._source_k0) * self._dt

    @property
    def canonical_state(self) -> Start:
        """Current canonical state ``(rho, phi)`` (phi unwrapped, rad)."""
        src = self._source
        return self._prim._advance(src.start, self._local_t(), src.tau)

    def _restart(self, tau: float, goal: np.ndarray, amp: np.ndarray,
                 start: Start | None = None) -> None:
        src, t = self._source, self._local_t()
        g, _, r, _ = src.filtered(np.array([t]))
        start = self.canonical_state if start is None else start
        new = _PeriodicSource(self._prim, start, tau, (g[0], goal), (r[0], amp))
        self._rebase(self._prim.discretization(tau, self._dt), new, tau / src.tau)

    @property
    def goal(self) -> np.ndarray:
        """Target centre of the oscillation, shape (D,)."""
        return self._source.g_to.copy()

    @goal.setter
    def goal(self, value: ArrayLike) -> None:
        self._restart(self.tau, as_vector(value, self._x.shape[1], "goal"), self._source.r_to)

    @property
    def amplitude(self) -> np.ndarray:
        """Target amplitude factor r, shape (D,)."""
        return self._source.r_to.copy()

    @amplitude.setter
    def amplitude(self, value: ArrayLike) -> None:
        self._restart(self.tau, self._source.g_to, as_vector(value, self._x.shape[1], "amplitude"))

    @property
    def tau(self) -> float:
        """Current temporal scaling (s); period = 2 pi tau."""
        return self._source.tau

    @tau.setter
    def tau(self, value: float) -> None:
        self._restart(as_positive(value, "tau"), self._source.g_to, self._source.r_to)

    def step_at(self, phase: float, tau: float, coupling: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """One step starting from canonical angle ``phase`` (rad) with temporal scaling ``tau`` (s).

        ``tau`` is rounded to a relative grid of 2e-3 so that discretisations are reused
        (the canonical angle is the given one; only the spring-damper sees the rounding).
        """
        tau = math.exp(round(math.log(as_positive(tau, "tau")) * 500.0) / 500.0)
        rho = self.canonical_state[0]
        self._restart(tau, self._source.g_to, self._source.r_to, start=(rho, float(phase)))
        self._V = self._disc.input_terms(*self._source.inputs(np.array([0.0, self._dt])))
        self._j, self._chunk_start = 0, 0
        return self.step(coupling)


class _PeriodicPrimitive(SpringDamperPrimitive):
    """Shared machinery of :class:`RhythmicDMP` and ``TransientRhythmicDMP`` (module docstring)."""

    def _init_dynamics(self, alpha_z, beta_z, alpha_g, ridge, hold) -> None:
        self.alpha_z = as_positive(alpha_z, "alpha_z")
        self.beta_z = None if beta_z is None else as_positive(beta_z, "beta_z")
        self.alpha_g = None if alpha_g is None else as_positive(alpha_g, "alpha_g")
        self.ridge = float(ridge)
        if not np.isfinite(self.ridge) or self.ridge < 0:
            raise ParameterError(f"ridge must be >= 0, got {ridge!r}")
        if hold not in HOLDS:
            raise ParameterError(f"hold must be one of {HOLDS}, got {hold!r}")
        self.hold = hold

    # ------------------------------------------------------------- subclass hooks
    def _features(self, t: np.ndarray, start: Start, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Normalised basis values (T, M) and their time derivatives (T, M)."""
        raise NotImplementedError  # pragma: no cover

    def _advance(self, start: Start, t: float, tau: float) -> Start:
        """Canonical state after ``t`` s from ``start``."""
        raise NotImplementedError  # pragma: no cover

    def _choose_starts(self, y0s: np.ndarray, yd0s: np.ndarray) -> np.ndarray:
        """Default canonical starts (B, 2) for member start states (B, D)."""
        return np.tile([1.0, 0.0], (y0s.shape[0], 1))

    # ------------------------------------------------------------------- parts

    @property
    def period_(self) -> float:
        """Learned period ``2 pi tau_`` (s)."""
        self._check_fitted()
        return 2.0 * math.pi * self.tau_



    def _forcing(self, t: np.ndarray, start: Start, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """``f`` (T, D) and ``df/dt`` (T, D) at local times ``t``; the last grid is memoised."""
        key = (t.shape[0], float(t[0]), float(t[-1]), tuple(map(float, start)), float(tau))
        hit = self.__dict__.get("_forcing_cache")
        if hit is not None and hit[0] == key and hit[1] is self.weights_:
            return hit[2]
        phi, phi_dt = self._features(t, start, tau)
        value = (phi @ self.weights_, phi_dt @ self.weights_)
        self.__dict__["_forcing_cache"] = (key, self.weights_, value)
        return value

    # --------------------------------------------------------------------- fit
    @staticmethod
    def _uniform(traj: Trajectory) -> Trajectory:
        if not isinstance(traj, Trajectory):
            raise TrajectoryError(f"fit expects a Trajectory, got {type(traj).__name__}")
        return traj if traj.dt is not None else traj.resample(float(np.median(np.diff(traj.t))))

    @staticmethod
    def _period(traj: Trajectory, period: float | None) -> float:
        if period is None:
            return estimate_period(traj).period
        try:
            period = float(period)
        except (TypeError, ValueError):
            raise ParameterError(f"period must be a number of seconds, got {period!r}") from None
        if not np.isfinite(period) or period <= 0:
            raise ParameterError(f"period must be positive and finite (s), got {period!r}")
        if traj.duration < period * (1 - 1e-9):
            raise TrajectoryError(
                f"the demonstration lasts {traj.duration:.4g} s, shorter than one period "
                f"({period:.4g} s); a rhythmic fit needs at least one whole period")
        return period

    @staticmethod
    def _whole_periods(traj: Trajectory, period: float, from_end: bool = False) -> Trajectory:
        """The longest part of ``traj`` spanning a whole number of periods (from its start or end)."""
        n = max(1, int(np.floor(traj.duration / period + 1e-6)))
        t0 = traj.t[-1] - n * period if from_end else traj.t[0]
        lo, hi = (t0 - 1e-9 * period, traj.t[-1]) if from_end else (t0, t0 + n * period * (1 + 1e-9))
        return traj.slice(lo, hi)

    @staticmethod
    def _centre(part: Trajectory, period: float) -> np.ndarray:
        """Mean over exactly the samples of whole periods (last sample of a closed cycle dropped)."""
        y = part.y
        if abs(part.duration / period - round(part.duration / period)) < 1e-6 and y.shape[0] > 2:
            y = y[:-1]
        return y.mean(axis=0)

    def _solve(self, design: np.ndarray, target: np.ndarray) -> np.ndarray:
        return solve_factored(design, ridge_factor(design, self.ridge), target)

    def _fit_rows(self, rows: list[dict[str, Any]], tau: float, goal: np.ndarray,
                  method: str) -> np.ndarray:
        """Weights (M, D) from demonstration rows {t, dt, traj, start} (local t from 0)."""
        k = self.alpha_z * self.beta
        designs, targets = [], []
        for row in rows:
            t, traj, start = row["t"], row["traj"], row["start"]
            phi, phi_dt = self._features(t, start, tau)
            if method == "positions":
                disc = self.discretization(tau, row["dt"])
                u0 = np.broadcast_to(k * goal, traj.y.shape)
                x0 = np.stack([traj.y[0], tau * traj.yd[0]])
                free = disc.positions(x0, u0, np.zeros_like(u0))
                designs.append(disc.positions(np.zeros((2, phi.shape[1])), phi, phi_dt))
                targets.append(traj.y - free)
            else:
                designs.append(phi)
                targets.append(tau**2 * traj.ydd + self.alpha_z * tau * traj.yd
                               - k * (goal - traj.y))
        design, target = np.vstack(designs), np.vstack(targets)
        if method == "forcing-lwr":
            psi = np.vstack([self.basis.activations(self._advance(r["start"], r["t"], tau)[1])
                             for r in rows])
            return (psi.T @ target) / (psi.sum(axis=0)[:, None] + 1e-12)
        return np.ascontiguousarray(self._solve(design, target))

    # --------------------------------------------------------------- execution
    def _defaults(self, y0, yd0, goal, tau, amplitude, dt):
        self._check_fitted()
        n = self.n_dims_
        y0 = self.y0_ if y0 is None else as_vector(y0, n, "y0")
        goal = self.goal_ if goal is None else as_vector(goal, n, "goal")
        tau = self.tau_ if tau is None else as_positive(tau, "tau")
        yd0 = self.yd0_ * (self.tau_ / tau) if yd0 is None else as_vector(yd0, n, "yd0")
        amp = np.ones(n) if amplitude is None else as_vector(amplitude, n, "amplitude")
        dt = self.dt_ if dt is None else as_positive(dt, "dt")
        return y0, yd0, goal, tau, amp, dt

    def _n_steps(self, tau: float, dt: float, duration: float | None) -> int:
        duration = self.duration_ * tau / self.tau_ if duration is None else \
            as_positive(duration, "duration")
        return int(np.floor(duration / dt + 1e-9)) + 1

    def _execute(self, y0, yd0, goal, tau, amplitude, dt, duration, coupling,
                 start: Start | None) -> Trajectory:
        y0, yd0, goal, tau, amp, dt = self._defaults(y0, yd0, goal, tau, amplitude, dt)
        if start is None:
            start = tuple(self._choose_starts(y0[None], yd0[None])[0])
        n = self._n_steps(tau, dt, duration)
        meta = {"primitive": type(self).__name__}
        if coupling is not None:
            runner = PeriodicRunner(self, y0, yd0, goal, amp, tau, dt, start)
            ys, yds = np.empty((n, y0.size)), np.empty((n, y0.size))
            ys[0], yds[0] = y0, yd0
            for j in range(1, n):
                ys[j], yds[j] = runner.step(coupling)
            return Trajectory(dt * np.arange(n), ys, yds, meta={**meta, "coupled": True})
        t = dt * np.arange(n)
        u, du = _PeriodicSource(self, start, tau, (goal, goal), (amp, amp)).inputs(t)
        disc = self.discretization(tau, dt)
        x = disc.simulate(np.stack([y0, tau * yd0]), disc.input_terms(u, du))
        y, z = x[:, 0], x[:, 1]
        ydd = (self.alpha_z * (-self.beta * y - z) + u) / tau**2
        return Trajectory(t, y, z / tau, ydd, meta)

    def runner(self, y0: ArrayLike | None = None, goal: ArrayLike | None = None,
               dt: float | None = None, yd0: ArrayLike | None = None, tau: float | None = None,
               amplitude: ArrayLike | None = None, start: Start | None = None) -> PeriodicRunner:
        """A :class:`PeriodicRunner` (defaults: the demonstration's start, centre, tau, r = 1)."""
        y0, yd0, goal, tau, amp, dt = self._defaults(y0, yd0, goal, tau, amplitude, dt)
        if start is None:
            start = tuple(self._choose_starts(y0[None], yd0[None])[0])
        return PeriodicRunner(self, y0, yd0, goal, amp, tau, dt, start)

    def rollout_batch(self, goals: ArrayLike | None = None, y0s: ArrayLike | None = None,
                      yd0s: ArrayLike | None = None, amplitudes: ArrayLike | None = None,
                      taus: ArrayLike | None = None, dt: float | None = None,
                      duration: float | None = None, starts: ArrayLike | None = None) -> np.ndarray:
        """Roll out B members at once by superposition (no Python loop over the batch).

        ``goals``, ``y0s``, ``yd0s`` (units/s), ``amplitudes``: shape (B, D); ``taus`` (B,) s;
        ``starts`` (B, 2) canonical starts. Member b is sampled at ``t = k dt tau_b / tau_``
        (as :meth:`motorbase.DMP.rollout_batch`). Returns positions, shape (B, T, D).
        The rollout is affine in ``(y0, z0, g)`` and linear in ``r``, so every member is a
        combination of the free responses and one forcing response per distinct start.
        """
        self._check_fitted()
        d = self.n_dims_
        arrays = [np.asarray(a, dtype=float) for a in (goals, y0s, yd0s, amplitudes, starts)
                  if a is not None]
        batch = (np.asarray(taus).size if taus is not None else
                 arrays[0].shape[0] if arrays and arrays[0].ndim == 2 else None)
        if batch is None:
            raise ParameterError("rollout_batch needs one of goals, y0s, yd0s, amplitudes, "
                                 "starts (B, ...) or taus (B,)")

        def member(a, default, name, width=d):
            if a is None:
                return np.broadcast_to(default, (batch, width)).astype(float)
            a = np.asarray(a, dtype=float)
            if a.shape != (batch, width) or not np.all(np.isfinite(a)):
                raise ParameterError(f"{name} must be finite with shape ({batch}, {width}), got {a.shape}")
            return a

        taus = np.full(batch, self.tau_) if taus is None else np.asarray(taus, float).ravel()
        if taus.shape != (batch,) or not np.all(np.isfinite(taus)) or np.any(taus <= 0):
            raise ParameterError(f"taus must be {batch} positive finite values")
        g, y0 = member(goals, self.goal_, "goals"), member(y0s, self.y0_, "y0s")
        yd0 = member(yd0s, self.yd0_[None] * (self.tau_ / taus)[:, None], "yd0s")
        amp = member(amplitudes, 1.0, "amplitudes")
        st = member(starts, self._choose_starts(y0, yd0) if starts is None else 0.0, "starts", 2)
        dt = self.dt_ if dt is None else as_positive(dt, "dt")
        n = self._n_steps(self.tau_, dt, duration)
        t = dt * np.arange(n)
        disc = self.discretization(self.tau_, dt)
        powers = disc.state_transition_powers(n)[:, 0]                    # (T, 2)
        unit = disc.positions(np.zeros(2), np.ones(n), np.zeros(n))
        uniq, which = np.unique(st, axis=0, return_inverse=True)
        resp = np.empty((uniq.shape[0], n, d))
        for i, s in enumerate(uniq):                                      # distinct starts only
            f, fd = self._forcing(t, (float(s[0]), float(s[1])), self.tau_)
            resp[i] = disc.positions(np.zeros((2, d)), f, fd)
        k = self.alpha_z * self.beta
        out = (powers[None, :, 0, None] * y0[:, None] + powers[None, :, 1, None]
               * (taus[:, None] * yd0)[:, None] + unit[None, :, None] * (k * g)[:, None])
        return out + amp[:, None, :] * resp[np.ravel(which)]

    def cycle(self, n_samples: int | None = None, goal: ArrayLike | None = None,
              amplitude: ArrayLike | None = None, tau: float | None = None) -> Trajectory:
        """The exact periodic steady state (limit cycle) of the discrete system over one period.

        Sampled at ``n_samples + 1`` points ``t = j P / n_samples`` from canonical angle 0 on the
        unit circle (the first and last sample coincide). The periodic initial state solves
        ``(I - Ad^n) x_0 = x_n(from rest)``, so the orbit closes to rounding.
        """
        _, _, goal, tau, amp, _ = self._defaults(None, None, goal, tau, amplitude, None)
        n = int(round(2 * math.pi * tau / self.dt_)) if n_samples is None else int(n_samples)
        if n < 8:
            raise ParameterError(f"n_samples must be >= 8, got {n}")
        dt = 2 * math.pi * tau / n
        t = dt * np.arange(n + 1)
        disc = self.discretization(tau, dt)
        u, du = _PeriodicSource(self, (1.0, 0.0), tau, (goal, goal), (amp, amp)).inputs(t)
        v = disc.input_terms(u, du)
        x_n = disc.simulate(np.zeros((2, goal.size)), v)[-1]
        x0 = np.linalg.solve(np.eye(2) - np.linalg.matrix_power(disc.Ad, n), x_n)
        x = disc.simulate(x0, v)
        ydd = (self.alpha_z * (-self.beta * x[:, 0] - x[:, 1]) + u) / tau**2
        return Trajectory(t, x[:, 0], x[:, 1] / tau, ydd, {"primitive": type(self).__name__,
                                                           "kind": "limit cycle"})

    # ----------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:
        return {"weights": self.weights_.tolist(), "goal": self.goal_.tolist(),
                "y0": self.y0_.tolist(), "yd0": self.yd0_.tolist(), "tau": self.tau_,
                "dt": self.dt_, "duration": self.duration_, "amplitude": self.amplitude_.tolist()}

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:
        w = array_from_json(learned["weights"], "weights", (self._n_features(), None))
        d = w.shape[1]
        for name in ("goal", "y0", "yd0", "amplitude"):
            setattr(self, name + "_", array_from_json(learned[name], name, (d,)))
        self.tau_ = as_positive(learned["tau"], "tau")
        self.dt_ = as_positive(learned["dt"], "dt")
        self.duration_ = as_positive(learned["duration"], "duration")
        self.weights_ = w


class RhythmicDMP(_PeriodicPrimitive):
    """Rhythmic DMP with von Mises bases and exact integration (module docstring).

    Parameters
    ----------
    n_basis : int, default 25
        Number of von Mises kernels N, ``c_i = 2 pi (i-1)/N``.
    alpha_z : float, default 25
    beta_z : float, optional
        Defaults to ``alpha_z / 4`` (critical damping).
    width_factor : float, default 2.5
        ``h_i = width_factor * N`` ([MEM -- verify], spec section 1.2).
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
        if fit_method not in RHYTHMIC_FIT_METHODS:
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
                duration: float | None = None, coupling: Any = None) -> Trajectory:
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

        Returns
        -------
        Trajectory
        """
        return self._execute(y0, yd0, goal, tau, amplitude, dt, duration, coupling,
                             (1.0, float(phase0)))
