"""The policy-parameter view of a primitive: one flat vector of its weights (and goal, tau).

Policy search (:mod:`motorbase.learning.improve`) works on a vector ``theta`` (P,).
:class:`PolicyParameters` maps a fitted primitive to that vector and back. The layout is
fixed and documented, so a user can read a learned mean or covariance:

``theta = [w_1 (N_1 D_1), w_2 (N_2 D_2), ..., goal (D) if goal=True, tau if tau=True]``

where ``w_b`` is block b's ``weights_`` (N, D) stored **dimension-major**: entry
``d N + i`` is basis ``i`` of dimension ``d`` (``weights_.T.ravel()``), so the ``(K, P)``
samples of the weights reshape to the ``(K, D, N)`` that
:meth:`motorbase.DMP.rollout_batch` takes. Blocks: one for DMP, ModifiedDMP, RhythmicDMP,
TransientRhythmicDMP and QuaternionDMP (its 3-D chart weights); ``position`` then
``orientation`` for CartesianDMP; the inner primitive for PeriodicCartesianDMP.

The scikit-learn style ``Primitive.get_params()`` returns the *hyper-parameters*; the policy
parameters are a different thing and live here, in :meth:`PolicyParameters.get_params` /
:meth:`PolicyParameters.set_params`.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import NotFittedError, ParameterError
from ..primitives import (
    DMP,
    CartesianDMP,
    ModifiedDMP,
    PeriodicCartesianDMP,
    QuaternionDMP,
    RhythmicDMP,
    TransientRhythmicDMP,
)

__all__ = ["ParameterBlock", "PolicyParameters"]

_VECTOR_GOAL = (DMP, ModifiedDMP, RhythmicDMP, TransientRhythmicDMP)
_SCALAR_TAU = (DMP, ModifiedDMP, RhythmicDMP, TransientRhythmicDMP, QuaternionDMP)


@dataclass(frozen=True)
class ParameterBlock:
    """One entry of the layout: ``theta[start:stop]`` is ``name`` of shape ``shape``."""

    name: str
    start: int
    stop: int
    shape: tuple[int, ...]


def _weight_holders(primitive: Any) -> list[tuple[str, Any]]:
    if isinstance(primitive, CartesianDMP):
        return [("position.weights", primitive.position),
                ("orientation.weights", primitive.orientation)]
    if isinstance(primitive, PeriodicCartesianDMP):
        return [("primitive.weights", primitive.primitive_)]
    if hasattr(type(primitive), "_fitted_attr") and hasattr(primitive, "weights_"):
        return [("weights", primitive)]
    raise ParameterError(
        f"no policy-parameter view for {type(primitive).__name__}; use a fitted DMP, "
        "ModifiedDMP, RhythmicDMP, TransientRhythmicDMP, QuaternionDMP, CartesianDMP or "
        "PeriodicCartesianDMP (a JoinedModifiedDMP: view each of its segments)")


class PolicyParameters:
    """Flat parameter vector of a fitted primitive (layout in the module docstring).

    Parameters
    ----------
    primitive : Primitive
        A fitted primitive; :meth:`set_params` writes into it (copy it first to keep it).
    goal : bool, default False
        Append the goal ``goal_`` (D,) to the vector (vector-goal primitives only).
    tau : bool, default False
        Append the duration ``tau_`` (s) (bounded below by ``tau_min``).
    lower, upper : float or array-like, shape (P,), optional
        Bounds of the vector; samples are clipped into them before a rollout. Default
        ``-inf`` / ``+inf``, and ``tau >= tau_min``.
    tau_min : float, default 1e-3
        Lower bound of ``tau`` (s).
    """

    def __init__(self, primitive: Any, goal: bool = False, tau: bool = False,
                 lower: ArrayLike | float | None = None, upper: ArrayLike | float | None = None,
                 tau_min: float = 1e-3) -> None:
        if not hasattr(primitive, "is_fitted"):
            _weight_holders(primitive)                 # raises the "no view" ParameterError
        if not primitive.is_fitted:
            raise NotFittedError(f"the {type(primitive).__name__} is not fitted; fit it "
                                 "before viewing its policy parameters")
        self.primitive = primitive
        self.goal, self.tau = bool(goal), bool(tau)
        blocks, start = [], 0
        for name, holder in _weight_holders(primitive):
            n, d = holder.weights_.shape
            blocks.append(ParameterBlock(name, start, start + n * d, (d, n)))
            start += n * d
        if self.goal:
            if not isinstance(primitive, _VECTOR_GOAL):
                raise ParameterError(f"goal=True: {type(primitive).__name__} has no vector goal "
                                     "to learn; use goal=False")
            d = primitive.goal_.shape[0]
            blocks.append(ParameterBlock("goal", start, start + d, (d,)))
            start += d
        if self.tau:
            if not isinstance(primitive, _SCALAR_TAU):
                raise ParameterError(f"tau=True is not supported for {type(primitive).__name__}; "
                                     "use tau=False")
            blocks.append(ParameterBlock("tau", start, start + 1, ()))
            start += 1
        self.layout: tuple[ParameterBlock, ...] = tuple(blocks)
        self.size = start
        self.lower = self._bound(lower, -np.inf, "lower")
        self.upper = self._bound(upper, np.inf, "upper")
        if self.tau:
            self.lower[-1] = max(self.lower[-1], float(tau_min))
        if np.any(self.lower > self.upper):
            raise ParameterError("lower must be <= upper in every entry")

    def _bound(self, value, default: float, name: str) -> np.ndarray:
        if value is None:
            return np.full(self.size, default)
        arr = np.broadcast_to(np.asarray(value, dtype=float), np.shape(value) or ())
        if arr.ndim == 0:
            return np.full(self.size, float(arr))
        if arr.shape != (self.size,):
            raise ParameterError(f"{name} must be a scalar or have shape ({self.size},) "
                                 f"(the parameter vector), got {arr.shape}")
        if np.any(np.isnan(arr)):
            raise ParameterError(f"{name} contains NaN")
        return arr.astype(float).copy()

    # ------------------------------------------------------------------ vector
    def get_params(self) -> np.ndarray:
        """The current parameter vector ``theta``, shape (P,)."""
        parts = [holder.weights_.T.ravel() for _, holder in _weight_holders(self.primitive)]
        if self.goal:
            parts.append(np.asarray(self.primitive.goal_, dtype=float))
        if self.tau:
            parts.append(np.array([float(self.primitive.tau_)]))
        return np.concatenate(parts).astype(float)

    def check(self, theta: ArrayLike, name: str = "theta") -> np.ndarray:
        """``theta`` as a finite float vector of shape (P,), or a :class:`ParameterError`."""
        arr = np.asarray(theta, dtype=float)
        if arr.shape != (self.size,):
            raise ParameterError(f"{name} must have shape ({self.size},) (layout: "
                                 f"{[b.name for b in self.layout]}), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name} contains non-finite values")
        return arr

    def set_params(self, theta: ArrayLike) -> Any:
        """Write ``theta`` (P,) into the primitive (clipped to the bounds); return it."""
        theta = np.clip(self.check(theta), self.lower, self.upper)
        for block, (_, holder) in zip(self.layout, _weight_holders(self.primitive)):
            d, n = block.shape
            w = np.ascontiguousarray(theta[block.start:block.stop].reshape(d, n).T)
            holder.weights_ = w
            if hasattr(holder, "_chart"):            # QuaternionDMP keeps its chart's weights
                holder._chart.weights_ = w
        for block in self.layout:
            if block.name == "goal":
                self.primitive.goal_ = theta[block.start:block.stop].copy()
            elif block.name == "tau":
                self.primitive.tau_ = float(theta[block.start])
        return self.primitive

    def with_params(self, theta: ArrayLike) -> Any:
        """A copy of the primitive carrying ``theta``; the viewed primitive is unchanged."""
        view = copy.copy(self)
        view.primitive = copy.deepcopy(self.primitive)
        return view.set_params(theta)

    def clip(self, samples: np.ndarray) -> np.ndarray:
        """Samples (K, P) projected into the bounds."""
        return np.clip(samples, self.lower, self.upper)

    @property
    def weights_only(self) -> bool:
        """True when the vector holds the weights of a single block and nothing else."""
        return len(self.layout) == 1 and self.layout[0].name == "weights"

    def weight_batch(self, samples: np.ndarray) -> np.ndarray:
        """The weight part of samples (K, P) as the (K, D, N) array of ``rollout_batch``."""
        block = self.layout[0]
        return samples[:, block.start:block.stop].reshape((samples.shape[0],) + block.shape)
