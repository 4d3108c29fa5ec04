"""Tests of the partial-path search (motorbase.database.search, spec 2.2 / 2.7)."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import Trajectory
from motorbase.database.join import min_jerk_join
from motorbase.database.search import SearchIndex, edge_costs, find_partial_paths
from motorbase.database.synthesize import (
    node_durations,
    node_timeline,
    transit_times,
    velocity_times,
)
from motorbase.errors import ParameterError


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def via_demo(points, duration=1.0, dt=0.01) -> Trajectory:
    """Rest-to-rest minimum-jerk movement through points equally spaced in time."""
    pts = np.asarray(points, dtype=float)
    times = np.linspace(0.0, duration, len(pts))
    return min_jerk_join([(times, pts)], dt=dt, lam=np.inf).trajectory


def corridor_demo(y0, y1, duration=2.0, dt=0.01, t1=0.7, t2=1.3) -> Trajectory:
    """x: 0 -> 2 (minimum jerk); y: y0 -> 0.5, holds 0.5 in [t1, t2], then -> y1."""
    t = np.arange(0.0, duration + 1e-9, dt)

    def piece(a, b, t0, t_end):
        return a + (b - a) * min_jerk(np.clip((t - t0) / (t_end - t0), 0, 1))

    x = piece(0.0, 2.0, 0.0, duration)
    y = np.where(t < t1, piece(y0, 0.5, 0.0, t1),
                 np.where(t <= t2, 0.5, piece(0.5, y1, t2, duration)))
    return Trajectory(t, np.c_[x, y])


def line_demo(y, duration=1.0, dt=0.01) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, dt)
    return Trajectory(t, np.c_[min_jerk(t / duration), np.full_like(t, y)])


@pytest.fixture(scope="module")
def three():
    demos = [via_demo([[0, 0], [0.5, 0.5], [1, 0]]), via_demo([[0, 1], [0.5, 1.5], [1, 1]]),
             via_demo([[0, -1], [0.5, -0.2], [1.2, -1]])]
    return demos, SearchIndex.build(demos)


@pytest.fixture(scope="module")
def crossing():
    a, c = corridor_demo(0.0, 1.0), corridor_demo(1.0, 0.0)
    return (a, c), SearchIndex.build([a, c])


@pytest.fixture(scope="module")
def parallel():
    demos = [line_demo(0.0), line_demo(0.3)]
    return demos, SearchIndex.build(demos)


def search(index, start, goal, **kwargs):
    return find_partial_paths(index, None, index.state(start), index.state(goal), **kwargs)


def clips_of(index, node):
    tree = index.tree
    return set(np.unique(tree.frame_clip[tree.node_frames(node)]).tolist())


# -------------------------------------------------------------------- spec 2.7
def test_reproduction_returns_the_demonstrations_own_node_sequence(three):
    demos, index = three
    for k, demo in enumerate(demos):
        res = search(index, demo.y[0], demo.y[-1])
        assert len(res.partial_paths) == 1 and res.found_level == res.level
        np.testing.assert_array_equal(res.partial_paths[0], index.tree.clip_path(k, -1))


def test_recombination_crosses_two_demonstrations(crossing):
    (a, c), index = crossing
    res = search(index, c.y[0], a.y[-1])         # C's start, A's goal: never demonstrated
    assert len(res.partial_paths) == 1
    path = res.partial_paths[0]
    owners = [clips_of(index, n) for n in path]
    shared = [i for i, o in enumerate(owners) if o == {0, 1}]
    assert shared, "the corridor nodes hold frames of both demonstrations"
    first, last = shared[0], shared[-1]
    assert all(o == {1} for o in owners[:first])          # C's first half
    assert all(o == {0} for o in owners[last + 1:])       # A's second half
    assert first > 3 and len(path) - last > 3
    assert res.start_node == index.tree.clip_path(1, -1)[0]
    assert res.goal_node == index.tree.clip_path(0, -1)[-1]


def test_coarse_level_fallback(parallel):
    demos, index = parallel
    res = search(index, demos[0].y[0], demos[1].y[-1])
    assert res.found_level < res.level == index.tree.n_levels - 1
    assert res.levels_searched == list(range(res.level, res.found_level - 1, -1))
    assert len(res.partial_paths) >= 2
    assert res.partial_paths[0][0] == res.start_node
    assert res.partial_paths[-1][-1] == res.goal_node
    nodes = set(index.tree.level_nodes(res.level).tolist())
    assert all(int(n) in nodes for n in res.nodes)
    assert clips_of(index, res.start_node) == {0} and clips_of(index, res.goal_node) == {1}


def test_unreachable_goal_without_climbing_is_a_clear_error(parallel):
    demos, index = parallel
    with pytest.raises(ParameterError, match="unreachable"):
        search(index, demos[0].y[0], demos[1].y[-1], max_climb=0)


def test_partial_paths_follow_graph_edges(crossing, parallel):
    for (_, index), (start, goal) in ((crossing, ([0, 1], [2, 1])),
                                      (parallel, ([0, 0], [1, 0.3]))):
        res = search(index, start, goal)
        costs = edge_costs(index.graphs, res.level)
        for path in res.partial_paths:
            loc = index.graphs.local(res.level, path)
            for i, j in pairwise(loc):
                assert costs[i, j] > 0            # an edge exists (cost >= 1e-9)


@settings(max_examples=25, deadline=None)
@given(st.floats(-0.2, 1.2), st.floats(-1.0, 1.5), st.floats(-0.2, 1.2), st.floats(-1.0, 1.5),
       st.integers(-4, -1))
def test_search_invariants(x0, y0, x1, y1, level):
    index = _THREE_INDEX
    res = search(index, [x0, y0], [x1, y1], level=level)
    lv = index.tree.n_levels + level
    assert res.level == lv and res.found_level <= lv
    assert res.start_node == res.partial_paths[0][0]
    assert res.goal_node == res.partial_paths[-1][-1]
    nodes = set(index.tree.level_nodes(lv).tolist())
    assert all(int(n) in nodes for n in res.nodes)
    costs = edge_costs(index.graphs, lv)
    for path in res.partial_paths:
        loc = index.graphs.local(lv, path)
        assert all(costs[i, j] > 0 for i, j in pairwise(loc))


_THREE_INDEX = SearchIndex.build([via_demo([[0, 0], [0.5, 0.5], [1, 0]]),
                                  via_demo([[0, 1], [0.5, 1.5], [1, 1]]),
                                  via_demo([[0, -1], [0.5, -0.2], [1.2, -1]])])


def test_deterministic(crossing):
    (a, c), index = crossing
    again = SearchIndex.build([a, c])
    r1, r2 = search(index, c.y[0], a.y[-1]), search(again, c.y[0], a.y[-1])
    assert [p.tolist() for p in r1.partial_paths] == [p.tolist() for p in r2.partial_paths]


# ------------------------------------------------------------------ edge costs
def test_edge_costs_are_minus_log_of_renormalised_off_diagonal_probabilities(three):
    _, index = three
    for level in (2, index.tree.n_levels - 1):
        q = edge_costs(index.graphs, level).copy()
        q.data = np.exp(-q.data)
        sums = np.asarray(q.sum(axis=1)).ravel()
        moving = sums > 0
        np.testing.assert_allclose(sums[moving], 1.0, rtol=1e-6)
        assert q.diagonal().max() == 0


# -------------------------------------------------------------------- timing
def test_node_timeline_spacing_is_mean_of_durations(three):
    _, index = three
    path = index.tree.clip_path(0, -1)
    dur = index.tree.node_duration(index.dt)[path]
    t, x = node_timeline(index.tree, path, index.dt)
    np.testing.assert_allclose(np.diff(t), 0.5 * (dur[1:] + dur[:-1]))
    np.testing.assert_array_equal(x, index.tree.representative[path])


def test_transit_and_velocity_times_match_a_single_clip(three):
    demos, index = three
    level = index.tree.n_levels - 1
    path = index.tree.clip_path(1, level)      # clip 1 shares no node with the others
    tree = index.tree
    nodes = tree.frame_nodes(level)
    rows = tree.frame_clip == 1
    mean_time = np.array([tree.frame_index[rows & (nodes == n)].mean() for n in path]) * index.dt
    np.testing.assert_allclose(transit_times(index, level, path), np.diff(mean_time), rtol=1e-9)
    steps = velocity_times(index, level, path)
    assert np.all(steps > 0)
    assert abs(steps.sum() - np.diff(mean_time).sum()) < 0.05 * demos[1].duration
    np.testing.assert_allclose(node_durations(tree, level, index.dt, "dwell")[path],
                               tree.node_duration(index.dt)[path])


# -------------------------------------------------------------------- errors
def test_bad_input(three):
    demos, index = three
    s = index.state(demos[0].y[0])
    with pytest.raises(ParameterError, match="shape"):
        find_partial_paths(index, None, s[:2], s)
    with pytest.raises(ParameterError, match="finite"):
        find_partial_paths(index, None, s, np.full_like(s, np.nan))
    with pytest.raises(ParameterError, match="level"):
        find_partial_paths(index, None, s, s, level=99)
    with pytest.raises(ParameterError, match="graphs"):
        find_partial_paths(index.tree, None, s, s)
    with pytest.raises(ParameterError, match="position"):
        index.state([1.0, 2.0, 3.0])
    res = find_partial_paths(index.tree, index.graphs, s, s)      # tree + graphs form
    assert len(res.partial_paths) == 1 and len(res.partial_paths[0]) == 1


def test_corridor_submatrix_equals_scipy_fancy_indexing():
    import scipy.sparse as sp

    from motorbase.database.search import _submatrix

    rng = np.random.default_rng(3)
    for _ in range(30):
        n = int(rng.integers(1, 120))
        m = sp.random(n, n, density=rng.uniform(0.0, 0.3), format="csr",
                      random_state=int(rng.integers(1 << 30)))
        keep = np.flatnonzero(rng.random(n) < 0.5)
        got, want = _submatrix(m, keep), m[keep][:, keep]
        assert got.shape == want.shape == (keep.size, keep.size)
        np.testing.assert_array_equal(got.toarray(), want.toarray())
