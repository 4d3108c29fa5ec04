"""Builds on Dask and in chunks equal the serial build, bit for bit, on both store backends.

The cluster is the one the issue names: ``LocalCluster(n_workers=2, threads_per_worker=1,
processes=True, dashboard_address=None)`` on 127.0.0.1 with ``OPENBLAS_NUM_THREADS=1`` in the
workers. Nothing here measures speed (benchmarks/bench_fleet.py does, on a noisy machine).
"""

from __future__ import annotations

import numpy as np
import pytest

from motorbase import Trajectory
from motorbase.database import MotionStore, build_index
from motorbase.database.executors import dask_client, map_ordered, split_by_frames
from motorbase.errors import ParameterError, TrajectoryError

pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2) as c:
        yield c


def arm_clip(seed: int, n: int, d: int = 14) -> Trajectory:
    """A smooth 14-D joint movement: random sums of a few sines, 100 Hz."""
    rng = np.random.default_rng(seed)
    t = 0.01 * np.arange(n)
    freq, phase, amp = rng.uniform(0.2, 1.5, (3, 1, d)), rng.uniform(0, 6, (3, 1, d)), \
        rng.uniform(0.1, 1.0, (3, 1, d))
    y = (amp * np.sin(2 * np.pi * freq * t[None, :, None] + phase)).sum(axis=0)
    return Trajectory(t, y)


def assert_same_index(a, b) -> None:
    ta, tb = a.tree.to_arrays(), b.tree.to_arrays()
    assert ta.keys() == tb.keys()
    for key in ta:
        assert ta[key].dtype == tb[key].dtype and np.array_equal(ta[key], tb[key]), key
    for lv in range(a.graphs.n_levels):
        assert (a.graphs.counts[lv] != b.graphs.counts[lv]).nnz == 0
    np.testing.assert_array_equal(a.scaler.mean, b.scaler.mean)
    np.testing.assert_array_equal(a.scaler.scale, b.scaler.scale)


def test_dask_and_chunked_builds_equal_the_serial_build(store_url, client):
    store = MotionStore(store_url)
    store.add_clips([arm_clip(i, 150 + 10 * i) for i in range(12)])
    params = dict(epsilon=0.2, max_depth=8, split="kmeans")
    serial = build_index(store, "serial", **params)
    chunked = build_index(store, "chunked", chunk_frames=400, **params)
    on_dask = build_index(store, "dask", executor=client, chunk_frames=500, **params)
    assert serial.tree.n_levels >= 5 and serial.tree.n_frames_total == store.count_frames()
    assert_same_index(serial, chunked)
    assert_same_index(serial, on_dask)
    assert on_dask.clip_ids == serial.clip_ids


def test_workers_run_one_blas_thread_on_loopback(client):
    import os

    envs = client.run(lambda: os.environ.get("OPENBLAS_NUM_THREADS"))
    assert len(envs) == 2 and set(envs.values()) == {"1"}
    assert all(addr.startswith("tcp://127.0.0.1:") for addr in envs)
    assert map_ordered(client, abs, [-3, 2, -1]) == [3, 2, 1]      # gathered in order


def test_errors_from_workers_and_bad_executors(tmp_path, client):
    store = MotionStore(str(tmp_path / "mixed.db"))
    store.add_clips([arm_clip(0, 100), arm_clip(1, 100, d=3)])
    with pytest.raises(TrajectoryError, match="different dimension"):
        build_index(store, executor=client, chunk_frames=100)
    assert store.indexes() == []
    with pytest.raises(ParameterError, match="in-memory store"):
        mem = MotionStore(":memory:")
        mem.add_clip(arm_clip(0, 100))
        build_index(mem, executor=client)
    with pytest.raises(ParameterError, match="executor must be"):
        map_ordered(object(), abs, [1])
    assert split_by_frames([1, 2, 3, 4], [5, 5, 20, 1], 10) == [[1, 2], [3], [4]]
    with pytest.raises(ParameterError, match="chunk_frames"):
        split_by_frames([1], [5], 0)


@pytest.mark.parametrize("split", ["pca", "kmeans"])
@pytest.mark.parametrize("mixed", [None, 0.05])
@pytest.mark.parametrize("top,max_depth", [(1, 20), (3, 20), (5, 6), (6, 6), (30, 20)])
def test_tree_grown_as_independent_subtrees_equals_the_serial_tree(split, mixed, top,
                                                                    max_depth):
    from concurrent.futures import ThreadPoolExecutor

    from motorbase.database import MotionTree

    rng = np.random.default_rng(top + max_depth)
    x = np.cumsum(rng.normal(size=(3000, 4)), axis=0) / 20      # 30 clips of 100 frames
    clips, fidx = np.repeat(np.arange(30), 100), np.tile(np.arange(100), 30)
    kw = dict(clip_ids=clips, frame_index=fidx, split=split, epsilon=0.05, max_depth=max_depth,
              mixed_spread=mixed)
    serial = MotionTree.build(x, **kw)
    with ThreadPoolExecutor(2) as pool:
        split_tree = MotionTree.build(x, executor=pool, top_levels=top, **kw)
    a, b = serial.to_arrays(), split_tree.to_arrays()
    for key in a:
        assert a[key].dtype == b[key].dtype and np.array_equal(a[key], b[key]), key
    assert serial.n_nodes > 100                  # a real tree (top=30: nothing left to split off)


def test_batch_fits_on_dask_equal_the_serial_fits(tmp_path, client):
    from motorbase.database import fit_clips

    store = MotionStore(str(tmp_path / "fit.db"))
    ids = store.add_clips([arm_clip(i, 120, d=3) for i in range(5)])
    serial = fit_clips(store, n_basis=20)
    on_dask = fit_clips(store, ids[::-1], executor=client, chunk_clips=2, n_basis=20)[::-1]
    for a, b, cid in zip(serial, on_dask, ids):
        assert a.to_dict() == b.to_dict()                      # weights etc. bit for bit
        demo = store.get_clip(cid)                             # and the fit reproduces its clip
        assert np.sqrt(np.mean((a.rollout().y - demo.y) ** 2)) < 0.02 * np.ptp(demo.y)
    assert type(serial[0]).__name__ == "DMP"
    with pytest.raises(ParameterError, match="primitive must name"):
        fit_clips(store, primitive="Trajectory")
