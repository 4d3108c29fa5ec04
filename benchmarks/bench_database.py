"""Benchmark the motion database build: frame states, MotionTree, TransitionGraphs, store I/O.

Usage::

    python benchmarks/bench_database.py          # 1e4, 1e5, 1e6 frames; writes RESULTS_database.md
    python benchmarks/bench_database.py --quick  # 1e4, 1e5 only; writes nothing by default
    python benchmarks/bench_database.py --sizes 10000 300000 --results /tmp/r.md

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
    from motorbase.database import MotionStore, MotionTree, TransitionGraphs, frame_states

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
          "positions": frames.positions}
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
    return "\n".join(out)


def report(rows: list[dict]) -> str:
    from motorbase import __version__

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, text=True,
                            capture_output=True, check=False).stdout.strip() or "unknown"
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text()
                .splitlines() if ln.startswith("model name")), platform.processor())
    load = " / ".join(f"{v:.2f}" for v in os.getloadavg())
    big = [r for r in rows if r["n_frames"] >= 1_000_000]
    verdict = [f"- **target at {r['n_frames']:,} frames**: tree + graphs "
               f"{r['t_tree'] + r['t_graphs']:.1f} s (<= 60 s: "
               f"{'met' if r['t_tree'] + r['t_graphs'] <= 60 else 'NOT met'}), peak RSS "
               f"{r['rss_build_mb']:.0f} MB (<= 2048 MB: "
               f"{'met' if r['rss_build_mb'] <= 2048 else 'NOT met'})" for r in big]
    lines = [
        "# Motion database build benchmark", "",
        f"- **date**: {_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC",
        f"- **cpu**: {cpu}, **cores**: {os.cpu_count()}",
        (f"- **python**: {platform.python_version()}, **numpy**: {np.__version__}, "
         f"**scipy**: {__import__('scipy').__version__}, **motorbase**: {__version__} "
         f"({commit})"),
        (f"- **load average at the end (1/5/15 min)**: {load} (the machine is shared; "
         "other work running at the same time slows every row)"),
        *verdict, "",
        ("Workload: 1000-frame clips of 7-D minimum-jerk reaches with a windowed "
         "sinusoid, 1 ms steps; states [x; xdot] (14-D), block z-scored. Default tree "
         "parameters (epsilon 0.01, min_frames 2 S = 28, max_depth 20). Each size in a "
         "fresh process. Target: tree + graphs over 1e6 frames in <= 60 s and <= 2 GB."), "",
        table(rows), "", "Growth:", growth(rows), "",
        ("Peak RSS is the whole child process (interpreter, the clips, the states, the "
         "tree and graphs); the tracemalloc peak counts only allocations during the PCA "
         "tree build. Rerun: `python benchmarks/bench_database.py`."), ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1e4 and 1e5 frames only")
    parser.add_argument("--sizes", type=int, nargs="+")
    parser.add_argument("--results", type=Path, help="where to write the Markdown table")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        with tempfile.TemporaryDirectory() as tmp:
            print(json.dumps(run_one(args.child, Path(tmp))))
        return
    sizes = args.sizes or ([10_000, 100_000] if args.quick else [10_000, 100_000, 1_000_000])
    rows = []
    for n in sizes:
        print(f"building over {n:,} frames ...", flush=True)
        rows.append(run_child(n))
        r = rows[-1]
        print(f"  tree {r['t_tree']:.2f} s, graphs {r['t_graphs']:.2f} s, "
              f"2-means tree {r['t_kmeans']:.2f} s, peak RSS {r['rss_build_mb']:.0f} MB",
              flush=True)
    text = report(rows)
    print(text)
    target = args.results or (None if args.quick else RESULTS_PATH)
    if target is not None:
        target.write_text(text)
        print(f"wrote {target}")


if __name__ == "__main__":
    main()
