"""New movements from the motion database: search, join, encode (Denisa & Ude 2015, spec 2.2).

``synthesize(source, start, goal, level)`` finds partial paths between the start and the goal
(:func:`~motorbase.database.search.find_partial_paths`), turns each into time-stamped node
representatives (:func:`~motorbase.database.search.node_timeline`), joins them into one
jerk-minimal rest-to-rest trajectory (:func:`~motorbase.database.join.min_jerk_join`) and
encodes it as a movement primitive (by default a :class:`~motorbase.ModifiedDMP`). The
:class:`SynthesisReport` says what was found and how good it is.

Timing of node representatives (step 3): ``node_timeline`` places them by node durations
(spec 2.1: ``"clips"``; ``"dwell"``), by the clips' own transit times (``"transit"``), or --
the default -- consistently with the nodes' mean velocities (``"velocity"``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits, check_limits_argument
from ..core.trajectory import Trajectory, as_trajectory
from ..errors import ParameterError
from ..primitives.dmp import DMP
from ..primitives.modified_dmp import ModifiedDMP
from .join import JoinResult, min_jerk_join
from .search import SearchIndex, SearchResult, find_partial_paths
from .tree import MotionTree

__all__ = [
    "DURATION_RULES",
    "SMOOTHING_FRACTION",
    "SynthesisReport",
    "as_search_index",
    "clip_duration",
    "demo_pace",
    "join_nodes",
    "node_durations",
    "node_timeline",
    "peak_jerk",
    "synthesize",
    "transit_times",
    "velocity_times",
]


@dataclass(frozen=True)
class SynthesisReport:
    """What :func:`synthesize` found.

    Attributes
    ----------
    partial_paths : list of list of int
        Node ids (global) of each partial path at ``level``.
    level, found_level : int
        Requested level L and the level l* where start and goal were connected.
    levels_searched : list of int
    n_partial_paths : int
    duration_s : float
    jerk_cost : float
        ``int |y'''|^2 dt`` of the joined trajectory (units^2 / s^5).
    peak_jerk, dmp_peak_jerk : float
        ``max_t |y'''(t)|`` of the joined trajectory and of the primitive's rollout (units / s^3).
    goal_error, dmp_goal_error : float
        ``|y(T) - goal|`` of the joined trajectory and of the primitive's rollout (units).
    fidelity_rmse : float
        RMS distance of the joined trajectory to the node representatives (units).
    objective : float
        Optimal value of the joining QP.
    time_scale : float
        Time stretch the limits imposed on the join (1.0: none).
    limit_check : dict or None
        :meth:`~motorbase.core.limits.LimitCheck.to_dict` of the joined trajectory against
        the limits applied (peak / bound ratios), None without limits.
    n_bridge_points : int
        Straight-line points the workspace guard added across gaps (0: the plain join
        stayed inside the box), :func:`~motorbase.database.join.min_jerk_join`.
    """

    partial_paths: list
    level: int
    found_level: int
    levels_searched: list
    n_partial_paths: int
    duration_s: float
    jerk_cost: float
    peak_jerk: float
    dmp_peak_jerk: float
    goal_error: float
    dmp_goal_error: float
    fidelity_rmse: float
    objective: float
    time_scale: float = 1.0
    limit_check: dict | None = None
    n_bridge_points: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return asdict(self)


DURATION_RULES = ("velocity", "transit", "dwell", "clips")
# when, within the first (last) node's stay, a rest-to-rest movement is at the node's mean
# position: y - y0 ~ j0 t^3 / 6 near rest, whose mean over [0, T] is reached at 4^(-1/3) T
_REST_FRACTION = 4.0 ** (-1.0 / 3.0)
# floor of the join's time scale, as a fraction of the demonstrations' duration (join_nodes)
SMOOTHING_FRACTION = 0.05


def node_durations(tree: MotionTree, level: int, dt: float, rule: str = "dwell") -> np.ndarray:
    """Duration (s) of every node of the tree as seen at ``level``, shape (M,).

    ``"clips"``: ``T = (n_frames / n_clips) dt`` (spec 2.1, the re-implementation's rule).
    ``"dwell"`` (also used by ``"transit"``) [DES]: the frame-weighted mean stay of a clip,
    ``T = sum_c n_c^2 / sum_c n_c dt`` with ``n_c`` the frames of clip c in the node -- the
    same for a node one clip crosses, but not shortened by a few stray frames of other clips.
    """
    if not isinstance(rule, str) or rule not in DURATION_RULES:
        raise ParameterError(f"duration_rule must be one of {DURATION_RULES}, got {rule!r}")
    if rule == "clips":
        return tree.node_duration(dt)
    owner, _, counts, _ = _clip_visits(tree, level)
    num = np.bincount(owner, weights=counts ** 2, minlength=tree.n_nodes)
    den = np.bincount(owner, weights=counts, minlength=tree.n_nodes)
    out = tree.node_duration(dt).astype(float)
    has = den > 0
    out[has] = num[has] / den[has] * dt
    return out


def _clip_visits(tree: MotionTree, level: int):
    """Per (node, clip) visit at ``level``: node (V,), clip code (V,), frame count (V,) and
    mean frame index (V,), sorted by ``node * n_clips + clip``."""
    nodes = tree.frame_nodes(level)
    _, clip = np.unique(tree.frame_clip, return_inverse=True)
    n_clips = int(clip.max()) + 1
    pairs, inverse, counts = np.unique(nodes * n_clips + clip, return_inverse=True,
                                       return_counts=True)
    mean_index = np.bincount(inverse, weights=tree.frame_index.astype(float)) / counts
    return pairs // n_clips, pairs % n_clips, counts.astype(float), mean_index


def index_durations(index: SearchIndex, level: int, rule: str) -> np.ndarray:
    """:func:`node_durations` of an index, memoised per (level, rule)."""
    key = ("durations", level, rule)
    if key not in index._cache:
        index._cache[key] = node_durations(index.tree, level, index.dt, rule)
    return index._cache[key]


def transit_times(index: SearchIndex, level: int, nodes: ArrayLike) -> np.ndarray:
    """Time (s) between consecutive nodes of a path, as the demonstrations took it, (n - 1,).

    For an edge k -> l: the mean, over clips visiting both nodes with a later mean frame
    time in l than in k, of that difference, weighted by ``min(n_c(k), n_c(l))`` [DES].
    An edge no clip traverses forwards gets the ``"dwell"`` spacing (mean of the two
    node durations).
    """
    key = ("visits", level)
    if key not in index._cache:
        owner, clip, counts, mean_index = _clip_visits(index.tree, level)
        n_clips = int(clip.max()) + 1
        index._cache[key] = (owner * n_clips + clip, n_clips, counts, mean_index,
                             np.r_[np.searchsorted(owner, np.arange(index.tree.n_nodes)),
                                   owner.size])
    pair_key, n_clips, counts, mean_index, bounds = index._cache[key]
    nodes = np.asarray(nodes, dtype=np.int64)
    dwell = index_durations(index, level, "dwell")
    out = 0.5 * (dwell[nodes[1:]] + dwell[nodes[:-1]])
    if nodes.size < 2:
        return out
    src, dst = nodes[:-1], nodes[1:]
    # every visit (node k, clip c) of a source node, looked up at the edge's target node
    lengths = bounds[src + 1] - bounds[src]
    edge = np.repeat(np.arange(src.size), lengths)
    rows = np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths) \
        + np.repeat(bounds[src], lengths)
    want = dst[edge] * n_clips + pair_key[rows] % n_clips
    hit = np.minimum(np.searchsorted(pair_key, want), pair_key.size - 1)
    found = pair_key[hit] == want
    delta = np.where(found, mean_index[hit] - mean_index[rows], 0.0)
    weight = np.where(found & (delta > 0), np.minimum(counts[rows], counts[hit]), 0.0)
    total = np.bincount(edge, weights=weight, minlength=src.size)
    moved = np.bincount(edge, weights=weight * delta, minlength=src.size)
    good = total > 0
    out[good] = moved[good] / total[good] * index.dt
    return out


def velocity_times(index: SearchIndex, level: int, nodes: ArrayLike,
                   kappa: float = 0.1) -> np.ndarray:
    """Time (s) between consecutive node representatives from the nodes' mean velocities.

    A representative is the mean position of its node's frames and ``v_k`` the mean velocity
    of the same frames, so ``x_l - x_k ~ vbar dt`` with ``vbar = (v_k + v_l) / 2``. The
    least-squares ``dt``, pulled towards the :func:`transit_times` value ``dt_tr`` where the
    nodes hardly move [DES]::

        dt = (dx . vbar + kappa^2 V^2 dt_tr) / (|vbar|^2 + kappa^2 V^2)

    with ``V`` the median ``|vbar|`` along the path. Unlike per-clip clocks this stays
    consistent with the representatives in nodes that mix frames of several clips.

    Tried and rejected: a floor ``dt >= |dx| / (b max(|v_k|, |v_l|))`` (representatives no
    faster than b times their nodes' mean speed). On the 10^5-frame benchmark it removed
    the few steps that run at up to 21x their nodes' speed (99th percentile 3.5x) but left
    the joins' width unchanged; on the discovery scenario's coarse level, whose hub nodes
    average velocities of clips going different ways, it slowed the movements: demonstrated
    pairs reproduced to 18-31 % instead of 12 %, generalisation error 7-21 % (b = 6 .. 1.5).
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    transit = transit_times(index, level, nodes)
    if index.scaler is None or nodes.size < 2:
        return transit
    d = index.scaler.n_position
    vel = index.scaler.inverse_transform(index.tree.mean[nodes])[:, d:]
    pos = index.tree.representative[nodes]
    vbar = 0.5 * (vel[1:] + vel[:-1])
    v2 = np.sum(vbar**2, axis=1)
    ridge = kappa**2 * max(float(np.median(v2)), 1e-300)
    steps = (np.sum(np.diff(pos, axis=0) * vbar, axis=1) + ridge * transit) / (v2 + ridge)
    return np.where(steps > 0, steps, transit)


def node_timeline(tree: MotionTree, nodes: ArrayLike, dt: float,
                  durations: np.ndarray | None = None,
                  steps: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Time stamps (n,) and representatives (n, P) of a node sequence (spec 2.1).

    Consecutive representatives are ``steps`` (n - 1,) apart, by default the mean of their
    two node durations (``durations`` (M,), default ``tree.node_duration(dt)``); the first
    is at t = 0.
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    if steps is None:
        d = (tree.node_duration(dt) if durations is None else durations)[nodes]
        steps = 0.5 * (d[1:] + d[:-1])
    return np.r_[0.0, np.cumsum(steps)], tree.representative[nodes].copy()


def as_search_index(source: Any, index: str = "default") -> SearchIndex:
    """A :class:`SearchIndex` from a SearchIndex, a StoredIndex or a MotionStore."""
    if isinstance(source, SearchIndex):
        return source
    if hasattr(source, "load_index"):
        return SearchIndex.from_store(source, index)
    if all(hasattr(source, a) for a in ("tree", "graphs", "scaler", "params")):
        return SearchIndex.from_stored(source)
    raise ParameterError(f"expected a MotionStore, StoredIndex or SearchIndex, got "
                         f"{type(source).__name__}")


def clip_duration(index: SearchIndex) -> float:
    """Median duration (s) of the indexed clips, ``(n_frames - 1) dt``, memoised per index."""
    if "clip_duration" not in index._cache:
        _, counts = np.unique(index.tree.frame_clip, return_counts=True)
        index._cache["clip_duration"] = float(np.median(counts) - 1) * index.dt
    return index._cache["clip_duration"]


def peak_jerk(traj: Trajectory) -> float:
    """``max_k |Delta^3 y_k| / dt^3`` over a uniformly sampled trajectory (units / s^3)."""
    dt = as_trajectory(traj).dt
    if dt is None or traj.n_steps < 4:
        raise ParameterError("peak_jerk needs a uniformly sampled trajectory of >= 4 samples")
    return float(np.max(np.linalg.norm(np.diff(traj.y, 3, axis=0), axis=1)) / dt**3)


def demo_pace(index: SearchIndex) -> float:
    """Mean speed of the indexed demonstrations (units/s), memoised per index.

    ``sum_k n_k |vbar_k| / sum_k n_k`` over the nodes k of the deepest level, ``n_k`` their
    frames and ``vbar_k`` their mean velocity (raw units, through the state scaler): at the
    deepest level a node holds a short stretch of motion, so ``|vbar_k|`` is the speed
    there, and the frame-weighted mean is the demonstrations' mean speed [DES].
    """
    if "pace" not in index._cache:
        nodes = np.unique(index.tree.frame_nodes(index.tree.n_levels - 1))
        d = index.scaler.n_position
        vel = index.scaler.inverse_transform(index.tree.mean[nodes])[:, d:]
        weights = index.tree.n_frames[nodes].astype(float)
        index._cache["pace"] = float(np.sum(weights * np.linalg.norm(vel, axis=1))
                                     / weights.sum())
    return index._cache["pace"]


def join_nodes(index: SearchIndex, partial_paths: list, level: int, start: np.ndarray,
               goal: np.ndarray, lam: float = 0.1, duration_rule: str = "velocity",
               smoothing: float = SMOOTHING_FRACTION, dt: float | None = None,
               limits: Limits | None = None, policy: str = "scale") -> JoinResult:
    """Join node sequences (global ids at ``level``) into one trajectory ``start`` -> ``goal``.

    The start and goal nodes are represented by ``start`` and ``goal`` themselves (the query
    lies in them; a leaf that stopped splitting may mix frames of several clips, so its mean
    can be far from the query), in the spirit of spec 2.1's final-frame rule. They sit at
    the beginning and the end of their node's stay ``T0`` (``T1`` at the goal), so the
    first and last spacing get an extra ``4^(-1/3) T0 ~ 0.63 T0`` [DES]: the movement is at
    rest there (the join's boundary conditions), ``y - y0 ~ j0 t^3 / 6``, and the mean of a
    cubic over ``[0, T0]`` -- the node's representative -- is reached at ``4^(-1/3) T0``,
    not at ``T0 / 2`` (the midpoint of a uniform motion). With ``T0 / 2`` the join left the
    start about 0.02 s early on the discovery scenario and its peak jerk (at t = 0) reached
    1.006x (defaults) and 1.018x (small config) the demonstrations' largest; with the cubic
    rule 0.84x and 0.89x.

    Smoothing time scale [DES]: :func:`~motorbase.database.join.min_jerk_join` measures time
    in units of the median spacing ``Delta`` of the representatives, smoothing features
    faster than about ``lam^(1/6) / Delta`` rad/s -- a cutoff that rises as levels get finer.
    At the deepest level of the discovery scenario (``Delta`` ~ 17 ms) the join followed the
    wiggles of hub leaves mixing clips at different phases (representatives stepping back
    1 cm within 10 ms): peak jerk 3.4x median, 8.7x max the demonstrations' largest. So the
    unit is floored by a fraction of the demonstrations' own duration::

        time_scale = max(Delta_median, smoothing * clip_duration(index))

    ``smoothing = 0.05`` (0.1 s for the discovery clips of 2 s) leaves level 6 bit-identical
    (``Delta_median`` ~ 0.15 s) and gives 0.74x / 0.89x at the deepest level, reproduction
    still 1.8 % max RMSE. Floors tried there (max ratio / max reproduction): 0.02 s 6.4x /
    1.8 %, 0.05 s 1.13x / 1.8 %, 0.067 s 0.84x, 0.1 s 0.89x, 0.15 s 0.87x / 2.9 %, 0.2 s
    0.75x / 5.5 %, 0.3 s 0.48x / 9.7 %. On the 10^5-frame benchmark the results' peak jerk
    over the clips' largest falls from 0.73x / 3.2x to 0.21x / 0.50x, the fit RMSE to the
    points rises from 0.008 to 0.066 (range ~2). Rejected: 0.05 of the *movement's* duration
    (fit RMSE 0.24 there: long multi-clip results were over-smoothed); weighting points by
    the time they represent (quadrature of ``int |y - x|^2 dt``): 0.92x / 2.5 % at the
    deepest level, 0.92x at level 6. ``smoothing = 0`` restores the node-spacing unit.

    Gaps between paths without a speed of their own (paths of one node, a single point)
    are timed by distance at the demonstrations' pace, :func:`demo_pace` [DES] -- before,
    by ``|goal - start|`` over the nodes' dwell times, which made a 3.5 m jump of the
    issue-11 example last 0.08 s (84 m/s; the demonstrations' peak is 0.93 m/s). A
    rest-to-rest join of distance ``L`` in ``L / v_pace`` peaks at ``1.875 v_pace``
    (minimum jerk), about the demonstrations' own peak for reaching motions. The grid has
    at least 8 samples (a very short movement gets a longer lead-out instead of an error).
    ``dt`` is the grid step (default the index's), ``limits`` / ``policy`` go to
    :func:`~motorbase.database.join.min_jerk_join` (workspace-guarded bridges, time
    re-parametrisation).
    """
    if not np.isfinite(smoothing) or smoothing < 0:
        raise ParameterError(f"smoothing must be a non-negative fraction of the clips' "
                             f"duration, got {smoothing!r}")
    durations = index_durations(index, level, duration_rule)
    step_rule = {"velocity": velocity_times, "transit": transit_times}.get(duration_rule)
    timed = [node_timeline(index.tree, p, index.dt, durations,
                           None if step_rule is None else step_rule(index, level, p))
             for p in partial_paths]
    first, last = partial_paths[0], partial_paths[-1]
    t0, x0 = timed[0]
    x0[0] = start
    t0[1:] += _REST_FRACTION * durations[first[0]]
    t1, x1 = timed[-1]
    x1[-1] = goal
    if t1.size > 1:
        t1[-1] += _REST_FRACTION * durations[last[-1]]
    pace = demo_pace(index)
    if not pace > 0:     # demonstrations that never move: the old dwell-time rule
        total = float(sum(durations[np.asarray(p)].sum() for p in partial_paths))
        pace = max(float(np.linalg.norm(goal - start)), 1e-12) / max(total, index.dt)
    return min_jerk_join(timed, start=start, goal=goal, dt=index.dt if dt is None else dt,
                         lam=lam, speed=pace, min_time_scale=smoothing * clip_duration(index),
                         limits=limits, policy=policy, min_samples=8)


def synthesize(source: Any, start: ArrayLike, goal: ArrayLike, level: int = -1, *,
               index: str = "default", lam: float = 0.1, max_climb: int | None = None,
               duration_rule: str = "velocity", primitive: str = "modified",
               dmp: DMP | ModifiedDMP | None = None, smoothing: float = SMOOTHING_FRACTION,
               dt: float | None = None, limits: Any = "index", policy: str = "scale"
               ) -> tuple[Trajectory, DMP | ModifiedDMP, SynthesisReport]:
    """A new movement from ``start`` to ``goal`` built from the database (spec 2.2 steps 1-5).

    Parameters
    ----------
    source : MotionStore, StoredIndex or SearchIndex
        The database (a store's index ``index`` is loaded).
    start, goal : array-like, shape (D,) or (2 D,)
        Positions (velocity zero) or raw states ``[x, xdot]`` in the clips' units.
    level : int, default -1
        Target level L (negative counts from the deepest).
    lam : float, default 0.1
        Fidelity weight of the joining (:func:`~motorbase.database.join.min_jerk_join`),
        lower than the join's own default 1e4: node representatives carry node-scale noise
        (a leaf may mix frames of several clips at different phases) and ``lam = 1e4``
        follows it -- 23x to 550x the demonstrations' peak jerk on the discovery scenario,
        against 0.6x (median) with 0.1, which still reproduces demonstrations to 1.2 %.
        Its unit of time is floored by ``smoothing`` (below), so the same ``lam`` smooths
        alike at every level.
    max_climb : int, optional
        Limit on climbing to coarser levels (``0``: level L only).
    duration_rule : {"velocity", "transit", "dwell", "clips"}
        How representatives are timed: ``"velocity"`` from the nodes' mean velocities
        (:func:`~motorbase.database.search.velocity_times`), ``"transit"`` the clips' own
        time between consecutive nodes (:func:`~motorbase.database.search.transit_times`),
        else spacing by node durations (:func:`~motorbase.database.search.node_durations`).
    primitive : {"modified", "dmp"}, default "modified"
        What encodes the joined trajectory (:meth:`~motorbase.database.join.JoinResult.to_dmp`):
        a :class:`~motorbase.ModifiedDMP` (Kulvicius et al. 2012; its moving sigmoid target
        starts at the start, so its spring does not pull at t = 0) or a standard
        :class:`~motorbase.DMP` (JSI preset), whose acceleration jumps at t = 0 by
        ``alpha_z beta_z (g - y0) / tau^2``. On the discovery scenario the rollouts' peak jerk
        over the demonstrations' largest (level 6) is 0.65 max (0.47 median) with "modified" against
        1.89 (1.26) with "dmp" (0.84, 0.55 for the joined trajectories).
    dmp : DMP or ModifiedDMP, optional
        Unfitted template for the encoding (overrides ``primitive``); default
        ``JoinResult.to_dmp(primitive=primitive)`` (kernels by content, fitted on 10 samples
        per kernel; its default rollout step is the database's ``dt``).
    smoothing : float, default 0.05
        Floor of the join's time scale, as a fraction of the clips' median duration
        (:func:`join_nodes`). Discovery, deepest level, 180 new movements: peak jerk 0.74x
        median, 0.89x max the demonstrations' (rollout 0.76x, 0.88x); 3.4x, 8.7x with 0.
    dt : float, optional
        Grid step of the joined trajectory (s); default the index's sampling step.
    limits : "index", Limits, None or False, default "index"
        What the new movement must respect. ``"index"``: the limits the index derived
        from its demonstrations (:attr:`SearchIndex.limits`, see
        :func:`~motorbase.database.build_index`: bounding box + 10 % margin, peak
        velocity / speed / acceleration / jerk x 1.5; an index saved without them gets no
        check). A :class:`~motorbase.Limits` overrides them; ``None`` or ``False``
        disables the check (the plain join). A movement too fast is time-stretched
        (:func:`~motorbase.database.join.min_jerk_join`), one leaving the box is bridged
        inside it or refused.
    policy : {"scale", "raise"}
        ``"raise"``: refuse a movement that breaks a derivative bound instead of stretching.

    Returns
    -------
    trajectory : Trajectory
        The joined trajectory, rest to rest, exactly from ``start`` to ``goal``.
    primitive : ModifiedDMP or DMP
        The primitive fitted to it.
    report : SynthesisReport

    Raises
    ------
    ParameterError
        Bad start/goal shapes or values, an empty or unknown index, or an unreachable goal
        within ``max_climb``.
    InfeasibleMovementError
        The movement would leave the workspace box (e.g. a start or goal outside it), or
        break a derivative bound with ``policy="raise"``.
    """
    idx = as_search_index(source, index)
    if isinstance(limits, str):
        if limits != "index":
            raise ParameterError(f"limits must be 'index', a Limits, None or False, "
                                 f"got {limits!r}")
        limits = idx.limits
    limits = check_limits_argument(limits)
    d = idx.scaler.n_position
    s_a, s_b = idx.state(start), idx.state(goal)
    x_a = np.asarray(start, dtype=float).reshape(-1)[:d]
    x_b = np.asarray(goal, dtype=float).reshape(-1)[:d]
    found: SearchResult = find_partial_paths(idx, None, s_a, s_b, level, max_climb)
    joined = join_nodes(idx, found.partial_paths, found.level, x_a, x_b, lam, duration_rule,
                        smoothing, dt, limits, policy)
    traj = joined.trajectory
    encoded = joined.to_dmp(primitive=primitive, template=dmp)
    rollout = encoded.rollout()
    report = SynthesisReport(
        partial_paths=[[int(n) for n in p] for p in found.partial_paths], level=found.level,
        found_level=found.found_level, levels_searched=list(found.levels_searched),
        n_partial_paths=len(found.partial_paths), duration_s=traj.duration,
        jerk_cost=joined.jerk_cost, peak_jerk=peak_jerk(traj),
        dmp_peak_jerk=peak_jerk(rollout),
        goal_error=float(np.linalg.norm(traj.y[-1] - x_b)),
        dmp_goal_error=float(np.linalg.norm(rollout.y[-1] - x_b)),
        fidelity_rmse=joined.fidelity_rmse, objective=joined.objective,
        time_scale=float(joined.trajectory.meta.get("time_scale", 1.0)),
        limit_check=None if limits is None else limits.check(traj).to_dict(),
        n_bridge_points=joined.qp.n_bridge)
    return traj.with_meta(name="synthesized", level=found.level,
                          found_level=found.found_level), encoded, report
