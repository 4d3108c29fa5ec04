"""Integrator kernels of :class:`~motorbase.primitives.quaternion_dmp.QuaternionDMP`.

The Lie-group step of the orientation DMP (Ude, Nemec, Petric, Morimoto 2014, ICRA; derivation
and error orders in the :mod:`motorbase.primitives.quaternion_dmp` docstring)::

    [y + rho, eta_{k+1}] = Ad [y, eta_k] + v_k + w_ramp U_k,    q_{k+1} = exp(rho/2) * q_k

:func:`chart_step_constants` (the step's scalars), :func:`chart_step` (numpy kernel for a batch),
:func:`_chart_rollout` (the batch time loop) and :func:`_scalar_step` (plain-float kernel of one
member, used by a single rollout and :class:`~motorbase.primitives.QuaternionDMPRunner`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..core.quaternion import quat_error, quat_from_rotvec, quat_multiply, right_jacobian_inv

if TYPE_CHECKING:
    from ..core.lti import SpringDamperDiscretization

__all__ = ["chart_step", "chart_step_constants"]


def chart_step_constants(disc: SpringDamperDiscretization, stiffness: float) -> tuple:
    """Scalars of one step (``stiffness = alpha_z beta_z``): ``Ad - I`` row 0, ``Ad`` row 1,
    ramp weights, velocity/acceleration hold weights, ``stiffness dt / tau``."""
    ad = disc.Ad
    ramp = disc.g1 + (disc.h0 + disc.h1) / disc.dt      # exact response to a 0 -> U ramp input
    return tuple(float(c) for c in (ad[0, 0] - 1.0, ad[0, 1], ad[1, 0], ad[1, 1], ramp[0],
                                    ramp[1], disc.vel_zoh[0], disc.vel_zoh[1], disc.acc_zoh[0],
                                    disc.acc_zoh[1], stiffness * disc.dt / disc.tau))


def chart_step(consts: tuple, e: np.ndarray, eta: np.ndarray, v0: np.ndarray, v1: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """One integrator step for a batch, shapes (..., 3): return ``rho`` and ``eta_{k+1}``.

    ``v0``, ``v1``: the DMP's input increments of this step; apply ``q <- exp(rho/2) * q``.
    """
    a00m1, a01, a10, a11, r0, r1, _, _, _, _, gain = consts
    ramp_u = -gain * right_jacobian_inv(e, eta, minus_identity=True)
    rho = -a00m1 * e + a01 * eta + v0 + r0 * ramp_u
    return rho, -a10 * e + a11 * eta + v1 + r1 * ramp_u



def _chart_rollout(consts: tuple, q0: np.ndarray, eta0: np.ndarray, goal: np.ndarray,
                   v: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Batch time loop of :func:`chart_step`: ``q`` (n, B, 4) and ``eta`` (n, B, 3).

    ``q0``, ``goal`` (B, 4); ``eta0`` (B, 3); ``v`` (n - 1, 2, B, 3) the DMP's input increments.
    """
    q = np.empty((n,) + q0.shape)
    eta = np.empty((n,) + eta0.shape)
    q[0], eta[0] = q0, eta0
    for k in range(n - 1):
        rho, eta[k + 1] = chart_step(consts, quat_error(goal, q[k]), eta[k], v[k, 0], v[k, 1])
        q[k + 1] = quat_multiply(quat_from_rotvec(rho), q[k])
    return q, eta


def _scalar_step(consts: tuple, q: tuple, g: tuple, eta: tuple, v0, v1, c_v=None, c_a=None):
    """:func:`chart_step` plus the quaternion update, in Python floats (one member).

    Returns ``(q_{k+1}, eta_{k+1})`` as tuples; ``c_v``, ``c_a``: held coupling or None.
    """
    a00m1, a01, a10, a11, r0, r1, vv0, vv1, va0, va1, gain = consts
    qw, qx, qy, qz = q
    gw, gx, gy, gz = g
    pw = gw * qw + gx * qx + gy * qy + gz * qz            # p = g * conj(q), then w >= 0
    px = -gw * qx + gx * qw - gy * qz + gz * qy
    py = -gw * qy + gx * qz + gy * qw - gz * qx
    pz = -gw * qz - gx * qy + gy * qx + gz * qw
    if pw < 0.0:
        pw, px, py, pz = -pw, -px, -py, -pz
    nu = math.sqrt(px * px + py * py + pz * pz)
    f = 2.0 * (math.atan2(nu, pw) / nu) if nu > 0.0 else 0.0
    ex, ey, ez = f * px, f * py, f * pz                    # e = 2 log(p)
    hx, hy, hz = eta if c_v is None else (eta[0] + c_v[0], eta[1] + c_v[1], eta[2] + c_v[2])
    a2 = ex * ex + ey * ey + ez * ez
    a = math.sqrt(a2)
    coef = 1.0 / 12.0 + a2 / 720.0 if a < 1e-3 else 1.0 / a2 - 0.5 / (a * math.tan(0.5 * a))
    cx, cy, cz = ey * hz - ez * hy, ez * hx - ex * hz, ex * hy - ey * hx
    dx, dy, dz = ey * cz - ez * cy, ez * cx - ex * cz, ex * cy - ey * cx
    u = (-gain * (0.5 * cx + coef * dx), -gain * (0.5 * cy + coef * dy),
         -gain * (0.5 * cz + coef * dz))
    e, h = (ex, ey, ez), eta
    rho = [-a00m1 * e[i] + a01 * h[i] + v0[i] + r0 * u[i] for i in range(3)]
    eta_next = [-a10 * e[i] + a11 * h[i] + v1[i] + r1 * u[i] for i in range(3)]
    for c, w0, w1 in ((c_v, vv0, vv1), (c_a, va0, va1)):
        if c is not None:
            rho = [rho[i] + w0 * c[i] for i in range(3)]
            eta_next = [eta_next[i] + w1 * c[i] for i in range(3)]
    sx, sy, sz = 0.5 * rho[0], 0.5 * rho[1], 0.5 * rho[2]  # exp(rho/2) * q
    th = math.sqrt(sx * sx + sy * sy + sz * sz)
    s = math.sin(th) / th if th > 0.0 else 1.0
    ew, sx, sy, sz = math.cos(th), s * sx, s * sy, s * sz
    q_next = (ew * qw - sx * qx - sy * qy - sz * qz, ew * qx + sx * qw + sy * qz - sz * qy,
              ew * qy - sx * qz + sy * qw + sz * qx, ew * qz + sx * qy - sy * qx + sz * qw)
    return q_next, tuple(eta_next)
