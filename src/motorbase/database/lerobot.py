"""LeRobot v3.0 interchange: a motion store <-> a LeRobot data set on disk (Parquet, no video).

The layout is LeRobot's ``CODEBASE_VERSION = "v3.0"`` (Hugging Face ``lerobot``,
``LeRobotDataset:v3.0``, 2025): many episodes per Parquet file, files grouped in chunks, and
relational metadata that says where each episode lives::

    DIR/meta/info.json                               codebase_version, fps, features, paths
    DIR/meta/tasks.parquet                           task (index) -> task_index
    DIR/meta/episodes/chunk-000/file-000.parquet     one row per episode: length, tasks,
                                                     data/chunk_index, data/file_index,
                                                     dataset_from_index, dataset_to_index
    DIR/data/chunk-000/file-000.parquet              one row per frame: observation.state,
                                                     timestamp, frame_index, episode_index,
                                                     index, task_index

A clip becomes an episode: ``y`` -> ``observation.state`` (T, D), ``t`` -> ``timestamp``, its
kind -> its task. motorbase writes float64 (LeRobot's own recorder writes float32), adds
``observation.velocity`` / ``observation.acceleration`` (``yd``, ``ydd``) and keeps the clip's
name, units, labels, query and meta as JSON columns ``motorbase/...`` of the episode table, so
``store -> export -> import`` gives the clips back bit for bit. A data set written by LeRobot
(float32, without those columns) imports too: ``timestamp`` and the chosen feature become
``t`` and ``y`` (float64), derivatives by :class:`~motorbase.Trajectory`'s rule. Groups of
clips are not exported (LeRobot has no such notion). Everything streams: one data file
(at most ``file_mb`` MB of samples) is in memory at a time.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.trajectory import Trajectory
from ..errors import DatasetError, MissingExtraError, ParameterError
from . import _schema as sch

if TYPE_CHECKING:  # pragma: no cover
    from .store import MotionStore

__all__ = ["CODEBASE_VERSION", "LeRobotExport", "export_lerobot", "import_lerobot"]

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
_STATE, _VEL, _ACC = "observation.state", "observation.velocity", "observation.acceleration"
_MB_COLUMNS = ("name", "kind", "units", "labels", "query", "meta")


def _arrow() -> tuple[Any, Any]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ModuleNotFoundError:
        raise MissingExtraError("pyarrow", "fleet", "LeRobot Parquet interchange") from None
    return pa, pq


@dataclass(frozen=True)
class LeRobotExport:
    """What :func:`export_lerobot` wrote: episodes, frames, data files, bytes on disk."""

    directory: Path
    n_episodes: int
    n_frames: int
    n_files: int
    n_bytes: int


def _frame_table(pa: Any, clips: list[tuple[int, Trajectory, int]], first_index: int) -> Any:
    """One data file's rows: the clips ``(episode_index, traj, task_index)`` one after another."""
    lengths = [tr.n_steps for _, tr, _ in clips]
    d = clips[0][1].n_dims
    cols: dict[str, Any] = {}
    for key, attr in ((_STATE, "y"), (_VEL, "yd"), (_ACC, "ydd")):
        flat = np.concatenate([getattr(tr, attr) for _, tr, _ in clips]).reshape(-1)
        cols[key] = pa.FixedSizeListArray.from_arrays(pa.array(flat, pa.float64()), d)
    cols["timestamp"] = pa.array(np.concatenate([tr.t for _, tr, _ in clips]), pa.float64())
    cols["frame_index"] = pa.array(np.concatenate([np.arange(n) for n in lengths]), pa.int64())
    cols["episode_index"] = pa.array(np.repeat([e for e, _, _ in clips], lengths), pa.int64())
    cols["index"] = pa.array(first_index + np.arange(sum(lengths)), pa.int64())
    cols["task_index"] = pa.array(np.repeat([k for _, _, k in clips], lengths), pa.int64())
    return pa.table(cols)


def _features(d: int) -> dict[str, Any]:
    names = [f"q{i}" for i in range(d)]
    vec = {"dtype": "float64", "shape": [d], "names": names}
    one = {"shape": [1], "names": None}
    return {_STATE: vec, _VEL: dict(vec), _ACC: dict(vec),
            "timestamp": {"dtype": "float64", **one}, "frame_index": {"dtype": "int64", **one},
            "episode_index": {"dtype": "int64", **one}, "index": {"dtype": "int64", **one},
            "task_index": {"dtype": "int64", **one}}


def export_lerobot(store: MotionStore, directory: str | Path, *, kind: str | None = None,
                   robot_type: str = "unknown", file_mb: float = 100.0,
                   chunks_size: int = 1000) -> LeRobotExport:
    """Write the store's clips (optionally of one ``kind``) as a LeRobot v3.0 data set.

    Parameters
    ----------
    directory : str or Path
        Must not exist or be empty.
    file_mb : float, default 100
        Start a new data file when this many MB of samples are in the current one
        (LeRobot's ``data_files_size_in_mb``); also bounds the memory used.
    chunks_size : int, default 1000
        Files per ``chunk-NNN`` folder (LeRobot's ``chunks_size``).

    Raises
    ------
    ParameterError
        No clips, clips of different dimension, or a non-empty ``directory``.
    """
    pa, pq = _arrow()
    root = Path(directory)
    if root.exists() and any(root.iterdir()):
        raise ParameterError(f"{root}: not empty; export into a new folder")
    infos = store.clips(kind)
    if not infos:
        raise ParameterError(f"{store.path}: no clips to export")
    dims = {c.n_dims for c in infos}
    if len(dims) > 1:
        raise ParameterError(f"clips have different dimensions {sorted(dims)}; a LeRobot data "
                             "set has one state shape: export one kind at a time (kind=...)")
    d = dims.pop()
    tasks = sorted({c.kind for c in infos})
    task_of = {t: i for i, t in enumerate(tasks)}
    budget = float(file_mb) * 1e6
    episodes: list[dict[str, Any]] = []
    pending: list[tuple[int, Trajectory, int]] = []
    pending_bytes, file_no, total = 0.0, 0, 0

    def flush() -> None:
        nonlocal pending, pending_bytes, file_no, total
        if not pending:
            return
        chunk, fidx = divmod(file_no, int(chunks_size))
        path = root / DATA_PATH.format(chunk_index=chunk, file_index=fidx)
        path.parent.mkdir(parents=True, exist_ok=True)
        table = _frame_table(pa, pending, total)
        pq.write_table(table, path)
        for ep, tr, _ in pending:
            episodes[ep].update({"data/chunk_index": chunk, "data/file_index": fidx,
                                 "dataset_from_index": total,
                                 "dataset_to_index": total + tr.n_steps})
            total += tr.n_steps
        pending, pending_bytes, file_no = [], 0.0, file_no + 1

    for ep, info in enumerate(infos):
        traj = store.get_clip(info.id)
        episodes.append({"episode_index": ep, "tasks": [info.kind], "length": traj.n_steps,
                         "motorbase/name": info.name, "motorbase/kind": info.kind,
                         "motorbase/units": info.units,
                         "motorbase/labels": sch.to_json(info.labels, "labels"),
                         "motorbase/query": sch.to_json(info.query, "query"),
                         "motorbase/meta": sch.to_json(traj.meta, "meta")})
        pending.append((ep, traj, task_of[info.kind]))
        pending_bytes += 8.0 * traj.n_steps * (3 * d + 5)
        if pending_bytes >= budget:
            flush()
    flush()
    ep_path = root / EPISODES_PATH.format(chunk_index=0, file_index=0)
    ep_path.parent.mkdir(parents=True, exist_ok=True)
    for e in episodes:
        e.update({"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0})
    pq.write_table(pa.Table.from_pylist(episodes), ep_path)
    _write_tasks(pa, pq, root / "meta" / "tasks.parquet", tasks)
    dts = [c.dt for c in infos if c.dt]
    fps = float(1.0 / np.median(dts)) if dts else 0.0
    info_json = {"codebase_version": CODEBASE_VERSION, "robot_type": robot_type,
                 "total_episodes": len(episodes), "total_frames": total,
                 "total_tasks": len(tasks), "chunks_size": int(chunks_size),
                 "data_files_size_in_mb": float(file_mb), "video_files_size_in_mb": 500,
                 "fps": round(fps) if abs(fps - round(fps)) < 1e-6 else fps,
                 "splits": {"train": f"0:{len(episodes)}"}, "data_path": DATA_PATH,
                 "video_path": None, "features": _features(d)}
    (root / "meta" / "info.json").write_text(json.dumps(info_json, indent=4))
    size = sum(p.stat().st_size for p in root.rglob("*") if p.is_file())
    return LeRobotExport(root, len(episodes), total, file_no, size)


def _write_tasks(pa: Any, pq: Any, path: Path, tasks: list[str]) -> None:
    """``tasks.parquet`` as LeRobot writes it with pandas: task strings as the named index."""
    pandas_meta = {"index_columns": ["task"], "column_indexes": [], "columns": [
        {"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
         "numpy_type": "int64", "metadata": None},
        {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object",
         "metadata": None}], "creator": {"library": "pyarrow", "version": pa.__version__}}
    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()),
                      "task": pa.array(tasks, pa.string())})
    pq.write_table(table.replace_schema_metadata({"pandas": json.dumps(pandas_meta)}), path)


def _vector_column(column: Any, n: int, where: str) -> np.ndarray:
    """(n, D) float64 from a fixed-size or variable list column (float32 or float64)."""
    import pyarrow as pa

    column = column.combine_chunks() if hasattr(column, "combine_chunks") else column
    if pa.types.is_fixed_size_list(column.type):
        d = column.type.list_size
    elif pa.types.is_list(column.type) or pa.types.is_large_list(column.type):
        d = len(column[0]) if n else 0
    else:
        return np.asarray(column.to_numpy(zero_copy_only=False), dtype=np.float64).reshape(n, 1)
    values = np.asarray(column.flatten().to_numpy(zero_copy_only=False), dtype=np.float64)
    if values.size != n * d:
        raise DatasetError(f"{where}: ragged vector column (rows of different length)")
    return values.reshape(n, d)


def import_lerobot(directory: str | Path, store: MotionStore, *,
                   feature: str = _STATE, kind: str | None = None,
                   batch_frames: int = 1_000_000) -> list[int]:
    """Read a LeRobot v3.0 data set into the store; return the new clip ids (episode order).

    Parameters
    ----------
    feature : str, default ``"observation.state"``
        The per-frame vector that becomes the clip's positions ``y`` (e.g. ``"action"``).
    kind : str, optional
        Kind of the new clips; default: the episode's stored kind, else its first task.
    batch_frames : int, default 1e6
        Clips are committed in transactions of about this many frames (each a bulk
        insert); a failure leaves earlier batches stored and the failed one absent.

    Raises
    ------
    DatasetError
        Not a v3.0 data set (missing ``meta/info.json``, other ``codebase_version``,
        missing feature or columns, inconsistent episode rows).
    """
    pa, pq = _arrow()
    root = Path(directory)
    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        raise DatasetError(f"{root}: not a LeRobot data set (no meta/info.json)")
    info = json.loads(info_path.read_text())
    if info.get("codebase_version") != CODEBASE_VERSION:
        raise DatasetError(f"{info_path}: codebase_version {info.get('codebase_version')!r}; "
                           f"this reader reads {CODEBASE_VERSION!r} (convert with LeRobot's "
                           "convert_dataset_v21_to_v30)")
    if feature not in info.get("features", {}):
        raise DatasetError(f"{info_path}: no feature {feature!r}; features: "
                           f"{sorted(info.get('features', {}))}")
    ep_files = sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not ep_files:
        raise DatasetError(f"{root}: no meta/episodes/chunk-*/file-*.parquet")
    episodes = pa.concat_tables([pq.read_table(p) for p in ep_files]).to_pylist()
    episodes.sort(key=lambda e: e["episode_index"])
    data_path = info.get("data_path", DATA_PATH)
    by_file: dict[tuple[int, int], list[dict]] = {}
    for e in episodes:
        by_file.setdefault((int(e["data/chunk_index"]), int(e["data/file_index"])), []).append(e)
    ids: list[int] = []
    batch: list[tuple[Trajectory, dict]] = []
    for (chunk, fidx), eps in sorted(by_file.items()):
        path = root / data_path.format(chunk_index=chunk, file_index=fidx)
        if not path.is_file():
            raise DatasetError(f"{path}: data file named by the episode table is missing")
        table = pq.read_table(path)
        missing = {feature, "timestamp", "episode_index"} - set(table.column_names)
        if missing:
            raise DatasetError(f"{path}: missing columns {sorted(missing)}")
        ep_col = table.column("episode_index").to_numpy()
        for e in eps:
            rows = np.flatnonzero(ep_col == e["episode_index"])
            if rows.size != int(e["length"]) or rows.size < 2:
                raise DatasetError(f"{path}: episode {e['episode_index']} has {rows.size} rows, "
                                   f"the episode table says {e['length']}")
            sub = table.take(pa.array(rows))
            batch.append((_episode_trajectory(sub, e, feature, str(path)), e))
            if sum(tr.n_steps for tr, _ in batch) >= batch_frames:
                ids += _store_batch(store, batch, kind)
                batch = []
    if batch:
        ids += _store_batch(store, batch, kind)
    return ids


def _episode_trajectory(sub: Any, e: dict, feature: str, where: str) -> Trajectory:
    n = sub.num_rows
    t = np.asarray(sub.column("timestamp").to_numpy(), dtype=np.float64)
    y = _vector_column(sub.column(feature), n, where)
    meta = sch.from_json(e.get("motorbase/meta"), where) if "motorbase/meta" in e else \
        {"name": f"episode_{e['episode_index']}"}
    if feature == _STATE and {_VEL, _ACC} <= set(sub.column_names):
        return Trajectory(t, y, _vector_column(sub.column(_VEL), n, where),
                          _vector_column(sub.column(_ACC), n, where), meta=meta)
    return Trajectory(t, y, meta=meta)


def _store_batch(store: MotionStore, batch: list[tuple[Trajectory, dict]],
                 kind: str | None) -> list[int]:
    """One bulk insert: motorbase's own columns where present, else LeRobot's fields."""
    ours = ["motorbase/name" in e for _, e in batch]
    return store.add_clips(
        [tr for tr, _ in batch],
        [e["motorbase/name"] if own else f"episode_{e['episode_index']}"
         for own, (_, e) in zip(ours, batch)],
        kind=[kind or (e["motorbase/kind"] if own else "demonstration")
              for own, (_, e) in zip(ours, batch)],
        labels=[sch.from_json(e["motorbase/labels"], "labels") if own else
                {"episode_index": int(e["episode_index"]), "tasks": list(e.get("tasks") or [])}
                for own, (_, e) in zip(ours, batch)],
        queries=[sch.from_json(e["motorbase/query"], "query") if own else None
                 for own, (_, e) in zip(ours, batch)],
        units=[e["motorbase/units"] if own else "" for own, (_, e) in zip(ours, batch)])
