"""TransitionGraphs: known counts, row sums, valid demonstration paths, serialisation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csgraph

from motorbase import Trajectory
from motorbase.database import MotionTree, TransitionGraphs, frame_states
from motorbase.errors import ParameterError, SerializationError


def demo_set(seed: int = 0, n_clips: int = 8) -> list[Trajectory]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, 70)
    s = (10 * t**3 - 15 * t**4 + 6 * t**5)[:, None]
    return [Trajectory(t, a + s * (b - a)) for a, b in
            zip(rng.uniform(-1, 1, (n_clips, 3)), rng.uniform(-1, 1, (n_clips, 3)))]


def tree_of(trajs, **kw):
    f = frame_states(trajs)
    return MotionTree.build(f.states, clip_ids=f.clip_ids, frame_index=f.frame_index, **kw), f


def test_known_counts_on_a_two_node_level():
    x = np.array([[0.0], [0.1], [0.2], [10.0], [10.1], [10.2]])  # one clip: A A A B B B
    tree = MotionTree.build(x, min_frames=4)  # the root splits, its 3-frame children do not
    assert tree.n_levels == 2 and list(tree.level_nodes(1)) == [1, 2]
    assert list(tree.frame_nodes(1)) == [1, 1, 1, 2, 2, 2]
    kept = TransitionGraphs.build(tree).matrix(1).toarray()
    np.testing.assert_allclose(kept, [[2 / 3, 1 / 3, 0], [0, 2 / 3, 1 / 3], [0, 0, 1]])
    dropped = TransitionGraphs.build(tree, self_transitions=False).matrix(1).toarray()
    np.testing.assert_allclose(dropped, [[0, 1, 0], [0, 0, 1], [0, 0, 1]])
    root = TransitionGraphs.build(tree).matrix(0).toarray()
    np.testing.assert_allclose(root, [[5 / 6, 1 / 6], [0, 1]])


def brute_force_counts(tree, level, clip, fidx):
    nodes = list(tree.level_nodes(level))
    k = len(nodes)
    m = np.zeros((k + 1, k + 1))
    fn = tree.frame_nodes(level)
    for c in np.unique(clip):
        rows = np.flatnonzero(clip == c)
        rows = rows[np.argsort(fidx[rows])]
        for a, b in itertools.pairwise(rows):
            m[nodes.index(fn[a]), nodes.index(fn[b])] += 1
        m[nodes.index(fn[rows[-1]]), k] += 1
    m[k, k] = 1
    return m


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(2, 60), self_tr=st.booleans())
def test_counts_match_brute_force_and_rows_sum_to_one(seed, n, self_tr):
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.normal(size=(n, 2)), axis=0)
    clip = rng.integers(0, 3, n)
    fidx = rng.permutation(n)  # frames in any row order: order comes from frame_index
    tree = MotionTree.build(x, clip_ids=clip, frame_index=fidx, min_frames=2, max_depth=6)
    graphs = TransitionGraphs.build(tree, self_transitions=self_tr)
    for lv in range(tree.n_levels):
        m = brute_force_counts(tree, lv, clip, fidx)
        if not self_tr:
            np.fill_diagonal(m[:-1, :-1], 0)
        np.testing.assert_array_equal(graphs.counts[lv].toarray(), m)
        p = graphs.matrix(lv)
        np.testing.assert_allclose(np.asarray(p.sum(axis=1)).ravel(), 1.0, rtol=0, atol=1e-12)
        assert p.shape == (graphs.end_index(lv) + 1,) * 2


@pytest.mark.parametrize("split", ["pca", "kmeans"])
@pytest.mark.parametrize("self_tr", [True, False])
def test_each_demonstration_is_a_valid_path_at_every_level(split, self_tr):
    trajs = demo_set()
    tree, _f = tree_of(trajs, split=split)
    graphs = TransitionGraphs.build(tree, self_transitions=self_tr)
    assert tree.n_levels > 4
    for lv in range(tree.n_levels):
        p = graphs.matrix(lv)
        np.testing.assert_allclose(np.asarray(p.sum(axis=1)).ravel(), 1.0, atol=1e-12)
        end = graphs.end_index(lv)
        for c in range(len(trajs)):
            path = tree.clip_path(c, lv)
            assert np.all(graphs.path_probabilities(lv, path) > 0)
            assert p[graphs.local(lv, path[-1])[0], end] > 0  # and it may end there
            if self_tr:
                full = tree.clip_path(c, lv, collapse=False)
                assert np.all(graphs.path_probabilities(lv, full) > 0)


def reachable(graphs, tree, level):
    start = graphs.local(level, tree.frame_nodes(level)[0])[0]  # first frame of clip A
    goal = graphs.local(level, tree.frame_nodes(level)[-1])[0]  # last frame of clip B
    return bool(np.isfinite(csgraph.shortest_path(graphs.matrix(level), indices=start,
                                                  unweighted=True)[goal]))


@pytest.mark.parametrize("b_start, joined", [((1.0, 0.0), True), ((5.0, 5.0), False)])
def test_shared_state_connects_different_demonstrations(b_start, joined):
    # A: (0,0) -> (1,0); B: b_start -> b_start + (0,1). Only when B starts where A stops
    # (same position, both at rest) does the graph lead from A's start to B's end.
    t = np.linspace(0, 1, 60)
    s = (10 * t**3 - 15 * t**4 + 6 * t**5)[:, None]
    a = Trajectory(t, np.array([0.0, 0.0]) + s * [1.0, 0.0])
    b = Trajectory(t, np.array(b_start) + s * [0.0, 1.0])
    tree, _f = tree_of([a, b], min_frames=4, epsilon=0.05)
    graphs = TransitionGraphs.build(tree)
    assert tree.n_levels > 3
    assert reachable(graphs, tree, 0)  # the root holds everything
    assert reachable(graphs, tree, -1) == joined
    if joined:
        assert all(reachable(graphs, tree, lv) for lv in range(tree.n_levels))


def test_serialisation_round_trip_and_errors():
    tree, f = tree_of(demo_set(1))
    graphs = TransitionGraphs.build(tree)
    again = TransitionGraphs.from_arrays(graphs.to_arrays(), graphs.params)
    for lv in range(graphs.n_levels):
        assert (again.matrix(lv) != graphs.matrix(lv)).nnz == 0
        np.testing.assert_array_equal(again.nodes[lv], graphs.nodes[lv])
    arrays = graphs.to_arrays()
    del arrays["indptr_2"]
    with pytest.raises(SerializationError, match="incomplete"):
        TransitionGraphs.from_arrays(arrays, graphs.params)
    with pytest.raises(ParameterError, match="shape"):
        TransitionGraphs.build(tree, clip_ids=f.clip_ids[:-1])
    with pytest.raises(ParameterError, match="repeats"):
        TransitionGraphs.build(tree, frame_index=np.zeros(tree.n_frames_total, int))
    with pytest.raises(ParameterError, match="not a node of level"):
        graphs.local(1, [tree.n_nodes - 1])
    with pytest.raises(ParameterError, match="outside"):
        graphs.matrix(graphs.n_levels)
    assert graphs.probability(0, 0, 0) == pytest.approx(1 - len(demo_set(1)) / tree.n_frames_total)
