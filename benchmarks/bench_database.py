"""Benchmark the motion database: build (states, tree, graphs, store I/O) and ``synthesize``.

Usage::

    python benchmarks/bench_database.py          # 1e4, 1e5, 1e6 frames; writes RESULTS_database.md
    python benchmarks/bench_database.py --quick  # 1e4, 1e5 only; writes nothing by default
    python benchmarks/bench_database.py --sizes 10000 300000 --results /tmp/r.md
    python benchmarks/bench_database.py --sizes --synth-sizes 100000   # synthesis only

Workload: K clips of T = 1000 frames each (K = N / 1000), 7-D positions, so the states
``[x; xdot]`` are 14-D. Clip k is a minimum-jerk reach between two random points plus a
Hann-windowed sinusoid per dimension (``numpy.random.default_rng(k)``), sampled at 1 ms.

Each size runs in a fresh child process so that its peak memory is its own. Reported:
wall time (``time.perf_counter``) of ``MotionStore.add_clips`` (one transaction),
``frame_states`` (Trajectory -> scaled states),
``MotionTree.build`` (PCA split and 2-means split), ``TransitionGraphs.build``, saving the
index to a SQLite store and loading it back; peak resident memory of the child
(``resource.getrusage(...).ru_maxrss``) after the build, and the peak of Python/numpy
allocations during the PCA build alone (``tracemalloc``). The target is tree + graphs over
1e6 frames in at most 60 s and 2 GB on a 2-core machine.

Synthesis (``--synth-sizes``, default 1e5 frames): the clips go into a store,
``build_index`` (default parameters) indexes them, and ``synthesize`` runs warm on 30
random queries (start of clip a -> end of clip b, ``default_rng(1)``) after one cold call
(the DMP caches are emptied before every call, so no fit design is reused);
reported: median / 90th percentile / max wall time of the whole call, the median of its
stages (search, join, DMP fit, report rollout), the result lengths and goal errors. Twice,
each in a fresh child: with BLAS limited to one thread (``OPENBLAS_NUM_THREADS=1``, the
convention of the other benchmarks here) and with the BLAS threads the environment gives.
The target is ``synthesize`` on a 1e5-frame database in at most 100 ms.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import itertools
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
from _machine import cpu_model, load_average

HERE = Path(__file__).resolve().parent
RESULTS_PATH = HERE / "RESULTS_database.md"
T_CLIP = 1000
N_POS = 7
DT = 1e-3


def make_clips(n_frames: int) -> list:
    """``n_frames / 1000`` synthetic 7-D clips of 1000 frames (see the module docstring)."""
    from motorbase import Trajectory

    t = DT * np.arange(T_CLIP)
    s = t / t[-1]
    profile = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    window = np.hanning(T_CLIP)[:, None]
    clips = []
    for k in range(max(1, n_frames // T_CLIP)):
        rng = np.random.default_rng(k)
        a, b = rng.uniform(-1, 1, N_POS), rng.uniform(-1, 1, N_POS)
        freq, amp = rng.uniform(1, 3, N_POS), rng.uniform(0.05, 0.2, N_POS)
        y = a + profile * (b - a) + amp * np.sin(2 * np.pi * freq * s[:, None]) * window
        clips.append(Trajectory(t, y))
    return clips


def rss_mb() -> float:
    """Peak resident set size of this process so far, MB (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_one(n_frames: int, tmp: Path) -> dict:
    """Time and measure one size (called in a child process)."""
    from motorbase.database import (SUGGESTED_MIXED_SPREAD, MotionStore, MotionTree,
                                    TransitionGraphs, frame_states)

    clips = make_clips(n_frames)
    store = MotionStore(tmp / "bench.db")
    t0 = time.perf_counter()
    ids = store.add_clips(clips)
    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    frames = frame_states(clips, ids)
    t_states = time.perf_counter() - t0
    del clips
    kw = {"clip_ids": frames.clip_ids, "frame_index": frames.frame_index,
          "positions": frames.positions, "mixed_spread": SUGGESTED_MIXED_SPREAD}  # build_index's
    tracemalloc.start()
    t0 = time.perf_counter()
    tree = MotionTree.build(frames.states, split="pca", **kw)
    t_tree = time.perf_counter() - t0
    traced_peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    t0 = time.perf_counter()
    graphs = TransitionGraphs.build(tree)
    t_graphs = time.perf_counter() - t0
    rss_build = rss_mb()
    t0 = time.perf_counter()
    tree_km = MotionTree.build(frames.states, split="kmeans", **kw)
    t_kmeans = time.perf_counter() - t0
    km_nodes, km_levels = tree_km.n_nodes, tree_km.n_levels
    del tree_km
    t0 = time.perf_counter()
    store.save_index("bench", tree, graphs, {"dt": DT}, frames.scaler)
    t_save = time.perf_counter() - t0
    t0 = time.perf_counter()
    store.load_index("bench")
    t_load = time.perf_counter() - t0
    store.close()
    db_mb = sum(f.stat().st_size for f in tmp.iterdir()) / 2**20
    return {"n_frames": frames.n_frames, "n_state": int(frames.states.shape[1]),
            "n_clips": len(ids), "t_import": t_import, "t_states": t_states,
            "t_tree": t_tree, "t_graphs": t_graphs, "t_kmeans": t_kmeans, "t_save": t_save,
            "t_load": t_load, "nodes": tree.n_nodes, "levels": tree.n_levels,
            "km_nodes": km_nodes, "km_levels": km_levels, "rss_build_mb": rss_build,
            "rss_total_mb": rss_mb(), "traced_peak_mb": traced_peak, "db_mb": db_mb}


SYNTH_QUERIES = 30
BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


WIDE_JOIN = 1.5   # a join wider than this many times its partial-path points overshoots


def join_width_ratio(joined, start: np.ndarray, goal: np.ndarray) -> float:
    """Largest per-axis range of the joined trajectory over that of its points and ends.

    1 when the join stays inside the box of the partial-path points, start and goal; a
    bridge that swings out of it (the defect ``speed_band`` and the tree's ``mixed_spread``
    address) makes it larger.
    """
    pts = np.vstack([x for _, x in joined.timeline.paths] + [start, goal])
    return float(np.ptp(joined.trajectory.y, axis=0).max() / np.ptp(pts, axis=0).max())


def run_synth(n_frames: int, tmp: Path) -> dict:
    """Time ``synthesize`` on a store of ``n_frames`` frames (called in a child process)."""
    from motorbase.database import MotionStore, SearchIndex, build_index
    from motorbase.database.search import find_partial_paths
    from motorbase.database.synthesize import join_nodes, synthesize
    from motorbase.primitives.dmp import clear_caches

    clips = make_clips(n_frames)
    with MotionStore(tmp / "synth.db") as store:
        store.add_clips(clips)
        t0 = time.perf_counter()
        build_index(store)
        t_build = time.perf_counter() - t0
        t0 = time.perf_counter()
        index = SearchIndex.from_store(store)
        t_load = time.perf_counter() - t0
    rng = np.random.default_rng(1)
    pairs = [(int(a), int(b)) for a, b in rng.integers(0, len(clips), (SYNTH_QUERIES + 1, 2))]
    queries = [(clips[a].y[0], clips[b].y[-1]) for a, b in pairs]
    t0 = time.perf_counter()
    synthesize(index, *queries[0])
    t_cold = time.perf_counter() - t0
    total, stages, lengths, errors, levels, widths = [], [], [], [], [], []
    for start, goal in queries[1:]:
        clear_caches()           # no fit design or discretisation left from an earlier call
        t0 = time.perf_counter()
        traj, dmp, rep = synthesize(index, start, goal)
        total.append(time.perf_counter() - t0)
        lengths.append(traj.n_steps)
        errors.append((rep.goal_error, rep.dmp_goal_error))
        levels.append((rep.found_level, rep.n_partial_paths, dmp.n_basis))
        clear_caches()
        marks = [time.perf_counter()]            # the same stages, timed one by one
        found = find_partial_paths(index, None, index.state(start), index.state(goal))
        marks.append(time.perf_counter())
        joined = join_nodes(index, found.partial_paths, found.level, start, goal)
        marks.append(time.perf_counter())
        widths.append(join_width_ratio(joined, start, goal))
        prim = joined.to_dmp()
        marks.append(time.perf_counter())
        prim.rollout()
        marks.append(time.perf_counter())
        stages.append(np.diff(marks))
    total_ms, stages_ms = 1e3 * np.array(total), 1e3 * np.median(stages, axis=0)
    errors, levels = np.array(errors), np.array(levels)
    return {"n_frames": int(index.tree.n_frames_total), "nodes": index.tree.n_nodes,
            "levels": index.tree.n_levels, "t_build": t_build, "t_load": t_load,
            "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default"),
            "cold_ms": 1e3 * t_cold, "median_ms": float(np.median(total_ms)),
            "p90_ms": float(np.percentile(total_ms, 90)), "max_ms": float(total_ms.max()),
            "stages_ms": [float(v) for v in stages_ms],
            "samples_median": int(np.median(lengths)), "samples_max": int(max(lengths)),
            "n_basis_median": float(np.median(levels[:, 2])),
            "partial_paths_max": int(levels[:, 1].max()),
            "goal_error_max": float(errors[:, 0].max()),
            "dmp_goal_error_max": float(errors[:, 1].max()),
            "width_ratio_max": float(max(widths)),
            "wide_joins": int(sum(w > WIDE_JOIN for w in widths)),
            "load": load_average()}


def run_synth_child(n_frames: int, one_thread: bool) -> dict:
    env = dict(os.environ)
    for var in BLAS_VARS:
        if one_thread:
            env[var] = "1"
        else:
            env.pop(var, None)
    out = subprocess.run([sys.executable, __file__, "--synth-child", str(n_frames)], env=env,
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        sys.exit(f"synthesize over {n_frames} frames failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def synth_table(rows: list[dict]) -> str:
    head = ("| frames | BLAS threads | nodes / levels | synthesize median [ms] | p90 [ms] | "
            "max [ms] | cold [ms] | search / join / DMP fit / rollout, median [ms] | "
            "result samples median / max | kernels median | goal error max, joined / DMP | "
            f"join width / points, max; joins > {WIDE_JOIN}x | load avg 1/5/15 |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        st = " / ".join(f"{v:.1f}" for v in r["stages_ms"])
        lines.append(
            f"| {r['n_frames']:,} | {r['blas_threads']} | {r['nodes']:,} / {r['levels']} | "
            f"{r['median_ms']:.1f} | {r['p90_ms']:.1f} | {r['max_ms']:.1f} | "
            f"{r['cold_ms']:.1f} | {st} | {r['samples_median']:,} / {r['samples_max']:,} | "
            f"{r['n_basis_median']:.0f} | {r['goal_error_max']:.1e} / "
            f"{r['dmp_goal_error_max']:.1e} | {r.get('width_ratio_max', float('nan')):.2f}; "
            f"{r.get('wide_joins', '-')} of {SYNTH_QUERIES} | {r['load']} |")
    return "\n".join(lines)


def run_child(n_frames: int) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(n_frames)],
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        sys.exit(f"the run over {n_frames} frames failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def table(rows: list[dict]) -> str:
    head = ("| frames | clips | store import [s] | states [s] | tree PCA [s] | graphs [s] | "
            "tree + graphs [s] | tree 2-means [s] | nodes / levels (PCA) | "
            "peak RSS after build [MB] | "
            "tracemalloc peak, PCA build [MB] | save / load index [s] | store file [MB] |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        lines.append(
            f"| {r['n_frames']:,} | {r['n_clips']} | {r['t_import']:.2f} | "
            f"{r['t_states']:.2f} | {r['t_tree']:.2f} | {r['t_graphs']:.2f} | "
            f"{r['t_tree'] + r['t_graphs']:.2f} | {r['t_kmeans']:.2f} | "
            f"{r['nodes']:,} / {r['levels']} | {r['rss_build_mb']:.0f} | "
            f"{r['traced_peak_mb']:.0f} | {r['t_save']:.2f} / {r['t_load']:.2f} | "
            f"{r['db_mb']:.0f} |")
    return "\n".join(lines)


def growth(rows: list[dict]) -> str:
    out = []
    for a, b in itertools.pairwise(rows):
        ratio = (b["t_tree"] + b["t_graphs"]) / (a["t_tree"] + a["t_graphs"])
        exponent = np.log(ratio) / np.log(b["n_frames"] / a["n_frames"])
        out.append(f"- {a['n_frames']:,} -> {b['n_frames']:,} frames: tree + graphs time x "
                   f"{ratio:.1f} (local exponent {exponent:.2f}; 1.0 = linear)")
    if len(rows) > 2:
        a, b = rows[0], rows[-1]
        ratio = (b["t_tree"] + b["t_graphs"]) / (a["t_tree"] + a["t_graphs"])
        exponent = np.log(ratio) / np.log(b["n_frames"] / a["n_frames"])
        out.append(f"- overall {a['n_frames']:,} -> {b['n_frames']:,} frames: x {ratio:.0f} "
                   f"(mean exponent {exponent:.2f})")
    return "\n".join(out)


def report(rows: list[dict], synth: list[dict] | None = None) -> str:
    from motorbase import __version__

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, text=True,
                            capture_output=True, check=False).stdout.strip() or "unknown"
    cpu = cpu_model()
    load = load_average()
    big = [r for r in rows if r["n_frames"] >= 1_000_000]
    verdict = [f"- **target at {r['n_frames']:,} frames**: tree + graphs "
               f"{r['t_tree'] + r['t_graphs']:.1f} s (<= 60 s: "
               f"{'met' if r['t_tree'] + r['t_graphs'] <= 60 else 'NOT met'}), peak RSS "
               f"{r['rss_build_mb']:.0f} MB (<= 2048 MB: "
               f"{'met' if r['rss_build_mb'] <= 2048 else 'NOT met'})" for r in big]
    lines = [
        "# Motion database benchmark: build and synthesize", "",
        f"- **date**: {_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC",
        f"- **cpu**: {cpu}, **cores**: {os.cpu_count()}",
        (f"- **python**: {platform.python_version()}, **numpy**: {np.__version__}, "
         f"**scipy**: {__import__('scipy').__version__}, **motorbase**: {__version__} "
         f"({commit})"),
        (f"- **load average at the end (1/5/15 min)**: {load} (the machine is shared; "
         "other work running at the same time slows every row)"),
        *verdict, *synth_verdict(synth or []), "",
        ("Workload: 1000-frame clips of 7-D minimum-jerk reaches with a windowed "
         "sinusoid, 1 ms steps; states [x; xdot] (14-D), block z-scored. Default tree "
         "parameters of `build_index` (epsilon 0.01, min_frames 2 S = 28, max_depth 20, "
         "mixed_spread 0.05). Each size in a "
         "fresh process. Target: tree + graphs over 1e6 frames in <= 60 s and <= 2 GB."), "",
        table(rows), "", "Growth:", growth(rows), "",
        ("Peak RSS is the whole child process (interpreter, the clips, the states, the "
         "tree and graphs); the tracemalloc peak counts only allocations during the PCA "
         "tree build. Rerun: `python benchmarks/bench_database.py`."), ""]
    if synth:
        lines += [
            "## synthesize", "",
            (f"`synthesize(index, start, goal)` with its defaults (deepest level, lam 0.1, "
             f"velocity timing, ModifiedDMP encoding) on a store built by `build_index` with default "
             f"parameters; {SYNTH_QUERIES} warm random queries (start of clip a -> end of "
             "clip b) after one cold call, each child process fresh. Stages: "
             "`find_partial_paths`, `join_nodes` (jerk-minimal QP), `JoinResult.to_dmp` "
             "(fit on 10 samples per kernel) and the report's rollout at the database step. "
             "Target: <= 100 ms on a 1e5-frame database."), "",
            synth_table(synth), "",
            ("BLAS threads 'default' is OpenBLAS's own choice (2 here). On this shared "
             "2-core machine, with other jobs running, OpenBLAS's threads wait for a busy "
             "core on every small matrix operation (a 6x6 `expm` in the DMP's exact "
             "discretisation took 8 ms instead of 0.02 ms), so the 1-thread rows are the "
             "cost of the algorithm; set `OPENBLAS_NUM_THREADS=1` when running many "
             "syntheses on a loaded machine."), ""]
    return "\n".join(lines)


def synth_verdict(synth: list[dict]) -> list[str]:
    return [f"- **synthesize at {r['n_frames']:,} frames, BLAS threads {r['blas_threads']}**: "
            f"median {r['median_ms']:.0f} ms, max {r['max_ms']:.0f} ms (<= 100 ms: "
            f"{'met' if r['max_ms'] <= 100 else 'median met' if r['median_ms'] <= 100 else 'NOT met'})"
            for r in synth if r["n_frames"] >= 100_000]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1e4 and 1e5 frames only")
    parser.add_argument("--sizes", type=int, nargs="*", help="build sizes (none: skip)")
    parser.add_argument("--synth-sizes", type=int, nargs="*", default=[100_000],
                        help="database sizes for the synthesize timing (none: skip)")
    parser.add_argument("--synth-child", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--results", type=Path, help="where to write the Markdown table")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child or args.synth_child:
        with tempfile.TemporaryDirectory() as tmp:
            run = run_one if args.child else run_synth
            print(json.dumps(run(args.child or args.synth_child, Path(tmp))))
        return
    sizes = args.sizes if args.sizes is not None else (
        [10_000, 100_000] if args.quick else [10_000, 100_000, 1_000_000])
    rows = []
    for n in sizes:
        print(f"building over {n:,} frames ...", flush=True)
        rows.append(run_child(n))
        r = rows[-1]
        print(f"  tree {r['t_tree']:.2f} s, graphs {r['t_graphs']:.2f} s, "
              f"2-means tree {r['t_kmeans']:.2f} s, peak RSS {r['rss_build_mb']:.0f} MB",
              flush=True)
    synth = []
    for n in args.synth_sizes:
        for one_thread in (True, False):
            print(f"synthesize over {n:,} frames, BLAS "
                  f"{'1 thread' if one_thread else 'default threads'} ...", flush=True)
            synth.append(run_synth_child(n, one_thread))
            r = synth[-1]
            print(f"  median {r['median_ms']:.1f} ms, max {r['max_ms']:.1f} ms", flush=True)
    text = report(rows, synth)
    print(text)
    target = args.results or (None if args.quick else RESULTS_PATH)
    if target is not None:
        target.write_text(text)
        print(f"wrote {target}")


if __name__ == "__main__":
    main()
