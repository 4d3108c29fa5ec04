"""Statistical generalisation: task query -> movement primitive (Ude et al. 2010, spec 1.4).

From K example movements labelled with task queries ``q_k`` (e.g. object positions),
:class:`Generalizer` predicts the movement, and a DMP encoding it, for a new query:

1. time-normalise every example to M samples; outputs ``Z_k`` = positions and duration
   (:func:`normalize_examples`);
2. regress ``Z`` on ``q`` -- locally weighted linear (or quadratic) regression
   (``method="lwr"``, numpy only; bandwidth by leave-one-out cross-validation) or Gaussian
   process regression (``method="gpr"``, scikit-learn, extra ``learn``), which also gives
   the predictive uncertainty, or a contextual ProMP (``method="promp"``: a joint Gaussian
   over ProMP weights, duration and query, conditioned on the new query; Paraschos et al.
   2013, :mod:`motorbase.generalize._promp`), also with uncertainty;
3. rebuild the trajectory (``t = s_j T``) and fit a DMP to it (tau = T, g = last sample).

Reference: A. Ude, A. Gams, T. Asfour, J. Morimoto, "Task-specific generalization of
discrete and periodic dynamic movement primitives", IEEE T-RO 26(5):800-815, 2010.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.trajectory import Trajectory
from ..errors import NotFittedError, ParameterError
from ..primitives.dmp import DMP
from ._gpr import GaussianProcessOutputs
from ._lwr import BANDWIDTH_FACTORS, LocallyWeightedRegression, default_bandwidth
from ._promp import ContextualProMPOutputs
from ._normalize import lwr_output_scale, normalize_examples, outputs_to_trajectory

__all__ = [
    "BANDWIDTH_FACTORS",
    "ContextualProMPOutputs",
    "METHODS",
    "GaussianProcessOutputs",
    "Generalizer",
    "LocallyWeightedRegression",
    "default_bandwidth",
    "lwr_output_scale",
    "normalize_examples",
    "outputs_to_trajectory",
]

METHODS = ("lwr", "gpr", "promp")


class Generalizer:
    """Predict movements for new task queries from labelled examples.

    Parameters
    ----------
    method : {"lwr", "gpr", "promp"}
        Locally weighted linear regression, Gaussian process regression, or a contextual
        ProMP conditioned on the query (:class:`ContextualProMPOutputs`).
    n_samples : int, default 100
        M, normalised instants per example.
    bandwidth : float or array-like, shape (m,), optional
        LWR kernel widths ``sigma_l`` (query units); GPR initial length scales. Default:
        LWR chooses them by leave-one-out cross-validation (:func:`lwr_output_scale` weighs
        the outputs: position RMSE over the movement range, duration error over the mean
        duration); GPR starts from the mean nearest-neighbour spacing per dimension.
    ridge : float, default 1e-8
        LWR relative ridge ``lam = ridge * trace(X^T A X)``.
    primitive : DMP, optional
        Unfitted template whose hyper-parameters :meth:`predict` uses; default
        ``DMP.preset("jsi")`` (the constants of Ude et al. 2010).
    gpr_kernel : sklearn kernel, optional
        Replaces the default GPR kernel (``_gpr``).
    n_restarts, random_state : int
        GPR optimiser restarts (default 0: one deterministic L-BFGS-B run) and seed.
    degree : {1, 2}, default 1
        LWR local model: linear (Ude et al. 2010) or quadratic (Cleveland & Devlin 1988).
    promp_basis : int, default 20
        ProMP kernels per dimension for ``method="promp"``.

    Attributes
    ----------
    queries_ : ndarray, shape (K, m)
    outputs_ : ndarray, shape (K, M n + 1)
    n_dims_ : int
        Dimension n of the movements.
    model_ : LocallyWeightedRegression or GaussianProcessOutputs

    Examples
    --------
    >>> import numpy as np
    >>> from motorbase.datasets.synthetic import minimum_jerk
    >>> goals = np.array([[0.2], [0.4], [0.6]])
    >>> demos = [minimum_jerk([0.0], g, 1.0, 0.01) for g in goals]
    >>> gen = Generalizer("lwr").fit(goals, demos)
    >>> round(float(gen.predict_trajectory([0.5]).y[-1, 0]), 6)
    0.5
    """

    def __init__(self, method: str = "lwr", n_samples: int = 100,
                 bandwidth: float | ArrayLike | None = None, ridge: float = 1e-8,
                 primitive: DMP | None = None, gpr_kernel: Any = None, n_restarts: int = 0,
                 random_state: int = 0, degree: int = 1, promp_basis: int = 20) -> None:
        if not isinstance(method, str) or method not in METHODS:
            raise ParameterError(f"method must be one of {METHODS}, got {method!r}")
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) \
                or n_samples < 4:
            raise ParameterError(f"n_samples must be an integer >= 4, got {n_samples!r}")
        if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) \
                or degree not in (1, 2):
            raise ParameterError(f"degree must be 1 (local linear) or 2 (local quadratic), "
                                 f"got {degree!r}")
        self.method = method
        self.n_samples = int(n_samples)
        self.bandwidth = bandwidth
        self.ridge = ridge
        self.degree = int(degree)
        self.primitive = primitive
        self.gpr_kernel = gpr_kernel
        self.n_restarts = n_restarts
        self.random_state = random_state
        if isinstance(promp_basis, bool) or not isinstance(promp_basis, (int, np.integer)) \
                or promp_basis < 2:
            raise ParameterError(f"promp_basis must be an integer >= 2, got {promp_basis!r}")
        self.promp_basis = int(promp_basis)

    # -------------------------------------------------------------------- fit
    def fit(self, queries: ArrayLike, examples: Sequence[Trajectory | DMP]) -> Generalizer:
        """Learn the query -> movement map.

        Parameters
        ----------
        queries : array-like, shape (K, m) or (K,)
            Task query of each example (finite).
        examples : sequence of K Trajectory or fitted primitives (rolled out)

        Returns
        -------
        self
        """
        q = self._check_queries(queries, None)
        if len(examples) != q.shape[0]:
            raise ParameterError(f"{q.shape[0]} queries but {len(examples)} examples; "
                                 "give one query per example")
        outputs, n_dims = normalize_examples(examples, self.n_samples)
        if self.method == "lwr":
            model = LocallyWeightedRegression(self.bandwidth, self.ridge, self.degree,
                                              lwr_output_scale(outputs, n_dims)).fit(q, outputs)
        elif self.method == "promp":
            model = ContextualProMPOutputs(self.promp_basis).fit(q, outputs, n_dims)
        else:
            if q.shape[0] < 2:
                raise ParameterError("method='gpr' needs at least 2 examples")
            if self.bandwidth is None:
                ls = default_bandwidth(q)
            else:
                ls = np.broadcast_to(np.asarray(self.bandwidth, float), (q.shape[1],)).copy()
            model = GaussianProcessOutputs(ls, self.gpr_kernel, n_restarts=self.n_restarts,
                                           random_state=self.random_state).fit(q, outputs)
        self.queries_, self.outputs_, self.n_dims_, self.model_ = q, outputs, n_dims, model
        return self

    def _check_queries(self, queries: ArrayLike, n_query_dims: int | None) -> np.ndarray:
        try:
            q = np.asarray(queries, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"queries must be numeric, got {queries!r}") from None
        if q.ndim == 0:
            q = q.reshape(1, 1)
        elif q.ndim == 1:
            # fit: K scalar queries; predict: one query of m values (or Q scalars if m = 1)
            one_query = n_query_dims is not None and n_query_dims > 1
            q = q[None, :] if one_query else q[:, None]
        if q.ndim != 2 or (n_query_dims is not None and q.shape[1] != n_query_dims):
            want = f"(Q, {n_query_dims})" if n_query_dims else "(K, m)"
            raise ParameterError(f"queries must have shape {want}, got {np.shape(queries)}")
        if q.shape[0] == 0 or not np.all(np.isfinite(q)):
            raise ParameterError("queries must be a non-empty array of finite numbers")
        return q

    def _check_fitted(self) -> None:
        if not hasattr(self, "model_"):
            raise NotFittedError("this Generalizer is not fitted yet; call fit(queries, examples)")

    # ---------------------------------------------------------------- predict
    def predict_outputs(self, queries: ArrayLike, return_std: bool = False):
        """Output vectors ``Z(q)``, shape (Q, M n + 1); with ``return_std`` their GP std."""
        self._check_fitted()
        q = self._check_queries(queries, self.queries_.shape[1])
        if return_std:
            if self.method == "lwr":
                raise ParameterError("uncertainty comes from the Gaussian process or the "
                                     "ProMP; use method='gpr' or 'promp' for return_std=True")
            return self.model_.predict(q, return_std=True)
        return self.model_.predict(q)

    def predict_trajectory(self, query: ArrayLike, return_std: bool = False):
        """The generalised trajectory for one query, M samples over the predicted duration.

        Returns
        -------
        Trajectory
            ``t = s_j T(q)``, positions (M, n).
        pos_std : ndarray, shape (M, n)
            Only with ``return_std`` (GPR): predictive standard deviation of the positions.
        duration_std : float
            Only with ``return_std``: standard deviation of the duration (s).
        """
        if return_std:
            mean, std = self.predict_outputs(query, return_std=True)
        else:
            mean, std = self.predict_outputs(query), None
        if mean.shape[0] != 1:
            raise ParameterError(f"predict_trajectory takes one query, got {mean.shape[0]}")
        query_list = np.asarray(query, dtype=float).ravel().tolist()
        traj = outputs_to_trajectory(mean[0], self.n_dims_,
                                     {"name": "generalized", "method": self.method,
                                      "query": query_list})
        if not return_std:
            return traj
        return traj, std[0, :-1].reshape(-1, self.n_dims_), float(std[0, -1])

    def predict(self, query: ArrayLike) -> DMP:
        """A DMP fitted to :meth:`predict_trajectory` (tau = predicted duration, g = last sample)."""
        traj = self.predict_trajectory(query)
        template = self.primitive if self.primitive is not None else DMP.preset("jsi")
        params = template.get_params()
        params["n_basis"] = int(min(params["n_basis"], traj.n_steps - 1))
        return type(template)(**params).fit(traj)
