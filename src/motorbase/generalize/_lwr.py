"""Locally weighted (linear) regression from task queries to output vectors (spec 1.4).

For a query q (Ude, Gams, Asfour & Morimoto 2010, IEEE T-RO 26(5), eqs. 9-12)::

    a_k(q) = exp(-d_k^2),   d_k^2 = sum_l (q_l - q_kl)^2 / sigma_l^2
    B      = (X^T A X + lam I)^-1 X^T A Z,  X rows [q_k - q, 1],  A = diag(a_k)
    Z(q)   = [0, 1] B                    (the local linear model at q)

Rows of X are centred at q (the same affine model as ``[q_k, 1]``, better conditioned).
Defaults [DES]: ``sigma_l`` = mean nearest-neighbour distance between training queries along
dimension l (distinct values only), ``lam = ridge * trace(X^T A X)``, ``ridge = 1e-8``.

Exactness: outputs that are affine in q are reproduced exactly (to the ridge's 1e-8) as long
as at least m + 1 affinely independent examples weigh much more than the ridge, i.e. for
kernels about as wide as the example spacing or wider. A much narrower kernel sees only the
nearest example; the ridge then sets the slope to zero (nearest-example prediction).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

__all__ = ["LocallyWeightedRegression", "default_bandwidth"]


def default_bandwidth(queries: np.ndarray) -> np.ndarray:
    """Per-dimension mean nearest-neighbour distance between distinct query values, (m,).

    On a grid this is the grid spacing; a dimension with a single value gets 1.
    """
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


class LocallyWeightedRegression:
    """Local linear regression with Gaussian weights (module docstring for the equations).

    Parameters
    ----------
    bandwidth : float or array-like, shape (m,), optional
        ``sigma_l`` in query units; default :func:`default_bandwidth`.
    ridge : float, default 1e-8
        Relative ridge: ``lam = ridge * trace(X^T A X)``.
    """

    def __init__(self, bandwidth: float | np.ndarray | None = None, ridge: float = 1e-8) -> None:
        self.bandwidth = bandwidth
        self.ridge = float(ridge)
        if not np.isfinite(self.ridge) or self.ridge < 0:
            raise ParameterError(f"ridge must be >= 0, got {ridge!r}")

    def fit(self, queries: np.ndarray, outputs: np.ndarray) -> LocallyWeightedRegression:
        """Store the examples: ``queries`` (K, m), ``outputs`` (K, p)."""
        self.queries_ = np.asarray(queries, dtype=float)
        self.outputs_ = np.asarray(outputs, dtype=float)
        m = self.queries_.shape[1]
        if self.bandwidth is None:
            sigma = default_bandwidth(self.queries_)
        else:
            sigma = np.broadcast_to(np.asarray(self.bandwidth, dtype=float), (m,)).copy()
        if not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
            raise ParameterError(f"bandwidth must be positive per query dimension, got {sigma}")
        self.bandwidth_ = sigma
        return self

    def predict(self, queries: np.ndarray) -> np.ndarray:
        """Outputs ``Z(q)`` for queries (Q, m); returns (Q, p). One batched solve."""
        q = np.asarray(queries, dtype=float)
        diff = self.queries_[None, :, :] - q[:, None, :]                 # (Q, K, m)
        d2 = np.sum((diff / self.bandwidth_) ** 2, axis=2)               # (Q, K)
        a = np.exp(-(d2 - d2.min(axis=1, keepdims=True)))                # scale-free weights
        x = np.concatenate([diff, np.ones(diff.shape[:2] + (1,))], axis=2)  # (Q, K, m+1)
        gram = np.einsum("qk,qki,qkj->qij", a, x, x)
        lam = self.ridge * np.trace(gram, axis1=1, axis2=2)
        gram += lam[:, None, None] * np.eye(x.shape[2])
        rhs = np.einsum("qk,qki,kp->qip", a, x, self.outputs_)
        coef = np.linalg.solve(gram, rhs)                                 # (Q, m+1, p)
        return coef[:, -1, :]
