"""Unit quaternions: vectorised product, conjugate, exp/log maps, sign handling, slerp.

Convention (used everywhere in motorbase)
-----------------------------------------
* A quaternion is an array ``q = [w, x, y, z]`` whose **scalar part comes first**; batches
  have shape ``(..., 4)``. (scipy's ``Rotation`` is scalar-*last*; use :func:`to_rotation`
  and :func:`from_rotation` to cross over.)
* Hamilton product, active rotations: a unit quaternion rotates a vector by
  ``v' = q * (0, v) * conj(q)``; ``p * q`` applies ``q`` first, then ``p``.
* Angular velocities are in the **world (spatial) frame**: ``dq/dt = 1/2 (0, omega) * q``.
* The maps of Ude et al. (2014, ICRA, "Orientation in Cartesian space dynamic movement
  primitives", eqs. 15-16): for ``q = v + u`` (``v`` scalar, ``u`` in R^3) and ``r`` in R^3::

      log(q) = arccos(v) u / |u|    (0 if u = 0)          -> R^3
      exp(r) = cos|r| + sin|r| r / |r|   (1 if r = 0)     -> unit quaternion

  so ``exp(theta/2 n)`` is the rotation by ``theta`` about the unit axis ``n`` and
  ``2 log(q)`` is the rotation vector (axis times angle) of ``q``.
* ``q`` and ``-q`` are the same rotation (double cover). :func:`canonicalize` picks the
  representative with ``w >= 0``; :func:`make_continuous` flips signs along a sequence so
  neighbours have a non-negative dot product.

All functions are pure numpy, broadcast over leading axes, and never renormalise their
input silently; :func:`as_unit_quaternions` validates and normalises user data.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError

__all__ = [
    "angular_velocity",
    "as_unit_quaternions",
    "canonicalize",
    "cross",
    "from_rotation",
    "make_continuous",
    "quat_conjugate",
    "quat_error",
    "quat_exp",
    "quat_from_rotvec",
    "quat_log",
    "quat_multiply",
    "right_jacobian_inv",
    "rotation_angle",
    "rotvec_from_quat",
    "sampled_angular_velocity",
    "slerp",
    "to_rotation",
]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product ``a x b`` over the last axis (shape (..., 3)); faster than ``np.cross``."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def quat_multiply(p: ArrayLike, q: ArrayLike) -> np.ndarray:
    """Hamilton product ``p * q``, shapes (..., 4) broadcast.

    ``(p_w + p_v) * (q_w + q_v) = p_w q_w - p_v . q_v + p_w q_v + q_w p_v + p_v x q_v``.
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, pv = p[..., :1], p[..., 1:]
    qw, qv = q[..., :1], q[..., 1:]
    w = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    v = pw * qv + qw * pv + cross(pv, qv)
    return np.concatenate([w, v], axis=-1)


def quat_conjugate(q: ArrayLike) -> np.ndarray:
    """Conjugate ``conj(v + u) = v - u`` (the inverse of a unit quaternion), shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def quat_exp(r: ArrayLike) -> np.ndarray:
    """``exp(r) = cos|r| + sin|r| r/|r|`` (Ude et al. 2014, eq. 16); ``r`` (..., 3) -> (..., 4).

    The result has unit norm to rounding for every finite ``r`` (``sin|r|/|r|`` by
    ``np.sinc``, so ``r -> 0`` is smooth).
    """
    r = np.asarray(r, dtype=float)
    angle = np.sqrt(np.sum(r * r, axis=-1, keepdims=True))
    return np.concatenate([np.cos(angle), np.sinc(angle / np.pi) * r], axis=-1)


def quat_log(q: ArrayLike) -> np.ndarray:
    """``log(v + u) = arccos(v) u/|u|`` (0 for ``u = 0``; Ude et al. 2014, eq. 15), (..., 4) -> (..., 3).

    Computed as ``atan2(|u|, v) u/|u|``, which equals ``arccos(v) u/|u|`` for unit ``q`` and
    stays accurate near the identity, where ``arccos`` loses half the digits.
    """
    q = np.asarray(q, dtype=float)
    u = q[..., 1:]
    norm_u = np.sqrt(np.sum(u * u, axis=-1, keepdims=True))
    positive = norm_u > 0.0
    factor = np.where(positive, np.arctan2(norm_u, q[..., :1]) / np.where(positive, norm_u, 1.0),
                      0.0)
    return factor * u


def quat_from_rotvec(r: ArrayLike) -> np.ndarray:
    """Unit quaternion of the rotation vector ``r`` (axis times angle, rad): ``exp(r/2)``."""
    return quat_exp(0.5 * np.asarray(r, dtype=float))


def rotvec_from_quat(q: ArrayLike) -> np.ndarray:
    """Rotation vector ``2 log(q)`` of the shortest representative (angle in ``[0, pi]``)."""
    return 2.0 * quat_log(canonicalize(q))


def quat_error(goal: ArrayLike, q: ArrayLike) -> np.ndarray:
    """Rotation vector ``2 log(goal * conj(q))`` that rotates ``q`` onto ``goal`` (world frame).

    The sign of ``goal * conj(q)`` is flipped to a non-negative scalar part first, so the
    shortest rotation is returned (angle in ``[0, pi]``) and ``q``, ``-q`` (or ``goal``,
    ``-goal``) give the same error. Shapes (..., 4) broadcast -> (..., 3).
    This is the attractor term of the orientation DMP (Ude et al. 2014, eq. 19).
    """
    return 2.0 * quat_log(canonicalize(quat_multiply(goal, quat_conjugate(q))))


def canonicalize(q: ArrayLike) -> np.ndarray:
    """The representative of ``{q, -q}`` with non-negative scalar part, shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    return np.where(q[..., :1] < 0.0, -q, q)


def make_continuous(q: ArrayLike) -> np.ndarray:
    """Flip signs along axis 0 so that ``q[j] . q[j-1] >= 0`` for all j (first sample kept).

    Parameters
    ----------
    q : array-like, shape (T, ..., 4)
        A sequence of unit quaternions.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[0] < 2:
        return q.copy()
    dots = np.sum(q[1:] * q[:-1], axis=-1, keepdims=True)
    flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=0)
    return np.concatenate([q[:1], q[1:] * flips], axis=0)


def slerp(q0: ArrayLike, q1: ArrayLike, s: ArrayLike, shortest: bool = True) -> np.ndarray:
    """Spherical linear interpolation ``q0 * (conj(q0) * q1)^s`` (Shoemake 1985).

    Parameters
    ----------
    q0, q1 : array-like, shape (..., 4)
        Unit quaternions (``s = 0`` gives ``q0``, ``s = 1`` gives ``q1`` or ``-q1``).
    s : array-like, shape (...)
        Interpolation parameter(s), broadcast against the quaternions' leading axes.
    shortest : bool, default True
        Interpolate along the shorter arc (flip ``q1`` when ``q0 . q1 < 0``).

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions, computed as ``exp(s log(conj(q0) q1)) `` applied to ``q0``.
    """
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    rel = quat_multiply(quat_conjugate(q0), q1)
    if shortest:
        rel = canonicalize(rel)
    s = np.asarray(s, dtype=float)[..., None]
    return quat_multiply(q0, quat_exp(s * quat_log(rel)))


def rotation_angle(p: ArrayLike, q: ArrayLike) -> np.ndarray:
    """Angle (rad, in ``[0, pi]``) of the rotation between ``p`` and ``q``; sign-invariant."""
    rel = quat_multiply(p, quat_conjugate(q))
    norm_v = np.sqrt(np.sum(rel[..., 1:] ** 2, axis=-1))
    return 2.0 * np.arctan2(norm_v, np.abs(rel[..., 0]))


def angular_velocity(q: ArrayLike, qd: ArrayLike) -> np.ndarray:
    """World-frame angular velocity ``omega = 2 vec(dq/dt * conj(q))`` (rad/s), shape (..., 3)."""
    return 2.0 * quat_multiply(qd, quat_conjugate(q))[..., 1:]


def sampled_angular_velocity(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """World-frame angular velocity (rad/s) of sampled orientations by local-chart differences.

    The non-uniform stencil of ``numpy.gradient(edge_order=2)`` applied in the chart of each
    sample, where the sample itself is 0: ``omega_j = a_j 2 log(q_{j-1} q_j^*) + c_j 2 log(q_{j+1}
    q_j^*)``, three-point one-sided formulas at the ends (second order). About a fixed axis this
    is ``numpy.gradient`` of the angle times the axis.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Strictly increasing times (s), ``T >= 3``.
    q : ndarray, shape (T, 4)
        Unit quaternions, sign-continuous.

    Returns
    -------
    ndarray, shape (T, 3)
    """
    dx = np.diff(t)
    omega = np.empty((t.size, 3))
    d1, d2 = dx[:-1, None], dx[1:, None]
    omega[1:-1] = (-d2 / (d1 * (d1 + d2)) * quat_error(q[:-2], q[1:-1])
                   + d1 / (d2 * (d1 + d2)) * quat_error(q[2:], q[1:-1]))
    d1, d2 = dx[0], dx[1]
    omega[0] = ((d1 + d2) / (d1 * d2) * quat_error(q[1], q[0])
                - d1 / (d2 * (d1 + d2)) * quat_error(q[2], q[0]))
    d1, d2 = dx[-2], dx[-1]
    omega[-1] = (d2 / (d1 * (d1 + d2)) * quat_error(q[-3], q[-1])
                 - (d1 + d2) / (d1 * d2) * quat_error(q[-2], q[-1]))
    return omega


def right_jacobian_inv(r: ArrayLike, v: ArrayLike, minus_identity: bool = False) -> np.ndarray:
    """``J_r(r)^-1 v`` for the SO(3) rotation vector ``r`` (..., 3), applied to ``v`` (..., 3).

    ``J_r^-1(r) = I + 1/2 [r]x + (1/a^2 - (1 + cos a)/(2 a sin a)) [r]x^2``, ``a = |r|``, so that
    ``log(Exp(r) Exp(d)) = r + J_r^-1(r) d + O(|d|^2)`` (Sola, Deray, Atchuthan 2018,
    arXiv:1812.01537, eqs. 143-144). The coefficient is evaluated by its series
    ``1/12 + a^2/720`` for small ``a``; valid for ``a < 2 pi``. With ``minus_identity=True``
    return ``(J_r^-1(r) - I) v`` without the cancellation of subtracting ``v`` afterwards.
    """
    r = np.asarray(r, dtype=float)
    v = np.asarray(v, dtype=float)
    a2 = np.sum(r * r, axis=-1, keepdims=True)
    a = np.sqrt(a2)
    small = a < 1e-3
    a_safe = np.where(small, 1.0, a)
    # (1 + cos a) / sin a = cot(a/2)
    coef = np.where(small, 1.0 / 12.0 + a2 / 720.0,
                    1.0 / a_safe**2 - 0.5 / (a_safe * np.tan(0.5 * a_safe)))
    rv = cross(r, v)
    correction = 0.5 * rv + coef * cross(r, rv)
    return correction if minus_identity else v + correction


def as_unit_quaternions(value: ArrayLike, name: str = "q", tol: float = 1e-3,
                        error: type[Exception] = ParameterError) -> np.ndarray:
    """Validate quaternions (..., 4): finite, norm within ``tol`` of 1; return them normalised.

    Samples whose norm deviates from 1 by at most ``tol`` are divided by their norm (this
    removes rounding of stored data); anything further off is not a unit quaternion --
    typically a wrong column order or a different rotation parameterisation -- and raises
    ``error`` naming the first offending index.
    """
    try:
        q = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be numeric quaternions [w, x, y, z], got {value!r}") from None
    if q.ndim == 0 or q.shape[-1] != 4:
        raise error(f"{name} must have shape (..., 4) (quaternions [w, x, y, z]), got {q.shape}")
    if not np.all(np.isfinite(q)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(q))[0])
        raise error(f"{name} contains a non-finite value at index {idx}")
    norm = np.sqrt(np.sum(q * q, axis=-1, keepdims=True))
    bad = np.abs(norm[..., 0] - 1.0) > tol
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise error(
            f"{name}{list(idx)} has norm {float(norm[idx][0]):.6g}, not a unit quaternion "
            f"(tolerance {tol:g}); pass quaternions [w, x, y, z] of norm 1"
        )
    return q / norm


def to_rotation(q: ArrayLike) -> Any:
    """A ``scipy.spatial.transform.Rotation`` from quaternions [w, x, y, z] (..., 4)."""
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(np.concatenate([q[..., 1:], q[..., :1]], axis=-1))


def from_rotation(rotation: Any) -> np.ndarray:
    """Quaternions [w, x, y, z] (..., 4) of a ``scipy.spatial.transform.Rotation``."""
    xyzw = np.asarray(rotation.as_quat(), dtype=float)
    return np.concatenate([xyzw[..., 3:], xyzw[..., :3]], axis=-1)
