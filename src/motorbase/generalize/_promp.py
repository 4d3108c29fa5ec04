"""Contextual ProMP generalisation: condition a joint Gaussian over (weights, duration, query).

Paraschos, Daniel, Peters, Neumann, NIPS 2013, sec. 2.2 ("context" variables): the example
movements' ProMP weights ``w_k`` (ridge least squares on the normalised instants
``s_j``, :class:`motorbase.ProMP` basis), their durations ``T_k`` and task queries ``q_k``
are stacked into ``v_k = [w_k; T_k; q_k]`` and modelled jointly as ``N(mu, Sigma)``.
The prediction for a new query ``q*`` is the conditional Gaussian

    mu_a|q    = mu_a + Sigma_aq Sigma_qq^-1 (q* - mu_q)
    Sigma_a|q = Sigma_aa - Sigma_aq Sigma_qq^-1 Sigma_qa

(2013, eqs. 5-7 with an exact observation of ``q``): with the maximum-likelihood covariance
(``prior_strength = 0``, the default) the mean is the least-squares linear regression of
the movement on the query, exact when the movements depend linearly on it; the covariance
gives the predictive uncertainty of every output.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve

from ..core.validation import as_float, as_int
from ..errors import ParameterError
from ..primitives._fitting import ridge_factor, solve_factored
from ..primitives._gaussian import fit_weight_gaussian
from ..primitives._promp_checks import check_prior
from ..primitives.promp import ProMP

__all__ = ["ContextualProMPOutputs"]


class ContextualProMPOutputs:
    """Output model of ``Generalizer(method="promp")`` (module docstring for the equations).

    Parameters
    ----------
    n_basis : int, default 20
        ProMP kernels per dimension (at most ``M - 1``).
    prior_strength : float, default 0.0
        Covariance shrinkage pseudo-count (0: maximum likelihood, the linear regression).
    ridge : float, default 1e-8
        Relative ridge of the per-example weight fit.
    """

    def __init__(self, n_basis: int = 20, prior_strength: float = 0.0, ridge: float = 1e-8) -> None:
        self.n_basis = as_int(n_basis, "n_basis", 2)
        self.prior_strength = check_prior(prior_strength)
        self.ridge = as_float(ridge, "ridge")
        if not 0.0 <= self.ridge < np.inf:
            raise ParameterError(f"ridge must be a finite number >= 0, got {self.ridge:g}")

    def fit(self, queries: np.ndarray, outputs: np.ndarray, n_dims: int) -> ContextualProMPOutputs:
        """Learn the joint Gaussian from queries (K, m) and output rows (K, M n + 1)."""
        k, m = queries.shape
        if k < 2:
            raise ParameterError("method='promp' needs at least 2 examples")
        n_samples = (outputs.shape[1] - 1) // n_dims
        n_basis = min(self.n_basis, n_samples - 1)
        promp = ProMP(n_basis=max(n_basis, 2))
        phi = promp.basis_functions(np.linspace(0.0, 1.0, n_samples))[0]        # (M, N)
        positions = outputs[:, :-1].reshape(k, n_samples, n_dims)
        factor = ridge_factor(phi, self.ridge)
        weights = np.stack([solve_factored(phi, factor, p).T.ravel() for p in positions])
        joint = np.column_stack([weights, outputs[:, -1], queries])
        if self.prior_strength > 0:
            mean, cov = fit_weight_gaussian(joint, self.prior_strength)
        else:
            mean = joint.mean(axis=0)
            cov = np.cov(joint.T, bias=True).reshape(joint.shape[1], joint.shape[1])
        q = slice(joint.shape[1] - m, None)
        cov_qq = cov[q, q] + 1e-12 * np.trace(cov[q, q]) / m * np.eye(m)
        try:
            factor_q = cho_factor(cov_qq, lower=True)
        except LinAlgError:
            raise ParameterError("the example queries do not vary in every query dimension; "
                                 "give examples that span the query space") from None
        a = slice(0, joint.shape[1] - m)
        self.gain_ = cho_solve(factor_q, cov[q, a]).T                          # (A, m)
        self.mean_a_, self.mean_q_ = mean[a], mean[q]
        self.cov_a_ = cov[a, a] - self.gain_ @ cov[q, a]
        self.phi_, self.n_dims_ = phi, n_dims
        return self

    def _to_outputs(self, a: np.ndarray) -> np.ndarray:
        n = self.phi_.shape[1]
        w = a[:, :-1].reshape(a.shape[0], self.n_dims_, n)
        positions = np.einsum("jn,qdn->qjd", self.phi_, w)
        return np.column_stack([positions.reshape(a.shape[0], -1), a[:, -1]])

    def predict(self, queries: np.ndarray, return_std: bool = False):
        """Mean outputs (Q, M n + 1); with ``return_std`` their predictive std (Q, M n + 1)."""
        a = self.mean_a_ + (queries - self.mean_q_) @ self.gain_.T
        mean = self._to_outputs(a)
        if not return_std:
            return mean
        n, d = self.phi_.shape[1], self.n_dims_
        var = np.empty(mean.shape[1])
        for k in range(d):
            block = self.cov_a_[k * n:(k + 1) * n, k * n:(k + 1) * n]
            var[k:-1:d] = np.einsum("jn,jn->j", self.phi_ @ block, self.phi_)
        var[-1] = self.cov_a_[-1, -1]
        std = np.sqrt(np.clip(var, 0.0, None))
        return mean, np.broadcast_to(std, mean.shape).copy()
