"""Search-distribution updaters: PI-BB (default), cross-entropy method, CMA-ES.

All three keep a Gaussian search distribution ``N(m, C)`` over the policy parameters
``theta`` (P,), draw K samples per update (:meth:`Updater.ask`) and move the distribution
towards the low-cost ones (:meth:`Updater.tell`).

PI-BB (Stulp & Sigaud 2013, "Robot Skill Learning: From Reinforcement Learning to
Evolution Strategies", Paladyn 4(1), eqs. 7-9; the weighting of PI^2, Theodorou et al.
2010)::

    P_k   = exp(-h (J_k - min J) / (max J - min J)) / sum_l exp(...)      (h = 10)
    m'    = sum_k P_k theta_k
    C'    = decay^2 C                                  covariance="decay"
    C'    = (1 - lr) C + lr sum_k P_k (theta_k - m)(theta_k - m)^T     covariance="adapt"

followed, for "adapt", by bounding the eigenvalues of ``C'`` into
``[(min_std sigma_0)^2, (max_std sigma_0)^2]`` (in coordinates scaled by the initial
standard deviations ``sigma_0``; keeps ``C'`` positive definite; dmpbbo bounds the diagonal).

Cross-entropy method (Rubinstein & Kroese 2004; Stulp & Sigaud 2013, eq. 10): the
``n_elite`` lowest-cost samples with equal weight ``1 / n_elite``,
``m' = mean(elite)``, ``C' = (1 - lr) C + lr cov(elite about m')`` with the same bounds.

CMA-ES (Hansen 2016, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772) through
the ``cma`` package (``pip install 'motorbase[learn]'``), on the standardised parameters
``z = (theta - m_0) / sigma_0``; the distribution reported is
``m = m_0 + sigma_0 z_mean``, ``C = diag(sigma_0) sigma^2 C_z diag(sigma_0)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import MissingExtraError, ParameterError

__all__ = [
    "CMAES",
    "METHODS",
    "PIBB",
    "CrossEntropy",
    "Updater",
    "make_updater",
    "pibb_weights",
]

METHODS = ("pibb", "cem", "cmaes")


def pibb_weights(costs: np.ndarray, h: float = 10.0) -> np.ndarray:
    """PI-BB weights ``exp(-h (J - min J)/(max J - min J))`` normalised to sum 1, shape (K,).

    Equal costs give equal weights (Stulp & Sigaud 2013, eq. 8).
    """
    costs = np.asarray(costs, dtype=float)
    span = float(costs.max() - costs.min())
    if span <= 0.0:
        return np.full(costs.shape, 1.0 / costs.size)
    w = np.exp(-h * (costs - costs.min()) / span)
    return w / w.sum()


def bound_covariance(cov: np.ndarray, std0: np.ndarray, min_std: float, max_std: float
                     ) -> np.ndarray:
    """``cov`` (P, P) with the eigenvalues of ``S^-1 cov S^-1`` (``S = diag(std0)``, the
    initial standard deviations) clipped into ``[min_std^2, max_std^2]``; symmetric, positive
    definite."""
    scaled = cov / std0[:, None] / std0[None, :]
    vals, vecs = np.linalg.eigh(0.5 * (scaled + scaled.T))
    vals = np.clip(vals, min_std ** 2, max_std ** 2)
    return std0[:, None] * ((vecs * vals) @ vecs.T) * std0[None, :]


class Updater:
    """A Gaussian search distribution and its update rule (subclasses: PIBB, CrossEntropy)."""

    name = "gaussian"

    def start(self, mean: np.ndarray, std: np.ndarray, seed: int | None) -> None:
        """Initialise ``N(mean, diag(std^2))`` and the random generator."""
        self.mean = np.asarray(mean, dtype=float).copy()
        self.cov = np.diag(np.asarray(std, dtype=float) ** 2)
        self.std0 = np.asarray(std, dtype=float).copy()
        self.rng = np.random.default_rng(seed)

    def ask(self, n_samples: int) -> np.ndarray:
        """K samples ``m + L z`` (``C = L L^T``, z standard normal), shape (K, P)."""
        chol = np.linalg.cholesky(self.cov + 1e-300 * np.eye(self.mean.size))
        z = self.rng.standard_normal((n_samples, self.mean.size))
        return self.mean + z @ chol.T

    def tell(self, samples: np.ndarray, costs: np.ndarray) -> np.ndarray:  # pragma: no cover
        """Update ``mean``/``cov`` from samples (K, P) and finite costs (K,); return weights."""
        raise NotImplementedError

    def _bounds(self) -> tuple[np.ndarray, float, float]:
        return self.std0, self.min_std, self.max_std

    def to_dict(self) -> dict[str, Any]:
        """Settings of the updater (JSON)."""
        return {k: v for k, v in vars(self).items()
                if k not in ("mean", "cov", "std0", "rng", "_es", "_m0")}


class PIBB(Updater):
    """PI-BB: reward-weighted averaging with PI^2 weights (module docstring).

    Parameters
    ----------
    h : float, default 10
        Eliteness.
    covariance : {"adapt", "decay", "fixed"}, default "adapt"
        Covariance update.
    decay : float, default 0.9
        Standard-deviation factor per update for ``"decay"``.
    learning_rate : float in (0, 1], default 0.5
        Low-pass factor of the adapted covariance (dmpbbo's demo uses 0.5).
    min_std, max_std : float, default 0.01, 10
        Eigenvalue bounds of the adapted covariance, relative to the initial standard
        deviations: ``(min_std sigma_0)^2 <= lambda <= (max_std sigma_0)^2``.
    """

    name = "pibb"

    def __init__(self, h: float = 10.0, covariance: str = "adapt", decay: float = 0.9,
                 learning_rate: float = 0.5, min_std: float = 0.01, max_std: float = 10.0) -> None:
        if covariance not in ("adapt", "decay", "fixed"):
            raise ParameterError(f"covariance must be 'adapt', 'decay' or 'fixed', got {covariance!r}")
        _positive(h, "h")
        if not 0.0 < decay <= 1.0:
            raise ParameterError(f"decay must lie in (0, 1], got {decay!r}")
        if not 0.0 < learning_rate <= 1.0:
            raise ParameterError(f"learning_rate must lie in (0, 1], got {learning_rate!r}")
        _check_std_bounds(min_std, max_std)
        self.h, self.covariance, self.decay = float(h), covariance, float(decay)
        self.learning_rate, self.min_std, self.max_std = float(learning_rate), float(min_std), float(max_std)

    def tell(self, samples: np.ndarray, costs: np.ndarray) -> np.ndarray:
        weights = pibb_weights(costs, self.h)
        eps = samples - self.mean
        self.mean = weights @ samples
        if self.covariance == "decay":
            self.cov = self.decay ** 2 * self.cov
        elif self.covariance == "adapt":
            new = (eps * weights[:, None]).T @ eps
            lr = self.learning_rate
            self.cov = bound_covariance((1 - lr) * self.cov + lr * new, *self._bounds())
        return weights


class CrossEntropy(Updater):
    """Cross-entropy method: equal weights on the ``n_elite`` best samples (module docstring).

    Parameters
    ----------
    n_elite : int, optional
        Elite size; default ``max(2, K // 2)``.
    learning_rate, min_std, max_std : float
        As for :class:`PIBB` (defaults 0.5, 0.2, 10). The higher floor than PI-BB's keeps
        exploring: the elite covariance of a few samples in many dimensions has a low rank and
        collapses otherwise (the "noisy CEM" remedy, Szita & Lorincz 2006).
    """

    name = "cem"

    def __init__(self, n_elite: int | None = None, learning_rate: float = 0.5,
                 min_std: float = 0.2, max_std: float = 10.0) -> None:
        if n_elite is not None and (isinstance(n_elite, bool) or int(n_elite) != n_elite
                                    or n_elite < 1):
            raise ParameterError(f"n_elite must be a positive integer, got {n_elite!r}")
        if not 0.0 < learning_rate <= 1.0:
            raise ParameterError(f"learning_rate must lie in (0, 1], got {learning_rate!r}")
        _check_std_bounds(min_std, max_std)
        self.n_elite = None if n_elite is None else int(n_elite)
        self.learning_rate, self.min_std, self.max_std = float(learning_rate), float(min_std), float(max_std)

    def tell(self, samples: np.ndarray, costs: np.ndarray) -> np.ndarray:
        k = samples.shape[0]
        n_elite = min(k, self.n_elite or max(2, k // 2))
        elite = np.argsort(costs, kind="stable")[:n_elite]
        weights = np.zeros(k)
        weights[elite] = 1.0 / n_elite
        self.mean = weights @ samples
        eps = samples[elite] - self.mean
        lr = self.learning_rate
        self.cov = bound_covariance((1 - lr) * self.cov + lr * (eps.T @ eps) / n_elite,
                                    *self._bounds())
        return weights


class CMAES(Updater):
    """CMA-ES (Hansen 2016) through the ``cma`` package, with its default settings.

    Parameters
    ----------
    options : dict, optional
        Further ``cma`` options (e.g. ``{"CMA_active": False}``); ``popsize``, ``seed`` and
        ``verbose`` are set by :func:`motorbase.learning.improve`.
    """

    name = "cmaes"

    def __init__(self, options: dict[str, Any] | None = None) -> None:
        self.options = dict(options or {})

    def start(self, mean: np.ndarray, std: np.ndarray, seed: int | None) -> None:
        try:
            import cma
        except ImportError:
            raise MissingExtraError("cma", "learn", "CMA-ES policy improvement") from None
        self.std0 = np.asarray(std, dtype=float).copy()
        self._m0 = np.asarray(mean, dtype=float).copy()
        # cma treats seed 0 as "random": shift so that every integer seed is reproducible
        seed = int(np.random.default_rng(seed).integers(1, 2**31 - 1))
        self._opts = {"seed": seed, "verbose": -9, **self.options}
        self._cma = cma
        self._es = None
        self.mean = self._m0.copy()
        self.cov = np.diag(self.std0 ** 2)

    def ask(self, n_samples: int) -> np.ndarray:
        if self._es is None:
            self._es = self._cma.CMAEvolutionStrategy(np.zeros(self._m0.size), 1.0,
                                                      {**self._opts, "popsize": n_samples})
        self._z = np.asarray(self._es.ask(), dtype=float)
        return self._m0 + self._z * self.std0

    def tell(self, samples: np.ndarray, costs: np.ndarray) -> np.ndarray:
        self._es.tell(list(self._z), [float(c) for c in costs])
        es = self._es
        self.mean = self._m0 + self.std0 * np.asarray(es.mean, dtype=float)
        cz = es.sigma ** 2 * np.asarray(es.sm.covariance_matrix, dtype=float)
        self.cov = self.std0[:, None] * cz * self.std0[None, :]
        mu = es.sp.weights.mu
        weights = np.zeros(len(costs))
        weights[np.argsort(costs, kind="stable")[:mu]] = np.asarray(es.sp.weights[:mu])
        return weights

    def to_dict(self) -> dict[str, Any]:
        return {"options": self.options}


def _positive(value: float, name: str) -> None:
    if not np.isfinite(value) or value <= 0:
        raise ParameterError(f"{name} must be a positive number, got {value!r}")


def _check_std_bounds(min_std: float, max_std: float) -> None:
    _positive(min_std, "min_std")
    _positive(max_std, "max_std")
    if min_std > max_std:
        raise ParameterError(f"min_std ({min_std}) must be <= max_std ({max_std})")


def make_updater(method: str | Updater, **options: Any) -> Updater:
    """The updater for ``method`` ("pibb", "cem", "cmaes") built with ``options``."""
    if isinstance(method, Updater):
        if options:
            raise ParameterError("updater options go to the Updater's constructor when an "
                                 "Updater instance is passed as method")
        return method
    classes = {"pibb": PIBB, "cem": CrossEntropy, "cmaes": CMAES}
    if method not in classes:
        raise ParameterError(f"method must be one of {METHODS} or an Updater, got {method!r}")
    try:
        return classes[method](**options)
    except TypeError as exc:
        raise ParameterError(f"invalid options for method {method!r}: {exc}") from None
