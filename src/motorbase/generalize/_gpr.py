"""Gaussian process regression from task queries to output vectors (spec 1.4).

Ude, Gams, Asfour & Morimoto 2010 (IEEE T-RO 26(5), sec. III-B); Rasmussen & Williams
2006, eqs. 2.23-2.24::

    Z(q)   = k(q)^T (K + sigma_n^2 I)^-1 (Z - Zbar) + Zbar
    var(q) = k(q, q) - k(q)^T (K + sigma_n^2 I)^-1 k(q)

with a squared-exponential kernel ``c exp(-sum_l (q_l - q'_l)^2 / (2 l_l^2))`` (one length
scale per query dimension) plus white noise; ``c``, ``l_l`` and ``sigma_n`` maximise the log
marginal likelihood summed over the outputs, each output standardised first
(``normalize_y``). Uses scikit-learn's ``GaussianProcessRegressor`` (extra ``learn``).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from ..core.validation import as_float
from ..errors import MissingExtraError

__all__ = ["GaussianProcessOutputs"]


def _sklearn_gp():
    try:
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
    except ImportError:
        raise MissingExtraError("scikit-learn", "learn",
                                "Gaussian process generalisation (method='gpr')") from None
    return GaussianProcessRegressor, RBF, ConstantKernel, WhiteKernel


class GaussianProcessOutputs:
    """Multi-output GP with one shared kernel (module docstring for the equations).

    Parameters
    ----------
    length_scale : array-like, shape (m,)
        Initial length scales (query units); bounds are 1e-2 .. 1e2 times them.
    kernel : sklearn kernel, optional
        Replaces the default ``ConstantKernel * RBF + WhiteKernel``.
    noise_level : float, default 1e-6
        Initial white-noise variance (of the standardised outputs).
    n_restarts : int, default 0
        Optimiser restarts (seeded by ``random_state``, so fits are deterministic).
    random_state : int, default 0
    """

    def __init__(self, length_scale: np.ndarray, kernel: Any = None, noise_level: float = 1e-6,
                 n_restarts: int = 0, random_state: int = 0) -> None:
        self.length_scale = np.asarray(length_scale, dtype=float)
        self.kernel = kernel
        self.noise_level = as_float(noise_level, "noise_level")
        self.n_restarts = int(n_restarts)
        self.random_state = random_state

    def fit(self, queries: np.ndarray, outputs: np.ndarray) -> GaussianProcessOutputs:
        """Optimise the hyper-parameters on ``queries`` (K, m) and ``outputs`` (K, p)."""
        regressor, rbf, constant, white = _sklearn_gp()
        kernel = self.kernel
        if kernel is None:
            ls = self.length_scale
            kernel = (constant(1.0, (1e-3, 1e3))
                      * rbf(ls, list(zip(1e-2 * ls, 1e2 * ls)))
                      + white(self.noise_level, (1e-12, 1e-1)))
        self.model_ = regressor(kernel=kernel, normalize_y=True,
                                n_restarts_optimizer=self.n_restarts,
                                random_state=self.random_state)
        with warnings.catch_warnings():
            # noise at its lower bound just means the examples are (nearly) noise-free
            warnings.filterwarnings("ignore", message=".*close to the specified lower bound")
            self.model_.fit(queries, outputs)
        return self

    def predict(self, queries: np.ndarray, return_std: bool = False):
        """Mean outputs (Q, p); with ``return_std`` also their standard deviations (Q, p)."""
        if not return_std:
            return np.asarray(self.model_.predict(queries)).reshape(len(queries), -1)
        mean, std = self.model_.predict(queries, return_std=True)
        q = len(queries)
        return np.asarray(mean).reshape(q, -1), np.asarray(std).reshape(q, -1)
