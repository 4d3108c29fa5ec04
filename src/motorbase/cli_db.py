"""The ``motorbase db`` sub-app: import recordings, build, inspect and search the database.

Commands::

    motorbase db import PATH... [--db motorbase.db] [--kind K] [--label K=V] [--query 1,2]
    motorbase db build [--db] [--name default] [--split pca|kmeans] [--epsilon E] ...
    motorbase db info [--db]                           clips, groups, indexes and their params
    motorbase db search --start 0,0 --goal 1,0.5 -o new.csv [--dmp prim.json] [--level L]
    motorbase db generalize --query 0.4,0.1 -o new.csv [--method gpr|lwr] [--dmp prim.json]
    motorbase db remove ID... [--db] [--force]        delete clips (indexes using them: --force)
    motorbase db export OUT [--db] [--format npz|csv] [--kind K] [--id ID ...]

Read-only commands (``info``, ``search``, ``generalize``) open the store read-only; SQLite's
write-ahead log then needs ``-wal``/``-shm`` files beside the store, which a read-only
connection may not delete, so afterwards they are handed back to SQLite, which deletes them
when no other program has the store open (:func:`_reading`).

:mod:`motorbase.cli` mounts ``db_app`` as ``db``; errors are handled as there (exit code 2).
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Optional

from ._cli_common import (
    Table,
    _cli_errors,
    _parse_params,
    _vector,
    console,
    err_console,
    escape,
    typer,
)
from .errors import ParameterError

__all__ = ["db_app"]

db_app = typer.Typer(name="db", no_args_is_help=True,
                     help="The motion database: import recordings, build the tree and graphs, "
                          "search new movements, generalise over task queries.")

_DbOption = Annotated[str, typer.Option(
    "--db", help="store: SQLite file, or postgresql://user@host:port/database")]
_OUT_SUFFIXES = (".csv", ".npz")


def _open_store(location: str, readonly: bool = False):
    """An existing store (never creates one: a typo must not leave an empty file behind)."""
    from .database import MotionStore
    from .database._backends import is_url

    if is_url(location) or "://" in location:   # a server store (an unknown scheme: refused)
        return MotionStore(location, readonly=readonly)
    path = Path(location)
    if not path.is_file() or path.stat().st_size == 0:
        raise ParameterError(f"{path}: no motion store here; create one with "
                             f"'motorbase db import FILES --db {path}'")
    return MotionStore(path, readonly=readonly)


@contextlib.contextmanager
def _reading(location: str | Path) -> Iterator[Any]:
    """The store opened read-only; leaves no ``-wal``/``-shm`` files that were not there before.

    A read-only SQLite connection to a WAL database creates the write-ahead log and its
    shared-memory index but may not remove them. When neither existed before, one ordinary
    connection is opened and closed afterwards: SQLite deletes both files when the last
    connection closes, and keeps them while another program (a writer) still uses them.
    A server store (``postgresql://...``) has no such files.
    """
    location = str(location)
    if "://" in location:
        with _open_store(location, readonly=True) as store:
            yield store
        return
    path = Path(location)
    side_files = [path.with_name(path.name + suffix) for suffix in ("-wal", "-shm")]
    existed = any(p.exists() for p in side_files)
    with _open_store(location, readonly=True) as store:
        yield store
    if existed:
        return
    try:
        conn = sqlite3.connect(path)
        try:
            conn.execute("SELECT count(*) FROM sqlite_master").fetchone()
        finally:
            conn.close()
    except (sqlite3.Error, OSError):     # a read-only folder or file: nothing to tidy
        pass


def _check_output(output: Path, dmp_path: Path | None) -> None:
    if output.suffix.lower() not in _OUT_SUFFIXES:
        raise ParameterError(f"{output}: write the movement as .csv or .npz, not "
                             f"{output.suffix or '(no suffix)'!r}")
    if dmp_path is not None and dmp_path.suffix.lower() != ".json":
        raise ParameterError(f"{dmp_path}: the primitive is saved as JSON (.json)")


def _write_movement(traj, output: Path, prim, dmp_path: Path | None) -> None:
    output.parent.mkdir(parents=True, exist_ok=True)
    if output.suffix.lower() == ".csv":
        traj.to_csv(output)
    else:
        traj.to_npz(output)
    console.print(f"saved: [bold]{escape(str(output))}[/]", soft_wrap=True)
    if dmp_path is not None:
        dmp_path.parent.mkdir(parents=True, exist_ok=True)
        prim.save(dmp_path)
        console.print(f"saved primitive: [bold]{escape(str(dmp_path))}[/]", soft_wrap=True)


def _fmt_vector(values: Any) -> str:
    return "[" + ", ".join(f"{float(v):.6g}" for v in values) + "]"


@db_app.command("import")
def db_import(
    paths: Annotated[list[Path], typer.Argument(metavar="PATH...",
                                                help=".npz .csv .c3d .bvh .bag .mcap, ROS 2 bag")],
    db: _DbOption = "motorbase.db",
    kind: Annotated[str, typer.Option(help="clip kind")] = "demonstration",
    label: Annotated[Optional[list[str]],
                     typer.Option(help="label KEY=VALUE for every clip (repeatable)")] = None,
    query: Annotated[Optional[str],
                     typer.Option(help="task query of every clip, e.g. 0.4,0.1")] = None,
    option: Annotated[Optional[list[str]],
                      typer.Option(help="reader option KEY=VALUE, e.g. units=m (repeatable)")
                      ] = None,
    fmt: Annotated[str, typer.Option("--format", help="'files' (by suffix) or 'lerobot-v3' "
                                                      "(PATH is a LeRobot data set folder)")
                   ] = "files",
    force: Annotated[bool, typer.Option(
        "--force", help="import recordings the store already holds (same name and samples) "
                        "again, as new clips")] = False,
) -> None:
    """Read recordings and store them as clips, all files in one transaction (all or none).

    A recording the store already holds (a clip of the same name with the same samples) is
    refused, so importing a file twice does not double it silently; --force imports it again.
    """
    from .database import MotionStore
    from .datasets.importers import read_any

    if fmt != "files":
        from .cli_fleet import import_dataset

        return import_dataset(paths, db, fmt, None if kind == "demonstration" else kind)
    with _cli_errors():
        labels = _parse_params(label or [], "--label")
        task_query = _vector(query, "query")
        options = _parse_params(option or [], "--option")
        trajs = []
        for path in paths:              # read (and validate) everything before writing
            try:
                trajs.extend(read_any(path, **options))
            except TypeError as exc:
                raise ParameterError(f"{path}: its reader does not take the option(s) "
                                     f"{sorted(options)} ({exc})") from None
        with MotionStore(db) as store:
            if not force:
                _refuse_copies(store, trajs, db)
            ids = store.add_clips(trajs, kind=kind, labels=[labels] * len(trajs),
                                  queries=[task_query] * len(trajs))
            total = store.count_clips()
        frames = sum(t.n_steps for t in trajs)
        console.print(f"imported {len(ids)} clip(s), {frames:,} frames, from {len(paths)} "
                      f"file(s) into {escape(str(db))}: ids {ids[0]}..{ids[-1]} "
                      f"(the store holds {total} clips)", soft_wrap=True)


def _refuse_copies(store, trajs, db: Path) -> None:
    """ParameterError if a clip of the same name holds exactly the samples of a new recording."""
    import numpy as np

    by_name: dict[str, list] = {}
    for info in store.clips():
        by_name.setdefault(info.name, []).append(info)
    for traj in trajs:
        name = str(traj.meta.get("name", "clip"))
        for info in by_name.get(name, []):
            if (info.n_steps, info.n_dims) != (traj.n_steps, traj.n_dims):
                continue
            old = store.get_clip(info.id)
            if np.array_equal(old.t, traj.t) and np.array_equal(old.y, traj.y):
                raise ParameterError(
                    f"{db} already holds {name!r} as clip {info.id} (same samples); nothing "
                    "was imported. Pass --force to import it again as a new clip")


@db_app.command("build")
def db_build(
    db: _DbOption = "motorbase.db",
    name: Annotated[str, typer.Option(help="index name")] = "default",
    split: Annotated[str, typer.Option(help="tree split: pca or kmeans")] = "pca",
    epsilon: Annotated[Optional[float],
                       typer.Option(help="stop splitting below this spread (scaled)")] = None,
    min_frames: Annotated[Optional[int], typer.Option(help="do not split smaller nodes")] = None,
    max_depth: Annotated[Optional[int], typer.Option(help="deepest level")] = None,
    mixed_spread: Annotated[Optional[float], typer.Option(
        help="also split small nodes whose clips lie this far apart (scaled; default 0.05)")
    ] = None,
    spec_rule: Annotated[bool, typer.Option(
        "--spec-rule", help="the spec's stopping rule only (no mixed-node splits)")] = False,
    kind: Annotated[Optional[str], typer.Option(help="index only clips of this kind")] = None,
    dt: Annotated[Optional[float],
                  typer.Option(help="resample every clip to this step (s) first")] = None,
    scaling: Annotated[str, typer.Option(help="state scaling: block or dim")] = "block",
    velocity_weight: Annotated[float, typer.Option(help="weight of the velocity block")] = 1.0,
    engine: Annotated[str, typer.Option(help="serial, or dask (per-clip work on a Dask "
                                             "cluster; the same result)")] = "serial",
    workers: Annotated[int, typer.Option(help="dask: workers of a local cluster")] = 2,
    scheduler: Annotated[Optional[str], typer.Option(
        help="dask: address of a running scheduler, e.g. tcp://10.0.0.5:8786")] = None,
    chunk_frames: Annotated[Optional[int], typer.Option(
        help="read clips in chunks of about this many frames (bounds the read buffers)")
    ] = None,
    force: Annotated[bool, typer.Option("--force",
                                        help="replace an existing index of this name")] = False,
) -> None:
    """Build the tree and transition graphs of the store's clips and save them as NAME.

    An existing index of the same name is kept (exit code 2) unless --force replaces it.
    """
    import time

    from .cli_fleet import build_executor
    from .database import build_index

    with _cli_errors():
        tree_params = {k: v for k, v in {"epsilon": epsilon, "min_frames": min_frames,
                                         "max_depth": max_depth,
                                         "mixed_spread": mixed_spread}.items() if v is not None}
        if spec_rule:
            tree_params["mixed_spread"] = None
        with _open_store(db) as store, build_executor(engine, workers, scheduler) as executor:
            if name in store.indexes() and not force:
                raise ParameterError(f"{db} already has an index {name!r}; pass --force to "
                                     "replace it, or --name NEW to build another")
            start = time.perf_counter()
            index = build_index(store, name, kind=kind, dt=dt, scaling=scaling,
                                velocity_weight=velocity_weight, split=split,
                                executor=executor, chunk_frames=chunk_frames, **tree_params)
            elapsed = time.perf_counter() - start
        tree = index.tree
        console.print(f"built index {escape(name)!r} in {elapsed:.2f} s: "
                      f"{len(index.clip_ids)} clips, {tree.n_frames_total:,} frames, "
                      f"{tree.n_levels} levels, {tree.n_nodes:,} nodes "
                      f"({tree.level_nodes(-1).size:,} at the deepest level), "
                      f"dt {index.params['dt']:g} s", soft_wrap=True)


@db_app.command("info")
def db_info(db: _DbOption = "motorbase.db",
            max_clips: Annotated[int, typer.Option(help="clips to list")] = 20) -> None:
    """Clips, frames, groups and built indexes (with the parameters that built them)."""
    with _cli_errors():
        with _reading(db) as store:
            db = store.path                             # a URL without its password
            clips, groups = store.clips(), store.groups()
            indexes = [store.load_index(n) for n in store.indexes()]
            frames, version = store.count_frames(), store.schema_version
        kinds: dict[str, int] = {}
        for c in clips:
            kinds[c.kind] = kinds.get(c.kind, 0) + 1
        summary = Table(title=f"motion store {escape(str(db))}", show_header=False)
        for key, value in (("schema version", version), ("clips", len(clips)),
                           ("frames", f"{frames:,}"),
                           ("kinds", ", ".join(f"{k}: {n}" for k, n in sorted(kinds.items()))),
                           ("groups", len(groups)), ("indexes", len(indexes))):
            summary.add_row(key, escape(str(value)))
        console.print(summary)
        table = Table(title="clips")
        for col in ("id", "name", "kind", "samples", "dims", "dt [s]", "units"):
            table.add_column(col, no_wrap=col != "name")
        for col in ("query", "labels"):
            table.add_column(col, overflow="fold")
        for c in clips[:max_clips]:
            table.add_row(str(c.id), escape(c.name), escape(c.kind), f"{c.n_steps:,}",
                          str(c.n_dims), "-" if c.dt is None else f"{c.dt:g}", escape(c.units),
                          escape(json.dumps(c.query)), escape(json.dumps(c.labels)))
        if len(clips) > max_clips:
            table.caption = f"... and {len(clips) - max_clips} more"
        console.print(table)
        if indexes:
            table = Table(title="indexes")
            for col in ("name", "clips", "frames", "levels", "nodes"):
                table.add_column(col, no_wrap=True)
            table.add_column("built with", overflow="fold")
            for ix in indexes:
                table.add_row(escape(ix.name), str(len(ix.clip_ids)),
                              f"{ix.tree.n_frames_total:,}", str(ix.tree.n_levels),
                              f"{ix.tree.n_nodes:,}", escape(_index_params(ix)))
            console.print(table)


def _index_params(ix: Any) -> str:
    """``split=pca epsilon=0.01 ...``: the tree parameters and the state parameters of an index."""
    tree_keys = ("split", "epsilon", "min_frames", "max_depth", "mixed_spread", "regularization")
    values = {**{k: ix.tree.params[k] for k in tree_keys if ix.tree.params.get(k) is not None},
              **{k: v for k, v in ix.params.items() if v is not None and k != "limits"}}
    return " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                    for k, v in values.items()) + f" (created {ix.created})"


@db_app.command("search")
def db_search(
    start: Annotated[str, typer.Option(help="start position, e.g. 0,0 (negative: --start=-1,2)")],
    goal: Annotated[str, typer.Option(help="goal position, e.g. 1,0.5")],
    output: Annotated[Path, typer.Option("--output", "-o", help="movement file (.csv/.npz)")],
    db: _DbOption = "motorbase.db",
    index: Annotated[str, typer.Option(help="index name")] = "default",
    level: Annotated[int, typer.Option(help="target level (negative: from the deepest)")] = -1,
    lam: Annotated[float, typer.Option(help="joining fidelity weight")] = 0.1,
    max_climb: Annotated[Optional[int],
                         typer.Option(help="climb at most this many levels")] = None,
    dmp: Annotated[Optional[Path], typer.Option(help="also save the DMP (JSON)")] = None,
    report: Annotated[Optional[Path],
                      typer.Option(help="also save the synthesis report (JSON)")] = None,
    no_limits: Annotated[bool, typer.Option(
        "--no-limits", help="do not apply the limits the index derived from its clips")] = False,
) -> None:
    """Search a new movement from START to GOAL in the database, join it, encode it as a primitive."""
    from .core.serialization import write_json_atomic
    from .database import SearchIndex
    from .database.synthesize import synthesize

    with _cli_errors():
        _check_output(output, dmp)
        a, b = _vector(start, "start"), _vector(goal, "goal")
        with _reading(db) as store:
            idx = SearchIndex.from_store(store, index)
        traj, prim, rep = synthesize(idx, a, b, level, lam=lam, max_climb=max_climb,
                                     limits=None if no_limits else "index")
        levels = ", ".join(str(v) for v in rep.levels_searched)
        console.print(f"new movement {_fmt_vector(a)} -> {_fmt_vector(b)}: "
                      f"{traj.n_steps} samples over {rep.duration_s:.3g} s", soft_wrap=True)
        console.print(f"levels: target {rep.level}, connected at {rep.found_level} "
                      f"(searched {levels}); {rep.n_partial_paths} partial path(s)",
                      soft_wrap=True)
        console.print(f"jerk: peak {rep.peak_jerk:.4g} (DMP {rep.dmp_peak_jerk:.4g}) units/s^3, "
                      f"integral {rep.jerk_cost:.4g} units^2/s^5", soft_wrap=True)
        console.print(f"goal error: {rep.goal_error:.3g} (DMP rollout {rep.dmp_goal_error:.3g}) "
                      "units of the clips", soft_wrap=True)
        if rep.limit_check is not None:
            worst = max(rep.limit_check["ratios"].items(), key=lambda kv: kv[1],
                        default=("-", 0.0))
            console.print(f"limits: within the index's (largest ratio {worst[1]:.3g}, "
                          f"{worst[0]}); time stretch {rep.time_scale:.3g}", soft_wrap=True)
        _write_movement(traj, output, prim, dmp)
        if report is not None:
            write_json_atomic(report, rep.to_dict())
            console.print(f"saved report: [bold]{escape(str(report))}[/]", soft_wrap=True)


def _query_examples(store, kind: str | None, n_query: int):
    """Clips carrying task queries of ``n_query`` values: (queries (K, m), trajectories)."""
    import numpy as np

    infos = [c for c in store.clips(kind) if c.query is not None]
    if not infos:
        what = f"of kind {kind!r} " if kind else ""
        raise ParameterError(f"{store.path}: no clips {what}carry a task query; import them "
                             "with 'motorbase db import FILES --query q1,q2'")
    queries = []
    for c in infos:
        try:
            q = np.asarray(c.query, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ParameterError(f"clip {c.id} ({c.name!r}) has a non-numeric query "
                                 f"{c.query!r}") from None
        if q.size != n_query:
            raise ParameterError(f"--query has {n_query} values but clip {c.id} ({c.name!r}) "
                                 f"has a query of {q.size}: {c.query!r}")
        queries.append(q)
    return np.array(queries), store.get_clips([c.id for c in infos])


@db_app.command("generalize")
def db_generalize(
    query: Annotated[str, typer.Option(help="new task query, e.g. 0.45,0.05")],
    output: Annotated[Path, typer.Option("--output", "-o", help="movement file (.csv/.npz)")],
    db: _DbOption = "motorbase.db",
    method: Annotated[str, typer.Option(help="gpr (scikit-learn) or lwr")] = "gpr",
    kind: Annotated[Optional[str], typer.Option(help="use only clips of this kind")] = None,
    dmp: Annotated[Optional[Path], typer.Option(help="also save the DMP (JSON)")] = None,
) -> None:
    """Predict the movement for a new task query from the clips that carry queries."""
    import numpy as np

    from .generalize import Generalizer

    with _cli_errors():
        _check_output(output, dmp)
        q = np.asarray(_vector(query, "query"))
        with _reading(db) as store:
            queries, examples = _query_examples(store, kind, q.size)
        gen = Generalizer(method).fit(queries, examples)
        if method == "gpr":
            traj, pos_std, _ = gen.predict_trajectory(q, return_std=True)
            spread = f"; GP std of the positions up to {float(pos_std.max()):.3g}"
        else:
            traj, spread = gen.predict_trajectory(q), ""
        lo, hi = queries.min(axis=0), queries.max(axis=0)
        inside = bool(np.all((q >= lo) & (q <= hi)))
        console.print(f"{method.upper()} over {len(examples)} examples: movement for query "
                      f"{_fmt_vector(q)}, {traj.duration:.3g} s, ends at "
                      f"{_fmt_vector(traj.y[-1])}{spread}", soft_wrap=True)
        if not inside:
            err_console.print(f"[yellow]warning:[/] query outside the demonstrated range "
                              f"{_fmt_vector(lo)} .. {_fmt_vector(hi)}; extrapolation",
                              soft_wrap=True)
        _write_movement(traj, output, gen.predict(q) if dmp is not None else None, dmp)


@db_app.command("remove")
def db_remove(
    ids: Annotated[list[int], typer.Argument(metavar="ID...", help="clip ids (see 'db info')")],
    db: _DbOption = "motorbase.db",
    force: Annotated[bool, typer.Option(
        help="also delete the saved indexes that use these clips")] = False,
) -> None:
    """Delete clips with their samples; refused for clips a saved index uses, unless --force."""
    with _cli_errors():
        with _open_store(db) as store:
            known = {c.id: c for c in store.clips()}
            missing = [i for i in ids if i not in known]
            if missing:
                raise ParameterError(f"{db}: no clip(s) with id {missing}; the store holds ids "
                                     f"{_id_ranges(sorted(known))} (see 'motorbase db info')")
            before = set(store.indexes())
            with store.transaction():
                for clip_id in ids:
                    store.remove(clip_id, force=force)
            dropped = sorted(before - set(store.indexes()))
            left = store.count_clips()
        names = ", ".join(f"{i} ({known[i].name})" for i in ids)
        console.print(f"removed {len(ids)} clip(s) from {escape(str(db))}: {escape(names)}; "
                      f"{left} left", soft_wrap=True)
        if dropped:
            console.print(f"deleted index(es) that used them: {escape(', '.join(dropped))}",
                          soft_wrap=True)


def _id_ranges(ids: list[int]) -> str:
    """``[1, 2, 3, 7]`` -> ``"1-3, 7"``."""
    if not ids:
        return "(none)"
    parts, start, prev = [], ids[0], ids[0]
    for i in ids[1:] + [None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        parts.append(f"{start}" if start == prev else f"{start}-{prev}")
        if i is not None:
            start = prev = i
    return ", ".join(parts)


EXPORT_FORMATS = ("npz", "csv")


def export_files(out: Path, db: str, fmt: str, kind: str | None,
                 clip_id: list[int] | None) -> None:
    """``db export OUT --format npz|csv``: one file per clip and ``OUT/clips.json`` listing
    names, kinds, labels and queries (the command is in :mod:`motorbase.cli_fleet`)."""
    from .core.serialization import write_json_atomic

    format = fmt
    with _cli_errors():
        with _reading(db) as store:
            db = store.path
            infos = store.clips(kind)
            if clip_id:
                wanted = set(clip_id)
                missing = sorted(wanted - {c.id for c in infos})
                if missing:
                    raise ParameterError(f"{db}: no clip(s) with id {missing}"
                                         f"{f' of kind {kind!r}' if kind else ''}")
                infos = [c for c in infos if c.id in wanted]
            if not infos:
                raise ParameterError(f"{db}: no clips{f' of kind {kind!r}' if kind else ''} "
                                     "to export")
            out.mkdir(parents=True, exist_ok=True)
            manifest = []
            for info in infos:
                traj = store.get_clip(info.id)
                safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in info.name)
                path = out / f"{info.id:06d}_{safe or 'clip'}.{format}"
                if format == "npz":
                    traj.to_npz(path)
                else:
                    traj.to_csv(path)
                manifest.append({"id": info.id, "file": path.name, "name": info.name,
                                 "kind": info.kind, "units": info.units,
                                 "labels": info.labels, "query": info.query,
                                 "groups": [list(g) for g in info.groups]})
        write_json_atomic(out / "clips.json", {"format": format, "store": str(db),
                                               "clips": manifest})
        console.print(f"exported {len(manifest)} clip(s) as {format.upper()} to "
                      f"[bold]{escape(str(out))}[/] (index: clips.json)", soft_wrap=True)


from . import cli_fleet as _cli_fleet  # noqa: E402,F401 - registers db export / serve-local
