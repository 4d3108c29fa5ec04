"""Jerk-minimal joining of partial paths into one smooth trajectory (spec 2.3).

``min_jerk_join``  joins time-stamped partial paths (node representatives found by the
                   database search, with gaps between them) into one C2 trajectory that
                   minimises squared jerk plus lambda times the distance to the partial paths,
                   with rest-to-rest boundary conditions. Solved exactly as a sparse QP.
``linear_join``    the baseline: the same timeline, gaps bridged by straight lines.
``jerk_cost``      discrete integral of squared jerk of a sampled trajectory.
``JoinResult``     trajectory, objective value, costs, the QP, and ``to_dmp()``.

The seed names an "optimised interpolation minimising jerk" between partial paths
(Denisa & Ude 2015); its objective, constraints and solver were not published, so this is
the design of spec 2.3, documented in :func:`min_jerk_join`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike

from ..core.trajectory import Trajectory
from ..errors import ParameterError
from ..primitives.dmp import DMP
from ..primitives.modified_dmp import ModifiedDMP

__all__ = ["GAP_SPEED_BAND", "MODIFIED_DEFAULTS", "PRIMITIVES", "JoinQP", "JoinResult",
           "Timeline", "jerk_cost", "linear_join", "min_jerk_join"]

_REFINEMENT_STEPS = 2
FIT_SAMPLES_PER_BASIS = 10      # fit grid of JoinResult.to_dmp: samples per kernel
PRIMITIVES = ("modified", "dmp")  # what JoinResult.to_dmp encodes with
# ModifiedDMP hyper-parameters of JoinResult.to_dmp(primitive="modified"): the sigmoid target
# has dr/dt(0) = 2.7 % of its peak rate, the exponential one its largest rate at t = 0
MODIFIED_DEFAULTS: dict[str, Any] = {"target_shape": "sigmoid"}
MIN_BASIS = {"dmp": 5, "modified": 12}   # floor of to_dmp's kernel count by content
GAP_SPEED_BAND = 1.5   # gap speeds within [1/1.5, 1.5] x the pace of all paths (min_jerk_join)


def _banded(coeffs: Sequence[float], rows: int, cols: int) -> sp.csr_matrix:
    """Sparse Toeplitz ``(rows, cols)`` with ``coeffs`` on diagonals 0, 1, 2, ..."""
    return sp.diags([np.full(rows, float(c)) for c in coeffs], list(range(len(coeffs))),
                    shape=(rows, cols), format="csr")


@dataclass(frozen=True)
class Timeline:
    """Partial paths laid end to end in time, with the gaps between them.

    Attributes
    ----------
    paths : tuple of (t, x)
        Each partial path's own time stamps (n_i,) and points (n_i, D).
    intervals : tuple of (t0, t1)
        Where each path sits on the joined time axis (s).
    gaps : tuple of float
        Gap durations (s): lead-in, between consecutive paths, lead-out.
    start, goal : ndarray, shape (D,)
    dt : float
        Grid step (s). ``n_samples`` : int, grid size N.
    """

    paths: tuple
    intervals: tuple
    gaps: tuple
    start: np.ndarray
    goal: np.ndarray
    dt: float
    n_samples: int


def _as_path(path: Any, index: int) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(path, Trajectory):
        return path.t.copy(), path.y.copy()
    try:
        times, points = path
        times = np.atleast_1d(np.asarray(times, dtype=float))
        points = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"partial path {index} must be a Trajectory or a (t, x) pair") from None
    if points.ndim == 1:
        points = points[None, :] if times.size == 1 else points[:, None]
    if times.ndim != 1 or points.ndim != 2 or points.shape[0] != times.size or times.size == 0:
        raise ParameterError(f"partial path {index}: t must have shape (n,) and x shape (n, D), "
                             f"got {times.shape} and {points.shape}")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(points))):
        raise ParameterError(f"partial path {index} contains non-finite values")
    if np.any(np.diff(times) <= 0):
        raise ParameterError(f"partial path {index}: time stamps must strictly increase")
    return times, points


def _speed(times: np.ndarray, points: np.ndarray) -> float:
    duration = float(times[-1] - times[0])
    length = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    return length / duration if duration > 0 and length > 0 else 0.0


def _overall_speed(paths: list) -> float:
    """Length over duration of all partial paths together (units/s), 0 if none moves."""
    length = sum(float(np.sum(np.linalg.norm(np.diff(x, axis=0), axis=1))) for _, x in paths)
    duration = sum(float(t[-1] - t[0]) for t, _ in paths)
    return length / duration if duration > 0 and length > 0 else 0.0


def layout_timeline(partial_paths: Sequence[Any], start: ArrayLike | None, goal: ArrayLike | None,
                    dt: float | None, min_gap_steps: int, speed: float | None,
                    speed_band: float = GAP_SPEED_BAND) -> Timeline:
    """Place partial paths and gaps on one time axis (rule in :func:`min_jerk_join`)."""
    paths = [_as_path(p, i) for i, p in enumerate(partial_paths)]
    dims = {p[1].shape[1] for p in paths}
    if len(dims) > 1:
        raise ParameterError(f"partial paths have different dimensions {sorted(dims)}")
    if not paths and (start is None or goal is None):
        raise ParameterError("without partial paths both start and goal must be given")
    n_dims = dims.pop() if dims else np.atleast_1d(np.asarray(start, dtype=float)).size
    start_v = paths[0][1][0].copy() if start is None else _vector(start, n_dims, "start")
    goal_v = paths[-1][1][-1].copy() if goal is None else _vector(goal, n_dims, "goal")
    if dt is None:
        steps = np.concatenate([np.diff(p[0]) for p in paths] + [np.empty(0)])
        if steps.size == 0:
            raise ParameterError("dt is needed: no partial path has two time stamps")
        dt = float(np.median(steps))
    if not np.isfinite(dt) or dt <= 0:
        raise ParameterError(f"dt must be a positive number of seconds, got {dt!r}")
    if isinstance(min_gap_steps, bool) or int(min_gap_steps) != min_gap_steps or min_gap_steps < 1:
        raise ParameterError(f"min_gap_steps must be an integer >= 1, got {min_gap_steps!r}")
    if isinstance(speed_band, bool) or not (isinstance(speed_band, (int, float)) and
                                            speed_band >= 1):      # also rejects nan
        raise ParameterError(f"speed_band must be a number >= 1 (inf: no band), "
                             f"got {speed_band!r}")
    speeds = [_speed(*p) for p in paths]
    positive = [v for v in speeds if v > 0]
    fallback = float(np.mean(positive)) if positive else speed
    v_ref = _overall_speed(paths)
    scale = max(float(np.ptp(np.vstack([start_v, goal_v] + [p[1] for p in paths]), axis=0).max()),
                1e-12)

    def gap(a: np.ndarray, b: np.ndarray, speeds_ab: list[float], forced: bool) -> float:
        dist = float(np.linalg.norm(b - a))
        if not forced and dist <= 1e-9 * scale:
            return 0.0
        v = [s for s in speeds_ab if s > 0]
        v_mean = float(np.mean(v)) if v else fallback
        if v_ref > 0 and v_mean is not None:     # the band of min_jerk_join's timeline rule
            v_mean = min(max(v_mean, v_ref / speed_band), v_ref * speed_band)
        if dist > 0 and (v_mean is None or v_mean <= 0):
            raise ParameterError("cannot time a gap: no partial path has a positive speed; "
                                 "pass speed= (units/s)")
        return max(dist / v_mean if dist > 0 else 0.0, min_gap_steps * dt)

    gaps, intervals, cursor = [], [], 0.0
    previous, prev_speed = start_v, []
    for i, (times, points) in enumerate(paths):
        gaps.append(gap(previous, points[0], prev_speed + [speeds[i]], forced=i > 0))
        cursor += gaps[-1]
        intervals.append((cursor, cursor + float(times[-1] - times[0])))
        cursor = intervals[-1][1]
        previous, prev_speed = points[-1], [speeds[i]]
    gaps.append(gap(previous, goal_v, prev_speed, forced=not paths))
    cursor += gaps[-1]
    n = int(np.ceil(cursor / dt - 1e-9)) + 1
    return Timeline(tuple(paths), tuple(intervals), tuple(gaps), start_v, goal_v, dt, n)


def _vector(value: ArrayLike, n_dims: int, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.shape != (n_dims,) or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be a finite vector of shape ({n_dims},), got {arr!r}")
    return arr.copy()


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
    """

    h: float
    lam: float
    jerk_op: sp.csr_matrix
    fit_op: sp.csr_matrix
    fit_target: np.ndarray
    constraint_op: sp.csr_matrix
    constraint_rhs: np.ndarray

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
        movements, peak jerk of the rollout over the demonstrations' largest): 1.89 max,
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
        if primitive not in PRIMITIVES:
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
            points = self.qp.fit_op.shape[0] + 2 * (len(self.timeline.paths) + 1)
            span = int(np.ceil((n - 1) * self.qp.h - 1e-9)) + 1   # T / time_scale + 1
            n_basis = min(max(points, span, MIN_BASIS[primitive]), 100)
        params["n_basis"] = int(min(n_basis, n - 1))
        fit_on = self.trajectory
        if samples_per_basis is not None and samples_per_basis * params["n_basis"] + 1 < n:
            fit_on = self.resample(samples_per_basis * params["n_basis"] + 1)
        fitted = type(proto)(**params).fit(fit_on)
        fitted.dt_ = float(self.timeline.dt)    # default rollout step: the joined grid's
        return fitted


def _fit_rows(timeline: Timeline) -> tuple[sp.csr_matrix, np.ndarray]:
    """B-spline weights of every partial-path time stamp, shape (P, M), and the points (P, D).

    On segment ``j`` at local time ``s`` in [0, 1) the weights of ``c_j .. c_{j+3}`` are
    ``((1-s)^3, 3s^3 - 6s^2 + 4, -3s^3 + 3s^2 + 3s + 1, s^3) / 6`` (de Boor 1978).
    """
    n, m = timeline.n_samples, timeline.n_samples + 2
    times = np.concatenate([t0 + p_t - p_t[0] for (t0, _), (p_t, _) in
                            zip(timeline.intervals, timeline.paths)] + [np.empty(0)])
    points = (np.vstack([p_x for _, p_x in timeline.paths]) if timeline.paths
              else np.empty((0, timeline.start.size)))
    u = np.clip(times / timeline.dt, 0.0, n - 1)
    seg = np.minimum(np.floor(u).astype(int), n - 2)
    s = u - seg
    weights = np.column_stack([(1 - s) ** 3, 3 * s**3 - 6 * s**2 + 4,
                               -3 * s**3 + 3 * s**2 + 3 * s + 1, s**3]) / 6.0
    cols = seg[:, None] + np.arange(4)
    rows = np.repeat(np.arange(times.size), 4)
    op = sp.csr_matrix((weights.ravel(), (rows, cols.ravel())), shape=(times.size, m))
    return op, points


def _build_qp(timeline: Timeline, h: float, lam: float) -> JoinQP:
    n, m = timeline.n_samples, timeline.n_samples + 2
    jerk_op = _banded([-1.0, 3.0, -3.0, 1.0], n - 1, m)
    pos, vel = _banded([1 / 6, 4 / 6, 1 / 6], n, m), _banded([-0.5, 0.0, 0.5], n, m)
    acc = _banded([1.0, -2.0, 1.0], n, m)
    ends = [0, n - 1]
    constraint_op = sp.vstack([op[[k]] for k in ends for op in (pos, vel, acc)], format="csr")
    zero = np.zeros_like(timeline.start)
    rhs = np.vstack([timeline.start, zero, zero, timeline.goal, zero, zero])
    fit_op, fit_target = _fit_rows(timeline)
    return JoinQP(h, lam, jerk_op, fit_op, fit_target, constraint_op, rhs)


def _solve_qp(qp: JoinQP) -> np.ndarray:
    """Exact minimiser of ``qp`` for all DOFs at once, shape (M, D).

    The boundary conditions are eliminated (``c_0 = c_1 = c_2 = start``,
    ``c_{M-3} = c_{M-2} = c_{M-1} = goal``: exactly what they mean for a cubic B-spline).
    The rest is ``min |A c_f - b|^2`` subject to ``G c_f = g`` (hard via points when
    ``lam = inf``), solved through its augmented KKT system (Bjorck 1996, sec. 2.5)::

        [ I    A    0  ] [ r  ]   [ b ]
        [ A^T  0    G^T] [ c_f] = [ 0 ]
        [ 0    G    0  ] [ nu ]   [ g ]

    by one sparse LU factorisation (``scipy.sparse.linalg.splu``) shared by all DOFs, plus
    two steps of iterative refinement. Its conditioning grows like cond(A) ~ N^3, whereas
    the normal-equations form ``[[2 A^T A, E^T], [E, 0]]`` grows like N^6 and loses every
    digit at N = 1000 samples (measured error 0.3 on a unit reach).
    """
    m, n_dims = qp.jerk_op.shape[1], qp.fit_target.shape[1]
    fixed, free = np.r_[0, 1, 2, m - 3, m - 2, m - 1], np.arange(3, m - 3)
    c_fixed = np.repeat(qp.constraint_rhs[[0, 3]], 3, axis=0)
    blocks, rhs = [qp.jerk_op / qp.h**2.5], [np.zeros((qp.jerk_op.shape[0], n_dims))]
    g_op = sp.csr_matrix((0, free.size))
    g_rhs = np.zeros((0, n_dims))
    if qp.fit_op.shape[0] and np.isfinite(qp.lam) and qp.lam > 0:
        blocks.append(np.sqrt(qp.lam) * qp.fit_op)
        rhs.append(np.sqrt(qp.lam) * qp.fit_target)
    elif qp.fit_op.shape[0] and not np.isfinite(qp.lam):
        keep = np.asarray(abs(qp.fit_op[:, free]).sum(axis=1)).ravel() > 1e-6
        g_op = qp.fit_op[keep][:, free]
        g_rhs = qp.fit_target[keep] - qp.fit_op[keep][:, fixed] @ c_fixed
    full = sp.vstack(blocks, format="csc")
    a, b = full[:, free], np.vstack(rhs) - full[:, fixed] @ c_fixed
    n_res, n_free, n_hard = a.shape[0], free.size, g_op.shape[0]
    kkt = sp.bmat([[sp.eye(n_res), a, None],
                   [a.T, None, g_op.T if n_hard else None],
                   [None, g_op if n_hard else None, None]], format="csc")
    kkt = kkt[: n_res + n_free + n_hard, : n_res + n_free + n_hard]
    right = np.vstack([b, np.zeros((n_free, n_dims)), g_rhs])
    try:
        lu = spla.splu(kkt)
    except RuntimeError as exc:
        raise ParameterError(
            f"the joining QP is singular ({exc}); with lam = inf, {n_hard} hard via points "
            f"meet {n_free} free control points -- use a finite lam or fewer points") from None
    z = lu.solve(right)
    for _ in range(_REFINEMENT_STEPS):
        z = z + lu.solve(right - kkt @ z)
    c = np.empty((m, n_dims))
    c[fixed], c[free] = c_fixed, z[n_res: n_res + n_free]
    if n_hard:
        _check_hard(c[free], g_op, g_rhs, np.vstack([c_fixed, qp.fit_target]))
    return c


def _check_hard(c_free: np.ndarray, g_op: sp.csr_matrix, g_rhs: np.ndarray,
                points: np.ndarray) -> None:
    """Hard via points must be met without blow-up, else they over-determine the spline."""
    scale = max(float(np.ptp(points, axis=0).max()), float(np.abs(points).max()), 1e-12)
    miss = float(np.abs(g_op @ c_free - g_rhs).max())
    if not np.all(np.isfinite(c_free)) or miss > 1e-6 * scale or \
            float(np.abs(c_free).max()) > 1e3 * scale:
        raise ParameterError(
            f"lam = inf: the {g_op.shape[0]} hard via points cannot be met by a rest-to-rest "
            f"C2 spline on this grid (miss {miss:.3g}); space them at least 2 steps apart, "
            "or use a finite lam")


def min_jerk_join(partial_paths: Sequence[Trajectory | tuple[ArrayLike, ArrayLike]],
                  start: ArrayLike | None = None, goal: ArrayLike | None = None,
                  dt: float | None = None, lam: float = 1e4, min_gap_steps: int = 3,
                  speed: float | None = None, time_scale: float | None = None,
                  speed_band: float = GAP_SPEED_BAND) -> JoinResult:
    r"""Join partial paths into one rest-to-rest trajectory of minimal squared jerk.

    Timeline (spec 2.3): the partial paths keep their own time stamps and are laid end to
    end; between two paths a gap of ``max(|x_first - x_last| / v, min_gap_steps dt)`` is
    left, ``v`` the mean speed (length / duration) of the two adjacent paths, held within
    a band around the pace of the whole movement [DES]::

        v = clip(v_adjacent, v_all / speed_band, v_all * speed_band),
        v_all = sum_i length_i / sum_i duration_i      (all partial paths)

    A path of two or three node representatives gives a noisy speed; a slow one made the
    gap long and the jerk term, ``int |y'''|^2 dt``, falls like ``T^-5`` with the gap's
    duration, so over a long gap the spline extrapolated the local velocity and curvature
    of the points (with ``lam = 0.1``) instead of blending: on the 10^5-frame benchmark
    database (40 queries of ``synthesize``) a 5.2 s gap over a distance of 2.1 swung the
    join to a range 10.8x that of its points; 7 of 40 joins spread more than 1.5x. With
    ``speed_band = 1.5``: longest gap 1.3 s, 2 of 40 above 1.5x (max 2.9x, both from
    point timing inside paths, not gaps); 4: 5 of 40, 2: 3 of 40, inf: the plain spec rule.
    A lead-in gap from ``start`` and a lead-out gap to ``goal`` follow the same rule where
    they do not coincide with the first / last path point. ``N`` samples at step ``dt``
    cover it all.

    Model: ``y(t)`` is the uniform cubic B-spline with control points ``c_0 .. c_{N+1}``
    and knot spacing ``dt``. Its jerk is constant on each segment, ``Delta^3 c_j / dt^3``,
    so the discrete jerk sum of spec 2.3 is the exact jerk integral of a C2 function.
    Objective, with time in units of ``time_scale`` (default: the median step between
    partial-path points, i.e. the node duration) and ``h = dt / time_scale``::

        J(c) = sum_j |Delta^3 c_j|^2 / h^5 + lam sum_i |y(t_i) - x_i|^2
             = time_scale^5 int |y'''(t)|^2 dt + lam sum_i |y(t_i) - x_i|^2

    over the partial-path points ``x_i`` at their time stamps ``t_i``. Hard constraints:
    ``y(0) = start``, ``y(T) = goal``, ``y' = y'' = 0`` at both ends (for the spline:
    ``c_0 = c_1 = c_2 = start`` and the mirror image at the goal, i.e. the spec's "first and
    second differences zero"). ``lam`` trades fidelity against smoothness: features faster
    than about ``lam^(1/6)`` rad per ``time_scale`` are smoothed. ``lam = inf`` makes the
    points hard via points: the cubic-spline (Ritz) approximation of the minimum-jerk
    via-point solution, a piecewise quintic (Flash & Hogan 1985); without points it tends
    to ``10 s^3 - 15 s^4 + 6 s^5`` (Flash & Hogan 1985, eq. 2) with error O(dt^2).

    Solver: the equality-constrained least-squares QP is solved exactly through its sparse
    augmented KKT system, one sparse LU for all DOFs (``_solve_qp``).

    Parameters
    ----------
    partial_paths : sequence of Trajectory or (t, x)
        Time-stamped points, ``t`` shape (n_i,) increasing (s), ``x`` shape (n_i, D); a
        single point (n_i = 1) is allowed. May be empty if ``start`` and ``goal`` are given.
    start, goal : array-like, shape (D,), optional
        Boundary positions; default the first / last partial-path point.
    dt : float, optional
        Grid step (s); default the median step of the partial paths.
    lam : float, default 1e4
        Fidelity weight (normalised units above, spec 2.5); ``0`` ignores the paths.
    min_gap_steps : int, default 3
        Minimal gap between two partial paths, in steps.
    speed : float, optional
        Speed (units/s) for gap durations when no partial path has a positive speed.
    time_scale : float, optional
        The unit of normalised time (s).
    speed_band : float, default 1.5
        Gap speeds are held within ``[1 / speed_band, speed_band]`` times the pace of all
        partial paths together (``inf``: no band, the plain spec 2.3 rule).

    Returns
    -------
    JoinResult
        ``.trajectory``, ``.objective``, ``.jerk_cost`` and ``.to_dmp()``.

    Raises
    ------
    ParameterError
        On inconsistent dimensions, non-finite values, a grid of fewer than 8 samples,
        negative ``lam``, or gaps whose duration cannot be derived.
    """
    lam = float(lam)
    if np.isnan(lam) or lam < 0:
        raise ParameterError(f"lam must be >= 0 (or inf for hard via points), got {lam!r}")
    timeline = layout_timeline(partial_paths, start, goal, dt, min_gap_steps, speed, speed_band)
    if timeline.n_samples < 8:
        raise ParameterError(f"the joined trajectory would have {timeline.n_samples} samples "
                             f"at dt = {timeline.dt} s; at least 8 are needed -- use a smaller dt")
    qp = _build_qp(timeline, timeline.dt / _time_scale(timeline, time_scale), lam)
    c = _solve_qp(qp)
    return _result(c, qp, timeline)


def _time_scale(timeline: Timeline, time_scale: float | None) -> float:
    """Unit of normalised time: ``time_scale``, else the median partial-path step, else T."""
    if time_scale is not None:
        if not np.isfinite(time_scale) or time_scale <= 0:
            raise ParameterError(f"time_scale must be a positive number of seconds, "
                                 f"got {time_scale!r}")
        return float(time_scale)
    steps = np.concatenate([np.diff(times) for times, _ in timeline.paths] + [np.empty(0)])
    return float(np.median(steps)) if steps.size else timeline.dt * (timeline.n_samples - 1)


def _result(c: np.ndarray, qp: JoinQP, timeline: Timeline) -> JoinResult:
    dt = timeline.dt
    t = dt * np.arange(timeline.n_samples)
    y = (c[:-2] + 4.0 * c[1:-1] + c[2:]) / 6.0
    yd = (c[2:] - c[:-2]) / (2.0 * dt)
    ydd = (c[2:] - 2.0 * c[1:-1] + c[:-2]) / dt**2
    jerk = float(np.sum((qp.jerk_op @ c) ** 2)) / dt**5
    dev = qp.fit_op @ c - qp.fit_target
    rmse = float(np.sqrt(np.mean(np.sum(dev**2, axis=1)))) if dev.size else 0.0
    lam = qp.lam if np.isfinite(qp.lam) else "inf"          # meta stays JSON
    traj = Trajectory(t, y, yd, ydd, {"name": "min_jerk_join", "lam": lam,
                                      "n_partial_paths": len(timeline.paths)})
    return JoinResult(traj, qp.objective(c) if np.isfinite(qp.lam) else float(
        np.sum((qp.jerk_op @ c) ** 2)) / qp.h**5, jerk, rmse, c, timeline, qp)


def linear_join(partial_paths: Sequence[Trajectory | tuple[ArrayLike, ArrayLike]],
                start: ArrayLike | None = None, goal: ArrayLike | None = None,
                dt: float | None = None, min_gap_steps: int = 3,
                speed: float | None = None, speed_band: float = GAP_SPEED_BAND) -> Trajectory:
    """Baseline join: the timeline of :func:`min_jerk_join`, gaps bridged by straight lines.

    Positions are the piecewise-linear interpolation in time of start, every partial-path
    point and goal, sampled on the same grid. Returns a Trajectory of shape (N, D).
    """
    timeline = layout_timeline(partial_paths, start, goal, dt, min_gap_steps, speed, speed_band)
    t = timeline.dt * np.arange(timeline.n_samples)
    knots_t = [np.array([0.0])]
    knots_x = [timeline.start[None, :]]
    for (t0, _), (times, points) in zip(timeline.intervals, timeline.paths):
        knots_t.append(t0 + times - times[0])
        knots_x.append(points)
    knots_t.append(np.array([t[-1]]))
    knots_x.append(timeline.goal[None, :])
    kt, kx = np.concatenate(knots_t), np.vstack(knots_x)
    kt = np.maximum.accumulate(kt)
    y = np.column_stack([np.interp(t, kt, kx[:, d]) for d in range(kx.shape[1])])
    return Trajectory(t, y, meta={"name": "linear_join"})


def jerk_cost(traj: Trajectory) -> float:
    """Discrete squared-jerk integral ``sum_k |Delta^3 y_k / dt^3|^2 dt`` (units^2 / s^5).

    Parameters
    ----------
    traj : Trajectory
        Uniformly sampled, at least 4 samples.
    """
    dt = traj.dt
    if dt is None or traj.n_steps < 4:
        raise ParameterError("jerk_cost needs a uniformly sampled trajectory of >= 4 samples, "
                             f"got T = {traj.n_steps}, dt = {dt}")
    third = np.diff(traj.y, n=3, axis=0) / dt**3
    return float(np.sum(third**2) * dt)
