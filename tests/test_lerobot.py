"""LeRobot v3.0 interchange: exact store -> data set -> store round trips on both backends,
a data set written here in LeRobot's own layout (float32, no motorbase columns), bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from motorbase import Trajectory
from motorbase.database import MotionStore
from motorbase.database.lerobot import export_lerobot, import_lerobot
from motorbase.errors import DatasetError, ParameterError

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")


def clip(seed: int, n: int, d: int = 3, uniform: bool = True) -> Trajectory:
    rng = np.random.default_rng(seed)
    t = 0.01 * np.arange(n) if uniform else np.cumsum(rng.uniform(0.005, 0.02, n))
    return Trajectory(t, rng.normal(size=(n, d)).cumsum(axis=0),
                      meta={"name": f"c{seed}", "source": "test", "seed": seed})


def fill(store: MotionStore) -> list[int]:
    ids = store.add_clips([clip(i, 40 + 7 * i) for i in range(5)], kind="demonstration",
                          labels=[{"series": i % 2} for i in range(5)],
                          queries=[[0.1 * i, -0.2] for i in range(5)])
    ids.append(store.add_clip(clip(9, 33, uniform=False), "odd", kind="synthesized",
                              units="rad"))
    return ids


def test_round_trip_is_exact_over_files_and_chunks(store_url, tmp_path):
    src = MotionStore(store_url)
    fill(src)
    out = export_lerobot(src, tmp_path / "ds", file_mb=0.004, chunks_size=2)  # ~1 clip a file
    assert out.n_episodes == 6 and out.n_frames == src.count_frames() and out.n_files >= 4
    assert (tmp_path / "ds/data/chunk-001/file-000.parquet").is_file()   # a second chunk
    dst = MotionStore(str(tmp_path / "back.db"))
    ids = import_lerobot(tmp_path / "ds", dst)
    assert len(ids) == 6
    for a, b in zip(src.clips(), dst.clips()):
        assert (a.name, a.kind, a.units, a.labels, a.query, a.n_steps, a.dt) == \
            (b.name, b.kind, b.units, b.labels, b.query, b.n_steps, b.dt)
        assert src.get_clip(a.id) == dst.get_clip(b.id)       # t, y, yd, ydd, meta bit-exact


def test_layout_is_lerobot_v3(tmp_path):
    store = MotionStore(":memory:")
    fill(store)
    export_lerobot(store, tmp_path / "ds", robot_type="arm")
    info = json.loads((tmp_path / "ds/meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == 6
    assert info["total_frames"] == store.count_frames() and info["fps"] == 100
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["features"]["observation.state"]["shape"] == [3]
    data = pq.read_table(tmp_path / "ds/data/chunk-000/file-000.parquet")
    for col in ("observation.state", "timestamp", "frame_index", "episode_index", "index",
                "task_index"):
        assert col in data.column_names
    np.testing.assert_array_equal(data.column("index").to_numpy(), np.arange(data.num_rows))
    eps = pq.read_table(tmp_path / "ds/meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [e["episode_index"] for e in eps] == list(range(6))
    assert eps[1]["dataset_from_index"] == eps[0]["dataset_to_index"] == eps[0]["length"]
    assert eps[5]["tasks"] == ["synthesized"]
    tasks = pq.read_table(tmp_path / "ds/meta/tasks.parquet").to_pylist()
    assert tasks == [{"task_index": 0, "task": "demonstration"},
                     {"task_index": 1, "task": "synthesized"}]


def write_foreign(root: Path, lengths: list[int], d: int = 6, fps: int = 30) -> list[np.ndarray]:
    """A data set as LeRobot's recorder writes it: float32 list columns, two data files."""
    rng = np.random.default_rng(5)
    states = [rng.normal(size=(n, d)).astype(np.float32) for n in lengths]
    split = len(lengths) // 2
    episodes, index = [], 0
    for f, part in enumerate((range(split), range(split, len(lengths)))):
        rows = {"observation.state": [], "action": [], "timestamp": [], "frame_index": [],
                "episode_index": [], "index": [], "task_index": []}
        for e in part:
            n = lengths[e]
            rows["observation.state"] += states[e].tolist()
            rows["action"] += (states[e] + 1).tolist()
            rows["timestamp"] += (np.arange(n, dtype=np.float32) / fps).tolist()
            rows["frame_index"] += list(range(n))
            rows["episode_index"] += [e] * n
            rows["index"] += list(range(index, index + n))
            rows["task_index"] += [0] * n
            episodes.append({"episode_index": e, "tasks": ["pick the cube"], "length": n,
                             "data/chunk_index": 0, "data/file_index": f,
                             "dataset_from_index": index, "dataset_to_index": index + n})
            index += n
        schema = pa.schema([("observation.state", pa.list_(pa.float32())),
                            ("action", pa.list_(pa.float32())), ("timestamp", pa.float32()),
                            ("frame_index", pa.int64()), ("episode_index", pa.int64()),
                            ("index", pa.int64()), ("task_index", pa.int64())])
        path = root / f"data/chunk-000/file-{f:03d}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.Table.from_pydict(rows, schema=schema), path)
    (root / "meta/episodes/chunk-000").mkdir(parents=True)
    pq.write_table(pa.Table.from_pylist(episodes),
                   root / "meta/episodes/chunk-000/file-000.parquet")
    vec = {"dtype": "float32", "shape": [d], "names": [f"j{i}" for i in range(d)]}
    (root / "meta/info.json").write_text(json.dumps({
        "codebase_version": "v3.0", "robot_type": "so100", "fps": fps,
        "total_episodes": len(lengths), "total_frames": index, "chunks_size": 1000,
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "features": {"observation.state": vec, "action": vec,
                     "timestamp": {"dtype": "float32", "shape": [1], "names": None}}}))
    return states


def test_import_of_a_data_set_written_in_lerobots_layout(tmp_path):
    states = write_foreign(tmp_path / "so100", [25, 40, 31])
    store = MotionStore(":memory:")
    ids = import_lerobot(tmp_path / "so100", store)
    assert len(ids) == 3
    for e, cid in enumerate(ids):
        traj, info = store.get_clip(cid), store.clip_info(cid)
        np.testing.assert_array_equal(traj.y, states[e].astype(np.float64))
        np.testing.assert_array_equal(traj.t, np.arange(len(states[e]), dtype=np.float32) / 30)
        assert info.name == f"episode_{e}" and info.labels["tasks"] == ["pick the cube"]
    act = import_lerobot(tmp_path / "so100", store, feature="action", kind="command")
    np.testing.assert_array_equal(store.get_clip(act[1]).y, states[1] + np.float32(1))
    assert store.count_clips("command") == 3


def test_bad_data_sets_and_exports(tmp_path):
    write_foreign(tmp_path / "ds", [10, 12])
    store = MotionStore(":memory:")
    with pytest.raises(DatasetError, match="no feature 'effort'"):
        import_lerobot(tmp_path / "ds", store, feature="effort")
    info = json.loads((tmp_path / "ds/meta/info.json").read_text())
    (tmp_path / "ds/meta/info.json").write_text(json.dumps({**info, "codebase_version": "v2.1"}))
    with pytest.raises(DatasetError, match="v2.1"):
        import_lerobot(tmp_path / "ds", store)
    with pytest.raises(DatasetError, match="no meta/info.json"):
        import_lerobot(tmp_path, store)
    assert store.count_clips() == 0
    with pytest.raises(ParameterError, match="no clips"):
        export_lerobot(store, tmp_path / "empty")
    store.add_clip(clip(0, 20, d=2))
    store.add_clip(clip(1, 20, d=3))
    with pytest.raises(ParameterError, match="different dimensions"):
        export_lerobot(store, tmp_path / "mixed")
    with pytest.raises(ParameterError, match="not empty"):
        export_lerobot(store, tmp_path / "ds")
