"""Gaussian weight distributions of the probabilistic primitives (ProMP, ProDMP).

One place for the linear-Gaussian algebra both primitives need:

* :func:`fit_weight_gaussian` -- mean and shrunk covariance of per-demonstration weight vectors;
* :func:`observation_covariance` -- the noise covariance of K observations, checked PD;
* :func:`condition_gaussian` -- Gaussian conditioning on linear observations (Kalman update);
* :func:`sample_gaussian` -- batched draws;
* :func:`covariance_root` -- a symmetric square root of a PSD matrix;
* :func:`gaussian_log_likelihood` -- log density of a whole trajectory (Woodbury).

References: Paraschos, Daniel, Peters, Neumann, "Probabilistic Movement Primitives", NIPS 2013,
eqs. (5)-(7) (conditioning), and "Using probabilistic movement primitives in robotics",
Autonomous Robots 42:529-551, 2018, eqs. (19)-(21) (learning) and (31)-(33) (conditioning).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg.lapack import dpotrf, dtrtrs

from ..errors import ParameterError
from ._promp_checks import obs_array

__all__ = [
    "condition_gaussian",
    "condition_on_observations",
    "covariance_root",
    "fit_weight_gaussian",
    "observation_covariance",
    "sample_gaussian",
]

_REL_FLOOR = 1e-10   # variance floor relative to the mean weight variance


def fit_weight_gaussian(weights: np.ndarray, prior_strength: float,
                        groups: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Mean and covariance of weight vectors with an inverse-Wishart-style shrinkage prior.

    ``mu = mean_i w_i`` and, with the scatter ``S = sum_i (w_i - mu)(w_i - mu)^T`` of the
    ``n`` demonstrations and the prior scale ``Psi0 = diag(S / n)`` (floored),

        Sigma = (S + kappa Psi0) / (n + kappa)

    -- the posterior mean of an inverse-Wishart prior on Sigma with scale ``kappa Psi0`` and
    ``kappa`` pseudo-observations (Gelman et al., Bayesian Data Analysis, 3rd ed., sec. 3.6;
    the empirical diagonal target of Ledoit & Wolf 2004). ``kappa = 0`` is the maximum
    likelihood estimate (Paraschos et al. 2018, eq. 21), singular when ``n - 1 < P``; any
    ``kappa > 0`` keeps the variances and shrinks the correlations by ``n / (n + kappa)``.

    Parameters
    ----------
    weights : ndarray, shape (n, P)
        One weight vector per demonstration.
    prior_strength : float
        ``kappa >= 0``.
    groups : int
        Number of equal blocks of ``P`` (one per dimension) whose variance floors are set
        separately (``1e-10`` x the block's mean variance, or of the overall one if a block
        has none).

    Returns
    -------
    mean : ndarray, shape (P,)
    cov : ndarray, shape (P, P)

    Raises
    ------
    ParameterError
        ``kappa = 0`` and the scatter is singular (fewer demonstrations than weights + 1).
    """
    w = np.asarray(weights, dtype=float)
    n, p = w.shape
    mean = w.mean(axis=0)
    centred = w - mean
    scatter = centred.T @ centred
    if prior_strength == 0.0:
        cov = scatter / n
        eig = np.linalg.eigvalsh(cov)
        if n - 1 < p or eig[0] <= 1e-12 * max(float(eig[-1]), 1e-300):
            raise ParameterError(
                f"the weight covariance of {n} demonstrations is singular ({p} weights need "
                f"at least {p + 1} demonstrations for maximum likelihood); set "
                "prior_strength > 0 (e.g. 1.0) or give more demonstrations")
        return mean, cov
    var = np.diag(scatter) / n
    blocks = var.reshape(groups, -1)
    overall = float(var.mean())
    block_mean = blocks.mean(axis=1, keepdims=True)
    floor = _REL_FLOOR * np.where(block_mean > 0, block_mean, overall if overall > 0 else 1.0)
    psi0 = np.maximum(blocks, floor).ravel()
    cov = scatter.copy()
    cov[np.diag_indices(p)] += prior_strength * psi0
    cov /= n + prior_strength
    return mean, cov


def observation_covariance(cov: ArrayLike | None, n_obs: int, n_dims: int, name: str,
                           default: float) -> np.ndarray:
    """Block-diagonal noise covariance (K D, K D) of K observations of D values.

    ``cov`` is ``None`` (``default`` x identity), a scalar variance, an array (D,) of
    variances, a (D, D) matrix shared by all observations or a (K, D, D) stack; each block
    must be symmetric positive definite.
    """
    size = n_obs * n_dims
    if cov is None:
        return np.eye(size) * default
    try:
        c = np.asarray(cov, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be numeric, got {cov!r}") from None
    if not np.all(np.isfinite(c)):
        raise ParameterError(f"{name} contains non-finite values")
    if c.ndim == 0:
        if c <= 0:
            raise ParameterError(f"{name} = {float(c)!r} is not positive definite; give a "
                                 "variance > 0")
        return np.eye(size) * float(c)
    if c.shape == (n_dims,):
        c = np.diag(c)
    if c.shape == (n_dims, n_dims):
        c = np.broadcast_to(c, (n_obs, n_dims, n_dims))
    if c.shape != (n_obs, n_dims, n_dims):
        raise ParameterError(f"{name} must be a scalar, shape ({n_dims},), ({n_dims}, {n_dims}) "
                             f"or ({n_obs}, {n_dims}, {n_dims}); got {np.shape(cov)}")
    asym = np.abs(c - np.swapaxes(c, 1, 2)).max(axis=(1, 2)) > 1e-10 * np.abs(c).max(axis=(1, 2))
    if asym.any():
        k = int(np.argmax(asym))
        raise ParameterError(f"{name}[{k}] is not symmetric: {c[k].tolist()}")
    try:
        np.linalg.cholesky(c)
    except np.linalg.LinAlgError:
        k = int(np.argmin(np.linalg.eigvalsh(c)[:, 0]))
        raise ParameterError(
            f"{name}[{k}] is not positive definite (eigenvalues "
            f"{np.linalg.eigvalsh(c[k]).round(12).tolist()}); give variances > 0") from None
    out = np.zeros((n_obs, n_dims, n_obs, n_dims))
    idx = np.arange(n_obs)
    out[idx, :, idx, :] = c
    return out.reshape(size, size)


def condition_gaussian(mean: np.ndarray, cov: np.ndarray, design: np.ndarray,
                       target: np.ndarray, noise: np.ndarray,
                       offset: np.ndarray | None = None,
                       design_cov: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Condition ``w ~ N(mean, cov)`` on ``target = design w + offset + e``, ``e ~ N(0, noise)``.

    Paraschos et al. 2013, eqs. (5)-(7) with all via-points stacked in ``design``::

        L      = Sigma H^T (noise + H Sigma H^T)^-1
        mu'    = mu + L (y* - offset - H mu)
        Sigma' = Sigma - L H Sigma

    Parameters
    ----------
    mean : ndarray, shape (P,); cov : ndarray, shape (P, P)
    design : ndarray, shape (M, P)
        Stacked observation rows ``H``.
    target : ndarray, shape (M,)
    noise : ndarray, shape (M, M) (PD) or (M,) (its diagonal, > 0)
    offset : ndarray, shape (M,), optional
    design_cov : ndarray, shape (M, P), optional
        ``H Sigma`` if already computed.

    Returns
    -------
    mean, cov : the conditioned Gaussian. With ``S = U^T U`` (Cholesky) and
        ``G = U^-T H Sigma``: ``L H Sigma = G^T G`` and ``L r = G^T U^-T r``, so the new
        covariance ``Sigma - G^T G`` is symmetric by construction.
    """
    hs = design @ cov if design_cov is None else design_cov          # (M, P)
    innovation_cov = hs @ design.T
    if noise.ndim == 1:
        innovation_cov.flat[::innovation_cov.shape[0] + 1] += noise
    else:
        innovation_cov += noise
    factor, info = dpotrf(innovation_cov, lower=0, clean=1, overwrite_a=1)   # S = U^T U
    if info != 0:
        raise ParameterError("the observations are degenerate (their predicted covariance is "
                             "singular); give a positive observation variance cov")
    m, p = hs.shape
    rhs = np.empty((m, p + 1), order="F")        # [H Sigma | residual], solved by U^T at once
    rhs[:, :p] = hs
    np.subtract(target, design @ mean, out=rhs[:, p])
    if offset is not None:
        rhs[:, p] -= offset
    solved, info = dtrtrs(factor, rhs, lower=0, trans=1, overwrite_b=1)
    if info != 0:  # pragma: no cover - only on invalid arguments
        raise np.linalg.LinAlgError(f"dtrtrs failed with info = {info}")
    g = solved[:, :p]                             # G = U^-T H Sigma: L H Sigma = G^T G
    new_mean = mean + solved[:, p] @ g
    new_cov = cov - g.T @ g                       # symmetric by construction (syrk)
    return new_mean, new_cov


def _noise_of(value_cov: ArrayLike | None, n_obs: int, n_dims: int, name: str,
              default: float) -> np.ndarray:
    """Diagonal (K D,) for ``None`` or a scalar variance, else the full matrix."""
    if value_cov is None:
        return np.full(n_obs * n_dims, default)
    if np.ndim(value_cov) == 0:
        try:
            var = float(value_cov)
        except (TypeError, ValueError):
            raise ParameterError(f"{name} must be numeric, got {value_cov!r}") from None
        if not np.isfinite(var) or var <= 0:
            raise ParameterError(f"{name} = {var!r} is not positive definite; give a "
                                 "variance > 0")
        return np.full(n_obs * n_dims, var)
    return observation_covariance(value_cov, n_obs, n_dims, name, default)


def condition_on_observations(mean: np.ndarray, cov: np.ndarray, observations: list,
                              n_obs: int, n_dims: int) -> tuple[np.ndarray, np.ndarray]:
    """Condition on several kinds of observations at once (positions, velocities ...).

    ``observations`` holds ``(design (K D, P), offset (K D,) or None, value (K, D), value_cov,
    name)`` per kind; ``value_cov`` as in :func:`observation_covariance`, default ``1e-10`` x
    the mean predicted variance of that kind (an almost exact via-point). One stacked update
    (:func:`condition_gaussian`).
    """
    if not observations:
        raise ParameterError("condition needs positions y and/or velocities yd at the times t")
    rows, targets, offsets, noises, products = [], [], [], [], []
    for design, offset, value, value_cov, name in observations:
        target = obs_array(value, n_obs, n_dims, name).ravel()
        hs = design @ cov
        predicted = float(np.einsum("ij,ij->", hs, design)) / design.shape[0]
        default = 1e-10 * max(predicted, 1e-20 * (1.0 + float(target @ target) / target.size))
        noises.append(_noise_of(value_cov, n_obs, n_dims, f"{name} covariance", default))
        rows.append(design)
        products.append(hs)
        targets.append(target)
        offsets.append(offset)
    if len(rows) == 1:
        return condition_gaussian(mean, cov, rows[0], targets[0], noises[0], offsets[0],
                                  products[0])
    offsets = [np.zeros(t.size) if o is None else o for o, t in zip(offsets, targets)]
    if all(n.ndim == 1 for n in noises):
        noise = np.concatenate(noises)
    else:
        from scipy.linalg import block_diag

        noise = block_diag(*[np.diag(n) if n.ndim == 1 else n for n in noises])
    return condition_gaussian(mean, cov, np.vstack(rows), np.concatenate(targets), noise,
                              np.concatenate(offsets), np.vstack(products))


def condition_per_dimension(mean: np.ndarray, cov: np.ndarray, rows: np.ndarray,
                            target: np.ndarray, kinds: list) -> tuple[np.ndarray, np.ndarray]:
    """:func:`condition_gaussian` for a block-diagonal design ``H = I_D (x) rows`` (ProMP).

    The same observation rows (J, N) apply to every dimension, so ``H Sigma`` is one batched
    product ``rows @ Sigma[d]`` and ``H Sigma H^T`` one more; ``H`` itself is never formed.
    Observations are ordered dimension-major internally.

    Parameters
    ----------
    mean : ndarray, shape (D N,); cov : ndarray, shape (D N, D N)
    rows : ndarray, shape (J, N)
        Basis rows of all observations (e.g. K position rows, then K velocity rows).
    target : ndarray, shape (J, D)
    kinds : list of (n_rows, value_cov, name)
        Consecutive groups of ``rows`` with their noise argument (as
        :func:`observation_covariance`; default ``1e-10`` x the group's mean predicted
        variance).
    """
    n_rows, n_basis = rows.shape
    n_dims = target.shape[1]
    p = cov.shape[0]
    hs = (rows @ cov.reshape(n_dims, n_basis, p)).reshape(n_dims * n_rows, p)    # (d, j) rows
    innovation = (hs.reshape(-1, n_basis) @ rows.T).reshape(n_dims * n_rows, n_dims * n_rows)
    diag = innovation.flat[::n_dims * n_rows + 1].reshape(n_dims, n_rows)
    noises, start, full = [], 0, False
    for count, value_cov, name in kinds:
        predicted = float(diag[:, start:start + count].mean())
        default = 1e-10 * max(predicted, 1e-300)
        noise = _noise_of(value_cov, count, n_dims, name, default)       # (k, d) order
        full = full or noise.ndim == 2
        noises.append(noise)
        start += count
    if not full:
        noise = np.concatenate(noises).reshape(n_rows, n_dims).T.ravel()
        innovation.flat[::n_dims * n_rows + 1] += noise
    else:
        from scipy.linalg import block_diag

        block = block_diag(*[np.diag(n) if n.ndim == 1 else n for n in noises])   # (j, d)
        order = (np.arange(n_rows)[None, :] * n_dims + np.arange(n_dims)[:, None]).ravel()
        innovation += block[np.ix_(order, order)]
    factor, info = dpotrf(innovation, lower=0, clean=1, overwrite_a=1)
    if info != 0:
        raise ParameterError("the observations are degenerate (their predicted covariance is "
                             "singular); give a positive observation variance cov")
    rhs = np.empty((n_dims * n_rows, p + 1), order="F")
    rhs[:, :p] = hs
    predicted_mean = rows @ mean.reshape(n_dims, n_basis).T                      # (J, D)
    rhs[:, p] = (target - predicted_mean).T.ravel()
    solved, info = dtrtrs(factor, rhs, lower=0, trans=1, overwrite_b=1)
    if info != 0:  # pragma: no cover - only on invalid arguments
        raise np.linalg.LinAlgError(f"dtrtrs failed with info = {info}")
    g = solved[:, :p]
    return mean + solved[:, p] @ g, cov - g.T @ g


def covariance_root(cov: np.ndarray) -> np.ndarray:
    """``R`` with ``R R^T = cov`` for a symmetric PSD ``cov`` (eigen-decomposition, negative
    rounding eigenvalues set to 0), shape (P, P)."""
    vals, vecs = np.linalg.eigh(cov)
    return vecs * np.sqrt(np.clip(vals, 0.0, None))


def sample_gaussian(mean: np.ndarray, cov: np.ndarray, n: int,
                    seed: int | np.random.Generator | None) -> np.ndarray:
    """``n`` draws of ``N(mean, cov)``, shape (n, P), from one batch of standard normals."""
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ParameterError(f"n must be a positive integer, got {n!r}")
    rng = np.random.default_rng(seed)
    eps = rng.standard_normal((int(n), mean.size))
    return mean + eps @ covariance_root(cov).T


def gaussian_log_likelihood(phi: np.ndarray, y: np.ndarray, mean_w: np.ndarray,
                            cov_w: np.ndarray, noise_var: np.ndarray) -> float:
    """``log N(vec y; A mu, A Sigma A^T + R)`` for ``A = I_D (x) phi``, ``R = diag(noise) (x) I_T``.

    With ``Sigma = B B^T`` (eigen root): ``log det C = log det R + log det(I + B^T A^T R^-1 A B)``
    and ``r^T C^-1 r = r^T R^-1 r - s^T (I + B^T A^T R^-1 A B)^-1 s``, ``s = B^T A^T R^-1 r``.
    """
    n_steps, d = y.shape
    n = phi.shape[1]
    resid = y - phi @ mean_w.reshape(d, n).T                        # (T, D)
    gram = phi.T @ phi                                                 # (N, N)
    inv_noise = 1.0 / noise_var
    root = covariance_root(cov_w)                                      # (D N, D N)
    blocks = root.reshape(d, n, -1)                                    # per-dimension rows
    inner = np.eye(root.shape[1])
    s = np.zeros(root.shape[1])
    proj = phi.T @ resid                                               # (N, D)
    for k in range(d):
        inner += inv_noise[k] * blocks[k].T @ gram @ blocks[k]
        s += inv_noise[k] * blocks[k].T @ proj[:, k]
    _sign, logdet_inner = np.linalg.slogdet(inner)
    quad = float(np.sum(resid**2 * inv_noise)) - float(s @ np.linalg.solve(inner, s))
    logdet = n_steps * float(np.sum(np.log(noise_var))) + logdet_inner
    return -0.5 * (quad + logdet + n_steps * d * np.log(2.0 * np.pi))
