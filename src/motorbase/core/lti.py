"""Exact discretisation of the DMP transformation system and its fast rollout.

The transformation system of every primitive in motorbase is the linear
spring-damper (Ijspeert et al. 2013, eq. 2.1)::

    tau * dz/dt = alpha * (beta * (g - y) - z) + f(t) + c_a(t)
    tau * dy/dt = z + c_v(t)

with state ``x = [y, z]`` (``z = tau * dy/dt`` when ``c_v = 0``) and, per degree of freedom,
the known input ``u(t) = alpha * beta * g(t) + f(t)``. In matrix form
``dx/dt = A x + b u + b_a c_a + b_v c_v`` with ``A = [[0, 1], [-alpha beta, -alpha]] / tau``,
``b = b_a = [0, 1] / tau`` and ``b_v = [1, 0] / tau``.

Over a step ``h`` the solution is ``x(t+h) = e^{Ah} x(t) + int_0^h e^{A(h-s)} b u(t+s) ds``.
The input is represented over each step by its cubic Hermite interpolant through the
values and time derivatives at both ends (``hold="cubic"``, local error O(h^5), global
O(h^4)), or linearly (``hold="linear"``, first-order hold). The integrals are computed
once, exactly, from the matrix exponential of an augmented (Van Loan) matrix, so::

    x_{k+1} = Ad x_k + g0 u_k + g1 u_{k+1} + h0 u'_k + h1 u'_{k+1}

Coupling inputs ``c_a``, ``c_v`` are held constant over a step (zero-order hold).
If the input is itself a cubic polynomial over each step the update is exact.

A whole rollout is then a linear recurrence with known input, which by the
Cayley--Hamilton theorem (``Ad^2 = tr(Ad) Ad - det(Ad) I``) reduces to one second-order
IIR filter per state component, run by ``scipy.signal.lfilter`` over all degrees of
freedom (and batch members) at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.signal import lfilter

from ..errors import ParameterError
from .validation import as_positive

__all__ = ["SpringDamperDiscretization", "HOLDS", "discretize", "van_loan_chain", "expm_small"]

HOLDS = ("cubic", "linear")


def expm_small(matrix: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small dense matrix by scaling and squaring of its Taylor series.

    The matrix is scaled by ``2^-s`` until its 1-norm is at most 1/2, the exponential is summed
    to degree 16 (truncation error below ``0.5^17 / 17! ~ 2e-20`` relative), then squared ``s``
    times (Higham 2005, SIAM J. Matrix Anal. Appl. 26(4), section 2). Used instead of
    ``scipy.linalg.expm`` for the 6x6 Van Loan matrices because LAPACK's solve inside SciPy's
    Pade step stalls for milliseconds on a busy multi-threaded BLAS; this is a few dozen
    6x6 products. A test holds it equal to ``scipy.linalg.expm`` to 1e-12 relative.
    """
    a = np.asarray(matrix, dtype=float)
    norm = float(np.abs(a).sum(axis=0).max())
    squarings = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    a = a / 2.0**squarings
    term = np.eye(a.shape[0])
    result = term.copy()
    for k in range(1, 17):
        term = term @ a / k
        result += term
    for _ in range(squarings):
        result = result @ result
    return result


def van_loan_chain(a_h: np.ndarray, b_h: np.ndarray, order: int) -> list[np.ndarray]:
    """Return ``[Ad, G_0 .. G_order]`` with ``G_j = int_0^1 e^{A h (1-s)} b h s^j / j! ds``.

    Time is in units of the step (``s = t/h``), so every block is O(1) and the matrix
    exponential is well conditioned even for small steps.
    """
    n = a_h.shape[0]
    m = order + 1
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a_h
    big[:n, n] = b_h
    for j in range(order):
        big[n + j, n + j + 1] = 1.0
    e = expm_small(big)
    return [e[:n, :n]] + [e[:n, n + j].copy() for j in range(m)]


@dataclass(frozen=True)
class SpringDamperDiscretization:
    """Discrete-time matrices of the spring-damper transformation system for one step.

    Parameters
    ----------
    alpha, beta : float
        Spring-damper gains (``alpha > 0``, ``beta > 0``; ``beta = alpha/4`` is critical damping).
    tau : float
        Temporal scaling constant (s).
    dt : float
        Step (s).
    hold : {"cubic", "linear"}
        How the known input is represented within a step (see module docstring).

    Attributes
    ----------
    Ad : ndarray, shape (2, 2)
        ``exp(A dt)``.
    g0, g1, h0, h1 : ndarray, shape (2,)
        Weights of ``u_k``, ``u_{k+1}``, ``u'_k``, ``u'_{k+1}`` (``u'`` in input units per second).
    acc_zoh, vel_zoh : ndarray, shape (2,)
        Zero-order-hold weights of acceleration- and velocity-level coupling inputs.
    """

    alpha: float
    beta: float
    tau: float
    dt: float
    hold: str = "cubic"

    def __post_init__(self) -> None:
        for name in ("alpha", "beta", "tau", "dt"):
            as_positive(getattr(self, name), name)
        if self.hold not in HOLDS:
            raise ParameterError(f"hold must be one of {HOLDS}, got {self.hold!r}")
        h = self.dt
        a_h = np.array([[0.0, 1.0], [-self.alpha * self.beta, -self.alpha]]) * (h / self.tau)
        b_acc = np.array([0.0, 1.0]) * (h / self.tau)
        b_vel = np.array([1.0, 0.0]) * (h / self.tau)
        ad, c0, c1, c2, c3 = van_loan_chain(a_h, b_acc, 3)
        if self.hold == "cubic":
            g0 = c0 - 6.0 * c2 + 12.0 * c3
            g1 = 6.0 * c2 - 12.0 * c3
            h0 = h * (c1 - 4.0 * c2 + 6.0 * c3)
            h1 = h * (-2.0 * c2 + 6.0 * c3)
        else:
            g0, g1 = c0 - c1, c1
            h0 = h1 = np.zeros(2)
        vel = van_loan_chain(a_h, b_vel, 0)[1]
        for name, value in (("Ad", ad), ("g0", g0), ("g1", g1), ("h0", h0), ("h1", h1),
                            ("acc_zoh", c0), ("vel_zoh", vel)):
            value = np.array(value)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ inputs
    def input_terms(self, u: np.ndarray, du: np.ndarray) -> np.ndarray:
        """Per-step input increments ``v_k``, shape ``(T-1, 2) + u.shape[1:]``.

        Parameters
        ----------
        u : ndarray, shape (T, ...)
            Input samples (units of ``tau * dz/dt``).
        du : ndarray, shape (T, ...)
            Their time derivatives (input units per second); ignored for ``hold="linear"``.
        """
        u = np.asarray(u, dtype=float)
        du = np.asarray(du, dtype=float)
        v = np.empty((u.shape[0] - 1, 2) + u.shape[1:])
        for c in (0, 1):
            vc = v[:, c]
            np.multiply(u[:-1], self.g0[c], out=vc)
            vc += self.g1[c] * u[1:]
            if self.hold == "cubic":
                vc += self.h0[c] * du[:-1]
                vc += self.h1[c] * du[1:]
        return v

    def _step_taps(self, c: int) -> tuple[np.ndarray, np.ndarray]:
        """FIR taps on ``(u_k, u_{k+1}, u_{k+2})`` and on ``du`` of ``v_{k+1} + (Ad - tr I) v_k``."""
        m = self.Ad - np.trace(self.Ad) * np.eye(2)
        taps = []
        for a, b in ((self.g0, self.g1), (self.h0, self.h1)):
            taps.append(np.array([m[c] @ a, a[c] + m[c] @ b, b[c]]))
        return taps[0], taps[1]

    # -------------------------------------------------------------- simulation
    def simulate(self, x0: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Run ``x_{k+1} = Ad x_k + v_k`` for all k at once.

        Parameters
        ----------
        x0 : ndarray, shape (2, ...)
            Initial state ``[y, z]``.
        v : ndarray, shape (T-1, 2, ...)
            Input increments from :meth:`input_terms` (plus any held coupling).

        Returns
        -------
        x : ndarray, shape (T, 2, ...)
            States at every step, ``x[0] = x0``.

        Notes
        -----
        Each component obeys ``x_{k+2} = tr x_{k+1} - det x_k + v_{k+1} + (Ad - tr I) v_k``
        (Cayley--Hamilton), filtered with ``scipy.signal.lfilter`` along the time axis.
        """
        x0 = np.asarray(x0, dtype=float)
        v = np.asarray(v, dtype=float)
        n = v.shape[0] + 1
        out = np.empty((n,) + x0.shape)
        out[0] = x0
        if n == 1:
            return out
        ad = self.Ad
        out[1, 0] = ad[0, 0] * x0[0] + ad[0, 1] * x0[1] + v[0, 0]
        out[1, 1] = ad[1, 0] * x0[0] + ad[1, 1] * x0[1] + v[0, 1]
        if n == 2:
            return out
        m = ad - np.trace(ad) * np.eye(2)
        for c in (0, 1):
            e = v[1:, c] + m[c, 0] * v[:-1, 0]
            e += m[c, 1] * v[:-1, 1]
            out[2:, c] = self._recurrence(e, out[0, c], out[1, c])
        return out

    def _recurrence(self, e: np.ndarray, x0: np.ndarray, x1: np.ndarray) -> np.ndarray:
        """Solve ``x_{k+2} = tr x_{k+1} - det x_k + e_k`` for ``k >= 0`` given ``x0, x1``."""
        ad = self.Ad
        tr = ad[0, 0] + ad[1, 1]
        det = ad[0, 0] * ad[1, 1] - ad[0, 1] * ad[1, 0]
        zi = np.stack([tr * x1 - det * x0, -det * x1])
        filtered, _ = lfilter([1.0], [1.0, -tr, det], e, axis=0, zi=zi)
        return filtered

    def positions(self, x0: np.ndarray, u: np.ndarray, du: np.ndarray) -> np.ndarray:
        """Position component only of the rollout driven by ``(u, du)``, shape ``(T,) + u.shape[1:]``.

        Equivalent to ``simulate(x0, input_terms(u, du))[:, 0]`` with fewer temporaries: the
        filter input is a 3-tap FIR of ``u`` and ``du`` (see :meth:`simulate`).
        """
        u = np.asarray(u, dtype=float)
        du = np.asarray(du, dtype=float)
        x0 = np.asarray(x0, dtype=float)
        n = u.shape[0]
        out = np.empty(u.shape)
        out[0] = x0[0]
        if n == 1:
            return out
        ad = self.Ad
        v0 = self.g0[0] * u[0] + self.g1[0] * u[1]
        if self.hold == "cubic":
            v0 = v0 + self.h0[0] * du[0] + self.h1[0] * du[1]
        out[1] = ad[0, 0] * x0[0] + ad[0, 1] * x0[1] + v0
        if n == 2:
            return out
        tu, tdu = self._step_taps(0)
        e = tu[0] * u[:-2]
        e += tu[1] * u[1:-1]
        e += tu[2] * u[2:]
        if self.hold == "cubic":
            e += tdu[0] * du[:-2]
            e += tdu[1] * du[1:-1]
            e += tdu[2] * du[2:]
        out[2:] = self._recurrence(e, out[0], out[1])
        return out

    def state_transition_powers(self, n: int) -> np.ndarray:
        """``Ad^k`` for ``k = 0 .. n-1``, shape (n, 2, 2) (free response to unit initial states)."""
        v = np.zeros((n - 1, 2, 2))
        return self.simulate(np.eye(2), v)


@lru_cache(maxsize=256)
def discretize(alpha: float, beta: float, tau: float, dt: float,
               hold: str = "cubic") -> SpringDamperDiscretization:
    """Memoised :class:`SpringDamperDiscretization` (instances are immutable)."""
    return SpringDamperDiscretization(float(alpha), float(beta), float(tau), float(dt), hold)
