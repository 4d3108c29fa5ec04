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
from dataclasses import replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike

from ..core.limits import Limits, check_limits_argument, time_scaled
from ..core.trajectory import Trajectory, as_trajectory
from ..errors import ParameterError
from ._join_result import (  # noqa: F401  (re-exported)
    FIT_SAMPLES_PER_BASIS,
    MIN_BASIS,
    MODIFIED_DEFAULTS,
    PRIMITIVES,
    JoinQP,
    JoinResult,
)
from ._timeline import GAP_SPEED_BAND, Timeline, bridge_points, layout_timeline

__all__ = ["GAP_SPEED_BAND", "MODIFIED_DEFAULTS", "PRIMITIVES", "JoinQP", "JoinResult",
           "Timeline", "jerk_cost", "linear_join", "min_jerk_join"]

_REFINEMENT_STEPS = 2


def _banded(coeffs: Sequence[float], rows: int, cols: int) -> sp.csr_matrix:
    """Sparse Toeplitz ``(rows, cols)`` with ``coeffs`` on diagonals 0, 1, 2, ..."""
    return sp.diags([np.full(rows, float(c)) for c in coeffs], list(range(len(coeffs))),
                    shape=(rows, cols), format="csr")


def _fit_rows(timeline: Timeline, bridge: tuple[np.ndarray, np.ndarray] | None = None
              ) -> tuple[sp.csr_matrix, np.ndarray]:
    """B-spline weights of every partial-path time stamp, shape (P, M), and the points (P, D).

    On segment ``j`` at local time ``s`` in [0, 1) the weights of ``c_j .. c_{j+3}`` are
    ``((1-s)^3, 3s^3 - 6s^2 + 4, -3s^3 + 3s^2 + 3s + 1, s^3) / 6`` (de Boor 1978).
    ``bridge`` (times, points) appends gap points (:func:`~._timeline.bridge_points`).
    """
    n, m = timeline.n_samples, timeline.n_samples + 2
    times = np.concatenate([t0 + p_t - p_t[0] for (t0, _), (p_t, _) in
                            zip(timeline.intervals, timeline.paths)] + [np.empty(0)])
    points = (np.vstack([p_x for _, p_x in timeline.paths]) if timeline.paths
              else np.empty((0, timeline.start.size)))
    if bridge is not None:
        times, points = np.r_[times, bridge[0]], np.vstack([points, bridge[1]])
    u = np.clip(times / timeline.dt, 0.0, n - 1)
    seg = np.minimum(np.floor(u).astype(int), n - 2)
    s = u - seg
    weights = np.column_stack([(1 - s) ** 3, 3 * s**3 - 6 * s**2 + 4,
                               -3 * s**3 + 3 * s**2 + 3 * s + 1, s**3]) / 6.0
    cols = seg[:, None] + np.arange(4)
    rows = np.repeat(np.arange(times.size), 4)
    op = sp.csr_matrix((weights.ravel(), (rows, cols.ravel())), shape=(times.size, m))
    return op, points


def _build_qp(timeline: Timeline, h: float, lam: float,
              bridge: tuple[np.ndarray, np.ndarray] | None = None) -> JoinQP:
    n, m = timeline.n_samples, timeline.n_samples + 2
    jerk_op = _banded([-1.0, 3.0, -3.0, 1.0], n - 1, m)
    pos, vel = _banded([1 / 6, 4 / 6, 1 / 6], n, m), _banded([-0.5, 0.0, 0.5], n, m)
    acc = _banded([1.0, -2.0, 1.0], n, m)
    ends = [0, n - 1]
    constraint_op = sp.vstack([op[[k]] for k in ends for op in (pos, vel, acc)], format="csr")
    zero = np.zeros_like(timeline.start)
    rhs = np.vstack([timeline.start, zero, zero, timeline.goal, zero, zero])
    fit_op, fit_target = _fit_rows(timeline, bridge)
    n_bridge = 0 if bridge is None else int(bridge[0].size)
    return JoinQP(h, lam, jerk_op, fit_op, fit_target, constraint_op, rhs, n_bridge)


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
                  speed_band: float = GAP_SPEED_BAND,
                  min_time_scale: float | None = None, limits: Limits | None = None,
                  policy: str = "scale", min_samples: int | None = None) -> JoinResult:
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

    over the partial-path points ``x_i`` at their time stamps ``t_i``; ``min_time_scale``
    floors the unit, ``time_scale <- max(time_scale, min_time_scale)`` (used by
    :func:`~motorbase.database.synthesize.join_nodes`: with the median node spacing as the
    unit the smoothing follows the node size, so fine tree levels follow node-scale noise).
    Hard constraints:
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
    min_time_scale : float, optional
        Floor of the unit of normalised time (s), so the smoothing does not shrink with the
        spacing of the points below it.
    speed_band : float, default 1.5
        Gap speeds are held within ``[1 / speed_band, speed_band]`` times the pace of all
        partial paths together (``inf``: no band, the plain spec 2.3 rule).
    limits : Limits, optional
        Bounds the joined movement must respect (``None``: no check, the plain join).
        Workspace box [DES]: if the join leaves ``[lower, upper]``, every gap is bridged by
        straight-line points (:func:`~motorbase.database._timeline.bridge_points`, one per
        unit of normalised time, fitted with the weight ``lam`` of the path points) and the
        QP solved again -- a segment between two points in the box stays in it, so the
        bridge no longer carries the paths' acceleration across a long gap; still outside
        -> :class:`~motorbase.errors.InfeasibleMovementError`. Derivative bounds: time
        re-parametrisation -- the timeline (paths' time stamps, gaps, time scale) is
        stretched by ``k = max(1, r_v, sqrt(r_a), cbrt(r_j))`` (:class:`~motorbase.Limits`)
        and the QP solved on the same ``dt`` grid, re-checked until it holds.
    policy : {"scale", "raise"}
        ``"raise"``: refuse instead of stretching time.
    min_samples : int, optional
        Lengthen the lead-out gap so the grid has at least this many samples (``>= 8``)
        instead of raising for a very short movement.

    Returns
    -------
    JoinResult
        ``.trajectory``, ``.objective``, ``.jerk_cost`` and ``.to_dmp()``.

    Raises
    ------
    ParameterError
        On inconsistent dimensions, non-finite values, a grid of fewer than 8 samples,
        negative ``lam``, or gaps whose duration cannot be derived.
    InfeasibleMovementError
        With ``limits``: the join cannot stay in the workspace box, or (``policy="raise"``)
        breaks a derivative bound.
    """
    lam = float(lam)
    if np.isnan(lam) or lam < 0:
        raise ParameterError(f"lam must be >= 0 (or inf for hard via points), got {lam!r}")
    if min_time_scale is not None and (not np.isfinite(min_time_scale) or min_time_scale < 0):
        raise ParameterError(f"min_time_scale must be a non-negative number of seconds, "
                             f"got {min_time_scale!r}")
    if min_samples is not None and (isinstance(min_samples, bool) or
                                    int(min_samples) != min_samples or min_samples < 8):
        raise ParameterError(f"min_samples must be an integer >= 8, got {min_samples!r}")
    limits = check_limits_argument(limits)
    base = layout_timeline(partial_paths, start, goal, dt, min_gap_steps, speed, speed_band)
    if limits is None:
        return _join(base, 1.0, lam, time_scale, min_time_scale, min_samples, None)
    stretched = [(t, x) for t, x in base.paths]

    def make(k: float) -> JoinResult:
        timeline = base if k == 1.0 else layout_timeline(
            [(k * t, x) for t, x in stretched], base.start, base.goal, base.dt, min_gap_steps,
            None if speed is None else speed / k, speed_band)
        return _join(timeline, k, lam, time_scale, min_time_scale, min_samples, limits)

    results: dict[float, JoinResult] = {}

    def make_trajectory(k: float) -> Trajectory:
        results[k] = make(k)
        return results[k].trajectory

    _, k = time_scaled(make_trajectory, limits, policy, "joined movement")
    return replace(results[k], trajectory=results[k].trajectory.with_meta(time_scale=k))


def _join(timeline: Timeline, k: float, lam: float, time_scale: float | None,
          min_time_scale: float | None, min_samples: int | None,
          limits: Limits | None) -> JoinResult:
    """One solve of the join on ``timeline`` (stretched by ``k``), workspace-guarded with
    ``limits`` (see :func:`min_jerk_join`)."""
    if min_samples is not None and timeline.n_samples < min_samples:
        extra = (min_samples - timeline.n_samples) * timeline.dt
        timeline = replace(timeline, n_samples=int(min_samples),
                           gaps=timeline.gaps[:-1] + (timeline.gaps[-1] + extra,))
    if timeline.n_samples < 8:
        gap = float(np.linalg.norm(timeline.goal - timeline.start))
        raise ParameterError(f"the joined trajectory would have {timeline.n_samples} samples "
                             f"at dt = {timeline.dt:g} s; at least 8 are needed: start and goal "
                             f"lie {gap:.3g} apart, too close for a movement at the clips' "
                             "speed -- move them apart, or use a finer sampling step "
                             "(min_jerk_join(dt=), synthesize(dt=), 'motorbase db build --dt') "
                             "or min_samples=")
    unit = _time_scale(timeline, None if time_scale is None else k * time_scale)
    if min_time_scale is not None:
        unit = max(unit, k * float(min_time_scale))
    qp = _build_qp(timeline, timeline.dt / unit, lam)
    result = _result(_solve_qp(qp), qp, timeline)
    if limits is None or (limits.lower is None and limits.upper is None):
        return result
    if not limits.check(result.trajectory).in_workspace:
        bridge = bridge_points(timeline, unit)
        if bridge[0].size:
            qp = _build_qp(timeline, timeline.dt / unit, lam, bridge)
            result = _result(_solve_qp(qp), qp, timeline)
        report = limits.check(result.trajectory)
        if not report.in_workspace:
            raise report.error("joined movement (gaps bridged)")
    return result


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
    dev = (qp.fit_op @ c - qp.fit_target)[: qp.fit_op.shape[0] - qp.n_bridge]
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
    dt = as_trajectory(traj).dt
    if dt is None or traj.n_steps < 4:
        raise ParameterError("jerk_cost needs a uniformly sampled trajectory of >= 4 samples, "
                             f"got T = {traj.n_steps}, dt = {dt}")
    third = np.diff(traj.y, n=3, axis=0) / dt**3
    return float(np.sum(third**2) * dt)
