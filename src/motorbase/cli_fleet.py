"""Fleet commands of ``motorbase db``: LeRobot v3 export/import, Dask builds, a local server.

Commands::

    motorbase db export --format lerobot-v3 DIR [--db URL] [--kind K]   (npz|csv: cli_db)
    motorbase db import DIR --format lerobot-v3 [--db URL]          (in motorbase.cli_db)
    motorbase db build --engine dask [--workers N | --scheduler ADDRESS]   (in motorbase.cli_db)
    motorbase db serve-local DIR [--port P]        a throw-away PostgreSQL server, until Ctrl-C

Registered on ``db_app`` when :mod:`motorbase.cli_db` is imported.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Optional

from ._cli_common import _cli_errors, console, escape, typer
from .cli_db import _DbOption, _open_store, db_app
from .errors import ParameterError

__all__ = ["build_executor", "import_dataset"]

FORMATS = ("lerobot-v3",)


def _check_format(fmt: str) -> None:
    if fmt not in FORMATS:
        raise ParameterError(f"unknown --format {fmt!r}; choose one of {list(FORMATS)}")


@contextlib.contextmanager
def build_executor(engine: str, workers: int, scheduler: str | None) -> Iterator[Any]:
    """``None`` for ``serial``; a ``dask.distributed.Client`` for ``dask`` (a LocalCluster of
    ``workers`` single-threaded processes on 127.0.0.1, or the running ``scheduler``)."""
    if engine == "serial":
        yield None
        return
    if engine != "dask":
        raise ParameterError(f"unknown --engine {engine!r}; choose serial or dask")
    from .database.executors import dask_client

    with dask_client(workers=workers, scheduler=scheduler) as client:
        yield client


def import_dataset(paths: list[Path], db: str, fmt: str, kind: str | None) -> None:
    """``db import DIR --format lerobot-v3``."""
    from .database import MotionStore
    from .database.lerobot import import_lerobot

    with _cli_errors():
        _check_format(fmt)
        if len(paths) != 1 or not paths[0].is_dir():
            raise ParameterError(f"--format {fmt} reads one data set folder, got {paths}")
        with MotionStore(db) as store:
            ids = import_lerobot(paths[0], store, kind=kind)
            frames, total = sum(store.clip_info(i).n_steps for i in ids), store.count_clips()
            where = store.path
        console.print(f"imported {len(ids)} episode(s), {frames:,} frames, from "
                      f"{escape(str(paths[0]))} into {escape(where)} (the store holds "
                      f"{total} clips)", soft_wrap=True)


@db_app.command("export")
def db_export(
    directory: Annotated[Path, typer.Argument(metavar="DIR", help="new data set folder")],
    db: _DbOption = "motorbase.db",
    fmt: Annotated[str, typer.Option(
        "--format", help="npz (one file per clip, exact), csv (t and positions) or "
                         "lerobot-v3 (a Parquet data set)")] = "npz",
    kind: Annotated[Optional[str], typer.Option(help="export only clips of this kind")] = None,
    robot_type: Annotated[str, typer.Option(help="lerobot-v3: info.json robot_type")
                          ] = "unknown",
    clip_id: Annotated[Optional[list[int]], typer.Option(
        "--id", help="npz/csv: only this clip (repeatable)")] = None,
) -> None:
    """Write the store's clips as files (npz, csv, with clips.json) or as a LeRobot v3.0 data
    set (Parquet, meta/info.json)."""
    from .cli_db import EXPORT_FORMATS, export_files
    from .database.lerobot import export_lerobot

    if fmt in EXPORT_FORMATS:
        export_files(directory, db, fmt, kind, clip_id)
        return
    with _cli_errors():
        if fmt not in FORMATS:
            raise ParameterError(f"unknown --format {fmt!r}; choose one of "
                                 f"{', '.join((*EXPORT_FORMATS, *FORMATS))}")
        with _open_store(db, readonly=True) as store:
            out = export_lerobot(store, directory, kind=kind, robot_type=robot_type)
        console.print(f"exported {out.n_episodes} episode(s), {out.n_frames:,} frames into "
                      f"{escape(str(directory))}: {out.n_files} data file(s), "
                      f"{out.n_bytes / 1e6:.1f} MB", soft_wrap=True)


@db_app.command("serve-local")
def db_serve_local(
    directory: Annotated[Path, typer.Argument(metavar="DIR",
                                              help="cluster folder (created; kept after stop)")],
    port: Annotated[Optional[int], typer.Option(help="TCP port (default: a free one)")] = None,
) -> None:
    """Run a throw-away PostgreSQL server on 127.0.0.1 (as user postgres) until Ctrl-C."""
    import time

    from .database.pgserver import LocalPostgres

    with _cli_errors():
        server = LocalPostgres(directory, port=port)
        url = server.start()
        console.print(f"PostgreSQL is running: [bold]{escape(url)}[/]\n"
                      f"  motorbase db import demos/*.csv --db {escape(url)}\n"
                      f"log: {escape(str(server.directory / 'server.log'))}; Ctrl-C stops it",
                      soft_wrap=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        finally:
            server.stop()
            console.print("stopped")
