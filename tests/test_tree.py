"""MotionTree: partitions, node statistics, stopping rule, determinism, descent, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import Trajectory
from motorbase.database import MotionTree, frame_states
from motorbase.errors import ParameterError, SerializationError


def demos(n_clips: int = 6, n_steps: int = 80, n_dims: int = 2, seed: int = 0) -> list[Trajectory]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n_steps)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    out = []
    for _ in range(n_clips):
        a, b = rng.uniform(-1, 1, n_dims), rng.uniform(-1, 1, n_dims)
        wiggle = 0.1 * np.sin(2 * np.pi * rng.uniform(1, 2) * t) * np.hanning(n_steps)
        wiggle = wiggle[:, None]
        out.append(Trajectory(t, a + np.outer(s, b - a) + wiggle))
    return out


def build(split: str = "pca", **kw) -> tuple[MotionTree, object]:
    frames = frame_states(demos())
    tree = MotionTree.build(frames.states, clip_ids=frames.clip_ids, frame_index=frames.frame_index,
                            positions=frames.positions, split=split, **kw)
    return tree, frames


def check_partitions(tree: MotionTree, states: np.ndarray) -> None:
    n = tree.n_frames_total
    for lv in range(tree.n_levels):
        nodes = tree.level_nodes(lv)
        fn = tree.frame_nodes(lv)
        assert set(np.unique(fn)) == set(nodes)  # every frame in exactly one node of the level
        np.testing.assert_array_equal(np.bincount(fn, minlength=tree.n_nodes)[nodes],
                                      tree.n_frames[nodes])
        assert tree.n_frames[nodes].sum() == n
    for p in np.flatnonzero(~tree.is_leaf):
        c0, c1 = tree.children[p]
        fp, f0, f1 = tree.node_frames(p), tree.node_frames(c0), tree.node_frames(c1)
        assert len(f0) and len(f1) and not set(f0) & set(f1)
        np.testing.assert_array_equal(np.sort(np.r_[f0, f1]), fp)  # children partition parent
        assert tree.parent[c0] == tree.parent[c1] == p
        assert tree.depth[c0] == tree.depth[c1] == tree.depth[p] + 1
    for lv in range(tree.n_levels):
        np.testing.assert_array_equal(tree.assign(states, lv), tree.frame_nodes(lv))


@pytest.mark.parametrize("split", ["pca", "kmeans"])
def test_levels_and_children_partition_frames(split):
    tree, frames = build(split)
    assert tree.n_levels > 4
    check_partitions(tree, frames.states)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 120), s=st.integers(1, 4), seed=st.integers(0, 10**6),
       split=st.sampled_from(["pca", "kmeans"]), min_frames=st.integers(2, 6),
       dup=st.booleans())
def test_partition_property(n, s, seed, split, min_frames, dup):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, s))
    if dup:  # repeated states: splits that would leave a child empty must stop
        x = np.round(x, 0)
    clip = np.sort(rng.integers(0, 3, n))
    tree = MotionTree.build(x, clip_ids=clip, frame_index=np.arange(n), split=split,
                            epsilon=0.0, min_frames=min_frames, max_depth=8)
    check_partitions(tree, x)
    check_stopping_rule(tree, x, min_frames, 0.0, 8)


def check_stopping_rule(tree, x, min_frames, epsilon, max_depth):
    assert tree.depth.max() <= max_depth and tree.n_levels == tree.depth.max() + 1
    split = ~tree.is_leaf
    assert np.all(tree.n_frames[split] >= min_frames)
    assert np.all(tree.spread[split] >= epsilon)
    assert np.all(tree.depth[split] < max_depth)
    for leaf in np.flatnonzero(tree.is_leaf):  # a leaf that could split had no valid split
        if tree.n_frames[leaf] >= min_frames and tree.spread[leaf] >= epsilon and \
                tree.depth[leaf] < max_depth and tree.params["split"] == "pca":
            xs = x[tree.node_frames(leaf)]
            _w, v = np.linalg.eigh(np.cov(xs.T, bias=True).reshape(x.shape[1], x.shape[1]))
            proj = (xs - xs.mean(0)) @ v[:, -1]
            assert np.all(proj >= -1e-9) or np.all(proj < 1e-9)


@pytest.mark.parametrize("min_frames, epsilon, max_depth", [(10, 0.01, 20), (4, 0.3, 20),
                                                            (2, 0.0, 5)])
def test_stopping_rule(min_frames, epsilon, max_depth):
    tree, frames = build(min_frames=min_frames, epsilon=epsilon, max_depth=max_depth)
    check_stopping_rule(tree, frames.states, min_frames, epsilon, max_depth)
    if max_depth == 5:
        assert tree.n_levels == 6  # depth-limited
    if epsilon == 0.3:
        leaves = tree.is_leaf & (tree.n_frames >= min_frames)
        assert np.all(tree.spread[leaves] < epsilon)


def test_default_min_frames_is_twice_state_dimension():
    tree, frames = build()
    assert tree.params["min_frames"] == 2 * frames.states.shape[1] == 8


@pytest.mark.parametrize("split", ["pca", "kmeans"])
def test_deterministic_build(split):
    a, _ = build(split)
    b, _ = build(split)
    for key, arr in a.to_arrays().items():
        np.testing.assert_array_equal(arr, b.to_arrays()[key], err_msg=key)


def test_node_statistics_match_direct_computation():
    tree, frames = build(regularization=1e-4)
    x, pos = frames.states, frames.positions
    for node in range(0, tree.n_nodes, 7):
        rows = tree.node_frames(node)
        xs = x[rows]
        mu = xs.mean(axis=0)
        np.testing.assert_allclose(tree.mean[node], mu, atol=1e-12)
        cov = (xs - mu).T @ (xs - mu) / len(rows) + 1e-4 * np.eye(x.shape[1])
        np.testing.assert_allclose(tree.cov[node], cov, atol=1e-12)
        np.testing.assert_allclose(tree.spread[node], np.linalg.norm(xs - mu, axis=1).mean(),
                                   atol=1e-12)
        assert tree.n_clips[node] == len(np.unique(frames.clip_ids[rows]))
        last = [r for r in rows if frames.frame_index[r] == 79]
        if len(last) == 1:  # holds the final frame of exactly one clip: representative = it
            assert tree.end_frame[node] == last[0] and tree.single_end[node]
            np.testing.assert_array_equal(tree.representative[node], pos[last[0]])
        else:
            assert tree.end_frame[node] == -1 and not tree.single_end[node]
            np.testing.assert_allclose(tree.representative[node], pos[rows].mean(0), atol=1e-12)
    np.testing.assert_allclose(tree.node_duration(0.01), tree.n_frames / tree.n_clips * 0.01)


def test_pca_split_is_first_principal_axis_through_the_mean():
    tree, _ = build()
    for node in np.flatnonzero(~tree.is_leaf)[:20]:
        _w, v = np.linalg.eigh(tree.cov[node])
        assert abs(abs(v[:, -1] @ tree.split_normal[node]) - 1) < 1e-9
        np.testing.assert_array_equal(tree.split_origin[node], tree.mean[node])


def test_kmeans_split_separates_unequal_blobs_and_is_a_lloyd_fixed_point():
    rng = np.random.default_rng(3)
    # 500 frames near 0 and 100 near 10: the PCA split cuts at the mean (about 1.7), inside
    # the big blob; 2-means moves the boundary to about 5 and separates the blobs exactly
    a = np.c_[rng.normal(0.0, 1.0, 500), rng.normal(0.0, 0.5, 500)]
    b = np.c_[rng.normal(10.0, 1.0, 100), rng.normal(0.0, 0.5, 100)]
    x = np.r_[a, b]
    truth = np.r_[np.zeros(500), np.ones(100)]
    km = MotionTree.build(x, split="kmeans", max_depth=1, kmeans_iter=100)
    pca = MotionTree.build(x, split="pca", max_depth=1)
    np.testing.assert_array_equal(km.frame_nodes(1) - 1, truth)
    assert 10 < np.sum((pca.frame_nodes(1) - 1) != truth) < 100
    side = km.frame_nodes(1) - 1
    c0, c1 = km.mean[1], km.mean[2]  # every frame is nearer its own centroid
    d0, d1 = np.linalg.norm(x - c0, axis=1), np.linalg.norm(x - c1, axis=1)
    np.testing.assert_array_equal(side, (d1 <= d0).astype(int))


def test_lookup_and_assign_follow_the_split_hyperplanes():
    tree, frames = build()
    for lv in (0, 3, -1):
        fn = tree.frame_nodes(lv)
        for r in range(0, frames.n_frames, 37):
            assert tree.lookup(frames.states[r], lv) == fn[r]
    probe = frames.states[::5] + 1e-3
    deep = tree.assign(probe, -1)
    for lv in range(tree.n_levels):  # coarser nodes are ancestors of the deepest one
        node = deep.copy()
        while True:
            up = (tree.depth[node] > lv)
            if not up.any():
                break
            node[up] = tree.parent[node[up]]
        np.testing.assert_array_equal(tree.assign(probe, lv), node)
    with pytest.raises(ParameterError, match="outside"):
        tree.assign(probe, tree.n_levels)
    with pytest.raises(ParameterError, match="columns"):
        tree.assign(probe[:, :2], 1)


def test_clip_path_follows_frames():
    tree, frames = build()
    path = tree.clip_path(2, -1)
    rows = np.flatnonzero(frames.clip_ids == 2)
    full = tree.frame_nodes(-1)[rows]
    np.testing.assert_array_equal(path, full[np.r_[True, full[1:] != full[:-1]]])
    assert np.all(path[1:] != path[:-1])
    with pytest.raises(ParameterError, match="no frames"):
        tree.clip_path(99, 1)


def test_serialisation_round_trip_and_corruption():
    tree, _ = build()
    again = MotionTree.from_arrays(tree.to_arrays(), tree.params)
    for key, arr in tree.to_arrays().items():
        np.testing.assert_array_equal(arr, again.to_arrays()[key])
    broken = dict(tree.to_arrays())
    broken["cov"] = broken["cov"][:-1]
    with pytest.raises(SerializationError, match="inconsistent"):
        MotionTree.from_arrays(broken, tree.params)
    with pytest.raises(SerializationError, match="newer"):
        MotionTree.from_arrays(tree.to_arrays(), {**tree.params, "version": 99})


def test_bad_input():
    x = np.random.default_rng(0).normal(size=(20, 3))
    x[7, 2] = np.nan
    with pytest.raises(ParameterError, match="frame 7, column 2"):
        MotionTree.build(x)
    with pytest.raises(ParameterError, match="shape"):
        MotionTree.build(np.zeros((0, 3)))
    with pytest.raises(ParameterError, match="split"):
        MotionTree.build(np.zeros((5, 2)), split="ward")
    with pytest.raises(ParameterError, match="clip_ids"):
        MotionTree.build(np.zeros((5, 2)), clip_ids=[0, 1])
    with pytest.raises(ParameterError, match="repeats"):
        MotionTree.build(np.zeros((4, 2)), clip_ids=[0, 0, 1, 1], frame_index=[0, 0, 0, 1])
    with pytest.raises(ParameterError, match="min_frames"):
        MotionTree.build(np.zeros((5, 2)), min_frames=1)


def test_single_frame_and_constant_states():
    one = MotionTree.build(np.ones((1, 2)))
    assert one.n_levels == 1 and one.n_nodes == 1 and one.end_frame[0] == 0
    const = MotionTree.build(np.ones((50, 2)), epsilon=0.0)
    assert const.n_levels == 1  # the split would leave a child empty
