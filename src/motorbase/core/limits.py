"""Movement limits: velocity, speed, acceleration and jerk bounds and a workspace box.

What a generator emits, a robot executes: :class:`Limits` states what a robot can do, and
:meth:`Limits.check` measures how close a :class:`~motorbase.core.trajectory.Trajectory`
comes to it. A movement that is too fast is *time-scaled*, never clipped.

Uniform time scaling. Replaying a path ``y(t)`` on the stretched clock ``t' = k t`` (k >= 1)
gives ``y'(t') = y(t'/k)`` and, by the chain rule (e.g. Hollerbach 1984, IEEE J. Robot.
Autom. RA-1(2):60-65, eq. 4 for the velocity/acceleration case)::

    dy'/dt' = yd / k,     d2y'/dt'2 = ydd / k^2,     d3y'/dt'3 = jerk / k^3

so with the peak ratios ``r_v = max |yd| / v_max``, ``r_a = max |ydd| / a_max`` and
``r_j = max |jerk| / j_max`` (per dimension, the worst one counts) the smallest stretch
that brings every derivative within its bound is::

    k = max(1, r_v, sqrt(r_a), cbrt(r_j))

A workspace violation (a position outside ``[lower, upper]``) does not depend on time and
cannot be repaired by time scaling: it raises :class:`~motorbase.errors.InfeasibleMovementError`.

Derivatives used by the check: ``yd`` and ``ydd`` as the trajectory holds them (given by the
generator, or its documented finite differences), and the jerk as the finite-difference
derivative of ``ydd`` on the sample grid (``numpy.gradient``, second-order central
differences inside, first-order at the two ends). Under ``t -> k t`` this estimate scales by
exactly ``1/k^3``, as the continuous jerk does.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InfeasibleMovementError, ParameterError, SerializationError
from .trajectory import Trajectory

__all__ = [
    "DEFAULT_FACTOR",
    "batch_time_scaled",
    "DEFAULT_MARGIN",
    "DERIVATIVE_KINDS",
    "LimitCheck",
    "Limits",
    "check_limits_argument",
    "combine_statistics",
    "demonstration_statistics",
    "jerk_of",
    "pose_view",
    "refuse_outside",
    "time_scaled",
    "time_scaled_copy",
]

LIMITS_FORMAT_VERSION = 1
#: derivative bounds and the power of ``k`` by which time scaling divides each
DERIVATIVE_KINDS: dict[str, int] = {"velocity": 1, "speed": 1, "acceleration": 2, "jerk": 3}
#: default factor on the demonstrations' peak speed / acceleration / jerk
DEFAULT_FACTOR = 1.5
#: default margin of the workspace box, as a fraction of the demonstrations' box size
DEFAULT_MARGIN = 0.10
#: a dimension's derivative bound is floored at this fraction of the largest dimension's
FLOOR_FRACTION = 1e-3
#: relative tolerance of :meth:`Limits.check` (rounding of a scaled rollout)
CHECK_RTOL = 1e-6


def jerk_of(traj: Trajectory) -> np.ndarray:
    """Jerk estimate, shape (T, D), units of y per s^3.

    ``numpy.gradient(traj.ydd, traj.t, axis=0)``: second-order central differences of the
    accelerations on the sample grid (first order at the two end samples).
    """
    return np.gradient(traj.ydd, traj.t, axis=0)


def _bound(value: Any, name: str) -> float | tuple[float, ...] | None:
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"Limits: {name} must be None, a number or a (D,) array, got "
                             f"{value!r}") from None
    if arr.ndim > 1:
        raise ParameterError(f"Limits: {name} must be a scalar or shape (D,), got {arr.shape}")
    if np.isnan(arr).any():
        raise ParameterError(f"Limits: {name} contains NaN ({arr}); use None for no bound")
    return float(arr) if arr.ndim == 0 else tuple(float(v) for v in arr)


@dataclass(frozen=True)
class LimitCheck:
    """Result of :meth:`Limits.check`.

    Attributes
    ----------
    ratios : dict str -> float
        Peak / bound for each bounded derivative kind (``"velocity"``, ``"speed"``,
        ``"acceleration"``, ``"jerk"``); ``<= 1`` means within the bound.
    dims, times : dict str -> int / float
        Dimension (``-1`` for ``speed``, the Euclidean norm) and time (s) of each peak.
    workspace_excess : float
        Largest distance (units of y) of a sample outside the box ``[lower, upper]``; 0 inside.
    workspace_dim, workspace_time : int, float
        Where that happens (``-1`` / ``nan`` when inside).
    factor : float
        The time stretch ``k = max(1, r_v, sqrt(r_a), cbrt(r_j))`` that repairs the derivatives.
    """

    ratios: dict[str, float] = field(default_factory=dict)
    dims: dict[str, int] = field(default_factory=dict)
    times: dict[str, float] = field(default_factory=dict)
    workspace_excess: float = 0.0
    workspace_dim: int = -1
    workspace_time: float = float("nan")
    factor: float = 1.0
    rtol: float = CHECK_RTOL

    @property
    def in_workspace(self) -> bool:
        """True when every sample lies in the box."""
        return self.workspace_excess <= 0.0

    @property
    def ok(self) -> bool:
        """True when every bound holds (ratios within ``1 + rtol``) and the path is in the box."""
        return self.in_workspace and all(r <= 1.0 + self.rtol for r in self.ratios.values())

    def worst(self) -> str | None:
        """The kind with the largest time-scaling need (``"workspace"`` first), or None."""
        if not self.in_workspace:
            return "workspace"
        need = {k: r ** (1.0 / DERIVATIVE_KINDS[k]) for k, r in self.ratios.items()
                if r > 1.0 + self.rtol}
        return max(need, key=need.get) if need else None

    def error(self, what: str = "movement") -> InfeasibleMovementError:
        """An :class:`InfeasibleMovementError` describing the worst violation."""
        kind = self.worst()
        if kind == "workspace":
            return InfeasibleMovementError(
                f"{what} leaves the workspace box by {self.workspace_excess:.4g} (units of y) in "
                f"dimension {self.workspace_dim} at t = {self.workspace_time:.4g} s; time scaling "
                "cannot repair a position -- move the start/goal inside the box or widen "
                "Limits(lower=, upper=)", limit="workspace", dim=self.workspace_dim,
                time_s=self.workspace_time, factor=float("inf"))
        if kind is None:
            kind = max(self.ratios, key=self.ratios.get) if self.ratios else "velocity"
        dim, time = self.dims.get(kind, -1), self.times.get(kind, float("nan"))
        where = "the speed (norm)" if dim == -1 else f"dimension {dim}"
        return InfeasibleMovementError(
            f"{what} exceeds its {kind} limit by {self.ratios.get(kind, 0.0):.4g}x in {where} "
            f"at t = {time:.4g} s; a time stretch by k = {self.factor:.4g} would respect every "
            "bound (use policy='scale' or a slower tau)", limit=kind, dim=dim, time_s=time,
            factor=self.factor)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {"ok": self.ok, "ratios": dict(self.ratios), "dims": dict(self.dims),
                "times": dict(self.times), "workspace_excess": self.workspace_excess,
                "factor": self.factor}


@dataclass(frozen=True)
class Limits:
    """Bounds a generated movement must respect (any subset; ``None`` = unbounded).

    Parameters
    ----------
    velocity : float or array-like, shape (D,), optional
        ``|yd_d| <= velocity_d``, units of y per s.
    acceleration : float or array-like, shape (D,), optional
        ``|ydd_d| <= acceleration_d``, units per s^2.
    jerk : float or array-like, shape (D,), optional
        ``|jerk_d| <= jerk_d``, units per s^3 (jerk estimated by :func:`jerk_of`).
    lower, upper : float or array-like, shape (D,), optional
        Workspace box ``lower_d <= y_d <= upper_d`` (units of y).
    units : str
        Unit of y (e.g. ``"m"``, ``"rad"``), for messages and files.
    speed : float, optional
        ``||yd||_2 <= speed`` (Euclidean norm over the dimensions), units per s.

    Examples
    --------
    >>> import numpy as np
    >>> from motorbase import Limits, Trajectory
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> traj = Trajectory(t, np.c_[t, 0.5 * t])      # 1 unit/s in dimension 0
    >>> round(Limits(velocity=0.5).scale_factor(traj), 9)
    2.0
    """

    velocity: float | tuple[float, ...] | None = None
    acceleration: float | tuple[float, ...] | None = None
    jerk: float | tuple[float, ...] | None = None
    lower: float | tuple[float, ...] | None = None
    upper: float | tuple[float, ...] | None = None
    units: str = ""
    speed: float | None = None

    def __post_init__(self) -> None:
        for name in ("velocity", "acceleration", "jerk", "speed"):
            value = _bound(getattr(self, name), name)
            if value is not None and np.any(np.asarray(value) <= 0.0):
                raise ParameterError(f"Limits: {name} bounds must be positive (np.inf for no "
                                     f"bound in a dimension), got {value}")
            if name == "speed" and isinstance(value, tuple):
                raise ParameterError("Limits: speed bounds the velocity norm; give one number")
            object.__setattr__(self, name, value)
        for name in ("lower", "upper"):
            object.__setattr__(self, name, _bound(getattr(self, name), name))
        if self.lower is not None and self.upper is not None:
            lo, hi = np.broadcast_arrays(np.asarray(self.lower), np.asarray(self.upper))
            if np.any(lo > hi):
                raise ParameterError(f"Limits: lower {self.lower} exceeds upper {self.upper} "
                                     "in some dimension")
        if not isinstance(self.units, str):
            raise ParameterError(f"Limits: units must be a string, got {self.units!r}")

    # ----------------------------------------------------------------- views
    @property
    def is_empty(self) -> bool:
        """True when no bound is set."""
        return all(getattr(self, n) is None for n in ("velocity", "acceleration", "jerk", "speed",
                                                      "lower", "upper"))

    def bound(self, kind: str, n_dims: int) -> np.ndarray | None:
        """The bound of ``kind`` as an array of shape (n_dims,) (``speed``: shape (1,)), or None."""
        value = getattr(self, kind)
        if value is None:
            return None
        arr = np.atleast_1d(np.asarray(value, dtype=float))
        if kind == "speed":
            return arr
        if arr.shape[0] == 1:
            return np.full(n_dims, arr[0])
        if arr.shape[0] != n_dims:
            raise ParameterError(f"Limits: {kind} has {arr.shape[0]} entries but the trajectory "
                                 f"has {n_dims} dimensions; give a scalar or shape ({n_dims},)")
        return arr

    # --------------------------------------------------------------- checking
    def check(self, traj: Trajectory, rtol: float = CHECK_RTOL) -> LimitCheck:
        """Peak/bound ratios of ``traj`` for every bound set, and the workspace excess.

        Parameters
        ----------
        traj : Trajectory, shape (T, D)
        rtol : float
            A ratio up to ``1 + rtol`` counts as within the bound.

        Returns
        -------
        LimitCheck
        """
        d, t = traj.n_dims, traj.t
        ratios, dims, times = {}, {}, {}
        series = {"velocity": lambda: traj.yd, "acceleration": lambda: traj.ydd,
                  "jerk": lambda: jerk_of(traj)}
        for kind, get in series.items():
            b = self.bound(kind, d)
            if b is None:
                continue
            rel = np.abs(get()) / b
            i = int(np.argmax(rel))
            row, dim = divmod(i, d)
            ratios[kind], dims[kind], times[kind] = float(rel.flat[i]), dim, float(t[row])
        if self.speed is not None:
            rel = np.linalg.norm(traj.yd, axis=1) / self.speed
            row = int(np.argmax(rel))
            ratios["speed"], dims["speed"], times["speed"] = float(rel[row]), -1, float(t[row])
        excess, wdim, wtime = 0.0, -1, float("nan")
        out = np.zeros_like(traj.y)
        for name, sign in (("lower", -1.0), ("upper", 1.0)):
            b = self.bound(name, d)
            if b is not None:
                out = np.maximum(out, sign * (traj.y - b))
        if out.size and out.max() > 0.0:
            i = int(np.argmax(out))
            row, wdim = divmod(i, d)
            excess, wtime = float(out.flat[i]), float(t[row])
        k = max([1.0] + [r ** (1.0 / DERIVATIVE_KINDS[kind]) for kind, r in ratios.items()])
        return LimitCheck(ratios, dims, times, excess, wdim, wtime, float(k), rtol)

    def check_batch(self, y: np.ndarray, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Time stretches and workspace excesses of B uniformly sampled position series.

        Parameters
        ----------
        y : ndarray, shape (B, T, D)
            Positions (a ``rollout_batch`` result), T >= 2.
        steps : ndarray, shape (B,)
            Sampling step of each member (s).

        Returns
        -------
        factors : ndarray, shape (B,)
            ``k_b = max(1, r_v, r_s, sqrt(r_a), cbrt(r_j))`` per member, the derivatives by
            repeated ``numpy.gradient`` of the positions (central differences, first order
            at the ends) -- positions are all a batch returns.
        excess : ndarray, shape (B,)
            Largest distance outside the box per member (0 inside).
        """
        y = np.asarray(y, dtype=float)
        h = np.asarray(steps, dtype=float).reshape(-1, 1, 1)
        batch, _, d = y.shape
        factors = np.ones(batch)
        deriv = y
        for kind, power in (("velocity", 1), ("acceleration", 2), ("jerk", 3)):
            deriv = np.gradient(deriv, axis=1) / h
            b = self.bound(kind, d)
            if b is not None:
                factors = np.maximum(factors, (np.abs(deriv) / b).max(axis=(1, 2)) ** (1 / power))
            if kind == "velocity" and self.speed is not None:
                speed = np.linalg.norm(deriv, axis=2).max(axis=1) / self.speed
                factors = np.maximum(factors, speed)
            if kind == "velocity" and self.acceleration is None and self.jerk is None:
                break
            if kind == "acceleration" and self.jerk is None:
                break
        out = np.zeros(batch)
        for name, sign in (("lower", -1.0), ("upper", 1.0)):
            b = self.bound(name, d)
            if b is not None:
                out = np.maximum(out, (sign * (y - b)).max(axis=(1, 2)))
        return factors, out

    def scale_factor(self, traj: Trajectory) -> float:
        """Smallest ``k >= 1`` so that ``t -> k t`` brings every derivative within its bound.

        ``k = max(1, r_v, r_s, sqrt(r_a), cbrt(r_j))`` (module docstring). A workspace
        violation is not considered here (time scaling cannot repair it); see :meth:`check`.
        """
        return self.check(traj).factor

    def enforce(self, traj: Trajectory, policy: str = "scale",
                what: str = "movement") -> Trajectory:
        """``traj`` if within the limits, else its time-scaled copy (or an error).

        Parameters
        ----------
        traj : Trajectory
        policy : {"scale", "raise"}
            ``"scale"``: return :func:`time_scaled_copy` ``(traj, k)`` with ``k`` from
            :meth:`scale_factor` (samples at ``t0 + k (t - t0)``, ``yd / k``, ``ydd / k^2``,
            ``meta["time_scale"] = k``). ``"raise"``: raise instead of scaling.

        Raises
        ------
        InfeasibleMovementError
            On a workspace violation (either policy), or any violation with ``"raise"``.
        """
        _check_policy(policy)
        report = self.check(traj)
        if report.ok:
            return traj
        if policy == "raise" or not report.in_workspace:
            raise report.error(what)
        return time_scaled_copy(traj, report.factor)

    # ---------------------------------------------------------- construction
    @classmethod
    def from_demonstrations(cls, trajs: Iterable[Trajectory], factor: float = DEFAULT_FACTOR,
                            margin: float = DEFAULT_MARGIN, units: str = "") -> Limits:
        """Limits that let a robot do what the demonstrations did, ``factor`` x faster at most.

        Bounds: ``velocity_d = factor * max |yd_d|``, ``acceleration_d = factor * max |ydd_d|``,
        ``jerk_d = factor * max |jerk_d|`` and ``speed = factor * max ||yd||`` over all samples
        of all demonstrations; each per-dimension bound is floored at ``1e-3`` times the
        largest dimension's (a dimension that never moved must still be allowed to). Box:
        ``[min y_d - m_d, max y_d + m_d]`` with ``m_d = margin * (max y_d - min y_d)``
        (floored at ``margin * 1e-3 *`` the largest box size).

        Parameters
        ----------
        trajs : iterable of Trajectory, all with the same D
        factor : float, >= 1
        margin : float, >= 0
        units : str
        """
        trajs = list(trajs)
        if not trajs:
            raise ParameterError("Limits.from_demonstrations needs at least one trajectory")
        # from_statistics checks factor and margin
        return cls.from_statistics(demonstration_statistics(trajs), factor, margin, units)

    @classmethod
    def from_statistics(cls, stats: Mapping[str, Any], factor: float = DEFAULT_FACTOR,
                        margin: float = DEFAULT_MARGIN, units: str = "") -> Limits:
        """:meth:`from_demonstrations` from :func:`demonstration_statistics` (which combine
        over groups of demonstrations by :func:`combine_statistics`, e.g. read in chunks)."""
        if not np.isfinite(factor) or factor < 1.0:
            raise ParameterError(f"factor must be >= 1 (a bound below the demos' peak would "
                                 f"refuse the demos themselves), got {factor!r}")
        if not np.isfinite(margin) or margin < 0.0:
            raise ParameterError(f"margin must be >= 0 (a fraction of the box size), "
                                 f"got {margin!r}")
        lo, hi, speed = np.asarray(stats["lo"]), np.asarray(stats["hi"]), float(stats["speed"])
        peaks = {k: np.asarray(stats[k]) for k in ("velocity", "acceleration", "jerk")}
        bounds = {}
        for kind, peak in peaks.items():
            top = float(peak.max())
            if top <= 0.0:
                bounds[kind] = None        # nothing moved: no statement about this derivative
                continue
            bounds[kind] = tuple(float(v) for v in factor * np.maximum(peak, FLOOR_FRACTION * top))
        size = hi - lo
        pad = margin * np.maximum(size, FLOOR_FRACTION * float(size.max()))
        return cls(velocity=bounds["velocity"], acceleration=bounds["acceleration"],
                   jerk=bounds["jerk"], lower=tuple(lo - pad), upper=tuple(hi + pad),
                   units=units, speed=factor * speed if speed > 0.0 else None)

    # ------------------------------------------------------------------- I/O
    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict (``{"format": "motorbase.limits", "version": 1, ...}``)."""
        out: dict[str, Any] = {"format": "motorbase.limits", "version": LIMITS_FORMAT_VERSION,
                               "units": self.units}
        for name in ("velocity", "acceleration", "jerk", "lower", "upper", "speed"):
            value = getattr(self, name)
            out[name] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Limits:
        """Inverse of :meth:`to_dict`."""
        from .serialization import check_header

        check_header(dict(data), "motorbase.limits", LIMITS_FORMAT_VERSION, "Limits")
        try:
            return cls(**{n: data.get(n) for n in ("velocity", "acceleration", "jerk", "lower",
                                                   "upper", "speed")}, units=data.get("units", ""))
        except ParameterError as exc:
            raise SerializationError(f"Limits: invalid stored bounds ({exc})") from None


def demonstration_statistics(trajs: Iterable[Trajectory]) -> dict[str, Any]:
    """What :meth:`Limits.from_demonstrations` needs of a group of demonstrations: their
    bounding box ``lo``, ``hi`` (D,), peak ``|yd|``, ``|ydd|``, ``|jerk|`` per dimension and
    peak speed ``||yd||``."""
    trajs = list(trajs)
    if not trajs:
        raise ParameterError("Limits.from_demonstrations needs at least one trajectory")
    d = trajs[0].n_dims
    for i, tr in enumerate(trajs):
        if tr.n_dims != d:
            raise ParameterError(f"trajectory {i} has {tr.n_dims} dimensions, the first {d}")
    return {
        "lo": np.min([tr.y.min(axis=0) for tr in trajs], axis=0),
        "hi": np.max([tr.y.max(axis=0) for tr in trajs], axis=0),
        "velocity": np.max([np.abs(tr.yd).max(axis=0) for tr in trajs], axis=0),
        "acceleration": np.max([np.abs(tr.ydd).max(axis=0) for tr in trajs], axis=0),
        "jerk": np.max([np.abs(jerk_of(tr)).max(axis=0) for tr in trajs], axis=0),
        "speed": max(float(np.linalg.norm(tr.yd, axis=1).max()) for tr in trajs),
    }


def combine_statistics(parts: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """:func:`demonstration_statistics` of the union of the groups (exact: minima / maxima)."""
    parts = list(parts)
    if not parts:
        raise ParameterError("combine_statistics needs at least one group")
    out = {"lo": np.min([p["lo"] for p in parts], axis=0),
           "hi": np.max([p["hi"] for p in parts], axis=0),
           "speed": max(float(p["speed"]) for p in parts)}
    for k in ("velocity", "acceleration", "jerk"):
        out[k] = np.max([p[k] for p in parts], axis=0)
    return out


def _check_policy(policy: str) -> None:
    if policy not in ("scale", "raise"):
        raise ParameterError(f"policy must be 'scale' or 'raise', got {policy!r}")


def check_limits_argument(limits: Any, name: str = "limits") -> Limits | None:
    """``None`` / ``False`` -> None; a :class:`Limits` -> itself; else ParameterError."""
    if limits is None or limits is False:
        return None
    if not isinstance(limits, Limits):
        raise ParameterError(f"{name} must be a motorbase.Limits or None, got "
                             f"{type(limits).__name__}")
    return limits


def refuse_outside(limits: Limits, y: np.ndarray, steps: np.ndarray, what: str = "member",
                   factors: np.ndarray | None = None, excess: np.ndarray | None = None) -> None:
    """Raise :class:`InfeasibleMovementError` naming the worst of B series that break
    ``limits`` (:meth:`Limits.check_batch`; ``y`` (B, T, D), ``steps`` (B,) s); else return."""
    steps = np.asarray(steps, dtype=float)
    if factors is None or excess is None:
        factors, excess = limits.check_batch(y, steps)
    if not (np.any(excess > 0) or np.any(factors > 1.0 + CHECK_RTOL)):
        return
    b = int(np.argmax(excess)) if np.any(excess > 0) else int(np.argmax(factors))
    member = Trajectory(float(steps[b]) * np.arange(y.shape[1]), y[b])
    report = limits.check(member)
    raise report.error(f"{what} {b}") if not report.ok else InfeasibleMovementError(
        f"{what} {b} breaks a limit (time stretch needed: k = {factors[b]:.4g})",
        limit="velocity", factor=float(factors[b]))


def batch_time_scaled(y: np.ndarray, taus: np.ndarray, step: Callable[[np.ndarray], np.ndarray],
                      rerun: Callable[[np.ndarray, np.ndarray], np.ndarray],
                      limits: Limits | None, policy: str = "scale",
                      max_rounds: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Per-member time stretching of a batch rollout until :meth:`Limits.check_batch` holds.

    ``y`` (B, T, D) positions, ``taus`` (B,) their time scalings, ``step(taus)`` the members'
    sampling steps, ``rerun(new_taus, k)`` the batch again with ``tau_b k_b`` (start
    velocities divided by ``k_b``). Returns the positions and the taus used.
    """
    _check_policy(policy)
    taus = np.asarray(taus, dtype=float)
    if limits is None:
        return y, taus
    k = np.ones(taus.size)
    for round_ in range(max_rounds + 1):
        factors, excess = limits.check_batch(y, step(taus * k))
        bad = factors > 1.0 + CHECK_RTOL
        if not bad.any() and not np.any(excess > 0):
            return y, taus * k
        if policy == "raise" or round_ == max_rounds or np.any(excess > 0):
            refuse_outside(limits, y, step(taus * k), "batch member", factors, excess)
        k = np.where(bad, k * factors * (1.0 + 10.0 ** (round_ - 4)), k)
        y = rerun(taus * k, k)
    return y, taus * k   # pragma: no cover - the loop returns or raises


def time_scaled_copy(traj: Trajectory, k: float) -> Trajectory:
    """The path of ``traj`` on the clock ``t' = t0 + k (t - t0)``: ``yd / k``, ``ydd / k^2``.

    Same samples (positions unchanged), sample spacing ``k`` times longer;
    ``meta["time_scale"]`` multiplies by ``k``.
    """
    t0 = traj.t[0]
    meta = traj.meta
    meta["time_scale"] = float(meta.get("time_scale", 1.0)) * float(k)
    return Trajectory(t0 + k * (traj.t - t0), traj.y, traj.yd / k, traj.ydd / k ** 2, meta)


def pose_view(traj: Trajectory, n_position: int = 0) -> Trajectory:
    """What limits see of a pose trajectory ``[p (P), q (4)]``: shape (T, P + 3).

    Columns ``0 .. P-1``: the positions with their ``yd``, ``ydd``. Columns ``P .. P+2``:
    the angular part -- velocity ``omega = 2 Im(qd q*)`` (rad/s, world frame,
    :func:`~motorbase.core.quaternion.angular_velocity`), acceleration
    ``numpy.gradient(omega, t)`` (rad/s^2), jerk by :func:`jerk_of` (rad/s^3); the
    "position" of those columns is 0 (orientations have no box: give ``lower``/``upper``
    ``-inf``/``inf`` there). ``speed`` then bounds the norm over all P + 3 columns.
    """
    from .quaternion import angular_velocity

    p = int(n_position)
    omega = angular_velocity(traj.y[:, p:p + 4], traj.yd[:, p:p + 4])
    omega_dot = np.gradient(omega, traj.t, axis=0)
    zeros = np.zeros_like(omega)
    return Trajectory(traj.t, np.hstack([traj.y[:, :p], zeros]),
                      np.hstack([traj.yd[:, :p], omega]), np.hstack([traj.ydd[:, :p], omega_dot]))


def time_scaled(make: Callable[[float], Trajectory], limits: Limits | None,
                policy: str = "scale", what: str = "movement", first: Trajectory | None = None,
                max_rounds: int = 8,
                view: Callable[[Trajectory], Trajectory] | None = None
                ) -> tuple[Trajectory, float]:
    """Generate with ``make(k)`` (``k`` = time stretch, 1 = as asked) until within ``limits``.

    For generators that are only approximately self-similar under a time stretch (a DMP
    rolled out with ``tau' = k tau`` at a fixed ``dt``): ``k`` from the first check is applied,
    the result is checked again and ``k`` multiplied by the new factor times
    ``1 + 10^(r - 4)`` in round r = 0, 1, ... (a growing overshoot, so a ratio that stays a
    hair above 1 converges; 0.01 % in the first round, enough for a DMP to pass after one
    re-rollout) until the check passes (at most ``max_rounds`` rounds).

    ``view`` maps a generated trajectory to what is checked (e.g. :func:`pose_view`).

    Returns
    -------
    traj : Trajectory
    k : float
        The stretch used (1.0 when no scaling was needed).

    Raises
    ------
    InfeasibleMovementError
        Workspace violations, any violation with ``policy="raise"``, or no convergence.
    """
    _check_policy(policy)
    traj = make(1.0) if first is None else first
    if limits is None:
        return traj, 1.0

    def check(tr: Trajectory) -> LimitCheck:
        return limits.check(tr if view is None else view(tr))

    report = check(traj)
    k = 1.0
    for round_ in range(max_rounds):
        if report.ok:
            return traj, k
        if policy == "raise" or not report.in_workspace:
            raise report.error(what)
        k *= report.factor * (1.0 + 10.0 ** (round_ - 4))   # overshoot 1e-4, 1e-3, ...
        traj = make(k)
        report = check(traj)
    if report.ok:
        return traj, k
    raise report.error(f"{what} (after time stretching by {k:.4g})")

