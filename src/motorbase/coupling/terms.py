"""Coupling terms for DMPs: constant, phase-indexed tables, a virtual spring between two arms.

All of them implement :class:`motorbase.core.coupling.CouplingTerm` (``term(t, phase, y, yd) ->
(c_v, c_a)``, held over one step), so every primitive's ``rollout(coupling=...)`` and
``runner().step(coupling=...)`` accepts them. The coupled transformation system is (Gams,
Nemec, Ijspeert, Ude 2014, IEEE T-RO 30(4), Sec. III; D2.2.1 spec sec. 5.1)::

    tau dz/dt = alpha_z (beta_z (g - y) - z) + f(x) + c_a
    tau dy/dt = z + c_v,                 c_v = C(x)

:class:`PhaseCoupling` stores ``C`` on a grid of phase values and interpolates in the phase,
so the correction stays attached to the same part of the movement when ``tau`` changes. Its
acceleration-level part ``c_a`` is chosen by ``mode`` (``r(x) = tau dx/dt``, which for the
exponential phase is ``-alpha_x x`` and does not depend on ``tau``):

``"velocity"``               ``c_a = 0``. Constant C gives the steady offset ``C / beta_z``.
``"velocity+acceleration"``  ``c_a = c_2 dC/dt`` with ``c_2 = kappa tau``, i.e.
                             ``c_a = kappa C'(x) r(x)``; default ``kappa = alpha_z/beta_z - 1``
                             (the spec's ``c_2 = tau (alpha_z/beta_z - 1)``, first-order exact).
``"exact-offset"``           ``c_a = (tau^2/beta_z) d2C/dt2 + tau (alpha_z/beta_z - 1) dC/dt``
                             ``= r (C'' r + C' r') / beta_z + (alpha_z/beta_z - 1) C' r``, which
                             makes ``y(t) = y_uncoupled(t) + C(x(t)) / beta_z`` for all t (if
                             ``C`` and ``dC/dt`` vanish at the start).

Derivation of the exact offset: substitute ``y = y_u + C/beta_z`` and ``z = z_u + tau
dC/dt / beta_z - C`` into the coupled system; the residual is zero exactly for that ``c_a``.
Because ``c_2`` scales with ``tau`` every mode is invariant under temporal scaling: executing
at ``k tau`` gives the same path at ``t / k``.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline

from ..core.phase import ExponentialPhase, LinearPhase
from ..core.serialization import array_from_json, check_header
from ..errors import ParameterError, SerializationError

__all__ = ["MODES", "ConstantCoupling", "PhaseProfile", "PhaseCoupling",
           "VirtualSpringCoupling", "coupling_response", "COUPLING_FORMAT"]

MODES = ("velocity", "velocity+acceleration", "exact-offset")
INTERPOLATIONS = ("cubic", "linear")
COUPLING_FORMAT = "motorbase.phase_coupling"


def _finite(value: ArrayLike, name: str, ndim: int | None = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be numeric, got {type(value).__name__}") from None
    if ndim is not None and arr.ndim != ndim:
        raise ParameterError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ParameterError(f"{name} contains NaN or inf (first at index "
                             f"{tuple(int(i) for i in bad)})")
    return arr


class ConstantCoupling:
    """A constant coupling ``(c_v, c_a)``; either part may be ``None``.

    Parameters
    ----------
    c_v : array-like, shape (D,), optional
        Velocity-level term (units of ``z``, i.e. of position).
    c_a : array-like, shape (D,), optional
        Acceleration-level term (units of ``tau dz/dt``).
    """

    def __init__(self, c_v: ArrayLike | None = None, c_a: ArrayLike | None = None) -> None:
        self.c_v = None if c_v is None else _finite(c_v, "c_v", 1)
        self.c_a = None if c_a is None else _finite(c_a, "c_a", 1)

    def __call__(self, t: float, phase: float, y: np.ndarray, yd: np.ndarray):
        """:class:`~motorbase.core.coupling.CouplingTerm` call: the constants."""
        return self.c_v, self.c_a

    def evaluate(self, phase: ArrayLike) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(c_v, c_a)`` at every phase value, each shape (T, D) or ``None``."""
        n = np.size(phase)
        return tuple(None if c is None else np.broadcast_to(c, (n, c.size)).copy()
                     for c in (self.c_v, self.c_a))


def _phase_rates(phase_system: Any) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    """``r(x) = tau dx/dt`` and ``dr/dx`` of a supported phase system."""
    if isinstance(phase_system, ExponentialPhase):
        a = phase_system.alpha_x
        return (lambda x: -a * x), -a
    if isinstance(phase_system, LinearPhase):
        return (lambda x: np.where(x < 1.0, 1.0, 0.0)), 0.0
    raise ParameterError(f"phase-indexed couplings support ExponentialPhase and LinearPhase, "
                         f"got {type(phase_system).__name__}")


class PhaseProfile:
    """Values stored on a phase grid, interpolated in the phase (held beyond the grid ends).

    Parameters
    ----------
    phase_grid : array-like, shape (M,)
        Strictly monotonic phase values (decreasing for the exponential phase).
    values : array-like, shape (M,) or (M, D)
    interpolation : {"cubic", "linear"}
        Cubic spline (not-a-knot, C2) or piecewise linear in the phase.
    """

    def __init__(self, phase_grid: ArrayLike, values: ArrayLike,
                 interpolation: str = "cubic") -> None:
        grid = _finite(phase_grid, "phase_grid", 1)
        vals = _finite(values, "values")
        self.scalar = vals.ndim == 1
        vals = vals[:, None] if self.scalar else vals
        if vals.ndim != 2 or vals.shape[0] != grid.size:
            raise ParameterError(f"values must have shape ({grid.size},) or ({grid.size}, D) to "
                                 f"match the phase grid, got {np.shape(values)}")
        if grid.size < 2:
            raise ParameterError("a phase grid needs at least 2 points")
        step = np.diff(grid)
        if not (np.all(step > 0) or np.all(step < 0)):
            k = int(np.argmax(step * np.sign(step[0]) <= 0))
            raise ParameterError(f"the phase grid must be strictly monotonic; it turns at index "
                                 f"{k + 1} (x = {grid[k + 1]:.6g})")
        if not isinstance(interpolation, str) or interpolation not in INTERPOLATIONS:
            raise ParameterError(f"interpolation must be one of {INTERPOLATIONS}, "
                                 f"got {interpolation!r}")
        self.phase_grid, self.values, self.interpolation = grid, vals, interpolation
        order = np.argsort(grid)
        self._x, self._v = grid[order], vals[order]
        self._spline = (CubicSpline(self._x, self._v, axis=0)
                        if interpolation == "cubic" and grid.size >= 4 else None)

    @property
    def n_dims(self) -> int:
        """Number of value columns D."""
        return self.values.shape[1]

    def __call__(self, phase: ArrayLike, derivative: int = 0) -> np.ndarray:
        """Value (or its ``derivative``-th phase derivative) at ``phase``, shape (T, D) or (T,)."""
        x = np.atleast_1d(np.asarray(phase, dtype=float))
        inside = (x >= self._x[0]) & (x <= self._x[-1])
        xc = np.clip(x, self._x[0], self._x[-1])
        if self._spline is not None:
            out = self._spline(xc, derivative)
        elif derivative == 0:
            out = np.stack([np.interp(xc, self._x, c) for c in self._v.T], axis=-1)
        elif derivative == 1:
            idx = np.clip(np.searchsorted(self._x, xc, side="right") - 1, 0, self._x.size - 2)
            out = (self._v[idx + 1] - self._v[idx]) / (self._x[idx + 1] - self._x[idx])[:, None]
        else:
            out = np.zeros((x.size, self.n_dims))
        if derivative:
            out = np.where(inside[:, None], out, 0.0)
        return out[:, 0] if self.scalar else out


class PhaseCoupling:
    """Coupling ``C(x)`` stored on a phase grid (see the module docstring for the modes).

    Parameters
    ----------
    phase_grid : array-like, shape (M,)
        Phase values ``x_i`` of the nominal execution (strictly monotonic).
    values : array-like, shape (M, D)
        ``C(x_i)`` (position units: ``C / beta_z`` is a position offset).
    mode : {"velocity", "velocity+acceleration", "exact-offset"}
    alpha_z, beta_z : float, optional
        Transformation-system gains; needed by "exact-offset" and the default ``kappa``.
    kappa : float, optional
        ``c_2 / tau`` for "velocity+acceleration"; default ``alpha_z / beta_z - 1``.
    phase_system : ExponentialPhase or LinearPhase, optional
        Default ``ExponentialPhase()`` (``x_end = 0.01``); use :meth:`for_dmp` to match a DMP.
    interpolation : {"cubic", "linear"}
        In the phase; "exact-offset" needs "cubic" (it uses ``C''``).
    """

    def __init__(self, phase_grid: ArrayLike, values: ArrayLike, mode: str = "velocity",
                 alpha_z: float | None = None, beta_z: float | None = None,
                 kappa: float | None = None, phase_system: Any = None,
                 interpolation: str = "cubic") -> None:
        if not isinstance(mode, str) or mode not in MODES:
            raise ParameterError(f"mode must be one of {MODES}, got {mode!r}")
        vals = _finite(values, "values")
        if vals.ndim != 2:
            raise ParameterError(f"values must have shape (M, D), got {vals.shape}")
        self.table = PhaseProfile(phase_grid, vals, interpolation)
        self.mode, self.interpolation = mode, interpolation
        self.phase_system = ExponentialPhase() if phase_system is None else phase_system
        self._rate, self._rate_slope = _phase_rates(self.phase_system)
        self.alpha_z = None if alpha_z is None else float(alpha_z)
        self.beta_z = None if beta_z is None else float(beta_z)
        needs_gains = mode == "exact-offset" or (mode == "velocity+acceleration" and kappa is None)
        if needs_gains and (self.alpha_z is None or self.beta_z is None
                            or self.alpha_z <= 0 or self.beta_z <= 0):
            raise ParameterError(f"mode {mode!r} needs positive alpha_z and beta_z (or an explicit "
                                 "kappa); build it with PhaseCoupling.for_dmp(dmp, ...)")
        if mode == "exact-offset" and interpolation != "cubic":
            raise ParameterError("mode 'exact-offset' uses C''(x); use interpolation='cubic'")
        if kappa is None and needs_gains:
            kappa = self.alpha_z / self.beta_z - 1.0
        self.kappa = None if kappa is None else float(kappa)

    @classmethod
    def for_dmp(cls, dmp: Any, values: ArrayLike, phase_grid: ArrayLike | None = None,
                tau: float | None = None, dt: float | None = None, **kwargs: Any) -> "PhaseCoupling":
        """Coupling matched to a DMP's gains and phase system.

        ``phase_grid`` defaults to the phases of the samples ``t_i = i dt`` at ``tau`` (defaults:
        the demonstration's), one per row of ``values``.
        """
        if phase_grid is None:
            vals = np.asarray(values, dtype=float)
            tau = dmp.tau_ if tau is None else float(tau)
            dt = dmp.dt_ if dt is None else float(dt)
            phase_grid = dmp.phase_system.value(dt * np.arange(vals.shape[0]), tau)
        return cls(phase_grid, values, alpha_z=dmp.alpha_z, beta_z=dmp.beta,
                   phase_system=dmp.phase_system, **kwargs)

    @property
    def phase_grid(self) -> np.ndarray:
        """The phase grid, shape (M,)."""
        return self.table.phase_grid

    @property
    def values(self) -> np.ndarray:
        """``C(x_i)``, shape (M, D)."""
        return self.table.values

    def with_values(self, values: ArrayLike) -> "PhaseCoupling":
        """The same coupling (grid, mode, gains) with new table values (M, D)."""
        return PhaseCoupling(self.phase_grid, values, self.mode, self.alpha_z, self.beta_z,
                             self.kappa, self.phase_system, self.interpolation)

    def evaluate(self, phase: ArrayLike) -> tuple[np.ndarray, np.ndarray | None]:
        """``(c_v, c_a)`` at every phase value, shapes (T, D) (``c_a`` None for "velocity")."""
        x = np.atleast_1d(np.asarray(phase, dtype=float))
        c_v = self.table(x)
        if self.mode == "velocity":
            return c_v, None
        r = self._rate(x)[:, None]
        slope = self.table(x, 1)
        if self.mode == "velocity+acceleration":
            return c_v, self.kappa * slope * r
        curv = self.table(x, 2)
        c_a = r * (curv * r + slope * self._rate_slope) / self.beta_z
        return c_v, c_a + (self.alpha_z / self.beta_z - 1.0) * slope * r

    def __call__(self, t: float, phase: float, y: np.ndarray, yd: np.ndarray):
        """:class:`~motorbase.core.coupling.CouplingTerm` call at one phase value."""
        c_v, c_a = self.evaluate(phase)
        return c_v[0], None if c_a is None else c_a[0]

    # ---------------------------------------------------------- serialisation
    def to_dict(self) -> dict[str, Any]:
        """Versioned JSON-serialisable dict (phase system stored by its parameters)."""
        ps = self.phase_system
        phase = ({"kind": "exponential", "alpha_x": ps.alpha_x}
                 if isinstance(ps, ExponentialPhase) else {"kind": "linear"})
        return {"format": COUPLING_FORMAT, "version": 1, "mode": self.mode,
                "interpolation": self.interpolation, "alpha_z": self.alpha_z,
                "beta_z": self.beta_z, "kappa": self.kappa, "phase_system": phase,
                "phase_grid": self.phase_grid.tolist(), "values": self.values.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "PhaseCoupling":
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict):
            raise SerializationError(f"expected a dict, got {type(data).__name__}")
        check_header(data, COUPLING_FORMAT, 1, where="phase coupling")
        try:
            phase = data["phase_system"]
            ps = (ExponentialPhase(float(phase["alpha_x"])) if phase["kind"] == "exponential"
                  else LinearPhase())
            grid = array_from_json(data["phase_grid"], "phase_grid", (None,))
            values = array_from_json(data["values"], "values", (grid.size, None))
            return cls(grid, values, data["mode"], data["alpha_z"], data["beta_z"],
                       data["kappa"], ps, data["interpolation"])
        except (KeyError, TypeError, ParameterError) as exc:
            raise SerializationError(f"invalid phase coupling data: {exc!r}") from None


def _lf_weights(lf: ArrayLike) -> np.ndarray:
    """Correction shares ``(lf1, lf2) / (lf1 + lf2)`` of arms 1 and 2 (spec 5.1, [DES])."""
    w = np.asarray(lf, dtype=float)
    if w.shape != (2,) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise ParameterError(f"lf must be two non-negative numbers, not both zero, got {lf!r}")
    return w / w.sum()


class VirtualSpringCoupling:
    """Online virtual spring between two arms stacked in one DMP state ``y = [y_1, y_2]``.

    The non-learning variant of Gams et al. (IROS 2013) as implemented in dfki-ric's
    movement_primitives: spring force ``F = k (d_d - (y_2 - y_1))``; arm 2 receives
    ``w_2 (c_1 F, c_2 c_1 F)`` and arm 1 ``-w_1 (c_1 F, c_2 c_1 F)`` as ``(c_v, c_a)``, with
    ``w = lf / (lf_1 + lf_2)``. ``lf = (0, 1)``: only arm 2 adapts (arm 1 leads).

    Parameters
    ----------
    desired : array-like, shape (n,) or callable(phase) -> (n,)
        Desired displacement ``d_d`` of arm 2 relative to arm 1 (position units).
    k, c1, c2 : float
        Spring constant and velocity/acceleration-level gains (defaults 1, 100, 30: dfki's
        1-D values; spec 5.4).
    lf : (float, float)
        Leader/follower flags.
    """

    def __init__(self, desired: ArrayLike | Callable[[float], ArrayLike], k: float = 1.0,
                 c1: float = 100.0, c2: float = 30.0, lf: ArrayLike = (0.0, 1.0)) -> None:
        self.desired = desired if callable(desired) else _finite(desired, "desired", 1)
        self.k, self.c1, self.c2 = float(k), float(c1), float(c2)
        self.weights = _lf_weights(lf)

    def __call__(self, t: float, phase: float, y: np.ndarray, yd: np.ndarray):
        """:class:`~motorbase.core.coupling.CouplingTerm` call on the stacked state (2n,)."""
        y = np.asarray(y, dtype=float)
        if y.size % 2:
            raise ParameterError(f"VirtualSpringCoupling needs a stacked state [y_1, y_2] of even "
                                 f"size, got {y.size}")
        n = y.size // 2
        desired = np.asarray(self.desired(phase) if callable(self.desired) else self.desired)
        force = self.k * (desired - (y[n:] - y[:n]))
        c_v = np.concatenate([-self.weights[0] * force, self.weights[1] * force]) * self.c1
        return c_v, self.c2 * c_v


def coupling_response(disc: Any, c_v: np.ndarray | None, c_a: np.ndarray | None,
                      tau: float) -> tuple[np.ndarray, np.ndarray]:
    """Change of a DMP's output caused by held couplings, by superposition.

    The transformation system is linear, so with the couplings of every step known in
    advance the coupled rollout is the uncoupled one plus the zero-state response
    ``dx_{k+1} = Ad dx_k + b_v c_v,k + b_a c_a,k`` (same exact zero-order-hold matrices as
    :class:`~motorbase.primitives.Runner`), computed by one vectorised recurrence.

    Parameters
    ----------
    disc : SpringDamperDiscretization
        ``dmp.discretization(tau, dt)``.
    c_v, c_a : ndarray, shape (T, ...) or None
        Couplings held over the step that starts at sample k.
    tau : float
        Temporal scaling (s).

    Returns
    -------
    dy, dyd : ndarray, shape (T, ...)
        Add to the uncoupled ``y`` and ``yd`` (``yd_k = (z_k + c_v,k-1) / tau`` as the runner
        reports it).
    """
    ref = c_v if c_v is not None else c_a
    if ref is None:
        raise ParameterError("coupling_response needs c_v or c_a")
    v = np.zeros((ref.shape[0] - 1, 2) + ref.shape[1:])
    for c, weights in ((c_v, disc.vel_zoh), (c_a, disc.acc_zoh)):
        if c is not None:
            v += weights.reshape((1, 2) + (1,) * (ref.ndim - 1)) * c[:-1, None]
    dx = disc.simulate(np.zeros((2,) + ref.shape[1:]), v)
    dyd = dx[:, 1].copy()
    if c_v is not None:
        dyd[1:] += c_v[:-1]
    return dx[:, 0], dyd / tau
