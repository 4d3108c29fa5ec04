"""Policy improvement of a primitive from a cost: :func:`improve` and its :class:`History`.

Each update draws K parameter vectors from the search distribution of an updater
(:mod:`motorbase.learning.updaters`), rolls the primitive out with each of them (and with
the current mean, for the learning curve), evaluates the cost of every rollout and moves
the distribution. For a DMP whose vector holds only weights (and goal), the K + 1 rollouts
are one :meth:`motorbase.DMP.rollout_batch` call with ``weights=(K+1, D, N)``: the
discrete rollout is linear in the weights, so this is one matrix product per dimension.

A cost is any callable ``cost(t, y) -> float`` on one rollout (``t`` (T,) s, ``y`` (T, D)).
It may also have a vectorised ``cost.batch(t, ys) -> (K,)`` for ``ys`` (K, T, D), which is
used when present; it must give, row by row, exactly what the single call gives (the
tasks in :mod:`motorbase.learning.tasks` do). A cost that raises or returns NaN / inf for
a sample is recorded (``History.failures``, the sample's cost ``None``), the sample counts
as the worst of its batch (the largest finite cost), and a :class:`CostFailureWarning` is
issued; if every sample of an update fails, the distribution is left as it was. The
parameters never become NaN.

With ``limits=`` (:class:`motorbase.Limits`) every sampled rollout is checked
(:meth:`~motorbase.Limits.check_batch`: the time stretch ``k >= 1`` its derivatives need and
its distance outside the workspace box). Infeasible samples are ranked behind every feasible
one and among themselves by their violation (the feasibility rules of Deb 2000, "An efficient
constraint handling method for genetic algorithms", CMAME 186): for the update their cost is
``max J_feasible + (max J - min J + 1) (1 + v)``, ``v = (k - 1) + excess / extent`` (extent:
the largest range of the batch's positions). The recorded costs stay the task's.
"""

from __future__ import annotations

import copy
import functools
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import CHECK_RTOL, check_limits_argument
from ..core.serialization import read_json, write_json_atomic
from ..errors import ParameterError, SerializationError
from ..primitives import DMP
from .executors import executor_name, map_ordered
from .params import PolicyParameters
from .updaters import Updater, make_updater

__all__ = [
    "HISTORY_FORMAT",
    "CostFailureWarning",
    "InfeasibleMeanWarning",
    "limit_violations",
    "History",
    "evaluate_costs",
    "improve",
    "rollout_samples",
]

HISTORY_FORMAT = "motorbase.learning.history"
_N_CHUNKS = 8


class CostFailureWarning(UserWarning):
    """A cost raised or returned NaN / inf for some samples (treated as the worst of the batch)."""


class InfeasibleMeanWarning(UserWarning):
    """The improved primitive's rollout breaks the ``limits`` given to :func:`improve`."""


@dataclass
class History:
    """What :func:`improve` did, update by update (JSON: :meth:`to_dict`, :meth:`save`).

    Attributes
    ----------
    method : str
        Updater name ("pibb", "cem", "cmaes").
    layout : list of dict
        The parameter vector's blocks (name, start, stop, shape).
    costs : ndarray, shape (U, K)
        Cost of every sample of every update (NaN where the cost failed).
    mean_costs : ndarray, shape (U + 1,)
        Cost of the distribution mean before each update and after the last one.
    means : ndarray, shape (U + 1, P)
        Distribution mean before each update and after the last one.
    covariances : ndarray, shape (U + 1, P, P)
        Distribution covariance, likewise.
    weights : ndarray, shape (U, K)
        The updater's sample weights.
    failures : list of dict
        ``{"update", "sample", "error"}`` per failed evaluation (``sample = -1``: the mean).
    settings : dict
        Arguments of the run (n_updates, n_samples, sigma, seed, updater settings).
    violations, mean_violations : ndarray, shape (U, K) and (U + 1,), optional
        With ``limits``: the violation ``v`` of every sample and of the mean (0 = within
        the limits); ``None`` without limits.
    """

    method: str
    layout: list[dict[str, Any]]
    costs: np.ndarray
    mean_costs: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    weights: np.ndarray
    failures: list[dict[str, Any]] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)
    violations: np.ndarray | None = None
    mean_violations: np.ndarray | None = None

    _ARRAYS = ("costs", "mean_costs", "means", "covariances", "weights")
    _OPTIONAL = ("violations", "mean_violations")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types; NaN costs become ``None``."""
        out: dict[str, Any] = {"format": HISTORY_FORMAT, "version": 1, "method": self.method,
                               "layout": self.layout, "failures": self.failures,
                               "settings": self.settings}
        for name in self._ARRAYS + self._OPTIONAL:
            if getattr(self, name) is None:
                out[name] = None
                continue
            arr = np.asarray(getattr(self, name), dtype=float)
            out[name] = np.where(np.isfinite(arr), arr, np.nan).astype(object)
            out[name][~np.isfinite(arr)] = None
            out[name] = out[name].tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> History:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict) or data.get("format") != HISTORY_FORMAT:
            raise SerializationError(f"not a {HISTORY_FORMAT} document")
        arrays = {name: np.array(data[name], dtype=float) for name in cls._ARRAYS}
        arrays.update({name: None if data.get(name) is None else np.array(data[name], dtype=float)
                       for name in cls._OPTIONAL})
        return cls(method=data["method"], layout=data["layout"], failures=data["failures"],
                   settings=data["settings"], **arrays)

    def save(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON (atomic)."""
        return write_json_atomic(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> History:
        """Read a file written by :meth:`save`."""
        return cls.from_dict(read_json(path))


# --------------------------------------------------------------------------- rollouts
def rollout_samples(view: PolicyParameters, thetas: np.ndarray, dt: float | None = None,
                    duration: float | None = None) -> tuple[np.ndarray, Any]:
    """Roll the viewed primitive out with each parameter vector of ``thetas`` (M, P).

    Returns ``(t, ys)``: ``t`` (T,) s and ``ys`` (M, T, D) -- one batched rollout for a
    DMP whose vector holds weights (and goal); otherwise one rollout per vector, and when
    ``tau`` is learned (rollouts of different length) ``t`` is ``None`` and ``ys`` a list
    of ``(t_m, y_m)`` pairs.
    """
    prim = view.primitive
    names = [b.name for b in view.layout]
    if isinstance(prim, DMP) and names[0] == "weights" and "tau" not in names:
        goals = None
        if view.goal:
            g = view.layout[names.index("goal")]
            goals = thetas[:, g.start:g.stop]
        ys = prim.rollout_batch(goals=goals, weights=view.weight_batch(thetas), dt=dt,
                                duration=duration)
        step = prim.dt_ if dt is None else float(dt)
        return step * np.arange(ys.shape[1]), ys
    kwargs = {k: v for k, v in (("dt", dt), ("duration", duration)) if v is not None}
    runs = [view.with_params(theta).rollout(**kwargs) for theta in thetas]
    if view.tau:
        return None, [(r.t, r.y) for r in runs]
    return runs[0].t, np.stack([r.y for r in runs])


# ------------------------------------------------------------------------ cost calls
def _call_one(cost: Callable, item: tuple[np.ndarray, np.ndarray]) -> tuple[float, str | None]:
    """``(cost(t, y), None)`` or ``(nan, error text)``; never raises."""
    try:
        value = float(cost(*item))
    except Exception as exc:          # noqa: BLE001 - a user cost may raise anything
        return float("nan"), f"{type(exc).__name__}: {exc}"
    if not np.isfinite(value):
        return float("nan"), f"the cost returned {value}"
    return value, None


def _call_batch(cost: Any, item: tuple[np.ndarray, np.ndarray]) -> list[tuple[float, str | None]]:
    """``cost.batch(t, ys)`` row by row; per-sample calls when the batch call raises."""
    t, ys = item
    try:
        values = np.asarray(cost.batch(t, ys), dtype=float)
        if values.shape != (ys.shape[0],):
            raise ParameterError(f"cost.batch returned shape {values.shape}, "
                                 f"expected ({ys.shape[0]},)")
    except Exception:                 # noqa: BLE001 - locate the failing sample
        return [_call_one(cost, (t, y)) for y in ys]
    return [(float(v), None) if np.isfinite(v) else (float("nan"), f"the cost returned {v}")
            for v in values]


def evaluate_costs(cost: Callable, t: np.ndarray | None, ys: Any, executor: Any = None
                   ) -> tuple[np.ndarray, list[str | None]]:
    """Costs (M,) of rollouts ``ys`` (from :func:`rollout_samples`) and an error per sample.

    Serially a cost with ``batch`` is called once on all rollouts; on an executor, on
    ``min(M, 8)`` chunks of rows (``cost`` must then be picklable for a process pool).
    Without ``batch``, one call per rollout. Results do not depend on the executor.
    """
    if t is None:
        results = map_ordered(executor, functools.partial(_call_one, cost), ys)
    elif callable(getattr(cost, "batch", None)):
        if executor is None:
            results = _call_batch(cost, (t, ys))
        else:
            chunks = np.array_split(np.arange(len(ys)), min(len(ys), _N_CHUNKS))
            parts = map_ordered(executor, functools.partial(_call_batch, cost),
                                [(t, ys[c]) for c in chunks])
            results = [r for part in parts for r in part]
    else:
        results = map_ordered(executor, functools.partial(_call_one, cost), [(t, y) for y in ys])
    values = np.array([r[0] for r in results], dtype=float)
    return values, [r[1] for r in results]


# ---------------------------------------------------------------------------- limits
def limit_violations(limits: Any, t: np.ndarray | None, ys: Any) -> np.ndarray:
    """Violation ``v = (k - 1) + excess / extent`` of each rollout (module docstring), (M,).

    ``k`` is the time stretch and ``excess`` the distance outside the box from
    :meth:`motorbase.Limits.check_batch`; ``extent`` the largest range of the positions.
    0 means within the limits (stretches below ``1 + CHECK_RTOL`` count as 1).
    """
    if t is None:                      # learned tau: rollouts of different lengths
        parts = [limit_violations(limits, tm, ym[None]) for tm, ym in ys]
        return np.concatenate(parts)
    steps = np.full(len(ys), float(t[1] - t[0]))
    factors, excess = limits.check_batch(np.asarray(ys), steps)
    extent = max(float(np.ptp(ys, axis=1).max()), 1e-300)
    stretch = np.where(factors > 1.0 + CHECK_RTOL, factors - 1.0, 0.0)
    return stretch + np.asarray(excess, dtype=float) / extent


def _feasible_first(costs: np.ndarray, violation: np.ndarray) -> np.ndarray:
    """Costs for the update: infeasible samples behind all feasible ones, ranked by violation."""
    bad = violation > 0
    if not bad.any():
        return costs
    base = costs[~bad].max() if (~bad).any() else costs.min()
    span = float(costs.max() - costs.min()) + 1.0
    return np.where(bad, base + span * (1.0 + violation), costs)


# --------------------------------------------------------------------------- improve
def _check_int(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_sigma(sigma: ArrayLike, size: int) -> np.ndarray:
    arr = np.asarray(sigma, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ParameterError(f"sigma must be a scalar or have shape ({size},) (one standard "
                             f"deviation per parameter), got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ParameterError(f"sigma must be positive and finite (the initial exploration "
                             f"standard deviation), got {sigma!r}")
    return arr


def _worst_filled(values: np.ndarray) -> np.ndarray:
    finite = np.isfinite(values)
    return np.where(finite, values, values[finite].max()) if finite.any() else values


def improve(primitive: Any, cost: Callable, method: str | Updater = "pibb", n_updates: int = 40,
            n_samples: int = 10, sigma: ArrayLike = 1.0, seed: int | None = None,
            executor: Any = None, goal: bool = False, tau: bool = False,
            lower: ArrayLike | None = None, upper: ArrayLike | None = None,
            dt: float | None = None, duration: float | None = None,
            updater_options: dict[str, Any] | None = None,
            progress: Callable[[int, int, str], None] | None = None,
            limits: Any = None) -> tuple[Any, History]:
    """Improve a fitted primitive's parameters to lower ``cost``; return it and the history.

    Parameters
    ----------
    primitive : Primitive
        A fitted primitive (not modified; the result is a copy).
    cost : callable
        ``cost(t, y) -> float`` for one rollout, ``t`` (T,) s, ``y`` (T, D); optionally with
        ``cost.batch(t, ys (K, T, D)) -> (K,)`` (module docstring). Lower is better.
    method : {"pibb", "cem", "cmaes"} or Updater, default "pibb"
        PI-BB, cross-entropy method or CMA-ES (:mod:`motorbase.learning.updaters`).
    n_updates : int >= 0, default 40
        Number of distribution updates U.
    n_samples : int >= 2, default 10
        Samples K per update.
    sigma : float or array-like, shape (P,), default 1
        Initial exploration standard deviation, in the units of the parameters
        (:class:`PolicyParameters` layout).
    seed : int, optional
        Seed of the sampling; the same seed gives the same history.
    executor : None, concurrent.futures.Executor or dask Client, optional
        Where costs are evaluated (:func:`motorbase.learning.executors.map_ordered`); the
        result is the same as serially.
    goal, tau, lower, upper :
        Parameter vector contents and bounds (:class:`PolicyParameters`). Samples outside
        the bounds are evaluated, and averaged, at their clipped values (CMA-ES keeps its
        own unclipped samples for its update).
    dt, duration : float, optional
        Rollout step and length (s); default the primitive's.
    updater_options : dict, optional
        Keyword arguments of the updater (e.g. ``{"h": 10, "covariance": "decay"}``).
    progress : callable, optional
        ``progress(done, total, what)`` after each update.
    limits : Limits, optional
        Movement limits every sampled rollout should respect: infeasible samples rank
        behind the feasible ones (module docstring); ``History.violations`` records them,
        and an :class:`InfeasibleMeanWarning` says when the final mean still breaks them.

    Returns
    -------
    primitive : Primitive
        Copy of the input carrying the final distribution mean.
    history : History
    """
    if not callable(cost):
        raise ParameterError(f"cost must be callable as cost(t, y) -> float, got {type(cost).__name__}")
    n_updates = _check_int(n_updates, "n_updates", 0)
    n_samples = _check_int(n_samples, "n_samples", 2)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
        raise ParameterError(f"seed must be an integer or None, got {seed!r}")
    executor_name(executor)
    limits = check_limits_argument(limits)
    view = PolicyParameters(copy.deepcopy(primitive), goal=goal, tau=tau, lower=lower, upper=upper)
    std = _check_sigma(sigma, view.size)
    updater = copy.deepcopy(make_updater(method, **(updater_options or {})))
    updater.start(view.get_params(), std, seed)
    p = view.size
    costs = np.full((n_updates, n_samples), np.nan)
    weights = np.zeros((n_updates, n_samples))
    means, covs = np.empty((n_updates + 1, p)), np.empty((n_updates + 1, p, p))
    mean_costs = np.full(n_updates + 1, np.nan)
    failures: list[dict[str, Any]] = []
    violations = None if limits is None else np.zeros((n_updates, n_samples))
    mean_violations = None if limits is None else np.zeros(n_updates + 1)
    for u in range(n_updates + 1):
        means[u], covs[u] = updater.mean, updater.cov
        last = u == n_updates
        samples = None if last else view.clip(updater.ask(n_samples))
        thetas = view.clip(updater.mean[None]) if last else np.vstack([view.clip(updater.mean[None]), samples])
        t, ys = rollout_samples(view, thetas, dt, duration)
        values, errors = evaluate_costs(cost, t, ys, executor)
        mean_costs[u] = values[0]
        violation = None if limits is None else limit_violations(limits, t, ys)
        if violation is not None:
            mean_violations[u] = violation[0]
        failed = [(k - 1, e) for k, e in enumerate(errors) if e is not None]
        failures.extend({"update": u, "sample": k, "error": e} for k, e in failed)
        if failed:
            warnings.warn(f"update {u}: {len(failed)} of {len(errors)} cost evaluations failed "
                          f"(first: sample {failed[0][0]}, {failed[0][1]}); a failed sample "
                          "counts as the worst of its batch", CostFailureWarning, stacklevel=2)
        if last:
            break
        if u == 0 and all(e is not None for e in errors):
            raise ParameterError(f"the cost failed on every rollout of the first update "
                                 f"({errors[0]}); check that it accepts cost(t (T,), y (T, D))")
        costs[u] = values[1:]
        if np.isfinite(costs[u]).any():
            ranked = _worst_filled(costs[u])
            if violation is not None:
                violations[u] = violation[1:]
                ranked = _feasible_first(ranked, violation[1:])
            weights[u] = updater.tell(samples, ranked)
        if progress is not None:
            progress(u + 1, n_updates, f"update {u + 1}/{n_updates}")
    view.set_params(means[-1])
    if mean_violations is not None and mean_violations[-1] > 0:
        warnings.warn(f"the improved movement breaks the limits (violation {mean_violations[-1]:.3g}: "
                      "time stretch - 1 + workspace excess / extent); roll it out with "
                      "limits= to time-scale it, or run more updates", InfeasibleMeanWarning,
                      stacklevel=2)
    settings = {"n_updates": n_updates, "n_samples": n_samples, "sigma": std.tolist(),
                "seed": seed, "goal": goal, "tau": tau, "dt": dt, "duration": duration,
                "updater": updater.to_dict(),
                "limits": None if limits is None else limits.to_dict()}
    layout = [{"name": b.name, "start": b.start, "stop": b.stop, "shape": list(b.shape)}
              for b in view.layout]
    history = History(updater.name, layout, costs, mean_costs, means, covs, weights, failures,
                      settings, violations, mean_violations)
    return view.primitive, history
