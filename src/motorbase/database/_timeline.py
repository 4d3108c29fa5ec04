"""Timeline of a join: partial paths and the gaps between them laid on one time axis.

``Timeline``         the paths' own time stamps, where each sits on the joined axis, the gaps.
``layout_timeline``  the layout rule of :func:`~motorbase.database.join.min_jerk_join`
                     (spec 2.3), shared by ``min_jerk_join`` and ``linear_join``.
``GAP_SPEED_BAND``   default band around the overall pace that gap speeds are held in.
``bridge_points``    straight-line points across the gaps (the workspace-guarded join).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.trajectory import Trajectory
from ..core.validation import check_sample_count
from ..errors import ParameterError

__all__ = ["GAP_SPEED_BAND", "Timeline", "bridge_points", "layout_timeline"]

GAP_SPEED_BAND = 1.5   # gap speeds within [1/1.5, 1.5] x the pace of all paths (min_jerk_join)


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
    n = check_sample_count(float(np.ceil(cursor / dt - 1e-9)) + 1.0,
                           f"a joined movement of {cursor:.4g} s at dt = {dt:g} s", minimum=0)
    return Timeline(tuple(paths), tuple(intervals), tuple(gaps), start_v, goal_v, dt, n)


def _vector(value: ArrayLike, n_dims: int, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.shape != (n_dims,) or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be a finite vector of shape ({n_dims},), got {arr!r}")
    return arr.copy()


def bridge_points(timeline: Timeline, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points across every gap on the straight segment between its two ends, shape (B,), (B, D).

    A gap from ``(t_a, x_a)`` (start or the end of a partial path) to ``(t_b, x_b)`` (the
    next path's first point, or the goal at the last grid time) of duration
    ``g = t_b - t_a`` gets ``m = floor(g / spacing) - 1`` points (none if ``m < 1``)::

        t_j = t_a + g j / (m + 1),   x_j = x_a + (x_b - x_a) j / (m + 1),   j = 1 .. m

    i.e. the segment traversed at uniform speed. The segment lies in every convex region
    (a box) that holds both ends, so fitting them holds a jerk-minimal bridge inside the
    region instead of letting it carry the paths' acceleration across a long gap.
    """
    t_end = timeline.dt * (timeline.n_samples - 1)
    ends = [(0.0, timeline.start)]
    for (t0, t1), (_, x) in zip(timeline.intervals, timeline.paths):
        ends += [(t0, x[0]), (t1, x[-1])]
    ends.append((t_end, timeline.goal))
    times, points = [np.empty(0)], [np.empty((0, timeline.start.size))]
    for (t_a, x_a), (t_b, x_b) in zip(ends[0::2], ends[1::2]):
        m = int(np.floor((t_b - t_a) / spacing + 1e-9)) - 1
        if m < 1:
            continue
        frac = np.arange(1, m + 1) / (m + 1.0)
        times.append(t_a + (t_b - t_a) * frac)
        points.append(x_a + np.outer(frac, x_b - x_a))
    return np.concatenate(times), np.vstack(points)
