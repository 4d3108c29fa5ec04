"""Blending and co-activation of ProMPs: a product of their trajectory Gaussians over time.

Paraschos, Daniel, Peters, Neumann, NIPS 2013, sec. 2.3, eqs. 8-10: with activations
``alpha_i(t) >= 0``, the combined distribution of the state at time ``t`` is proportional to
``prod_i N(y; mu_i(t), Sigma_i(t))^{alpha_i(t)}``, a Gaussian with

    Sigma(t)^-1 = sum_i alpha_i(t) Sigma_i(t)^-1,
    mu(t)       = Sigma(t) sum_i alpha_i(t) Sigma_i(t)^-1 mu_i(t).

Blending is a hand-over from one primitive to the next (``alpha_1`` falls while ``alpha_2``
rises); co-activation keeps both active, so the result follows the more certain primitive
where their variances differ (e.g. each was conditioned on its own via-points).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..core.trajectory import Trajectory
from ..errors import ParameterError
from .promp import ProMP

__all__ = ["blend_promps"]


def blend_promps(promps: Sequence[ProMP], activations: Sequence[ArrayLike | Callable] | np.ndarray,
                 duration: float | None = None,
                 n_points: int | None = None) -> tuple[Trajectory, np.ndarray]:
    """Product of the trajectory Gaussians of several ProMPs with time-varying activations.

    Parameters
    ----------
    promps : sequence of P fitted ProMP, all of one dimension D
    activations : array-like, shape (P, T), or P callables ``alpha_i(z)`` of the phase (T,)
        Non-negative; at every time at least one is positive.
    duration : float, optional
        Duration ``T`` (s) of the combined movement; default the first ProMP's.
    n_points : int, optional
        Number of samples; default the first ProMP's step over the duration, or the
        activations' length when they are an array.

    Returns
    -------
    mean : Trajectory
        ``mu(t)`` (T, D) with velocities by finite differences.
    cov : ndarray, shape (T, D, D)
        ``Sigma(t)`` (Paraschos et al. 2013, eq. 10).
    """
    if len(promps) < 1 or not all(isinstance(p, ProMP) for p in promps):
        raise ParameterError("blend_promps needs a sequence of fitted ProMP objects")
    dims = {p.n_dims_ for p in promps}
    if len(dims) != 1:
        raise ParameterError(f"the ProMPs have different dimensions {sorted(dims)}; blend "
                             "primitives of one dimension")
    first = promps[0]
    duration = first.duration_ if duration is None else float(duration)
    fixed = None
    if not any(callable(a) for a in activations):
        fixed = np.asarray(activations, dtype=float)
        if fixed.ndim != 2 or fixed.shape[0] != len(promps):
            raise ParameterError(f"activations must have shape ({len(promps)}, T), got {fixed.shape}")
        n_points = fixed.shape[1]
    probe = first.mean_trajectory(duration=duration, n_points=n_points)
    t = probe.t
    phase = t / duration
    if fixed is None:
        if len(activations) != len(promps):
            raise ParameterError(f"give one activation per ProMP ({len(promps)}), got {len(activations)}")
        fixed = np.stack([np.broadcast_to(np.asarray(a(phase), dtype=float), phase.shape)
                          for a in activations])
    if not np.all(np.isfinite(fixed)) or np.any(fixed < 0):
        raise ParameterError("activations must be finite and non-negative")
    if np.any(fixed.sum(axis=0) <= 0):
        k = int(np.argmax(fixed.sum(axis=0) <= 0))
        raise ParameterError(f"no ProMP is active at t = {t[k]:.4g} s; every time needs an "
                             "activation > 0")
    precision = np.zeros((t.size, probe.n_dims, probe.n_dims))
    weighted = np.zeros((t.size, probe.n_dims))
    for p, alpha in zip(promps, fixed):
        mean = p.mean_at(phase * p.duration_, p.duration_)
        inv = np.linalg.inv(p.cov_trajectory(phase * p.duration_, p.duration_))   # (T, D, D)
        precision += alpha[:, None, None] * inv
        weighted += alpha[:, None] * np.einsum("tde,te->td", inv, mean)
    cov = np.linalg.inv(precision)
    cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
    mean = np.einsum("tde,te->td", cov, weighted)
    return Trajectory(t, mean, meta={"primitive": "blend_promps"}), cov
