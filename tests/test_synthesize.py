"""Tests of synthesis (search + join + DMP) and of the planners' discrete face (spec 2.7)."""

from __future__ import annotations

import numpy as np
import pytest

from motorbase import DMP, ModifiedDMP, Trajectory
from motorbase.database import MotionStore, build_index
from motorbase.database.join import jerk_cost, linear_join, min_jerk_join
from motorbase.database.planning import SymbolicPlanner
from motorbase.database.search import SearchIndex
from motorbase.database.synthesize import (
    SMOOTHING_FRACTION,
    clip_duration,
    join_nodes,
    node_timeline,
    peak_jerk,
    synthesize,
)
from motorbase.errors import ParameterError


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def via_demo(points, duration=1.0, dt=0.01) -> Trajectory:
    pts = np.asarray(points, dtype=float)
    return min_jerk_join([(np.linspace(0, duration, len(pts)), pts)], dt=dt,
                         lam=np.inf).trajectory


def corridor_demo(y0, y1, duration=2.0, dt=0.01, t1=0.7, t2=1.3) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, dt)

    def piece(a, b, t0, t_end):
        return a + (b - a) * min_jerk(np.clip((t - t0) / (t_end - t0), 0, 1))

    y = np.where(t < t1, piece(y0, 0.5, 0.0, t1),
                 np.where(t <= t2, 0.5, piece(0.5, y1, t2, duration)))
    return Trajectory(t, np.c_[piece(0.0, 2.0, 0.0, duration), y])


def line_demo(y, duration=1.0, dt=0.01) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, dt)
    return Trajectory(t, np.c_[min_jerk(t / duration), np.full_like(t, y)])


def normalised_rmse(a: Trajectory, b: Trajectory) -> float:
    """RMSE between two movements on normalised time, relative to b's range."""
    s = np.linspace(0, 1, 400)
    ya = np.column_stack([np.interp(s * a.duration, a.t - a.t[0], a.y[:, d]) for d in range(2)])
    yb = np.column_stack([np.interp(s * b.duration, b.t - b.t[0], b.y[:, d]) for d in range(2)])
    return float(np.sqrt(np.mean(np.sum((ya - yb) ** 2, axis=1))) / np.ptp(b.y, axis=0).max())


DEMOS = [via_demo([[0, 0], [0.5, 0.5], [1, 0]]), via_demo([[0, 1], [0.5, 1.5], [1, 1]]),
         via_demo([[0, -1], [0.5, -0.2], [1.2, -1]])]


@pytest.fixture(scope="module")
def index():
    return SearchIndex.build(DEMOS)


@pytest.fixture(scope="module")
def crossing():
    a, c = corridor_demo(0.0, 1.0), corridor_demo(1.0, 0.0)
    return (a, c), SearchIndex.build([a, c])


# ---------------------------------------------------------------- synthesize
def test_reproduction_of_a_demonstrated_pair(index):
    for demo in DEMOS:
        traj, dmp, report = synthesize(index, demo.y[0], demo.y[-1])
        assert report.n_partial_paths == 1 and report.found_level == report.level
        assert normalised_rmse(traj, demo) < 0.05
        assert traj.duration == pytest.approx(demo.duration, rel=0.05)
        assert report.goal_error < 1e-9
        # the start and goal nodes are timed for a start at rest (join_nodes): the join leaves
        # the start no faster than the demonstration (measured 0.86-0.89 of its peak jerk;
        # 0.91-1.03 when the start node's representative was put at half its stay)
        assert report.peak_jerk <= peak_jerk(demo)
        np.testing.assert_allclose(traj.y[0], demo.y[0], atol=1e-9)
        np.testing.assert_allclose(traj.yd[[0, -1]], 0.0, atol=1e-9)
        assert isinstance(dmp, ModifiedDMP)
        assert report.dmp_goal_error < 0.01 * np.ptp(demo.y, axis=0).max()
        assert report.dmp_peak_jerk == pytest.approx(peak_jerk(dmp.rollout()))


def test_primitive_option_and_the_smoother_default(index):
    demo = DEMOS[0]
    _, smooth, rep = synthesize(index, demo.y[0], demo.y[-1])
    _, standard, rep_dmp = synthesize(index, demo.y[0], demo.y[-1], primitive="dmp")
    assert type(smooth) is ModifiedDMP and type(standard) is DMP
    assert rep.peak_jerk == rep_dmp.peak_jerk                 # same joined trajectory
    # the moving target starts at y0: no spring pull at t = 0 for the forcing term to cancel
    assert rep.dmp_peak_jerk < rep_dmp.dmp_peak_jerk
    for r in (rep, rep_dmp):
        assert r.dmp_goal_error < 0.01 * np.ptp(demo.y, axis=0).max()
    with pytest.raises(ParameterError, match="primitive must be one of"):
        synthesize(index, demo.y[0], demo.y[-1], primitive="promp")


def test_recombination_gives_the_crossed_movement(crossing):
    (a, c), idx = crossing
    traj, _, report = synthesize(idx, c.y[0], a.y[-1])
    crossed = corridor_demo(1.0, 1.0)             # C's first part, A's second part
    assert normalised_rmse(traj, crossed) < 0.05
    assert normalised_rmse(traj, a) > 0.1 and normalised_rmse(traj, c) > 0.1  # not a demo
    assert report.n_partial_paths == 1
    # measured 1.06: within 10 % of the demonstrations' peak jerk
    assert report.peak_jerk < 1.1 * max(peak_jerk(a), peak_jerk(c))


def test_coarse_level_fallback_reports_levels_and_gaps():
    demos = [line_demo(0.0), line_demo(0.3)]
    idx = SearchIndex.build(demos)
    traj, _, report = synthesize(idx, demos[0].y[0], demos[1].y[-1])
    assert report.n_partial_paths >= 2
    assert report.found_level < report.level
    assert report.levels_searched[0] == report.level
    assert report.levels_searched[-1] == report.found_level
    np.testing.assert_allclose(traj.y[-1], demos[1].y[-1], atol=1e-9)
    assert report.goal_error < 1e-9


def test_joined_jerk_below_linear_join_of_the_same_partial_paths(crossing):
    (a, c), idx = crossing
    traj, _, report = synthesize(idx, c.y[0], a.y[-1])
    paths = [node_timeline(idx.tree, p, idx.dt) for p in report.partial_paths]
    assert jerk_cost(traj) < jerk_cost(linear_join(paths, c.y[0], a.y[-1], dt=idx.dt))


@pytest.fixture(scope="module")
def small_discovery():
    from motorbase.scenarios import discovery

    cfg = discovery.SMALL_CONFIG
    demos, starts, goals, pairs = discovery.make_demonstrations(cfg)
    new = [(starts[r], goals[g]) for r in range(len(starts)) for g in range(len(goals))
           if (r, g) not in set(pairs)]
    return demos, new, SearchIndex.build(demos), max(peak_jerk(d) for d in demos)


def test_deepest_level_new_movements_no_jerkier_than_the_demonstrations(small_discovery):
    # the smoothing floor (0.05 of the clips' 2 s): measured 0.85 max (joined and rollout);
    # with the node-spacing unit (smoothing=0) the joins follow the hub leaves' wiggles
    from motorbase.scenarios.discovery import _normalised_rmse

    demos, new, idx, peak = small_discovery
    ratios = []
    for start, goal in new:
        traj, _, rep = synthesize(idx, start, goal, level=-1)
        ratios.append((rep.peak_jerk / peak, rep.dmp_peak_jerk / peak))
        assert rep.goal_error < 1e-9 and rep.dmp_goal_error < 1e-3
        np.testing.assert_allclose(np.r_[traj.yd[[0, -1]], traj.ydd[[0, -1]]], 0.0, atol=1e-9)
    assert np.max(ratios) < 0.9
    rough = [synthesize(idx, s, g, level=-1, smoothing=0.0)[2].peak_jerk / peak for s, g in new]
    assert max(rough) > 1.5
    for demo in demos:                          # fidelity kept: demonstrations reproduced
        assert _normalised_rmse(synthesize(idx, demo.y[0], demo.y[-1], level=-1)[0],
                                demo) < 0.03


def test_join_time_scale_is_floored_by_the_clips_duration(small_discovery):
    demos, new, idx, _ = small_discovery
    assert clip_duration(idx) == pytest.approx(demos[0].duration)
    found_fine = synthesize(idx, *new[0], level=-1)[2]
    joined = join_nodes(idx, found_fine.partial_paths, found_fine.level, *new[0])
    steps = np.concatenate([np.diff(t) for t, _ in joined.timeline.paths])
    floor = SMOOTHING_FRACTION * clip_duration(idx)
    assert np.median(steps) < floor                 # deepest level: nodes finer than the floor
    assert joined.qp.h == pytest.approx(idx.dt / floor)
    with pytest.raises(ParameterError, match="smoothing"):
        join_nodes(idx, found_fine.partial_paths, found_fine.level, *new[0], smoothing=-1.0)


def test_report_is_json_ready(index):
    import json

    _, _, report = synthesize(index, DEMOS[0].y[0], DEMOS[0].y[-1])
    data = json.loads(json.dumps(report.to_dict()))
    assert data["n_partial_paths"] == 1 and data["levels_searched"] == [data["level"]]


def test_synthesize_from_a_store(tmp_path):
    with MotionStore(tmp_path / "db.sqlite") as store:
        for k, demo in enumerate(DEMOS):
            store.add_clip(demo, f"demo{k}")
        build_index(store)
        traj, _, _ = synthesize(store, DEMOS[1].y[0], DEMOS[1].y[-1])
        assert normalised_rmse(traj, DEMOS[1]) < 0.05
        with pytest.raises(ParameterError, match="no index named"):
            synthesize(store, DEMOS[1].y[0], DEMOS[1].y[-1], index="missing")


def test_empty_store_is_a_clear_error(tmp_path):
    with MotionStore(tmp_path / "empty.sqlite") as store, pytest.raises(ParameterError):
        synthesize(store, [0.0, 0.0], [1.0, 0.0])


def test_bad_start_and_goal(index):
    with pytest.raises(ParameterError, match="position"):
        synthesize(index, [0.0, 0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ParameterError, match="non-finite"):
        synthesize(index, [0.0, np.nan], [1.0, 0.0])
    with pytest.raises(ParameterError, match="MotionStore"):
        synthesize("not a database", [0.0, 0.0], [1.0, 0.0])


def test_unreachable_goal_within_max_climb():
    demos = [line_demo(0.0), line_demo(0.3)]
    idx = SearchIndex.build(demos)
    with pytest.raises(ParameterError, match="unreachable"):
        synthesize(idx, demos[0].y[0], demos[1].y[-1], max_climb=0)


# ---------------------------------------------------------------- planning
def test_plan_between_symbols_on_a_demonstration(index):
    planner = SymbolicPlanner(index)
    path = index.tree.clip_path(0, -1)
    plan = planner.plan(path[2], path[-3])
    np.testing.assert_array_equal(plan.symbols, path[2:-2])
    assert 0 < plan.probability <= 1
    tree = index.tree
    np.testing.assert_allclose(plan.trajectory.y[0], tree.representative[path[2]], atol=1e-9)
    np.testing.assert_allclose(plan.trajectory.y[-1], tree.representative[path[-3]], atol=1e-9)
    assert isinstance(plan.primitive, ModifiedDMP)       # JoinResult.to_dmp's default
    assert planner.sequence_probability(plan.symbols) == pytest.approx(plan.probability)


def test_to_symbols_maps_a_demonstration_to_its_node_sequence(index):
    planner = SymbolicPlanner(index)
    for level in (3, -1):
        for k, demo in enumerate(DEMOS):
            np.testing.assert_array_equal(planner.to_symbols(demo, level),
                                          index.tree.clip_path(k, level))


def test_planning_errors(index):
    planner = SymbolicPlanner(index)
    level_nodes = planner.symbols(-1)
    other = index.tree.clip_path(1, -1)
    first = index.tree.clip_path(0, -1)
    with pytest.raises(ParameterError, match="not a symbol"):
        planner.plan(10**6, level_nodes[0])
    with pytest.raises(ParameterError, match="node id"):
        planner.plan("a", level_nodes[0])
    with pytest.raises(ParameterError, match="same"):
        planner.plan(first[1], first[1])
    with pytest.raises(ParameterError, match="cannot be reached.*synthesize|cannot be reached"):
        planner.plan(first[1], other[-2])
    with pytest.raises(ParameterError, match="D = 1"):
        planner.to_symbols(Trajectory([0, 1], [[0.0], [1.0]]))
