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
freedom (and batch members) at once. ``windowed_positions`` does the same for many inputs
that are non-zero only on short windows (filtering the windows, then copying in the free
decay), ``unit_responses`` gives the responses to a unit start state and a unit input.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import ParameterError
from .validation import as_positive


def lfilter(*args, **kwargs):
    """``scipy.signal.lfilter``, imported on first use: importing ``scipy.signal`` takes
    ~0.5-0.8 s, which every ``motorbase`` command would pay at start-up otherwise."""
    from scipy.signal import lfilter as _lfilter

    return _lfilter(*args, **kwargs)


__all__ = ["SpringDamperDiscretization", "HOLDS", "discretize", "van_loan_chain", "expm_small"]

HOLDS = ("cubic", "linear")
_TAIL_BLOCK = 16   # block length of the free-tail products in windowed_positions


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
    product = np.empty_like(term)
    for k in range(1, 17):                 # term = term @ a / k, without temporaries
        np.matmul(term, a, out=product)
        np.divide(product, k, out=term)
        result += term
    for _ in range(squarings):
        result = result @ result
    return result


def van_loan_chain(a_h: np.ndarray, b_h: np.ndarray, order: int,
                   zoh: tuple[np.ndarray, ...] = ()) -> list[np.ndarray]:
    """Return ``[Ad, G_0 .. G_order, Z_1 ..]`` with ``G_j = int_0^1 e^{A h (1-s)} b h s^j / j! ds``.

    Time is in units of the step (``s = t/h``), so every block is O(1) and the matrix
    exponential is well conditioned even for small steps. Each extra input ``c`` in ``zoh``
    adds its zero-order-hold weight ``Z = int_0^1 e^{A h (1-s)} c ds`` from the same exponential.
    """
    n = a_h.shape[0]
    m = order + 1
    size = n + m + len(zoh)
    big = np.zeros((size, size))
    big[:n, :n] = a_h
    big[:n, n] = b_h
    for j in range(order):
        big[n + j, n + j + 1] = 1.0
    for j, c in enumerate(zoh):
        big[:n, n + m + j] = c
    e = expm_small(big)
    return [e[:n, :n]] + [e[:n, n + j].copy() for j in range(m + len(zoh))]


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
        if not isinstance(self.hold, str) or self.hold not in HOLDS:
            raise ParameterError(f"hold must be one of {HOLDS}, got {self.hold!r}")
        h = self.dt
        a_h = np.array([[0.0, 1.0], [-self.alpha * self.beta, -self.alpha]]) * (h / self.tau)
        b_acc = np.array([0.0, 1.0]) * (h / self.tau)
        b_vel = np.array([1.0, 0.0]) * (h / self.tau)
        ad, c0, c1, c2, c3, vel = van_loan_chain(a_h, b_acc, 3, (b_vel,))
        if self.hold == "cubic":
            g0 = c0 - 6.0 * c2 + 12.0 * c3
            g1 = 6.0 * c2 - 12.0 * c3
            h0 = h * (c1 - 4.0 * c2 + 6.0 * c3)
            h1 = h * (-2.0 * c2 + 6.0 * c3)
        else:
            g0, g1 = c0 - c1, c1
            h0 = h1 = np.zeros(2)
        for name, value in (("Ad", ad), ("g0", g0), ("g1", g1), ("h0", h0), ("h1", h1),
                            ("acc_zoh", c0), ("vel_zoh", vel)):
            value = np.array(value)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        tr = float(ad[0, 0] + ad[1, 1])
        det = float(ad[0, 0] * ad[1, 1] - ad[0, 1] * ad[1, 0])
        object.__setattr__(self, "_char", (tr, det))         # Ad^2 = tr Ad - det I
        taps0 = self._compute_taps(0)
        for value in taps0:
            value.setflags(write=False)
        object.__setattr__(self, "_taps0", taps0)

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
        return self._taps0 if c == 0 else self._compute_taps(c)

    def _compute_taps(self, c: int) -> tuple[np.ndarray, np.ndarray]:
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

    def windowed_positions(self, starts: np.ndarray, u: np.ndarray, du: np.ndarray,
                           n: int) -> np.ndarray:
        """Zero-state position responses to inputs that are non-zero only on short windows.

        Input ``i`` equals ``u[i, j]`` (derivative ``du[i, j]``) at sample ``starts[i] + j``,
        ``0 <= j < W``, and 0 elsewhere; the state starts at 0. The result equals
        ``positions(0, U, dU).T`` for the dense inputs ``U`` (T = ``n``), at a cost of
        ``O(N W)`` filtering plus ``O(N n)`` copying.

        Parameters
        ----------
        starts : ndarray of int, shape (N,)
            First sample of each window, ``0 <= starts[i] <= n - W``.
        u, du : ndarray, shape (N, W)
            Input samples on the windows and their time derivatives (per second).
        n : int
            Number of samples of the responses (``n >= W + 2``).

        Returns
        -------
        ndarray, shape (N, n)
            Positions ``y_k`` of every response (a view with unit column stride).

        Notes
        -----
        On the window the Cayley--Hamilton recurrence of :meth:`simulate`,
        ``y_{k+2} = tr y_{k+1} - det y_k + e_k``, is an IIR filter whose input ``e`` is a 3-tap
        FIR of ``(u, du)``, so one ``lfilter`` with both numerator and denominator gives the
        response past the window (a window at sample 0 also gets the exact start ``y_0 = 0``,
        ``y_1 = v_0``). After that the input is 0 and the response is the free solution
        ``y_{k0+m} = y_{k0+1} p_{m-1} - det y_{k0} p_{m-2}`` (``p`` the impulse response of
        ``1 / (1 - tr q^-1 + det q^-2)``): its value pairs at the starts of blocks of 16 samples
        come from that formula, and the samples inside all blocks from one matrix product
        ``(pairs) @ (2, 16)``.
        """
        starts = np.asarray(starts, dtype=np.intp)
        n_in, width = u.shape
        block = _TAIL_BLOCK
        span = width + block + 1                 # filtered head: window + 2 + up to a block
        n_blocks = -(-(n + block + 1) // block)  # row length n_blocks * block >= starts + span
        tr, det = self._char
        den = [1.0, -tr, det]
        tu, tdu = self._taps0
        cubic = self.hold == "cubic"
        # e_j = sum_l tu_l u_{j-l} + tdu_l du_{j-l} (causal taps: tu reversed), each row zero
        # padded past its window, so one 1-D convolution of the flattened rows does all rows
        padded = np.zeros((n_in, span))
        padded[:, :width] = u
        e = np.convolve(padded.reshape(-1), tu[::-1])[:padded.size]
        if cubic:
            padded[:, :width] = du
            e += np.convolve(padded.reshape(-1), tdu[::-1])[:padded.size]
        e = e.reshape(n_in, span)
        first = np.flatnonzero(starts == 0)
        if first.size:                           # a window at sample 0: e_0 = 0, e_1 = v_0
            a, b = u[first], du[first]
            v0 = self.g0[0] * a[:, 0] + self.g1[0] * a[:, 1]
            if cubic:
                v0 += self.h0[0] * b[:, 0] + self.h1[0] * b[:, 1]
            e[first, 0] = 0.0
            e[first, 1] = v0
        y = lfilter([1.0], den, e, axis=-1)      # y[i, j] = y_{starts_i + j}
        # p: impulse response of 1 / (1 - tr q^-1 + det q^-2); with p_{-1} = 0, p_{-2} = -1/det
        # a free solution is y_{k0+m} = y_{k0+1} p_{m-1} - det y_{k0} p_{m-2}, m >= 0
        impulse = np.zeros(n_blocks * block + 2)
        impulse[2] = 1.0
        p = lfilter([1.0], den, impulse)         # p[m + 2] = p_m, p[0] = p[1] = 0
        # pairs (y_{bB-1}, y_{bB-2}) at every block start b >= b0 of the free region:
        # y_{k0+1} [p_m, p_{m-1}] - det y_{k0} [p_{m-1}, p_{m-2}], m = (b - b0) B (0 for b < b0),
        # as one product in each row's own block frame, then shifted by b0 with a gather
        b0 = (starts + (width + 1 + block)) // block
        local = b0 * block - 2 - starts          # y_{k0} = y[i, local], k0 = b0 B - 2
        rows = np.arange(n_in)
        coef = np.stack([y[rows, local + 1], y[rows, local]], axis=-1)           # (N, 2)
        m = np.arange(n_blocks) * block + 2                                       # p_m index
        table = np.empty((2, n_blocks + 1, 2))   # [y_{k0+1}, y_{k0}] -> block-start pairs
        table[0, 1:, 0], table[0, 1:, 1] = p[m], p[m - 1]
        table[1, 1:, 0], table[1, 1:, 1] = -det * p[m - 1], -det * p[m - 2]
        table[1, 1, 1] = 1.0                     # m = 0: -det p_{-2} = 1 (y_{k0} itself)
        table[:, 0] = 0.0                        # lag "-1": blocks before b0 stay zero
        local_pairs = (coef @ table.reshape(2, -1)).reshape(n_in, n_blocks + 1, 2)
        lags = np.maximum(np.arange(n_blocks) - b0[:, None], -1)
        lags += (rows * (n_blocks + 1) + 1)[:, None]
        pairs = local_pairs.reshape(-1).view(np.complex128)   # one 16-byte item per pair
        pair = pairs[lags.reshape(-1)].view(np.float64).reshape(-1, 2)         # (N nb, 2)
        # inside block b: y_{bB+j} = y_{bB-1} p_{j+1} - det y_{bB-2} p_j, one product for all
        shape = np.stack([p[3:block + 3], -det * p[2:block + 2]])            # (2, B)
        buf = (pair @ shape).reshape(n_in, n_blocks * block)
        heads = np.ndarray((buf.size - span + 1, span), buffer=buf, strides=(8, 8))  # windows
        heads[starts + rows * (n_blocks * block)] = y    # exact filtered heads, row by row
        return buf[:, :n]

    def unit_responses(self, n: int) -> np.ndarray:
        """Positions (n, 3) of the responses to ``y_0 = 1``, to ``z_0 = 1`` and to ``u = 1``.

        Columns: free response from ``x_0 = [1, 0]``, from ``x_0 = [0, 1]``, and the zero-state
        response to a unit constant input (``du = 0``); equal to :meth:`positions` with those
        inputs, from one filter call.
        """
        tr, det = self._char
        tu, _ = self._taps0
        out = np.empty((3, n))
        out[:, 0] = (1.0, 0.0, 0.0)
        if n == 1:
            return out.T
        out[:, 1] = (self.Ad[0, 0], self.Ad[0, 1], self.g0[0] + self.g1[0])
        if n > 2:
            e = np.zeros((3, n - 2))
            e[2] = tu.sum()
            zi = np.stack([tr * out[:, 1] - det * out[:, 0], -det * out[:, 1]], axis=-1)
            out[:, 2:] = lfilter([1.0], [1.0, -tr, det], e, axis=-1, zi=zi)[0]
        return out.T

    def state_transition_powers(self, n: int) -> np.ndarray:
        """``Ad^k`` for ``k = 0 .. n-1``, shape (n, 2, 2) (free response to unit initial states)."""
        v = np.zeros((n - 1, 2, 2))
        return self.simulate(np.eye(2), v)


def discretize(alpha: float, beta: float, tau: float, dt: float,
               hold: str = "cubic") -> SpringDamperDiscretization:
    """Memoised :class:`SpringDamperDiscretization` (instances are immutable)."""
    if not isinstance(hold, str):
        raise ParameterError(f"hold must be one of {HOLDS}, got {hold!r:.60}")
    return _discretize(as_positive(alpha, "alpha"), as_positive(beta, "beta"),
                       as_positive(tau, "tau"), as_positive(dt, "dt"), hold)


@lru_cache(maxsize=256)
def _discretize(alpha: float, beta: float, tau: float, dt: float,
                hold: str) -> SpringDamperDiscretization:
    return SpringDamperDiscretization(alpha, beta, tau, dt, hold)


discretize.cache_clear = _discretize.cache_clear  # type: ignore[attr-defined]
