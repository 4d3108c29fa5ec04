"""Shared fixed point of two spring-coupled DMP agents and its linearised stability.

At the end of a movement (``r_a = g_a``, ``f_a = u^A_a = u^I_a = 0``) the pair of seed eqs.
2.1-2.5 is autonomous (D2.2.1 spec sec. 6.2; Kulvicius et al. 2013 report that it equilibrates
and can be solved analytically). With ``G = |g_1 - g_2|`` and ``e_g = (g_1 - g_2)/G``:

* ``y_1* + y_2* = g_1 + g_2`` -- the midpoint of the goals is preserved;
* ``y_1* - y_2* = L e_g`` with ``L = (m alpha beta G + 2 k d) / (m alpha beta + 2 k)``
  (a stiffness-weighted average of goal separation and rest length; each agent misses its
  goal by ``(G - L)/2`` along ``e_g``).

Linearisation about it (state ``[y_1, y_2, z_1, z_2]``): the spring's Jacobian
``dF^S_1/dy_1 = -K_s``, ``K_s = k (I - (d/L)(I - e e^T))``, decouples into

* centroid ``c = (y_1 + y_2)/2`` (n modes): ``s^2 + alpha s + alpha beta = 0``;
* relative coordinate along ``e`` (1 mode): ``m s^2 + m alpha s + m alpha beta + 2k = 0``;
* relative, transverse (n - 1 modes): ``m s^2 + m alpha s + m alpha beta G / L = 0``
  (``m alpha beta + 2k (1 - d/L) = m alpha beta G/L``).

All stiffnesses are positive for ``k >= 0`` and ``G > 0``, so the fixed point is asymptotically
stable; ``G = 0`` with ``k d > 0`` is degenerate (a circle/sphere of equilibria).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..primitives._base import as_positive

__all__ = ["PairEquilibrium", "PairStability", "pair_equilibrium", "pair_jacobian",
           "pair_stability"]


@dataclass(frozen=True)
class PairEquilibrium:
    """Analytical shared fixed point.

    Attributes
    ----------
    y1, y2 : ndarray, shape (n,)
        Final positions of agents 1 and 2 (m).
    midpoint : ndarray, shape (n,)
        ``(g_1 + g_2)/2`` (m).
    separation : float
        ``L`` (m). ``goal_separation``: ``G`` (m). ``goal_miss``: ``(G - L)/2`` (m, per agent).
    """

    y1: np.ndarray
    y2: np.ndarray
    midpoint: np.ndarray
    separation: float
    goal_separation: float
    goal_miss: float


@dataclass(frozen=True)
class PairStability:
    """Linearised stability of the fixed point.

    Attributes
    ----------
    jacobian : ndarray, shape (4n, 4n)
        Jacobian of ``[y_1, y_2, z_1, z_2]'`` at the fixed point (1/s, 1/s^2 blocks).
    eigenvalues : ndarray, shape (4n,)
        Its eigenvalues (1/s), by ``numpy.linalg.eigvals``, sorted by imaginary then real part.
        Repeated (defective) roots such as the critically damped centroid's double pole at
        ``-alpha/2`` come out perturbed by ~``sqrt(eps) alpha`` (~1e-7 alpha).
    analytic_eigenvalues : ndarray, shape (4n,)
        Roots of the modal characteristic polynomials (module docstring), same sorting.
    max_real_part : float
        Largest real part (1/s); ``stable`` is ``max_real_part < 0``.
    relative_underdamped : bool
        Whether the relative mode along the spring oscillates.
    """

    jacobian: np.ndarray
    eigenvalues: np.ndarray
    analytic_eigenvalues: np.ndarray
    max_real_part: float
    stable: bool
    relative_underdamped: bool


def _params(k: float, d: float, m: float, alpha: float, beta: float | None):
    k, d = float(k), float(d)
    if not np.isfinite(k) or k < 0:
        raise ParameterError(f"k must be a finite number >= 0, got {k!r}")
    if not np.isfinite(d) or d < 0:
        raise ParameterError(f"d must be a finite number >= 0, got {d!r}")
    alpha = as_positive(alpha, "alpha")
    beta = alpha / 4.0 if beta is None else as_positive(beta, "beta")
    return k, d, as_positive(m, "m"), alpha, beta


def _goals(g1: ArrayLike, g2: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    g1, g2 = np.asarray(g1, dtype=float), np.asarray(g2, dtype=float)
    if g1.ndim != 1 or g1.shape != g2.shape or not (np.all(np.isfinite(g1)) and np.all(np.isfinite(g2))):
        raise ParameterError(f"goals must be finite vectors of one shape (n,), got {g1.shape} "
                             f"and {g2.shape}")
    return g1, g2


def pair_equilibrium(g1: ArrayLike, g2: ArrayLike, k: float, d: float, m: float = 1.0,
                     alpha: float = 25.0, beta: float | None = None) -> PairEquilibrium:
    """Analytical fixed point of the coupled pair (spec sec. 6.2; see module docstring).

    Parameters
    ----------
    g1, g2 : array-like, shape (n,)
        Goals (m).
    k : float
        Spring stiffness (N/m), ``>= 0``. ``d``: rest length (m), ``>= 0``.
    m, alpha, beta : float
        Mass (kg) and DMP gains (1/s); ``beta`` defaults to ``alpha/4``.

    Raises
    ------
    ParameterError
        For negative ``k``/``d``, non-positive ``m``/``alpha``/``beta``, or coincident goals with
        ``k d > 0`` (then every point of a circle of radius ``L/2`` about the goal is a fixed
        point and there is no unique answer).
    """
    k, d, m, alpha, beta = _params(k, d, m, alpha, beta)
    g1, g2 = _goals(g1, g2)
    diff = g1 - g2
    big_g = float(np.linalg.norm(diff))
    stiff = m * alpha * beta
    sep = (stiff * big_g + 2.0 * k * d) / (stiff + 2.0 * k)
    mid = 0.5 * (g1 + g2)
    if big_g == 0.0:
        if k * d > 0:
            raise ParameterError(
                "the goals coincide (G = 0) while k d > 0: the fixed points form a circle of "
                f"radius {sep / 2:.3g} m around the goal, so there is no unique equilibrium; "
                "give the agents distinct goals")
        return PairEquilibrium(mid.copy(), mid.copy(), mid, 0.0, 0.0, 0.0)
    e = diff / big_g
    return PairEquilibrium(mid + 0.5 * sep * e, mid - 0.5 * sep * e, mid, float(sep), big_g,
                           float(0.5 * (big_g - sep)))


def pair_jacobian(y1: ArrayLike, y2: ArrayLike, k: float, d: float, m: float = 1.0,
                  alpha: float = 25.0, beta: float | None = None) -> np.ndarray:
    """Jacobian of the pair's vector field at positions ``y1``, ``y2`` (any velocities).

    State order ``[y_1, y_2, z_1, z_2]``; goals and plans enter additively and drop out.
    Uses ``dF^S_1/dy_1 = -k (I - (d/|D|)(I - e e^T))``, ``D = y_1 - y_2``, ``e = D/|D|``.

    Returns
    -------
    ndarray, shape (4n, 4n)
    """
    k, d, m, alpha, beta = _params(k, d, m, alpha, beta)
    y1, y2 = _goals(y1, y2)
    n = y1.size
    delta = y1 - y2
    dist = float(np.linalg.norm(delta))
    eye = np.eye(n)
    if k * d > 0:
        if dist == 0.0:
            raise ParameterError("the agents coincide, where eq. 2.2 is not differentiable")
        e = delta / dist
        k_s = k * (eye - d / dist * (eye - np.outer(e, e)))
    else:
        k_s = k * eye
    jac = np.zeros((4 * n, 4 * n))
    jac[: 2 * n, 2 * n:] = np.eye(2 * n)
    own = -alpha * beta * eye - k_s / m
    jac[2 * n: 3 * n, :n], jac[2 * n: 3 * n, n: 2 * n] = own, k_s / m
    jac[3 * n:, :n], jac[3 * n:, n: 2 * n] = k_s / m, own
    jac[2 * n:, 2 * n:] = -alpha * np.eye(2 * n)
    return jac


def _sorted(values: np.ndarray) -> np.ndarray:
    """Sort by imaginary, then real part (real parts often coincide at -alpha/2)."""
    return values[np.lexsort((values.real, np.round(values.imag, 6)))]


def pair_stability(g1: ArrayLike, g2: ArrayLike, k: float, d: float, m: float = 1.0,
                   alpha: float = 25.0, beta: float | None = None) -> PairStability:
    """Eigenvalues of the Jacobian at the analytical fixed point, numeric and analytic.

    Parameters are those of :func:`pair_equilibrium`.
    """
    k, d, m, alpha, beta = _params(k, d, m, alpha, beta)
    eq = pair_equilibrium(g1, g2, k, d, m, alpha, beta)
    jac = pair_jacobian(eq.y1, eq.y2, k, d, m, alpha, beta)
    n = eq.y1.size
    lam = _sorted(np.linalg.eigvals(jac))
    # alpha beta G / L equals alpha beta + 2 k (1 - d/L) / m; with L = 0 (G = d = 0) it is alpha beta + 2k/m
    transverse = (alpha * beta * eq.goal_separation / eq.separation if eq.separation > 0
                  else alpha * beta + 2 * k / m)
    roots = [np.roots([1.0, alpha, alpha * beta])] * n
    roots += [np.roots([1.0, alpha, alpha * beta + 2 * k / m])]
    roots += [np.roots([1.0, alpha, transverse])] * (n - 1)
    analytic = _sorted(np.concatenate(roots).astype(complex))
    relative_under = alpha**2 < 4 * (alpha * beta + 2 * k / m)
    max_re = float(lam.real.max())
    return PairStability(jac, lam, analytic, max_re, max_re < 0, bool(relative_under))
