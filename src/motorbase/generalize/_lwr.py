"""Locally weighted regression from task queries to output vectors (spec 1.4).

For a query q (Ude, Gams, Asfour & Morimoto 2010, IEEE T-RO 26(5), eqs. 9-12)::

    a_k(q) = exp(-d_k^2),   d_k^2 = sum_l (q_kl - q_l)^2 / sigma_l^2
    B      = (X^T A X + lam I)^-1 X^T A Z,   A = diag(a_k)
    Z(q)   = e_0^T B                     (the local model's value at q)

Row k of X is the local polynomial basis in ``u_k = (q_k - q) / h`` (``h``: the reference
spacing :func:`default_bandwidth`, so the model does not depend on the query units):
``[1, u_k]`` for ``degree=1`` (the paper's local linear model; the same affine fit as
``[q_k, 1]``, better conditioned) and ``[1, u_k, u_kl u_kj (l <= j)]`` for ``degree=2``
(local quadratic, Cleveland & Devlin 1988, JASA 83(403):596-610).
``lam = ridge * trace(X^T A X)``.

Bandwidth [DES]: given explicitly, ``sigma`` is used as is. By default it is chosen by
leave-one-out cross-validation (Hastie, Tibshirani & Friedman 2009, *The Elements of
Statistical Learning*, sec. 7.10) over ``sigma_l = c_l h_l``, every ``c_l`` on the log-spaced
grid :data:`BANDWIDTH_FACTORS` = 2^(3 .. -2 in steps of -1/2). One factor per query dimension,
so a dimension along which the outputs change abruptly (e.g. a different route) gets a narrow
kernel and a smooth one a wide kernel::

    CV(sigma) = 1/K sum_k sum_c (Z_kc - Z^(-k)_c(q_k))^2 / s_c^2

``Z^(-k)(q_k)`` is the prediction at example k's query with example k left out (its weight
set to zero, everything else as in ``predict``; exact, no leverage approximation); ``s_c`` are
output scales (``output_scale``; default 1, i.e. the outputs' own units). The full product
grid is searched when it has at most :data:`MAX_GRID` points (m <= 2), otherwise coordinate
descent from the best isotropic factor. The smallest CV wins; exact ties go to the candidate
searched first (wider kernels first), so the choice is deterministic. At ``c = 1/4`` a
neighbour one spacing away weighs ``e^-16``: the narrow end is the nearest-neighbour regime.
At ``c = 8`` the fit is practically global.

Exactness: outputs that are polynomials of degree <= ``degree`` in q are reproduced exactly
as long as the examples that weigh much more than the ridge determine the local polynomial
(m + 1 affinely independent ones for degree 1), i.e. for kernels about as wide as the example
spacing or wider; the ridge's bias is ~1e-8 for degree 1 and up to ~1e-6 for degree 2 (its
u^4 terms make X^T A X worse conditioned). A much narrower kernel sees only the nearest
example; the ridge then sets the slopes to zero (nearest-example prediction).

Caveat of leave-one-out on a grid of queries: a left-out grid point always has neighbours
on its own row, so the criterion cannot see how a kernel that is narrow across rows
interpolates *between* rows; it picks one only when that predicts the rows better.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..core.trajectory import as_finite_array
from ..core.validation import as_float
from ..errors import ParameterError

__all__ = ["BANDWIDTH_FACTORS", "MAX_GRID", "LocallyWeightedRegression", "default_bandwidth"]

#: Multipliers ``c`` of the reference spacing searched by leave-one-out (wide to narrow).
BANDWIDTH_FACTORS = tuple(float(2.0 ** e) for e in np.arange(3.0, -2.01, -0.5))
#: Largest product grid searched exhaustively; beyond it, coordinate descent.
MAX_GRID = 256
_CV_RIDGE = 1e-12       # ridge floor while cross-validating (a left-out fit can be singular)
_CHUNK = 4e6            # float64 values per batch of candidate smoothers (C K K P)


def default_bandwidth(queries: np.ndarray) -> np.ndarray:
    """Per-dimension mean nearest-neighbour distance between distinct query values, (m,).

    On a grid this is the grid spacing; a dimension with a single value gets 1. It is the
    reference spacing ``h`` of :class:`LocallyWeightedRegression`.
    """
    queries = as_finite_array(queries, "queries")
    if queries.ndim != 2 or queries.shape[0] < 1 or queries.shape[1] < 1:
        raise ParameterError(f"queries must have shape (K, m), got {queries.shape}")
    sigma = np.ones(queries.shape[1])
    for l in range(queries.shape[1]):
        values = queries[:, l]
        diff = np.abs(values[:, None] - values[None, :])
        diff[diff <= 1e-12 * max(np.ptp(values), 1e-300)] = np.inf
        nearest = diff.min(axis=1)
        nearest = nearest[np.isfinite(nearest)]
        if nearest.size:
            sigma[l] = float(nearest.mean())
    return sigma


def _n_terms(m: int, degree: int) -> int:
    """Number of local polynomial coefficients P: m + 1, or (m + 1)(m + 2) / 2."""
    return m + 1 if degree == 1 else (m + 1) * (m + 2) // 2


def _design(u: np.ndarray, degree: int) -> np.ndarray:
    """Local polynomial basis of scaled offsets ``u`` (..., m): ``[1, u, u_l u_j (l <= j)]``."""
    cols = [np.ones(u.shape[:-1] + (1,)), u]
    if degree == 2:
        i, j = np.triu_indices(u.shape[-1])
        cols.append(u[..., i] * u[..., j])
    return np.concatenate(cols, axis=-1)


def _smoother(queries: np.ndarray, at: np.ndarray, sigma: np.ndarray, spacing: np.ndarray,
              degree: int, ridge: float, leave_out: bool = False) -> np.ndarray:
    """Weights ``W`` (C, Q, K) of the linear smoother ``Z(at) = W Z`` for C bandwidths.

    ``sigma`` (C, m); ``at`` (Q, m). ``W[c, i] = e_0^T (X^T A X + lam I)^-1 X^T A`` at query i
    with bandwidth c: one batched solve of ``G v = e_0`` (``G`` is symmetric). With
    ``leave_out`` (``at`` = the training queries), example k gets weight 0 at query k.
    """
    diff = queries[None, :, :] - at[:, None, :]                          # (Q, K, m)
    d2 = np.einsum("qkl,cl->cqk", diff**2, 1.0 / sigma**2)               # (C, Q, K)
    if leave_out:
        d2[:, np.arange(at.shape[0]), np.arange(at.shape[0])] = np.inf
    a = np.exp(-(d2 - d2.min(axis=2, keepdims=True)))                    # scale-free weights
    x = _design(diff / spacing, degree)                                  # (Q, K, P)
    xa = a[..., None] * x                                                # (C, Q, K, P)
    gram = np.swapaxes(xa, 2, 3) @ x                                     # (C, Q, P, P)
    lam = ridge * np.trace(gram, axis1=2, axis2=3)
    gram += lam[..., None, None] * np.eye(x.shape[2])
    e0 = np.zeros(gram.shape[:-1] + (1,))
    e0[..., 0, 0] = 1.0
    v = np.linalg.solve(gram, e0)                    # G^-1 e_0 (G symmetric), (C, Q, P, 1)
    return (xa @ v)[..., 0]


def _as_bandwidth(bandwidth, m: int) -> np.ndarray:
    try:
        sigma = np.broadcast_to(np.asarray(bandwidth, dtype=float), (m,)).copy()
    except (TypeError, ValueError):
        raise ParameterError(f"bandwidth must be a positive number or {m} of them (query "
                             f"units), or None for leave-one-out; got {bandwidth!r}") from None
    if not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
        raise ParameterError(f"bandwidth must be positive and finite per query dimension, "
                             f"got {sigma}")
    return sigma


class LocallyWeightedRegression:
    """Local polynomial regression with Gaussian weights (module docstring for the equations).

    Parameters
    ----------
    bandwidth : float or array-like, shape (m,), optional
        ``sigma_l`` in query units. Default: chosen by leave-one-out cross-validation over
        ``c_l h_l``, ``c_l`` in :data:`BANDWIDTH_FACTORS`, ``h`` = :func:`default_bandwidth`.
    ridge : float, default 1e-8
        Relative ridge: ``lam = ridge * trace(X^T A X)``.
    degree : {1, 2}, default 1
        Local linear (Ude et al. 2010) or local quadratic model.
    output_scale : float or array-like, shape (p,), optional
        ``s_c`` of the cross-validation criterion (positive); default 1 for every output.
        :class:`~motorbase.generalize.Generalizer` passes :func:`lwr_output_scale`.

    Attributes
    ----------
    bandwidth_ : ndarray, shape (m,)
        The kernel widths used (query units).
    spacing_ : ndarray, shape (m,)
        Reference spacing ``h`` (scales the local coordinates and the factor grid).
    cv_score_ : float
        Leave-one-out criterion of ``bandwidth_`` (NaN when given explicitly).
    """

    def __init__(self, bandwidth: float | np.ndarray | None = None, ridge: float = 1e-8,
                 degree: int = 1, output_scale: np.ndarray | None = None) -> None:
        self.bandwidth = bandwidth
        self.ridge = as_float(ridge, "ridge")
        if not np.isfinite(self.ridge) or self.ridge < 0:
            raise ParameterError(f"ridge must be >= 0, got {ridge!r}")
        if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) \
                or degree not in (1, 2):
            raise ParameterError(f"degree must be 1 (local linear) or 2 (local quadratic), "
                                 f"got {degree!r}")
        self.degree = int(degree)
        self.output_scale = output_scale
        if bandwidth is not None:
            _as_bandwidth(bandwidth, np.size(bandwidth))

    def fit(self, queries: np.ndarray, outputs: np.ndarray) -> LocallyWeightedRegression:
        """Store the examples ``queries`` (K, m), ``outputs`` (K, p); choose the bandwidth."""
        self.queries_ = np.asarray(queries, dtype=float)
        self.outputs_ = np.asarray(outputs, dtype=float)
        if not (np.all(np.isfinite(self.queries_)) and np.all(np.isfinite(self.outputs_))):
            raise ParameterError("LWR queries and outputs must be finite (no NaN or inf)")
        k, m = self.queries_.shape
        self.spacing_ = default_bandwidth(self.queries_)
        if self.bandwidth is not None:
            self.bandwidth_, self.cv_score_ = _as_bandwidth(self.bandwidth, m), float("nan")
        elif k < 2:
            self.bandwidth_, self.cv_score_ = self.spacing_.copy(), float("nan")
        else:
            self.bandwidth_, self.cv_score_ = self._cross_validate()
        return self

    # ------------------------------------------------------------ cross-validation
    def _scaled_outputs(self) -> np.ndarray:
        p = self.outputs_.shape[1]
        if self.output_scale is None:
            return self.outputs_
        s = np.broadcast_to(np.asarray(self.output_scale, dtype=float), (p,))
        if not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise ParameterError(f"output_scale must hold {p} positive finite values, "
                                 f"got shape {np.shape(self.output_scale)}")
        return self.outputs_ / s

    def loo_scores(self, factors: np.ndarray) -> np.ndarray:
        """Leave-one-out criterion CV(sigma) of the fitted examples (module docstring).

        Parameters
        ----------
        factors : array-like, shape (C, m) or (m,)
            Bandwidth factors ``c``; ``sigma = factors * spacing_``.

        Returns
        -------
        ndarray, shape (C,)
            ``CV = trace(R S R^T) / K`` with ``R = W_loo - I`` and ``S`` the K x K Gram matrix
            of the scaled outputs, so the cost does not grow with the output length p; inf
            where a left-out fit is not finite.
        """
        factors = np.atleast_2d(np.asarray(factors, dtype=float))
        zs = self._scaled_outputs()
        gram = zs @ zs.T                                                  # (K, K)
        k = gram.shape[0]
        scores = np.empty(factors.shape[0])
        chunk = max(1, int(_CHUNK // (k * k * _n_terms(self.queries_.shape[1], self.degree))))
        for i in range(0, factors.shape[0], chunk):
            sigma = factors[i:i + chunk] * self.spacing_
            w = _smoother(self.queries_, self.queries_, sigma, self.spacing_, self.degree,
                          max(self.ridge, _CV_RIDGE), leave_out=True)
            r = w - np.eye(k)                                             # residual operator
            scores[i:i + chunk] = np.sum((r @ gram) * r, axis=(1, 2)) / k
        return np.where(np.isfinite(scores), np.maximum(scores, 0.0), np.inf)

    def _cross_validate(self) -> tuple[np.ndarray, float]:
        m = self.queries_.shape[1]
        grid = np.asarray(BANDWIDTH_FACTORS)
        if grid.size**m <= MAX_GRID:
            cands = np.array(list(itertools.product(grid, repeat=m)))
            scores = self.loo_scores(cands)
            best = int(np.argmin(scores))                   # first minimum (wider first)
            return cands[best] * self.spacing_, float(scores[best])
        scores = self.loo_scores(np.repeat(grid[:, None], m, axis=1))
        best, score = np.full(m, grid[int(np.argmin(scores))]), float(scores.min())
        improved = True
        while improved:                                     # coordinate descent
            improved = False
            for l in range(m):
                cands = np.repeat(best[None, :], grid.size, axis=0)
                cands[:, l] = grid
                scores = self.loo_scores(cands)
                i = int(np.argmin(scores))
                if scores[i] < score:
                    best, score, improved = cands[i], float(scores[i]), True
        return best * self.spacing_, score

    # --------------------------------------------------------------------- predict
    def predict(self, queries: np.ndarray) -> np.ndarray:
        """Outputs ``Z(q)`` for queries (Q, m); returns (Q, p). One batched solve."""
        q = np.asarray(queries, dtype=float)
        try:
            w = _smoother(self.queries_, q, self.bandwidth_[None, :], self.spacing_,
                          self.degree, self.ridge)[0]
        except np.linalg.LinAlgError:
            raise ParameterError(
                f"the local fit is singular (ridge={self.ridge}): fewer examples with weight "
                f"than the {_n_terms(q.shape[1], self.degree)} coefficients of the degree-"
                f"{self.degree} model; use ridge > 0 or a wider bandwidth") from None
        return w @ self.outputs_
