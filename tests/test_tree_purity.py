"""MotionTree's mixed-node rule (``mixed_spread``): small leaves no longer mix distant clips.

Properties: with the rule on every level still partitions the frames and children partition
their parents; every small node that is split, and no leaf that could split, mixes clips
whose means lie apart (between-clip spread >= threshold); the rule only adds splits to the
spec's tree; with the rule off the tree is the spec-rule tree of before the rule existed;
clips that only meet at a shared segment stay merged there. The build parameter is stored.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_tree import build, check_partitions, check_stopping_rule, demos

from motorbase.database import MotionStore, MotionTree, SearchIndex, build_index
from motorbase.database._treebuild import clip_spread
from motorbase.database.synthesize import synthesize
from motorbase.database.tree import SUGGESTED_MIXED_SPREAD as MIXED
from motorbase.errors import ParameterError
from motorbase.scenarios import discovery


def between_spread(x: np.ndarray, clips: np.ndarray) -> float:
    """Reference ``sum_c n_c ||mu_c - mu|| / n`` of one node's frames (a plain loop)."""
    mu = x.mean(axis=0)
    return sum(np.sum(clips == c) * np.linalg.norm(x[clips == c].mean(axis=0) - mu)
               for c in np.unique(clips)) / len(x)


def check_mixed_rule(tree: MotionTree, x: np.ndarray, clips: np.ndarray) -> None:
    """Split small nodes mix distant clips; a leaf that qualifies had no two-sided split."""
    p = tree.params
    mf, eps, mixed, max_depth = p["min_frames"], p["epsilon"], p["mixed_spread"], p["max_depth"]
    for node in range(tree.n_nodes):
        rows = tree.node_frames(node)
        small = tree.n_frames[node] < mf
        b = between_spread(x[rows], clips[rows]) if small else 0.0
        if not tree.is_leaf[node]:
            assert tree.spread[node] >= eps and tree.depth[node] < max_depth
            if small:  # split only by the mixed-node rule
                assert tree.n_clips[node] >= 2 and b >= mixed - 1e-12, (node, b)
        elif (tree.depth[node] < max_depth and tree.spread[node] >= eps
              and (not small or b >= mixed + 1e-12) and p["split"] == "pca"):
            xs = x[rows]  # the leaf could split: its PCA hyperplane left one side empty
            _w, v = np.linalg.eigh(np.cov(xs.T, bias=True).reshape(x.shape[1], x.shape[1]))
            proj = (xs - xs.mean(0)) @ v[:, -1]
            assert np.all(proj >= -1e-9) or np.all(proj < 1e-9)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10**6), s=st.integers(1, 4), k=st.integers(1, 6))
def test_clip_spread_kernel_matches_its_definition(seed, s, k):
    rng = np.random.default_rng(seed)
    cnt = rng.integers(1, 12, k)
    x = rng.normal(size=(cnt.sum(), s))
    codes = rng.integers(0, 3, cnt.sum())
    rows = rng.permutation(cnt.sum())            # frames of the segments in any order
    xt = np.ascontiguousarray(x[rows].T)
    starts = np.r_[0, np.cumsum(cnt)[:-1]]
    mean = np.array([x[rows[a:a + c]].mean(0) for a, c in zip(starts, cnt)])
    nodes = np.flatnonzero(rng.random(k) < 0.7)
    ctx = (xt, codes, 3)
    got = clip_spread(ctx, xt, rows, cnt, nodes, mean[nodes])
    want = [between_spread(x[rows[starts[i]:starts[i] + cnt[i]]],
                           codes[rows[starts[i]:starts[i] + cnt[i]]]) for i in nodes]
    np.testing.assert_allclose(got, want, atol=1e-12)


@st.composite
def clip_sets(draw):
    """2-4 clips, each a smooth random curve of 3-40 frames, overlapping in space."""
    rng = np.random.default_rng(draw(st.integers(0, 10**6)))
    s, n_clips = draw(st.integers(1, 3)), draw(st.integers(2, 4))
    xs, ids = [], []
    for c in range(n_clips):
        n = draw(st.integers(3, 40))
        t = np.linspace(0.0, 1.0, n)[:, None]
        a, b = rng.normal(size=s), rng.normal(size=s)
        xs.append(a + t * (b - a) + 0.05 * rng.normal(size=(n, s)))
        ids.append(np.full(n, c))
    x = np.vstack(xs)
    if draw(st.booleans()):  # repeated states: splits leaving a child empty must stop
        x = np.round(x, 1)
    return x, np.concatenate(ids)


@settings(max_examples=25, deadline=None)
@given(data=clip_sets(), split=st.sampled_from(["pca", "kmeans"]),
       mixed=st.sampled_from([0.0, 0.02, 0.1, 0.5]), min_frames=st.integers(2, 8))
def test_rule_on_keeps_partitions_and_its_stopping_rule(data, split, mixed, min_frames):
    x, clips = data
    tree = MotionTree.build(x, clip_ids=clips, frame_index=np.arange(len(x)), split=split,
                            epsilon=0.0, min_frames=min_frames, max_depth=10,
                            mixed_spread=mixed)
    check_partitions(tree, x)
    check_mixed_rule(tree, x, clips)
    assert tree.depth.max() <= 10 and tree.n_levels == tree.depth.max() + 1


@pytest.mark.parametrize("split", ["pca", "kmeans"])
def test_suggested_rule_on_demonstrations(split):
    tree, frames = build(split, mixed_spread=MIXED)
    assert tree.params["mixed_spread"] == MIXED == 0.05
    check_partitions(tree, frames.states)
    check_mixed_rule(tree, frames.states, frames.clip_ids)


def two_lines(gap: float = 0.5, n: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Clip 0 on y = 0, clip 1 on y = gap, both x = 0 .. 10 in n frames."""
    xs = np.linspace(0.0, 10.0, n)
    x = np.r_[np.c_[xs, np.zeros(n)], np.c_[xs, np.full(n, gap)]]
    return x, np.repeat([0, 1], n)


def test_two_distant_clips_in_one_small_leaf_get_separated():
    # the PCA axis runs along the lines, so the spec's rule cuts them into 4-frame pieces
    # (2 frames of each clip) and stops there (min_frames 8): representatives at y = 0.25,
    # between the clips; with the rule the pieces are split until every leaf holds one clip
    x, clips = two_lines()
    kw = {"clip_ids": clips, "frame_index": np.r_[np.arange(16), np.arange(16)],
          "min_frames": 8}
    spec = MotionTree.build(x, mixed_spread=None, **kw)
    pure = MotionTree.build(x, mixed_spread=MIXED, **kw)
    deep = spec.level_nodes(-1)
    mixed = deep[spec.n_clips[deep] == 2]
    assert mixed.size >= 6 and np.all(spec.n_frames[mixed] < 8)
    np.testing.assert_allclose(spec.mean[mixed, 1], 0.25)
    deep = pure.level_nodes(-1)
    assert np.all(pure.n_clips[deep] == 1)
    on_line = np.isclose(pure.mean[deep, 1], 0.0) | np.isclose(pure.mean[deep, 1], 0.5)
    assert np.all(on_line)
    check_partitions(pure, x)
    # a gap far below the threshold (b = 0.01 < 0.05) is "the same place": left merged
    near, _ = two_lines(gap=0.02)
    merged = MotionTree.build(near, mixed_spread=MIXED, **kw)
    assert merged.n_nodes == MotionTree.build(near, mixed_spread=None, **kw).n_nodes


def test_clips_meeting_at_a_shared_segment_stay_merged_there():
    # two clips cross through one identical segment (the hub of spec 2.8): b = 0 there, so
    # the deepest level still has nodes of both clips (the graph keeps the connection)
    n = 12
    shared = np.c_[np.linspace(-1.0, 1.0, n), np.zeros(n)]
    left_a = np.c_[np.linspace(-3.0, -1.2, n), np.linspace(-2.0, -0.2, n)]
    left_b = left_a * [1, -1]
    a, b = np.r_[left_a, shared, -left_b[::-1]], np.r_[left_b, shared, -left_a[::-1]]
    x, clips = np.r_[a, b], np.repeat([0, 1], 3 * n)
    tree = MotionTree.build(x, clip_ids=clips, mixed_spread=MIXED,
                            frame_index=np.r_[np.arange(3 * n), np.arange(3 * n)])
    deep = tree.level_nodes(-1)
    both = deep[tree.n_clips[deep] == 2]
    assert both.size > 0
    for node in both:
        rows = tree.node_frames(node)
        assert np.all(np.abs(x[rows, 1]) < 1e-12)  # only the shared segment stays mixed
    assert np.all(tree.n_clips[deep[np.abs(tree.mean[deep, 1]) > 0.1]] == 1)


def _structure_digest(tree: MotionTree) -> str:
    h = hashlib.sha256()
    for key in ("parent", "children", "depth", "n_frames", "n_clips", "end_frame", "frame_node"):
        h.update(np.ascontiguousarray(tree.to_arrays()[key], dtype=np.int64).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("split, digest", [
    ("pca", "def4a174e917c7c5ceddf81e1d8cecb536732b63c3d84e8102ca496ef9a5c6d9"),
    ("kmeans", "2252d9f55ee357f868d65f170ec1e32e48e706afaeced8620a2b2e54d8991995")])
def test_rule_off_is_the_tree_built_before_the_rule_existed(split, digest):
    # digests of the integer structure (partition of every level, parents, children,
    # counts) recorded with the implementation before the mixed-node rule; bit-identity of
    # all float arrays was checked against that implementation as well (see the report)
    tree, frames = build(split)  # the default is the spec rule
    assert tree.params["mixed_spread"] is None
    assert _structure_digest(tree) == digest
    check_stopping_rule(tree, frames.states, tree.params["min_frames"], 0.01, 20)


@pytest.mark.parametrize("split", ["pca", "kmeans"])
def test_the_rule_only_adds_splits(split):
    off, _ = build(split, mixed_spread=None)
    on, _ = build(split, mixed_spread=MIXED)
    assert on.n_nodes > off.n_nodes
    for node in range(off.n_nodes):  # every node of the spec tree is a node of the new one
        lv, rows = off.depth[node], off.node_frames(node)
        mates = np.unique(on.frame_nodes(lv)[rows])
        assert mates.size == 1 and on.n_frames[mates[0]] == rows.size
        if not off.is_leaf[node]:  # split the same way
            twin = mates[0]
            assert not on.is_leaf[twin]
            np.testing.assert_allclose(on.split_normal[twin], off.split_normal[node], atol=1e-12)
            for c_off, c_on in zip(off.children[node], on.children[twin]):
                np.testing.assert_array_equal(off.node_frames(c_off), on.node_frames(c_on))


def test_deepest_level_reproduces_demonstrations():
    # spec 2.7.1 at the deepest level, on the small discovery scenario (10 demonstrations
    # through a hub): the spec rule's mixed leaves let the reproductions wander through
    # neighbouring clips (measured: RMSE median 8.0 %, max 15.2 %, path up to 1.15x as
    # long); with the rule 1.1 %, 2.4 %, 1.014x -- still one partial path each
    demos_ = discovery.make_demonstrations(discovery.SMALL_CONFIG)[0]
    results = {}
    for mixed in (None, MIXED):
        index = SearchIndex.build(demos_, mixed_spread=mixed)
        err, ratio, pieces = [], [], []
        for d in demos_:
            traj, _, rep = synthesize(index, d.y[0], d.y[-1], level=-1)
            err.append(discovery._normalised_rmse(traj, d))
            ratio.append(path_length(traj.y) / path_length(d.y))
            pieces.append(rep.n_partial_paths)
        results[mixed] = (max(err), max(ratio), max(pieces))
    assert results[MIXED][0] < 0.05 and results[MIXED][1] < 1.05
    assert results[MIXED][2] == 1
    assert results[MIXED][0] < results[None][0]


def path_length(y: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(y, axis=0), axis=1)))


def test_parameter_is_stored_and_old_params_load_with_the_spec_rule(tmp_path):
    tree, _ = build(mixed_spread=0.1)
    assert tree.params["mixed_spread"] == 0.1
    assert MotionTree.from_arrays(tree.to_arrays(), tree.params).params["mixed_spread"] == 0.1
    old = {k: v for k, v in tree.params.items() if k != "mixed_spread"}  # saved before the rule
    assert MotionTree.from_arrays(tree.to_arrays(), old).params["mixed_spread"] is None
    with MotionStore(tmp_path / "db.sqlite") as store:
        store.add_clips(demos())
        for mixed in (0.1, None):
            saved = build_index(store, "x", mixed_spread=mixed).tree
            loaded = store.load_index("x").tree
            assert loaded.params == saved.params and loaded.params["mixed_spread"] == mixed
            for key, arr in saved.to_arrays().items():
                np.testing.assert_array_equal(arr, loaded.to_arrays()[key])


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), "a"])
def test_bad_mixed_spread(bad):
    with pytest.raises(ParameterError, match="mixed_spread must be a finite number >= 0"):
        MotionTree.build(np.random.default_rng(0).normal(size=(10, 2)), mixed_spread=bad)

