"""The ``motorbase`` command line (typer + rich; extra ``motorbase[cli]``).

Commands::

    motorbase demo [--out motorbase-out] [--small]     every scenario + OUT/report.html
    motorbase run NAME [--out DIR] [--config JSON] [--small]
    motorbase scenarios                                list the registered scenarios
    motorbase fit DEMO.npz|DEMO.csv -o prim.json [--n-basis 50] [--kind dmp] [--param K=V]
    motorbase rollout prim.json -o out.csv|out.npz [--goal 1,2] [--y0 0,0] [--tau S] [--dt S]
    motorbase bench [ARGS ...]                         benchmarks/bench_dmp.py (source checkout)
    motorbase db import PATH... [--db motorbase.db] [--kind K] [--label K=V] [--query 1,2]
    motorbase db build [--db] [--name default] [--split pca|kmeans] [--epsilon E] ...
    motorbase db info [--db]                           clips, groups, indexes and their params
    motorbase db search --start 0,0 --goal 1,0.5 -o new.csv [--dmp prim.json] [--level L]
    motorbase db generalize --query 0.4,0.1 -o new.csv [--method gpr|lwr] [--dmp prim.json]

Errors raised on purpose by motorbase (``motorbase.errors``) and file-system errors are
caught here and printed as one red line on stderr, with exit code 2.
"""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Optional

from .errors import MissingExtraError, MotorbaseError, ParameterError

try:
    import typer
    from rich.console import Console
    from rich.markup import escape
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
    )
    from rich.table import Table
except ModuleNotFoundError as _exc:  # pragma: no cover - exercised only without the extra
    raise MissingExtraError(_exc.name or "typer", "cli", "the motorbase command line") from None


__all__ = ["app", "main", "PRIMITIVE_KINDS", "EXIT_ERROR"]

EXIT_ERROR = 2
PRIMITIVE_KINDS: dict[str, str] = {
    # --kind name -> class name in motorbase.primitives; one line per primitive type
    "dmp": "DMP",
    "modified": "ModifiedDMP",
    "quaternion": "QuaternionDMP",
    "cartesian": "CartesianDMP",
    "rhythmic": "RhythmicDMP",
    "transient-rhythmic": "TransientRhythmicDMP",
}
# the hyper-parameter that --n-basis sets, where it is not called n_basis
_BASIS_PARAM = {"TransientRhythmicDMP": "n_phase_basis"}

app = typer.Typer(name="motorbase", no_args_is_help=True, add_completion=False,
                  help="motorbase: movement primitives, a motion database, coupling and "
                       "learning. Run 'motorbase demo' to see it work.")
console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False)


# ------------------------------------------------------------------ helpers
@contextlib.contextmanager
def _cli_errors() -> Iterator[None]:
    """Turn motorbase and file-system errors into a red message and exit code 2."""
    try:
        yield
    except MotorbaseError as exc:
        err_console.print(f"[bold red]error:[/] {escape(str(exc))}", soft_wrap=True)
        raise typer.Exit(EXIT_ERROR) from None
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        err_console.print(f"[bold red]error:[/] {escape(exc.strerror or str(exc))}"
                          f"{escape(where)}", soft_wrap=True)
        raise typer.Exit(EXIT_ERROR) from None


def _vector(text: str | None, name: str) -> list[float] | None:
    """Parse ``"1,2.5,-3"`` into floats."""
    if text is None:
        return None
    try:
        return [float(v) for v in text.replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise ParameterError(f"--{name} must be comma-separated numbers like 1,2.5,-3; "
                             f"got {text!r}") from None


def _read_demo(path: Path):
    from .core.trajectory import Trajectory

    suffix = path.suffix.lower()
    if suffix == ".npz":
        return Trajectory.from_npz(path)
    if suffix == ".csv":
        return Trajectory.from_csv(path)
    raise ParameterError(f"{path}: unknown demonstration format {suffix or '(no suffix)'!r}; "
                         "use .npz (Trajectory.to_npz) or .csv (time column, then positions)")


def _parse_params(items: list[str]) -> dict[str, Any]:
    """``["scaling=pastor", "alpha_z=30"]`` -> dict; values parsed as JSON when they can be."""
    params: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ParameterError(f"--param expects KEY=VALUE, got {item!r}")
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value
    return params


def _load_config(text: str | None) -> dict[str, Any] | None:
    """``--config``: a JSON object, or the path of a JSON file."""
    if text is None:
        return None
    if text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ParameterError(f"--config is not valid JSON: {exc}") from None
    else:
        from .core.serialization import read_json

        data = read_json(text)
    if not isinstance(data, dict):
        raise ParameterError("--config must be a JSON object")
    return data


def _progress() -> Progress:
    return Progress(SpinnerColumn(), TextColumn("[bold]{task.fields[name]}"),
                    BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TextColumn("{task.description}"), console=console)


def _headline(name: str, metrics: dict[str, Any]) -> str:
    """A few scalar metrics for the summary table (the module's HEADLINE, else the first 4)."""
    from .scenarios import get_scenario

    keys = getattr(get_scenario(name), "HEADLINE", None)
    if not keys:
        keys = [k for k, v in metrics.items()
                if isinstance(v, (int, float)) and not isinstance(v, bool)][:4]
    parts = []
    for key in keys:
        value = metrics.get(key)
        parts.append(f"{key} = {value:.4g}" if isinstance(value, float) else f"{key} = {value}")
    return "\n".join(parts)


def _run_with_progress(progress: Progress, name: str, out: Path,
                       config: dict[str, Any] | None, small: bool):
    from .scenarios import get_scenario, run_scenario

    get_scenario(name)                       # unknown names fail before a bar is drawn
    task = progress.add_task("starting", name=name, total=None)

    def update(done: int, total: int, what: str) -> None:
        progress.update(task, completed=done, total=total, description=escape(what))

    try:
        return run_scenario(name, out, config=config, small=small, progress=update)
    finally:
        progress.update(task, description="")
        progress.stop_task(task)


def _summary_table(rows: list[tuple[str, str, str, str]]) -> Table:
    table = Table(title="scenarios")
    for column in ("scenario", "status", "time", "headline metrics"):
        table.add_column(column)
    for row in rows:
        table.add_row(*row)
    return table


# ----------------------------------------------------------------- commands
@app.command()
def demo(
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("motorbase-out"),
    small: Annotated[bool, typer.Option(help="small configurations (a few seconds)")] = False,
    embed: Annotated[bool, typer.Option(help="embed figures in report.html (else link)")] = True,
) -> None:
    """Run every registered scenario; write OUT/NAME/metrics.json, PNGs and OUT/report.html."""
    from .report import write_report
    from .scenarios import scenario_names, scenario_title

    results, failures, rows = [], {}, []
    worst_exit = 0
    with _cli_errors():
        names = scenario_names()
        out.mkdir(parents=True, exist_ok=True)
        with _progress() as progress:
            for name in names:
                try:
                    result = _run_with_progress(progress, name, out, None, small)
                except MotorbaseError as exc:
                    failures[name] = str(exc)
                    worst_exit = max(worst_exit, EXIT_ERROR)
                    rows.append((name, "[red]failed", "", escape(str(exc))))
                    continue
                except Exception as exc:
                    progress.console.print_exception()
                    failures[name] = f"{type(exc).__name__}: {exc}"
                    worst_exit = max(worst_exit, 1)
                    rows.append((name, "[red]crashed", "", escape(failures[name])))
                    continue
                results.append(result)
                rows.append((name, "[green]ok", f"{result.wall_time_s:.1f} s",
                             escape(_headline(name, result.metrics))))
        titles = {r.name: scenario_title(r.name) for r in results}
        report = write_report(results, out, embed=embed, failures=failures, titles=titles)
    console.print(_summary_table(rows))
    console.print(f"metrics and figures: [bold]{escape(str(out.resolve()))}[/]/NAME/",
                  soft_wrap=True)
    console.print(f"report: [bold]{escape(str(report.resolve()))}[/]", soft_wrap=True)
    if worst_exit:
        err_console.print(f"[bold red]{len(failures)} scenario(s) failed:[/] "
                          f"{escape(', '.join(failures))}", soft_wrap=True)
        raise typer.Exit(worst_exit)


@app.command()
def run(
    name: Annotated[str, typer.Argument(help="scenario name (see 'motorbase scenarios')")],
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("motorbase-out"),
    config: Annotated[Optional[str],
                      typer.Option(help="config overrides: a JSON object or a JSON file")] = None,
    small: Annotated[bool, typer.Option(help="start from the small configuration")] = False,
) -> None:
    """Run one scenario; write OUT/NAME/metrics.json, run.json and its PNG figures."""
    with _cli_errors():
        overrides = _load_config(config)
        with _progress() as progress:
            result = _run_with_progress(progress, name, out, overrides, small)
        folder = (out / name).resolve()
        console.print(f"[green]{escape(name)}[/] done in {result.wall_time_s:.1f} s")
        console.print(escape(_headline(name, result.metrics)))
        console.print(f"metrics: [bold]{escape(str(folder / 'metrics.json'))}[/]", soft_wrap=True)
        for fig_name, path in result.figures.items():
            console.print(f"figure {escape(fig_name)}: {escape(str(Path(path).resolve()))}",
                          soft_wrap=True)


@app.command("scenarios")
def list_scenarios() -> None:
    """List the registered scenarios."""
    from .scenarios import scenario_names, scenario_title

    with _cli_errors():
        table = Table(title="registered scenarios")
        table.add_column("name")
        table.add_column("what it shows")
        for name in scenario_names():
            table.add_row(name, escape(scenario_title(name)))
        console.print(table)


@app.command()
def fit(
    demo_file: Annotated[Path, typer.Argument(metavar="DEMO", help="demonstration .npz or .csv")],
    output: Annotated[Path, typer.Option("--output", "-o", help="primitive JSON to write")],
    n_basis: Annotated[int, typer.Option(help="number of basis functions")] = 50,
    kind: Annotated[str, typer.Option(help=f"primitive: {', '.join(PRIMITIVE_KINDS)}")] = "dmp",
    param: Annotated[Optional[list[str]],
                     typer.Option(help="hyper-parameter KEY=VALUE (repeatable)")] = None,
) -> None:
    """Fit a primitive to one demonstration and save it as versioned JSON."""
    import numpy as np

    from . import primitives

    with _cli_errors():
        if kind not in PRIMITIVE_KINDS:
            raise ParameterError(f"unknown --kind {kind!r}; "
                                 f"choose one of {sorted(PRIMITIVE_KINDS)}")
        cls = getattr(primitives, PRIMITIVE_KINDS[kind])
        traj = _read_demo(demo_file)
        params = {_BASIS_PARAM.get(cls.__name__, "n_basis"): n_basis,
                  **_parse_params(param or [])}
        try:
            prim = cls(**params)
        except TypeError as exc:
            raise ParameterError(f"invalid parameters for {cls.__name__}: {exc}") from None
        prim.fit(traj)
        repro = prim.rollout()
        output.parent.mkdir(parents=True, exist_ok=True)
        prim.save(output)
        msg = (f"fitted {cls.__name__} to {escape(str(demo_file))}: {traj.n_steps} samples, "
               f"{traj.n_dims} dims, {traj.duration:.4g} s")
        if repro.n_steps == traj.n_steps:
            rmse = float(np.sqrt(np.mean(np.sum((repro.y - traj.y) ** 2, axis=1))))
            msg += f"; reproduction RMSE {rmse:.3g} (units of the data)"
        console.print(msg, soft_wrap=True)
        console.print(f"saved: [bold]{escape(str(output))}[/]", soft_wrap=True)


@app.command()
def rollout(
    primitive: Annotated[Path, typer.Argument(help="primitive JSON written by 'motorbase fit'")],
    output: Annotated[Path, typer.Option("--output", "-o", help="trajectory file (.csv/.npz)")],
    goal: Annotated[Optional[str],
                    typer.Option(help="goal, comma-separated: 1,2 (negative: --goal=-1,2)")] = None,
    y0: Annotated[Optional[str], typer.Option(help="start position, comma-separated")] = None,
    tau: Annotated[Optional[float], typer.Option(help="temporal scaling / duration (s)")] = None,
    dt: Annotated[Optional[float], typer.Option(help="sampling step (s)")] = None,
) -> None:
    """Execute a saved primitive and write the trajectory (t, y columns) as CSV or NPZ."""
    from .primitives import load_primitive

    with _cli_errors():
        suffix = output.suffix.lower()
        if suffix not in (".csv", ".npz"):
            raise ParameterError(f"{output}: write the rollout as .csv or .npz, not "
                                 f"{suffix or '(no suffix)'!r}")
        prim = load_primitive(primitive)
        kwargs = {k: v for k, v in {"goal": _vector(goal, "goal"), "y0": _vector(y0, "y0"),
                                    "tau": tau, "dt": dt}.items() if v is not None}
        n_dims = getattr(prim, "n_dims_", None)
        for key in ("goal", "y0"):
            if key in kwargs and n_dims is not None and len(kwargs[key]) != n_dims:
                raise ParameterError(f"--{key} has {len(kwargs[key])} values but the primitive "
                                     f"in {primitive} has {n_dims} dimensions")
        traj = prim.rollout(**kwargs)
        output.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".csv":
            traj.to_csv(output)
        else:
            traj.to_npz(output)
        end = ", ".join(f"{v:.6g}" for v in traj.y[-1])
        console.print(f"rolled out {type(prim).__name__}: {traj.n_steps} samples over "
                      f"{traj.duration:.4g} s, final position {escape('[' + end + ']')}",
                      soft_wrap=True)
        console.print(f"saved: [bold]{escape(str(output))}[/]", soft_wrap=True)


# ------------------------------------------------------------ db sub-app
db_app = typer.Typer(name="db", no_args_is_help=True,
                     help="The motion database: import recordings, build the tree and graphs, "
                          "search new movements, generalise over task queries.")
app.add_typer(db_app, name="db")

_DbOption = Annotated[Path, typer.Option("--db", help="store file (SQLite)")]
_OUT_SUFFIXES = (".csv", ".npz")


def _open_store(path: Path, readonly: bool = False):
    """An existing store (never creates one: a typo must not leave an empty file behind)."""
    from .database import MotionStore

    if not path.is_file() or path.stat().st_size == 0:
        raise ParameterError(f"{path}: no motion store here; create one with "
                             f"'motorbase db import FILES --db {path}'")
    return MotionStore(path, readonly=readonly)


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
    db: _DbOption = Path("motorbase.db"),
    kind: Annotated[str, typer.Option(help="clip kind")] = "demonstration",
    label: Annotated[Optional[list[str]],
                     typer.Option(help="label KEY=VALUE for every clip (repeatable)")] = None,
    query: Annotated[Optional[str],
                     typer.Option(help="task query of every clip, e.g. 0.4,0.1")] = None,
    option: Annotated[Optional[list[str]],
                      typer.Option(help="reader option KEY=VALUE, e.g. units=m (repeatable)")
                      ] = None,
) -> None:
    """Read recordings and store them as clips, all files in one transaction (all or none)."""
    from .database import MotionStore
    from .datasets.importers import read_any

    with _cli_errors():
        labels = _parse_params(label or [])
        task_query = _vector(query, "query")
        options = _parse_params(option or [])
        trajs = []
        for path in paths:              # read (and validate) everything before writing
            try:
                trajs.extend(read_any(path, **options))
            except TypeError as exc:
                raise ParameterError(f"{path}: its reader does not take the option(s) "
                                     f"{sorted(options)} ({exc})") from None
        with MotionStore(db) as store:
            ids = store.add_clips(trajs, kind=kind, labels=[labels] * len(trajs),
                                  queries=[task_query] * len(trajs))
            total = store.count_clips()
        frames = sum(t.n_steps for t in trajs)
        console.print(f"imported {len(ids)} clip(s), {frames:,} frames, from {len(paths)} "
                      f"file(s) into {escape(str(db))}: ids {ids[0]}..{ids[-1]} "
                      f"(the store holds {total} clips)", soft_wrap=True)


@db_app.command("build")
def db_build(
    db: _DbOption = Path("motorbase.db"),
    name: Annotated[str, typer.Option(help="index name")] = "default",
    split: Annotated[str, typer.Option(help="tree split: pca or kmeans")] = "pca",
    epsilon: Annotated[Optional[float],
                       typer.Option(help="stop splitting below this spread (scaled)")] = None,
    min_frames: Annotated[Optional[int], typer.Option(help="do not split smaller nodes")] = None,
    max_depth: Annotated[Optional[int], typer.Option(help="deepest level")] = None,
    kind: Annotated[Optional[str], typer.Option(help="index only clips of this kind")] = None,
    dt: Annotated[Optional[float],
                  typer.Option(help="resample every clip to this step (s) first")] = None,
    scaling: Annotated[str, typer.Option(help="state scaling: block or dim")] = "block",
    velocity_weight: Annotated[float, typer.Option(help="weight of the velocity block")] = 1.0,
) -> None:
    """Build the tree and transition graphs of the store's clips and save them as NAME."""
    import time

    from .database import build_index

    with _cli_errors():
        tree_params = {k: v for k, v in {"epsilon": epsilon, "min_frames": min_frames,
                                         "max_depth": max_depth}.items() if v is not None}
        with _open_store(db) as store:
            start = time.perf_counter()
            index = build_index(store, name, kind=kind, dt=dt, scaling=scaling,
                                velocity_weight=velocity_weight, split=split, **tree_params)
            elapsed = time.perf_counter() - start
        tree = index.tree
        console.print(f"built index {escape(name)!r} in {elapsed:.2f} s: "
                      f"{len(index.clip_ids)} clips, {tree.n_frames_total:,} frames, "
                      f"{tree.n_levels} levels, {tree.n_nodes:,} nodes "
                      f"({tree.level_nodes(-1).size:,} at the deepest level), "
                      f"dt {index.params['dt']:g} s", soft_wrap=True)


@db_app.command("info")
def db_info(db: _DbOption = Path("motorbase.db"),
            max_clips: Annotated[int, typer.Option(help="clips to list")] = 20) -> None:
    """Clips, frames, groups and built indexes (with the parameters that built them)."""
    with _cli_errors():
        with _open_store(db, readonly=True) as store:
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
    tree_keys = ("split", "epsilon", "min_frames", "max_depth", "regularization")
    values = {**{k: ix.tree.params[k] for k in tree_keys if k in ix.tree.params},
              **{k: v for k, v in ix.params.items() if v is not None}}
    return " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                    for k, v in values.items()) + f" (created {ix.created})"


@db_app.command("search")
def db_search(
    start: Annotated[str, typer.Option(help="start position, e.g. 0,0 (negative: --start=-1,2)")],
    goal: Annotated[str, typer.Option(help="goal position, e.g. 1,0.5")],
    output: Annotated[Path, typer.Option("--output", "-o", help="movement file (.csv/.npz)")],
    db: _DbOption = Path("motorbase.db"),
    index: Annotated[str, typer.Option(help="index name")] = "default",
    level: Annotated[int, typer.Option(help="target level (negative: from the deepest)")] = -1,
    lam: Annotated[float, typer.Option(help="joining fidelity weight")] = 0.1,
    max_climb: Annotated[Optional[int],
                         typer.Option(help="climb at most this many levels")] = None,
    dmp: Annotated[Optional[Path], typer.Option(help="also save the DMP (JSON)")] = None,
    report: Annotated[Optional[Path],
                      typer.Option(help="also save the synthesis report (JSON)")] = None,
) -> None:
    """Search a new movement from START to GOAL in the database, join it, encode it as a primitive."""
    from .core.serialization import write_json_atomic
    from .database import SearchIndex
    from .database.synthesize import synthesize

    with _cli_errors():
        _check_output(output, dmp)
        a, b = _vector(start, "start"), _vector(goal, "goal")
        with _open_store(db, readonly=True) as store:
            idx = SearchIndex.from_store(store, index)
        traj, prim, rep = synthesize(idx, a, b, level, lam=lam, max_climb=max_climb)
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
    db: _DbOption = Path("motorbase.db"),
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
        with _open_store(db, readonly=True) as store:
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


def _find_benchmark() -> Path | None:
    """``benchmarks/bench_dmp.py`` of the source checkout motorbase runs from, or of the cwd."""
    package_root = Path(__file__).resolve().parent           # .../src/motorbase
    for root in (package_root.parent.parent, Path.cwd()):
        script = root / "benchmarks" / "bench_dmp.py"
        if script.is_file():
            return script
    return None


@app.command()
def recognize(
    db: Annotated[Path, typer.Option("--db", help="motion store with paired recordings")],
    stream: Annotated[Path, typer.Option("--stream", help="passer observations (.npz/.csv)")],
    index: Annotated[str, typer.Option(help="name of the paired index in the store")] = "handover",
    build: Annotated[bool, typer.Option(help="build and save the index if it is missing")] = False,
    every: Annotated[int, typer.Option(help="print every N-th frame")] = 10,
) -> None:
    """Replay a recorded passer stream frame by frame: matched node, progress, robot pose."""
    from .recognition.cli_support import recognize_command

    with _cli_errors():
        report = recognize_command(db, stream, index=index, build=build, every=every)
        table = Table(*report.columns, title=f"recognition of {stream.name}")
        for row in report.rows:
            table.add_row(*(escape(f"{v:.4g}" if isinstance(v, float) else str(v)) for v in row))
        console.print(table)
        for key, value in report.summary.items():
            console.print(f"{escape(str(key))}: {escape(str(value))}", soft_wrap=True)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def bench(ctx: typer.Context) -> None:
    """Run benchmarks/bench_dmp.py (source checkout); extra arguments go to it (e.g. --quick)."""
    script = _find_benchmark()
    if script is None:
        how = ("benchmarks/bench_dmp.py is not here: the benchmarks ship with the source, not "
               "the installed package. Clone the motorbase repository, then from its root: "
               "pip install -e '.[bench]' && python benchmarks/bench_dmp.py "
               "(see benchmarks/README.md)")
        err_console.print(f"[bold red]error:[/] {escape(how)}", soft_wrap=True)
        raise typer.Exit(EXIT_ERROR)
    console.print(f"running {escape(str(script))} {escape(' '.join(ctx.args))}", soft_wrap=True)
    code = subprocess.call([sys.executable, str(script), *ctx.args], cwd=script.parent.parent)
    raise typer.Exit(code)


def main() -> None:
    """Entry point of the ``motorbase`` console script."""
    app(prog_name="motorbase")


if __name__ == "__main__":  # pragma: no cover
    main()
