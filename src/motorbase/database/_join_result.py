"""Data classes of a join: the quadratic programme solved and the result it gives.

``JoinQP``      the QP of :func:`~motorbase.database.join.min_jerk_join` (objective, gradient).
``JoinResult``  trajectory, objective value, costs, the QP, ``resample()`` and ``to_dmp()``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from ..core.trajectory import Trajectory
from ..errors import ParameterError
from ..primitives.dmp import DMP
from ..primitives.modified_dmp import ModifiedDMP
from ._timeline import Timeline

__all__ = ["FIT_SAMPLES_PER_BASIS", "MIN_BASIS", "MODIFIED_DEFAULTS", "PRIMITIVES", "JoinQP",
           "JoinResult"]

FIT_SAMPLES_PER_BASIS = 10      # fit grid of JoinResult.to_dmp: samples per kernel
PRIMITIVES = ("modified", "dmp")  # what JoinResult.to_dmp encodes with
# ModifiedDMP hyper-parameters of JoinResult.to_dmp(primitive="modified"): the sigmoid target
# has dr/dt(0) = 2.7 % of its peak rate, the exponential one its largest rate at t = 0
MODIFIED_DEFAULTS: dict[str, Any] = {"target_shape": "sigmoid"}
MIN_BASIS = {"dmp": 5, "modified": 12}   # floor of to_dmp's kernel count by content


@dataclass(frozen=True)
class JoinQP:
    """The quadratic programme of :func:`min_jerk_join` (one matrix shared by all DOFs).

    Unknowns are the control points ``c`` (shape ``(M, D)``, ``M = N + 2``) of the uniform
    cubic B-spline ``y(t)`` with knot spacing ``dt`` sampled at the ``N`` grid times.

    Attributes
    ----------
    h : float
        Normalised step ``dt / time_scale``.
    lam : float
        Fidelity weight lambda (``inf``: the partial-path points are hard via points).
    jerk_op : sparse, shape (N - 1, M)
        ``Delta^3 c_j``, the jerk of spline segment j times ``dt^3``.
    fit_op : sparse, shape (P, M)
        The spline at the P partial-path time stamps (4 B-spline weights per row).
    fit_target : ndarray, shape (P, D)
        The partial-path points ``x_i``.
    constraint_op : sparse, shape (6, M) ; constraint_rhs : ndarray, shape (6, D)
        ``E c = e``: position, ``dt`` velocity and ``dt^2`` acceleration at both ends.
    n_bridge : int
        How many of the last rows of ``fit_op`` are gap-bridge points, not partial-path
        points (:func:`~motorbase.database._timeline.bridge_points`; 0 unless a workspace
        box made the join bridge its gaps).
    """

    h: float
    lam: float
    jerk_op: sp.csr_matrix
    fit_op: sp.csr_matrix
    fit_target: np.ndarray
    constraint_op: sp.csr_matrix
    constraint_rhs: np.ndarray
    n_bridge: int = 0

    def objective(self, c: ArrayLike) -> float:
        """``J(c) = sum_j |Delta^3 c_j|^2 / h^5 + lam sum_i |y(t_i) - x_i|^2`` (finite lam)."""
        c = np.asarray(c, dtype=float).reshape(self.jerk_op.shape[1], -1)
        value = float(np.sum((self.jerk_op @ c) ** 2)) / self.h**5
        if np.isfinite(self.lam) and self.lam > 0:
            value += self.lam * float(np.sum((self.fit_op @ c - self.fit_target) ** 2))
        return value

    def gradient(self, c: ArrayLike) -> np.ndarray:
        """Gradient of :meth:`objective`, shape ``(M, D)``."""
        c = np.asarray(c, dtype=float).reshape(self.jerk_op.shape[1], -1)
        grad = 2.0 * (self.jerk_op.T @ (self.jerk_op @ c)) / self.h**5
        if np.isfinite(self.lam) and self.lam > 0:
            grad = grad + 2.0 * self.lam * (self.fit_op.T @ (self.fit_op @ c - self.fit_target))
        return grad


@dataclass(frozen=True)
class JoinResult:
    """Output of :func:`min_jerk_join`.

    Attributes
    ----------
    trajectory : Trajectory
        ``t`` (N,), ``y``, ``yd``, ``ydd`` (N, D): exact values and derivatives of the C2
        cubic spline at the grid times.
    objective : float
        Optimal value of the normalised objective (units of y squared).
    jerk_cost : float
        ``int |y'''(t)|^2 dt`` of the spline (units^2 / s^5), exact.
    fidelity_rmse : float
        RMS distance of the spline to the partial-path points (units of y; 0 if none).
    control_points : ndarray, shape (N + 2, D)
    timeline : Timeline
        Where each partial path and gap sits in time.
    qp : JoinQP
        The programme that was solved (for diagnostics and tests).
    """

    trajectory: Trajectory
    objective: float
    jerk_cost: float
    fidelity_rmse: float
    control_points: np.ndarray
    timeline: Timeline
    qp: JoinQP = field(repr=False)

    @property
    def spline(self):
        """The C2 trajectory as a ``scipy.interpolate.BSpline`` of degree 3 over ``t``."""
        from scipy.interpolate import BSpline

        t, dt = self.trajectory.t, self.timeline.dt
        knots = t[0] + dt * (np.arange(self.control_points.shape[0] + 4) - 3.0)
        return BSpline(knots, self.control_points, 3, extrapolate=False)

    def resample(self, n_samples: int) -> Trajectory:
        """The spline at ``n_samples`` uniform times over ``[0, T]``, exact values and derivatives.

        On segment ``j`` at local time ``s`` the value, first and second derivative weights of
        ``c_j .. c_{j+3}`` are the cubic B-spline's (de Boor 1978), see :func:`_fit_rows`;
        the first and last samples are the grid's own (start and goal bit-exact).
        """
        grid = self.trajectory
        n = grid.n_steps
        if isinstance(n_samples, bool) or int(n_samples) != n_samples or not 2 <= n_samples:
            raise ParameterError(f"n_samples must be an integer >= 2, got {n_samples!r}")
        u = np.linspace(0.0, n - 1.0, int(n_samples))
        seg = np.minimum(np.floor(u).astype(int), n - 2)
        s = (u - seg)[:, None]
        c = self.control_points[seg[:, None] + np.arange(4)]          # (n_samples, 4, D)
        w = [np.hstack([(1 - s) ** 3, 3 * s**3 - 6 * s**2 + 4, -3 * s**3 + 3 * s**2 + 3 * s + 1,
                        s**3]) / 6.0,
             np.hstack([-(1 - s) ** 2, 3 * s**2 - 4 * s, -3 * s**2 + 2 * s + 1, s**2]) / 2.0,
             np.hstack([1 - s, 3 * s - 2, 1 - 3 * s, s])]
        y, yd, ydd = (np.einsum("nk,nkd->nd", wk, c) / self.timeline.dt**i
                      for i, wk in enumerate(w))
        for k, j in ((0, 0), (-1, -1)):
            y[k], yd[k], ydd[k] = grid.y[j], grid.yd[j], grid.ydd[j]
        t = np.linspace(0.0, float(grid.t[-1]), int(n_samples))
        return Trajectory(t, y, yd, ydd, grid.meta)

    def to_dmp(self, preset: str = "jsi", n_basis: int | None = None, *,
               primitive: str = "modified", template: DMP | ModifiedDMP | None = None,
               samples_per_basis: int | None = FIT_SAMPLES_PER_BASIS,
               **overrides: Any) -> DMP | ModifiedDMP:
        """Encode the joined trajectory as a fitted movement primitive.

        ``primitive="modified"`` (default): a :class:`~motorbase.ModifiedDMP` (Kulvicius et
        al. 2012) with ``MODIFIED_DEFAULTS`` (sigmoid moving target) and ``overrides``. Its
        target starts at the start, ``r(0) = y0``, and (sigmoid) leaves it slowly, so the
        spring does not pull at t = 0 and the forcing term has no jump to cancel: like the
        joined trajectory, the rollout starts at rest with a small acceleration and jerk.
        ``primitive="dmp"``: a standard :class:`~motorbase.DMP` with spec 2.5's JSI constants
        (``preset``, ``alpha_z = 48, beta_z = 12``); its acceleration jumps at t = 0 to
        ``alpha_z beta_z (g - y0) / tau^2`` unless the forcing term cancels it, which a
        content-sized basis does only roughly. Measured on the discovery scenario (180 new
        movements at level 6, peak jerk of the rollout over the demonstrations' largest): 1.89 max,
        1.26 median with "dmp"; 0.65 max, 0.47 median with "modified" (joined: 0.84 max).
        ``template`` (an unfitted DMP or ModifiedDMP) replaces both with its own
        hyper-parameters. The number
        of kernels follows the movement's content, not its sampling rate:
        ``N = max(P + 2 (n_paths + 1), T / time_scale + 1)``, clipped to [5, 100] (to [12,
        100] for "modified"): the P partial-path points the spline follows plus two
        conditions per gap and end, or, when long gaps hold more, one kernel per unit of the
        join's time scale (features faster than that are smoothed, see :func:`min_jerk_join`).
        The floor of 12 for "modified" is measured: on a one-path, four-point reach (the
        discovery demonstrations' shape) the rollout's peak jerk is 1.29x (hard via points)
        and 2.76x (``lam = 0.1``) the joined trajectory's with 8 kernels, 0.77x and 0.87x with
        12, <= 1.0x up to 30. The fit runs on the spline
        resampled exactly (:meth:`resample`) to ``samples_per_basis * N + 1`` samples when
        that is fewer than the grid's (``None``: always on the grid), so its cost, O(T N^2),
        no longer grows with the duration at a fine ``dt``; the DMP keeps the grid's ``dt``
        as its default rollout step. Measured on 20 syntheses on the 10^5-frame benchmark
        database (1 ms grid, 1.5k-5.6k samples): the resampled fit moves the rollout by at
        most 5e-5 of the range (max abs), the fit error to the joined trajectory stays at
        <= 6e-4 of the range, and the fit takes 5 ms instead of 18 ms (one BLAS thread).
        """
        n = self.trajectory.n_steps
        if not isinstance(primitive, str) or primitive not in PRIMITIVES:
            raise ParameterError(f"to_dmp: primitive must be one of {PRIMITIVES}, "
                                 f"got {primitive!r}")
        if template is not None:
            proto = template
        elif primitive == "dmp":
            proto = DMP.preset(preset, **overrides)
        else:
            proto = ModifiedDMP(**{**MODIFIED_DEFAULTS, **overrides})
        params = proto.get_params()
        if template is not None and n_basis is None:
            n_basis = params["n_basis"]
        if samples_per_basis is not None and (isinstance(samples_per_basis, bool) or
                                              int(samples_per_basis) != samples_per_basis or
                                              samples_per_basis < 2):
            raise ParameterError(f"samples_per_basis must be an integer >= 2 or None, "
                                 f"got {samples_per_basis!r}")
        if n_basis is None:
            points = self.qp.fit_op.shape[0] - self.qp.n_bridge + 2 * (len(self.timeline.paths) + 1)
            span = int(np.ceil((n - 1) * self.qp.h - 1e-9)) + 1   # T / time_scale + 1
            n_basis = min(max(points, span, MIN_BASIS[primitive]), 100)
        params["n_basis"] = int(min(n_basis, n - 1))
        fit_on = self.trajectory
        if samples_per_basis is not None and samples_per_basis * params["n_basis"] + 1 < n:
            fit_on = self.resample(samples_per_basis * params["n_basis"] + 1)
        fitted = type(proto)(**params).fit(fit_on)
        fitted.dt_ = float(self.timeline.dt)    # default rollout step: the joined grid's
        return fitted
