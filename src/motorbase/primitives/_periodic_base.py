"""``_PeriodicPrimitive``: what the rhythmic and the transient-rhythmic DMP share.

Fitting through the linear-in-weights rollout, rollout, superposition batches, the runner
and files (equations in :mod:`.rhythmic_dmp`); a subclass supplies the canonical state
(``_advance``) and the forcing features (``_features``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits
from ..core.lti import HOLDS
from ..core.serialization import array_from_json
from ..core.trajectory import Trajectory
from ..errors import ParameterError, TrajectoryError
from ..core.validation import as_float, n_samples as grid_samples
from ._base import (SpringDamperPrimitive, as_positive, as_vector, batch_within_limits,
                    within_limits)
from ._fitting import ridge_factor, solve_factored
from ._periodic_runner import PeriodicRunner, Start, _PeriodicSource
from .frequency import estimate_period

__all__ = ["_PeriodicPrimitive"]


class _PeriodicPrimitive(SpringDamperPrimitive):
    """Shared machinery of :class:`RhythmicDMP` and ``TransientRhythmicDMP`` (module docstring)."""

    def _init_dynamics(self, alpha_z, beta_z, alpha_g, ridge, hold) -> None:
        self.alpha_z = as_positive(alpha_z, "alpha_z")
        self.beta_z = None if beta_z is None else as_positive(beta_z, "beta_z")
        self.alpha_g = None if alpha_g is None else as_positive(alpha_g, "alpha_g")
        self.ridge = as_float(ridge, "ridge")
        if not np.isfinite(self.ridge) or self.ridge < 0:
            raise ParameterError(f"ridge must be >= 0, got {ridge!r}")
        if not isinstance(hold, str) or hold not in HOLDS:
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
    def _periodic_defaults(self, y0, yd0, goal, tau, amplitude, dt):
        y0, yd0, goal, tau, dt = self._defaults(y0, yd0, goal, tau, dt)
        n = self.n_dims_
        amp = np.ones(n) if amplitude is None else as_vector(amplitude, n, "amplitude")
        return y0, yd0, goal, tau, amp, dt

    def _n_steps(self, tau: float, dt: float, duration: float | None) -> int:
        if duration is None:
            return grid_samples(self.duration_ * tau / self.tau_, dt, "the cycle duration at this tau")
        return grid_samples(as_positive(duration, "duration"), dt)

    def _execute(self, y0, yd0, goal, tau, amplitude, dt, duration, coupling,
                 start: Start | None, limits: Limits | None = None,
                 policy: str = "scale") -> Trajectory:
        """The rollout; with ``limits`` the period is stretched: ``tau' = k tau`` (the period
        is ``2 pi tau``), ``yd0 / k``, ``duration k`` -- see :func:`._base.within_limits`."""
        y0, yd0, goal, tau, amp, dt = self._periodic_defaults(y0, yd0, goal, tau, amplitude, dt)
        if start is None:
            start = tuple(self._choose_starts(y0[None], yd0[None])[0])
        traj = self._execute_plain(y0, yd0, goal, tau, amp, dt, duration, coupling, start)
        if limits is None:
            return traj
        return within_limits(self, traj, limits, policy, lambda k: self._execute_plain(
            y0, yd0 / k, goal, k * tau, amp, dt, None if duration is None else k * duration,
            coupling, start))

    def _execute_plain(self, y0, yd0, goal, tau, amp, dt, duration, coupling,
                       start: Start) -> Trajectory:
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
               amplitude: ArrayLike | None = None, start: Start | None = None,
               limits: Limits | None = None, policy: str = "scale") -> PeriodicRunner:
        """A :class:`PeriodicRunner` (defaults: the demonstration's start, centre, tau, r = 1).

        ``limits``: the planned rollout (the fitted duration, scaled with ``tau``) is
        checked at construction and the period stretched (or the runner refused), as for
        :meth:`motorbase.DMP.runner`.
        """
        y0, yd0, goal, tau, amp, dt = self._periodic_defaults(y0, yd0, goal, tau, amplitude, dt)
        if start is None:
            start = tuple(self._choose_starts(y0[None], yd0[None])[0])
        if limits is not None:
            plan = self._execute(y0, yd0, goal, tau, amp, dt, None, None, start, limits, policy)
            k = float(plan.meta.get("time_scale", 1.0))
            tau, yd0 = k * tau, yd0 / k
        return PeriodicRunner(self, y0, yd0, goal, amp, tau, dt, start)

    def rollout_batch(self, goals: ArrayLike | None = None, y0s: ArrayLike | None = None,
                      yd0s: ArrayLike | None = None, amplitudes: ArrayLike | None = None,
                      taus: ArrayLike | None = None, dt: float | None = None,
                      duration: float | None = None, starts: ArrayLike | None = None,
                      limits: Limits | None = None, policy: str = "scale",
                      return_taus: bool = False) -> np.ndarray:
        """Roll out B members at once by superposition (no Python loop over the batch).

        ``goals``, ``y0s``, ``yd0s`` (units/s), ``amplitudes``: shape (B, D); ``taus`` (B,) s;
        ``starts`` (B, 2) canonical starts. Member b is sampled at ``t = k dt tau_b / tau_``
        (as :meth:`motorbase.DMP.rollout_batch`). Returns positions, shape (B, T, D).
        ``limits`` / ``policy`` / ``return_taus`` as for :meth:`motorbase.DMP.rollout_batch`
        (each member's period stretched alone).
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
        out = out + amp[:, None, :] * resp[np.ravel(which)]
        if limits is None and not return_taus:
            return out
        return batch_within_limits(self, out, taus, dt, limits, policy, lambda tt, k: (
            self.rollout_batch(goals, y0s, yd0 / k[:, None], amplitudes, tt, dt, duration, st)),
            return_taus)

    def cycle(self, n_samples: int | None = None, goal: ArrayLike | None = None,
              amplitude: ArrayLike | None = None, tau: float | None = None) -> Trajectory:
        """The exact periodic steady state (limit cycle) of the discrete system over one period.

        Sampled at ``n_samples + 1`` points ``t = j P / n_samples`` from canonical angle 0 on the
        unit circle (the first and last sample coincide). The periodic initial state solves
        ``(I - Ad^n) x_0 = x_n(from rest)``, so the orbit closes to rounding.
        """
        _, _, goal, tau, amp, _ = self._periodic_defaults(None, None, goal, tau, amplitude, None)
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
