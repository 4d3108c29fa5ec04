"""Fleet-scale benchmark: concurrent writers (SQLite vs PostgreSQL), builds (serial, chunked,
Dask) over 1e6 frames x 14-D, LeRobot v3 export/import. Writes ``RESULTS_fleet.md``.

    python benchmarks/bench_fleet.py             # full run (a few minutes on 2 cores)
    python benchmarks/bench_fleet.py --quick     # small sizes, prints only

Needs the ``fleet`` extra and PostgreSQL server binaries (``apt-get install postgresql``).
The PostgreSQL server here is :class:`motorbase.database.pgserver.LocalPostgres` with
durable settings (fsync on, synchronous commit), the SQLite store is WAL with
``synchronous = FULL``: both commit to disk. Each build mode runs in a fresh subprocess, so
its peak RSS (``getrusage``) is its own; Dask workers report theirs. BLAS is pinned to one
thread everywhere. The machine is shared with other jobs: the load average is recorded.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import multiprocessing
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _machine import cpu_model, load_average  # noqa: E402

from motorbase import Trajectory  # noqa: E402
from motorbase.database import MotionStore, build_index  # noqa: E402

RESULTS_PATH = HERE / "RESULTS_fleet.md"
D = 14
TOP = 3  # tree levels split in the client before the subtrees go to the workers


def arm_clip(seed: int, n: int, d: int = D) -> Trajectory:
    rng = np.random.default_rng(seed)
    t = 0.01 * np.arange(n)
    freq, phase, amp = (rng.uniform(0.2, 1.5, (3, 1, d)), rng.uniform(0, 6, (3, 1, d)),
                        rng.uniform(0.1, 1.0, (3, 1, d)))
    return Trajectory(t, (amp * np.sin(2 * np.pi * freq * t[None, :, None] + phase)).sum(0))


# ------------------------------------------------------------------ concurrent writers
def _writer(location: str, clip: Trajectory, n: int, start, out) -> None:
    with MotionStore(location, timeout=600) as store:
        start.wait()
        lat, t0 = [], time.perf_counter()
        for i in range(n):
            a = time.perf_counter()
            store.add_clip(clip, f"w{os.getpid()}/{i}")      # one transaction per clip
            lat.append(time.perf_counter() - a)
        out.put((t0, time.perf_counter(), lat))


def writers(location: str, n_procs: int, per_proc: int) -> dict:
    ctx = multiprocessing.get_context("fork")
    MotionStore(location).close()
    start, out = ctx.Event(), ctx.Queue()
    clip = arm_clip(0, 200)
    procs = [ctx.Process(target=_writer, args=(location, clip, per_proc, start, out))
             for _ in range(n_procs)]
    for p in procs:
        p.start()
    time.sleep(0.5)
    start.set()
    results = [out.get(timeout=900) for _ in procs]
    for p in procs:
        p.join()
    t0, t1 = min(r[0] for r in results), max(r[1] for r in results)
    lat = np.concatenate([r[2] for r in results])
    with MotionStore(location, readonly=True) as store:
        assert store.count_clips() == n_procs * per_proc
    return {"clips": int(lat.size), "clips_per_s": lat.size / (t1 - t0),
            "p50_ms": 1e3 * float(np.percentile(lat, 50)),
            "p99_ms": 1e3 * float(np.percentile(lat, 99))}


# ------------------------------------------------------------------------- builds
def fill(location: str, n_frames: int) -> None:
    """The workload of bench_database.py: 1000-frame 7-D reaches, states [x; xdot] 14-D."""
    from bench_database import make_clips

    clips = make_clips(n_frames)
    with MotionStore(location) as store:
        for start in range(0, len(clips), 100):
            store.add_clips(clips[start:start + 100])


def build_child(location: str, mode: str, workers: int) -> dict:
    """One build in this (fresh) process; wall, CPU, peak RSS (and the Dask workers')."""
    from motorbase.database.executors import dask_client

    store = MotionStore(location)
    r0, c0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
    worker_rss, worker_cpu = [], 0.0
    if mode == "dask":
        with dask_client(workers=workers) as client:
            r0, c0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
            index = build_index(store, mode, executor=client, chunk_frames=100_000,
                                top_levels=TOP)
            stats = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF))
            worker_rss = [s.ru_maxrss / 1024 for s in stats.values()]
            worker_cpu = sum(s.ru_utime + s.ru_stime for s in stats.values())
    else:
        index = build_index(store, mode, chunk_frames=100_000 if mode == "chunked" else None)
    wall = time.perf_counter() - r0
    c1 = resource.getrusage(resource.RUSAGE_SELF)
    digest = hashlib.sha256()
    for key, arr in sorted(index.tree.to_arrays().items()):
        digest.update(key.encode() + np.ascontiguousarray(arr).tobytes())
    return {"wall_s": wall, "cpu_s": c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime,
            "workers_cpu_s": worker_cpu, "rss_mb": c1.ru_maxrss / 1024,
            "worker_rss_mb": worker_rss, "nodes": index.tree.n_nodes,
            "levels": index.tree.n_levels, "tree_sha256": digest.hexdigest()[:16]}


def build(location: str, mode: str, workers: int = 2) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", location, mode, str(workers)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------------------ lerobot
def lerobot(location: str, folder: Path, target: str) -> dict:
    from motorbase.database.lerobot import export_lerobot, import_lerobot

    with MotionStore(location, readonly=True) as store:
        t0 = time.perf_counter()
        out = export_lerobot(store, folder)
        t_export = time.perf_counter() - t0
    with MotionStore(target) as dst:
        t0 = time.perf_counter()
        import_lerobot(folder, dst)
        t_import = time.perf_counter() - t0
        assert dst.count_frames() == out.n_frames
    return {"frames": out.n_frames, "files": out.n_files, "mb": out.n_bytes / 1e6,
            "export_s": t_export, "import_s": t_import}


# -------------------------------------------------------------------------- report
def report(w: dict, builds: dict, lr: dict, n_frames: int, started: str, load0: str) -> str:
    import dask
    import psycopg
    import pyarrow

    lines = [
        "# Fleet scale: concurrent writers, builds on Dask, LeRobot interchange\n",
        f"Run {started} by `python benchmarks/bench_fleet.py` on {cpu_model()} "
        f"({os.cpu_count()} cores, **shared with other jobs: load average {load0} at the "
        f"start, {load_average()} at the end**), Python {platform.python_version()}, numpy "
        f"{np.__version__}, psycopg {psycopg.__version__}, dask {dask.__version__}, pyarrow "
        f"{pyarrow.__version__}, PostgreSQL {w.get('pg_version', '?')} (local server, fsync "
        "on), SQLite WAL synchronous=FULL. OPENBLAS_NUM_THREADS=1. Noisy machine: read the "
        "ratios, not the absolute numbers.\n",
        "## Concurrent writers (one transaction per clip of 200 frames x 14-D)\n",
        "| writers | SQLite clips/s | SQLite p50 / p99 ms | PostgreSQL clips/s | "
        "PostgreSQL p50 / p99 ms | PG / SQLite throughput |",
        "|---:|---:|---:|---:|---:|---:|"]
    for n in sorted(k for k in w if isinstance(k, int)):
        s, p = w[n]["sqlite"], w[n]["postgresql"]
        lines.append(f"| {n} | {s['clips_per_s']:.0f} | {s['p50_ms']:.1f} / {s['p99_ms']:.1f} "
                     f"| {p['clips_per_s']:.0f} | {p['p50_ms']:.1f} / {p['p99_ms']:.1f} | "
                     f"{p['clips_per_s'] / s['clips_per_s']:.2f}x |")
    lines += [
        f"\n## Build over {n_frames:.0e} frames, 14-D states (SQLite store, `build_index` defaults)\n",
        "| mode | wall s | CPU s (client + workers) | peak RSS MB client | workers | nodes | "
        "tree sha256 |", "|---|---:|---:|---:|---:|---:|---|"]
    for mode, b in builds.items():
        wrss = ", ".join(f"{x:.0f}" for x in b["worker_rss_mb"]) or "-"
        lines.append(f"| {mode} | {b['wall_s']:.1f} | {b['cpu_s']:.1f} + "
                     f"{b['workers_cpu_s']:.1f} | {b['rss_mb']:.0f} | {wrss} | {b['nodes']:,} | "
                     f"`{b['tree_sha256']}` |")
    serial, small = builds["serial"], builds["serial, N/4"]
    expo = np.log(serial["cpu_s"] / small["cpu_s"]) / np.log(4.0)
    rss_per_frame = (serial["rss_mb"] - small["rss_mb"]) / (0.75 * n_frames)   # MB a frame
    base = serial["rss_mb"] - rss_per_frame * n_frames

    def cpu_at(n: float) -> float:
        return serial["cpu_s"] * (n / n_frames) ** expo

    lines += [
        "\nWorkload of `bench_database.py` (1000-frame 7-D reaches, 1 ms steps; states "
        "[x; xdot] 14-D). Same sha256 = the same tree, bit for bit. *chunked* reads clips 1e5 "
        "frames at a time in this process; *dask* reads and decodes them in 1e5-frame tasks "
        "on a LocalCluster (2 worker processes, 1 thread each, 127.0.0.1), splits the top 3 "
        "levels in the client and grows the 8 subtrees below as tasks on the workers. "
        "*serial, N/4* is the serial build of the first quarter of the clips, for the scaling "
        "fit below.\n",
        f"Extrapolation (fitted, not run): CPU grows as N^{expo:.2f} between N/4 and N "
        f"({1e6 * serial['cpu_s'] / n_frames:.1f} us of CPU a frame at N = {n_frames:.0e}), "
        f"peak RSS as {base:.0f} MB + {1e3 * rss_per_frame:.2f} kB a frame. So 1e7 frames: "
        f"~{cpu_at(1e7):.0f} s CPU and ~{(base + rss_per_frame * 1e7) / 1024:.1f} GB peak in "
        "the building process (the issue's target, <= 4 GB per process, is **not met**: the "
        "client still holds every frame's state; only reading and the subtrees below the "
        "top levels leave it). 1e8 frames: "
        f"~{cpu_at(1e8) / 60:.0f} min of CPU. With the top {TOP} of {serial['levels']} levels "
        f"in the client and the rest spread evenly over 16 workers (a model: the per-level "
        f"cost is about constant), that is ~"
        f"{cpu_at(1e8) * (TOP / serial['levels'] + (1 - TOP / serial['levels']) / 16) / 60:.0f}"
        " min of wall time, if the client had the memory for 1e8 states (~"
        f"{(base + rss_per_frame * 1e8) / 1024:.0f} GB). 1e7 was not run on this shared "
        "machine.\n",
        f"## LeRobot v3.0 interchange ({lr['frames']:.0e} frames x 7-D, float64)\n",
        "| export s | import s (into PostgreSQL, COPY BINARY) | size MB | data files |",
        "|---:|---:|---:|---:|",
        f"| {lr['export_s']:.1f} | {lr['import_s']:.1f} | {lr['mb']:.0f} | {lr['files']} |\n"]
    return "\n".join(lines)


class _Reuse(Exception):
    """--writers-only: skip to the report with the previous run's builds."""


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        print(json.dumps(build_child(sys.argv[2], sys.argv[3], int(sys.argv[4]))))
        return
    from motorbase.database.pgserver import LocalPostgres

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes, print only")
    parser.add_argument("--writers-only", action="store_true",
                        help="rerun the writer benchmark only; builds and LeRobot rows from the "
                             "previous full run's raw results (bench_fleet_raw.json in TMPDIR)")
    args = parser.parse_args()
    raw_path = Path(tempfile.gettempdir()) / "bench_fleet_raw.json"
    previous = json.loads(raw_path.read_text()) if args.writers_only else None
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load0 = load_average()
    n_frames = 50_000 if args.quick else 1_000_000
    counts = {1: 10, 8: 4} if args.quick else {1: 100, 8: 40, 32: 12}
    tmp = Path(tempfile.mkdtemp(prefix="mb-fleet-", dir="/tmp"))
    tmp.chmod(0o755)                    # the server user (postgres) must enter it
    server = LocalPostgres(tmp / "pg", durable=True)
    server.start()
    try:
        import psycopg
        with psycopg.connect(server.url) as conn:
            version = conn.execute("SHOW server_version").fetchone()[0]
        w: dict = {"pg_version": version}
        for n, per in counts.items():
            w[n] = {"sqlite": writers(str(tmp / f"w{n}.db"), n, per),
                    "postgresql": writers(server.create_database(f"w{n}"), n, per)}
            print(n, w[n], file=sys.stderr, flush=True)
        if previous is not None:
            raise _Reuse
        quarter = str(tmp / "quarter.db")
        fill(quarter, n_frames // 4)
        builds = {"serial, N/4": build(quarter, "serial")}
        db = str(tmp / "build.db")
        fill(db, n_frames)
        for mode in ("serial", "chunked", "dask"):
            builds[mode] = build(db, mode)
            print(mode, builds[mode], file=sys.stderr, flush=True)
        lr = lerobot(db, tmp / "lerobot", server.create_database("lerobot"))
        print(lr, file=sys.stderr)
    except _Reuse:
        builds, lr, n_frames = previous["builds"], previous["lr"], previous["n_frames"]
        started = f"{started} (writers; builds and LeRobot: {previous['started']})"
    finally:
        server.stop()
    raw = {"w": {str(k): v for k, v in w.items()}, "builds": builds, "lr": lr,
           "n_frames": n_frames, "started": started, "load0": load0}
    raw_path.write_text(json.dumps(raw))
    text = report(w, builds, lr, n_frames, started, load0)
    print(text)
    if not args.quick:
        RESULTS_PATH.write_text(text)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
