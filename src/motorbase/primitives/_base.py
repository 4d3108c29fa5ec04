"""Shared machinery of all primitives: parameters, fitted-state checks, versioned JSON."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np

from ..core.limits import Limits, batch_time_scaled, check_limits_argument, time_scaled
from ..core.lti import SpringDamperDiscretization, discretize
from ..core.serialization import check_header, read_json, write_json_atomic
from ..core.validation import as_positive, as_vector
from ..errors import NotFittedError, ParameterError, SerializationError

__all__ = ["Primitive", "SpringDamperPrimitive", "as_vector", "as_positive", "load_primitive", "PRIMITIVE_FORMAT"]

PRIMITIVE_FORMAT = "motorbase.primitive"
P = TypeVar("P", bound="Primitive")


class Primitive:
    """Base class: the constructor holds hyper-parameters only, ``fit`` learns (``*_`` attributes).

    Subclasses implement ``_learned_to_dict`` / ``_learned_from_dict`` for their fitted state
    and list the learned attribute that marks a fitted instance in ``_fitted_attr``.
    """

    _version: ClassVar[int] = 1
    _fitted_attr: ClassVar[str] = "weights_"
    _registry: ClassVar[dict[str, type["Primitive"]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        Primitive._registry[cls.__name__] = cls

    # ------------------------------------------------------------ parameters
    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p for p in sig.parameters if p != "self"]

    def get_params(self) -> dict[str, Any]:
        """The constructor's hyper-parameters (scikit-learn convention)."""
        return {name: getattr(self, name) for name in self._param_names()}

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({params})"

    @property
    def is_fitted(self) -> bool:
        """Whether learned parameters are present."""
        return hasattr(self, self._fitted_attr)

    def _check_fitted(self) -> None:
        if not self.is_fitted:
            raise NotFittedError(
                f"this {type(self).__name__} is not fitted yet; call fit(trajectory) "
                "or load a saved primitive first"
            )

    # --------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:  # pragma: no cover
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict: format, version, class, hyper-parameters, learned state."""
        self._check_fitted()
        return {
            "format": PRIMITIVE_FORMAT,
            "version": self._version,
            "class": type(self).__name__,
            "params": self.get_params(),
            "learned": self._learned_to_dict(),
        }

    @classmethod
    def from_dict(cls: type[P], data: dict[str, Any]) -> P:
        """Rebuild a fitted primitive from :meth:`to_dict` output (exact round trip)."""
        if not isinstance(data, dict):
            raise SerializationError(f"expected a dict, got {type(data).__name__}")
        check_header(data, PRIMITIVE_FORMAT, cls._version, where=f"{cls.__name__} data")
        name = data.get("class")
        target = Primitive._registry.get(name) if isinstance(name, str) else None
        if target is None:
            raise SerializationError(f"unknown primitive class {name!r}")
        if not issubclass(target, cls):
            raise SerializationError(f"the data holds a {name}, not a {cls.__name__}")
        params = data.get("params")
        learned = data.get("learned")
        if not isinstance(params, dict) or not isinstance(learned, dict):
            raise SerializationError("primitive data needs 'params' and 'learned' objects")
        unknown = set(params) - set(target._param_names())
        if unknown:
            raise SerializationError(f"unknown {name} parameters in file: {sorted(unknown)}")
        try:
            obj = target(**params)
        except ParameterError as exc:
            raise SerializationError(f"invalid {name} parameters in file: {exc}") from None
        try:
            obj._learned_from_dict(learned)
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, SerializationError):
                raise
            raise SerializationError(f"invalid learned state for {name}: {exc!r}") from None
        return obj

    def save(self, path: str | Path) -> Path:
        """Write the primitive as versioned JSON (atomic write); return the path."""
        return write_json_atomic(path, self.to_dict())

    @classmethod
    def load(cls: type[P], path: str | Path) -> P:
        """Read a primitive written by :meth:`save`."""
        data = read_json(path)
        try:
            return cls.from_dict(data)
        except SerializationError as exc:
            raise SerializationError(f"{path}: {exc}") from None


class SpringDamperPrimitive(Primitive):
    """A primitive whose transformation system is the spring-damper of :mod:`motorbase.core.lti`.

    Subclasses hold the hyper-parameters ``alpha_z``, ``beta_z`` (``None`` means ``alpha_z/4``,
    critical damping) and ``hold``, and learn ``weights_`` of shape (N, D).
    """

    alpha_z: float
    beta_z: float | None
    hold: str

    @property
    def beta(self) -> float:
        """Effective ``beta_z`` (default ``alpha_z / 4``: a double pole at ``-alpha_z/(2 tau)``)."""
        return self.alpha_z / 4.0 if self.beta_z is None else self.beta_z

    @property
    def n_dims_(self) -> int:
        """Number of dimensions D of the fitted primitive."""
        self._check_fitted()
        return int(self.weights_.shape[1])

    def discretization(self, tau: float, dt: float) -> SpringDamperDiscretization:
        """Exact discrete transformation system for ``tau`` and step ``dt`` (memoised)."""
        return discretize(self.alpha_z, self.beta, tau, dt, self.hold)

    def kinked_input_terms(self, tau: float, t: np.ndarray, u: np.ndarray, du: np.ndarray,
                           kinks: Sequence[float],
                           one_sided: Callable[[np.ndarray, str], tuple[np.ndarray, np.ndarray]]
                           ) -> np.ndarray:
        """Per-step input terms on the uniform grid ``t`` for an input smooth between ``kinks``.

        The cubic input hold is exact for an input that is a cubic over each step; where the
        input's slope jumps (at the kink times ``kappa``, s, e.g. a phase that stops at
        ``t = tau``) one hold over the step is off by O(jump h) and the global error drops to
        O(h^2). Each step containing a kink is therefore split there: with
        ``h_1 = kappa - t_k``, ``h_2 = t_{k+1} - kappa``,

            v_k = Ad(h_2) v(h_1; u_k, u'_k, u(kappa), u'(kappa-)) + v(h_2; u(kappa), u'(kappa+), u_{k+1}, u'_{k+1})

        (the exact flow of the linear system over the two smooth pieces); a kink on a grid
        point only needs the right-hand slope at the start of the step after it.

        Parameters
        ----------
        tau : float
            Temporal scaling (s) of the discretisation.
        t : ndarray, shape (T,)
            Uniform grid (s) of ``u``; ``u``, ``du`` shape (T, ...): input and its rate, whose
            values at kink times are the left-hand limits.
        kinks : sequence of float
            Times (s, same clock as ``t``) where the input's slope jumps.
        one_sided : callable
            ``one_sided(times, side)`` -> ``(u, du)`` at ``times`` with ``side`` ("left" /
            "right") choosing the one-sided slope at a kink.

        Returns
        -------
        ndarray, shape ``(T - 1, 2) + u.shape[1:]``
        """
        dt = float(t[1] - t[0]) if t.size > 1 else 0.0
        disc = self.discretization(tau, dt)
        v = disc.input_terms(u, du)
        for kappa in kinks:
            j = (float(kappa) - float(t[0])) / dt if dt > 0 else -1.0
            k = int(np.floor(j + 1e-9))
            if not 0 <= k < t.size - 1:
                continue
            if j - k <= 1e-9:                   # on the grid: right-hand slope from t_k on
                du_r = one_sided(t[k:k + 1], "right")[1][0]
                v[k] = disc.input_terms(u[k:k + 2], np.stack([du_r, du[k + 1]]))[0]
                continue
            h1 = (j - k) * dt
            first, second = self.discretization(tau, h1), self.discretization(tau, dt - h1)
            at = np.array([float(kappa)])
            u_k, du_left = one_sided(at, "left")
            du_right = one_sided(at, "right")[1]
            v1 = first.input_terms(np.stack([u[k], u_k[0]]), np.stack([du[k], du_left[0]]))[0]
            v2 = second.input_terms(np.stack([u_k[0], u[k + 1]]), np.stack([du_right[0],
                                                                             du[k + 1]]))[0]
            v[k] = np.tensordot(second.Ad, v1, axes=(1, 0)) + v2
        return v

    def _defaults(self, y0, yd0, goal, tau, dt):
        """Checked run arguments ``(y0, yd0, goal, tau, dt)``, each defaulting to the learned one.

        The default start velocity is the demonstration's, temporally scaled
        (``yd0_ tau_ / tau``: ``z0 = tau yd0`` is kept), so ``tau = k tau_`` is a pure
        temporal scaling of the demonstration.
        """
        self._check_fitted()
        n = self.n_dims_
        y0 = self.y0_ if y0 is None else as_vector(y0, n, "y0")
        goal = self.goal_ if goal is None else as_vector(goal, n, "goal")
        tau = self.tau_ if tau is None else as_positive(tau, "tau")
        yd0 = self.yd0_ * (self.tau_ / tau) if yd0 is None else as_vector(yd0, n, "yd0")
        dt = self.dt_ if dt is None else as_positive(dt, "dt")
        return y0, yd0, goal, tau, dt


def within_limits(owner: Any, traj: Any, limits: Limits | None, policy: str,
                  rerun: Any, view: Any = None) -> Any:
    """``traj`` if it respects ``limits``, else ``rerun(k)`` -- the movement with its time
    scaling ``tau`` multiplied by ``k`` (start velocity divided by ``k``) -- for the smallest
    stretch found by :func:`~motorbase.core.limits.time_scaled` (re-checked after each
    rollout: a DMP at a fixed ``dt`` is not exactly self-similar). ``meta["time_scale"]``
    says ``k``. ``limits=None``: ``traj`` unchanged, nothing computed. ``view``: what is
    checked (:func:`~motorbase.core.limits.pose_view` for orientations)."""
    limits = check_limits_argument(limits)
    if limits is None:
        return traj
    out, k = time_scaled(rerun, limits, policy, f"{type(owner).__name__} rollout", first=traj,
                         view=view)
    return out if k == 1.0 else out.with_meta(time_scale=float(k))


def planned_stretch(owner: Any, y0: Any, yd0: Any, goal: Any, tau: float, dt: float,
                    limits: Limits, policy: str) -> tuple[float, Any]:
    """``(k tau, yd0 / k)`` for a runner whose planned rollout (``owner.rollout`` with
    ``limits``) needed the stretch ``k`` (1 if none); raises as the rollout does."""
    plan = owner.rollout(y0, yd0, goal, tau, dt, limits=limits, policy=policy)
    k = float(plan.meta.get("time_scale", 1.0))
    return k * tau, yd0 / k


def batch_within_limits(owner: Any, out: Any, taus: Any, dt: float | None, limits: Limits | None,
                        policy: str, rerun: Any, return_taus: bool) -> Any:
    """The ``rollout_batch`` counterpart of :func:`within_limits`: member b (sampled every
    ``dt tau_b / tau_``) is stretched alone, ``tau_b -> k_b tau_b``
    (:func:`~motorbase.core.limits.batch_time_scaled`); returns positions, or
    ``(positions, taus)`` with ``return_taus``."""
    limits = check_limits_argument(limits)
    batch = out.shape[0]
    taus = np.full(batch, owner.tau_) if taus is None else np.asarray(taus, float).ravel()
    if limits is not None:
        dt = owner.dt_ if dt is None else as_positive(dt, "dt")
        out, taus = batch_time_scaled(out, taus, lambda tt: dt * tt / owner.tau_, rerun,
                                      limits, policy)
    return (out, taus) if return_taus else out


def load_primitive(path: str | Path) -> Primitive:
    """Load any saved primitive, whatever its class."""
    return Primitive.load(path)
