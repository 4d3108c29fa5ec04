"""Potential-field obstacle avoidance for any primitive and for spring-coupled agents.

Obstacles are spheres ``(c, R)`` and axis-aligned boxes ``(c, h)`` (centre, half extents).
For each the signed distance ``s(y)`` to the surface (negative inside) and its gradient, the
outward normal ``n(y)``, are known in closed form. The avoidance acceleration is the negative
gradient of a repulsive potential summed over obstacles, ``u^A(y) = -sum_o grad U(s_o(y))``:

``"gaussian"`` (default; D2.2.1 spec sec. 6.2 [DES], the Gaussian of Kulvicius et al. 2013)
    ``U = A exp(-s_+^2 / (2 sigma^2))``, ``s_+ = max(s, 0)``, so
    ``u^A = (A / sigma^2) s_+ exp(-s_+^2 / (2 sigma^2)) n``. For a point obstacle (``R = 0``) this
    is the spec's ``(A/sigma^2) exp(-|y - o|^2/(2 sigma^2)) (y - o)``. The push is largest at
    ``s = sigma`` (``A/sigma e^{-1/2}``) and vanishes on and inside the surface.
``"firas"`` (Khatib 1986, IJRR 5(1), eq. 16; "FIRAS")
    ``U = eta/2 (1/s - 1/rho0)^2`` for ``s < rho0``, else 0, so
    ``u^A = eta (1/s - 1/rho0) / s^2 n``: zero beyond the influence distance ``rho0``, unbounded at
    the surface. ``s`` is clamped to ``min_distance`` so a state that stepped inside still gets a
    large, finite, outward push.

``A`` (m^2/s^2) and ``eta`` (m^3/s^2) make ``u^A`` an acceleration (m/s^2). At a sphere's centre
the normal is undefined and taken as zero (no push); inside a box the normal is that of the
nearest face. Starting inside an obstacle is refused by :meth:`PotentialField.check_clear`
(:class:`~motorbase.agents.SpringPair` calls it for every agent that has a field).

As a :class:`~motorbase.core.coupling.CouplingTerm` the field returns ``(None, c_a)`` with
``c_a = tau^2 u^A(y)``: a DMP's ``tau dz/dt = ... + c_a`` with ``z = tau dy/dt`` then feels the
physical acceleration ``u^A``. Set ``tau`` to the primitive's temporal scaling.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..core.validation import as_float
from ..errors import ParameterError
from ..primitives._base import as_positive

__all__ = ["POTENTIALS", "Box", "PotentialField", "Sphere"]

POTENTIALS = ("gaussian", "firas")


def _point(value: ArrayLike, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a finite 2-D or 3-D point, got {value!r:.60}"
                             ) from None
    if arr.ndim != 1 or arr.size not in (2, 3) or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be a finite 2-D or 3-D point, got {value!r}")
    return arr


@dataclass(frozen=True)
class Sphere:
    """Spherical (circular in 2-D) obstacle: centre ``center`` (m), radius ``radius >= 0`` (m)."""

    center: np.ndarray
    radius: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point(self.center, "Sphere.center"))
        r = as_float(self.radius, "Sphere.radius")
        if not np.isfinite(r) or r < 0:
            raise ParameterError(f"Sphere.radius must be >= 0, got {self.radius!r}")
        object.__setattr__(self, "radius", r)

    def distance(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance ``s = |y - c| - R`` (m), shape (...), and unit normal, shape (..., n)."""
        rel = y - self.center
        norm = np.sqrt(np.sum(rel * rel, axis=-1))
        normal = rel / np.where(norm > 0, norm, 1.0)[..., None]
        return norm - self.radius, normal


@dataclass(frozen=True)
class Box:
    """Axis-aligned box obstacle: centre ``center`` (m) and positive half extents ``half`` (m)."""

    center: np.ndarray
    half: np.ndarray

    def __post_init__(self) -> None:
        c = _point(self.center, "Box.center")
        try:
            h = np.asarray(self.half, dtype=float)
        except (TypeError, ValueError):
            h = np.full(c.shape, np.nan)
        if h.shape != c.shape or not np.all(np.isfinite(h)) or np.any(h <= 0):
            raise ParameterError(f"Box.half must be {c.size} positive numbers, got "
                                 f"{self.half!r:.60}")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "half", h)

    def distance(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed (Euclidean outside, Chebyshev inside) distance (m) and outward normal.

        Outside, ``s = |max(|y - c| - h, 0)|`` with normal ``sign(y - c) max(q, 0) / s``;
        inside, ``s = max_i (|y_i - c_i| - h_i) < 0`` with the normal of the nearest face.
        """
        rel = y - self.center
        q = np.abs(rel) - self.half
        outside = np.maximum(q, 0.0)
        s_out = np.sqrt(np.sum(outside * outside, axis=-1))
        s_in = np.max(q, axis=-1)
        is_out = s_out > 0
        sign = np.sign(rel)
        n_out = sign * outside / np.where(is_out, s_out, 1.0)[..., None]
        face = np.argmax(q, axis=-1)
        n_in = np.where(rel >= 0, 1.0, -1.0) * (np.arange(q.shape[-1]) == face[..., None])
        return np.where(is_out, s_out, s_in), np.where(is_out[..., None], n_out, n_in)


Obstacle = Sphere | Box


class PotentialField:
    """Repulsive potential field around obstacles (see the module docstring for the equations).

    Parameters
    ----------
    obstacles : sequence of Sphere or Box
        All of one spatial dimension n.
    potential : {"gaussian", "firas"}
        Potential form.
    strength : float, default 1
        ``A`` (gaussian, m^2/s^2) or ``eta`` (firas, m^3/s^2).
    width : float, default 0.05
        ``sigma`` (gaussian) or influence distance ``rho0`` (firas), m.
    min_distance : float, default 1e-3
        Clamp of ``s`` in the FIRAS force (m).
    tau : float, default 1
        Temporal scaling of the primitive it couples into (s): ``c_a = tau^2 u^A``.

    Examples
    --------
    >>> field = PotentialField([Sphere([0.5, 0.0], 0.1)], strength=2.0, width=0.05)
    >>> field.force(np.array([0.65, 0.0])).round(3)
    array([24.261,  0.   ])
    """

    def __init__(self, obstacles: Sequence[Obstacle], potential: str = "gaussian",
                 strength: float = 1.0, width: float = 0.05, min_distance: float = 1e-3,
                 tau: float = 1.0) -> None:
        obstacles = list(obstacles)
        if not obstacles or not all(isinstance(o, (Sphere, Box)) for o in obstacles):
            raise ParameterError("obstacles must be a non-empty sequence of Sphere/Box objects")
        dims = {o.center.size for o in obstacles}
        if len(dims) != 1:
            raise ParameterError(f"obstacles mix spatial dimensions {sorted(dims)}")
        if not isinstance(potential, str) or potential not in POTENTIALS:
            raise ParameterError(f"potential must be one of {POTENTIALS}, got {potential!r}")
        self.obstacles = tuple(obstacles)
        self.n_dims = dims.pop()
        self.potential = potential
        self.strength = as_positive(strength, "strength")
        self.width = as_positive(width, "width")
        self.min_distance = as_positive(min_distance, "min_distance")
        self.tau = as_positive(tau, "tau")

    def __repr__(self) -> str:
        return (f"PotentialField({len(self.obstacles)} obstacles, potential={self.potential!r}, "
                f"strength={self.strength}, width={self.width})")

    def _check(self, y: ArrayLike) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if y.ndim == 0 or y.shape[-1] != self.n_dims:
            raise ParameterError(f"positions must have shape (..., {self.n_dims}), got {y.shape}")
        return y

    def distance(self, y: ArrayLike) -> np.ndarray:
        """Smallest signed distance to any obstacle surface (m), shape ``y.shape[:-1]``."""
        y = self._check(y)
        return np.min([o.distance(y)[0] for o in self.obstacles], axis=0)

    def potential_value(self, y: ArrayLike) -> np.ndarray:
        """``U(y) = sum_o U(s_o(y))`` (m^2/s^2), shape ``y.shape[:-1]``."""
        y = self._check(y)
        total = np.zeros(y.shape[:-1])
        for o in self.obstacles:
            s = o.distance(y)[0]
            if self.potential == "gaussian":
                sp = np.maximum(s, 0.0)
                total = total + self.strength * np.exp(-sp**2 / (2 * self.width**2))
            else:
                sc = np.maximum(s, self.min_distance)
                val = 0.5 * self.strength * (1.0 / sc - 1.0 / self.width) ** 2
                total = total + np.where(s < self.width, val, 0.0)
        return total

    def force(self, y: ArrayLike) -> np.ndarray:
        """Avoidance acceleration ``u^A(y) = -grad U`` (m/s^2), shape of ``y`` (``(..., n)``).

        Vectorised over any leading axes (batch, agents, time).
        """
        y = self._check(y)
        total = np.zeros_like(y)
        for o in self.obstacles:
            s, normal = o.distance(y)
            if self.potential == "gaussian":
                sp = np.maximum(s, 0.0)
                mag = self.strength / self.width**2 * sp * np.exp(-sp**2 / (2 * self.width**2))
            else:
                sc = np.maximum(s, self.min_distance)
                mag = np.where(s < self.width,
                               self.strength * (1.0 / sc - 1.0 / self.width) / sc**2, 0.0)
            total = total + mag[..., None] * normal
        return total

    def check_clear(self, y: ArrayLike, where: str = "start") -> None:
        """Raise ``ParameterError`` if any position in ``y`` (..., n) lies inside an obstacle."""
        s = self.distance(y)
        if np.any(s <= 0):
            idx = tuple(int(i) for i in np.argwhere(np.atleast_1d(s) <= 0)[0])
            raise ParameterError(
                f"{where}: position {np.asarray(y)[idx] if np.ndim(s) else np.asarray(y)} lies "
                f"inside an obstacle (signed distance {np.atleast_1d(s)[idx]:.3g} m); start outside "
                "every obstacle, the repulsion has no useful direction inside")

    def __call__(self, t: float, phase: float, y: np.ndarray,
                 yd: np.ndarray) -> tuple[None, np.ndarray]:
        """:class:`~motorbase.core.coupling.CouplingTerm`: ``(None, tau^2 u^A(y))``."""
        return None, self.tau**2 * self.force(y)
