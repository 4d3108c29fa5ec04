"""ETDRK4 integrator kernel of :class:`~motorbase.agents.SpringPair` around the exact DMP flows.

The linear DMP part with its known (cubic-hold) input is integrated exactly
(:mod:`motorbase.core.lti`); the coupling ``N(y)`` enters by the exponential Runge-Kutta scheme
ETDRK4 (Cox & Matthews 2002, J. Comput. Phys. 176, eqs. 26-29). See the
:mod:`motorbase.agents.spring_pair` docstring for the model and measured accuracy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.lti import discretize, van_loan_chain
from ._kinks import kink_increments

if TYPE_CHECKING:
    from ._plan import AgentPlan


def _etd_weights(alpha: float, beta: float, h: float) -> dict[str, Any]:
    """Exact flows for h and h/2 and the ETDRK4 weights ``h phi_j(A h) b`` (Cox & Matthews 2002).

    ``"inputs"`` (6, 4) maps ``[u_k, u'_k, u_k+1, u'_k+1]`` of a step to the input increments of
    the full step and of both half steps (rows: full y, z; first half y, z; second half y, z).
    The half steps use the cubic Hermite interpolant's mid-step value and slope
    ``u_m = (u_k + u_k+1)/2 + h (u'_k - u'_k+1)/8``, ``u'_m = 3 (u_k+1 - u_k)/(2h) - (u'_k + u'_k+1)/4``.
    """
    full = discretize(alpha, beta, 1.0, h, "cubic")
    half = discretize(alpha, beta, 1.0, h / 2, "cubic")
    a_h = np.array([[0.0, 1.0], [-alpha * beta, -alpha]]) * h
    _, p1, p2, p3 = van_loan_chain(a_h, np.array([0.0, h]), 2)   # h phi_1, h phi_2, h phi_3
    eye = np.eye(4)
    mid = np.array([0.5, 0.5, h / 8, -h / 8])
    dmid = np.array([-1.5 / h, 1.5 / h, -0.25, -0.25])
    g = lambda d, a, b, da, db: (np.outer(d.g0, a) + np.outer(d.g1, b) + np.outer(d.h0, da)
                                 + np.outer(d.h1, db))
    inputs = np.vstack([g(full, eye[0], eye[1], eye[2], eye[3]),
                        g(half, eye[0], mid, eye[2], dmid), g(half, mid, eye[1], dmid, eye[3])])
    inputs = inputs[:, [0, 2, 1, 3]]            # columns in the order u_k, u'_k, u_k+1, u'_k+1
    return {"full": full.Ad, "half": half.Ad, "inputs": inputs, "q": half.acc_zoh,
            "wu": p1 - 3 * p2 + 4 * p3, "wab": 2 * p2 - 4 * p3, "wc": 4 * p3 - p2}


def _flow(ad: np.ndarray, y, z, v):
    return ad[0, 0] * y + ad[0, 1] * z + v[0], ad[1, 0] * y + ad[1, 1] * z + v[1]


def _stack_inputs(p1: AgentPlan, p2: AgentPlan, alpha: float, beta: float) -> np.ndarray:
    """Known inputs and their rates of both agents, shape (T, 2 [u, u'], B', 2 [agent], n)."""
    parts = []
    for pair in zip(p1.inputs(alpha, beta), p2.inputs(alpha, beta)):
        a, b = (x[:, None] if x.ndim == 2 else x for x in pair)
        parts.append(np.stack(np.broadcast_arrays(a, b), axis=2))
    return np.stack(parts, axis=1)


def _etd_step(w, coupling, k: int, y, z, v, coef):
    """One ETDRK4 step (Cox & Matthews 2002, eqs. 26-29) around the exact linear flows.

    ``v`` (6, B', 2, n): input increments of the full step and both half steps; ``coef`` the
    interaction coefficients held over the step. Returns ``y, z`` at ``t_k+1`` and ``N(y_k)``
    with its parts.
    """
    h, q, half = coupling.dt, w["q"], w["half"]
    first = coupling(y, coef, k * h)
    n_n = first[0]
    yh, zh = _flow(half, y, z, v[2:4])
    ya, za = yh + q[0] * n_n, zh + q[1] * n_n
    n_a = coupling(ya, coef, (k + 0.5) * h)[0]
    n_b = coupling(yh + q[0] * n_a, coef, (k + 0.5) * h)[0]
    yc = _flow(half, ya, za, v[4:6])[0] + q[0] * (2.0 * n_b - n_n)
    n_c = coupling(yc, coef, (k + 1) * h)[0]
    yf, zf = _flow(w["full"], y, z, v[0:2])
    wu, wab, wc = w["wu"], w["wab"], w["wc"]
    mid = n_a + n_b
    return (yf + wu[0] * n_n + wab[0] * mid + wc[0] * n_c,
            zf + wu[1] * n_n + wab[1] * mid + wc[1] * n_c, first)


def _integrate(w, p1, p2, alpha, beta, y, z, coupling, n_steps):
    """Time loop over the ETDRK4 steps; returns the recorded arrays with time first."""
    ud = _stack_inputs(p1, p2, alpha, beta)
    flat, step_shape = ud.reshape(n_steps, 2, -1), (6,) + ud.shape[2:]
    shape = (n_steps,) + y.shape
    ys, zs, ua_rec, ui_rec = np.empty(shape), np.empty(shape), np.zeros(shape), np.zeros(shape)
    spring = np.zeros((n_steps, y.shape[0], y.shape[-1]))
    ys[0], zs[0] = y, z
    kinked: dict[int, list] = {}
    for a, plan in enumerate((p1, p2)):          # steps across a kink of an agent's input
        for kink in plan.kinks:
            kinked.setdefault(kink.k, []).append((a, kink))
    for k in range(n_steps - 1):
        v = (w["inputs"] @ flat[k:k + 2].reshape(4, -1)).reshape(step_shape)
        for a, kink in kinked.get(k, ()):
            v[:, :, a] = kink_increments(kink, alpha, beta, coupling.dt, ud[k:k + 2, 0, :, a],
                                         ud[k:k + 2, 1, :, a])
        coef = coupling.coefficients(k)
        y, z, (_, spring[k], ua, acc) = _etd_step(w, coupling, k, y, z, v, coef)
        _record(k, ua, acc, coef, ua_rec, ui_rec)
        coupling.check_step(ys[k], y, k * coupling.dt)
        ys[k + 1], zs[k + 1] = y, z
        if coupling.term is not None:
            coupling.term.observe(k, y, coupling.spring(y, (k + 1) * coupling.dt))
    last = n_steps - 1
    coef = coupling.coefficients(last)
    _, spring[last], ua, acc = coupling(y, coef, last * coupling.dt)
    _record(last, ua, acc, coef, ua_rec, ui_rec)
    return ys, zs, spring, ua_rec, ui_rec


def _record(k, ua, acc, coef, ua_rec, ui_rec) -> None:
    if ua is not None:
        ua_rec[k] = ua
    rho, offset = coef
    if rho is not None:
        ui_rec[k] = rho * acc
    if offset is not None:
        ui_rec[k] += offset
