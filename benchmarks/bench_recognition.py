"""Benchmark the online recognizer: per-frame ``Recognizer.update`` latency vs database size.

Usage::

    python benchmarks/bench_recognition.py              # 1e4, 1e5, 1e6 frames; writes RESULTS_recognition.md
    python benchmarks/bench_recognition.py --quick      # 1e4, 1e5 only; writes nothing by default
    python benchmarks/bench_recognition.py --sizes 100000 --results /tmp/r.md

Workload: the SYNTHETIC handover set of :mod:`motorbase.datasets.handover` (cup, box, pen;
about 227 frames per recording at 100 Hz), as many recordings as make the database size,
built with the default paired database (W = 5, delta = 2, object-relative marker, velocity
weight 4, 16 principal axes, default tree) and the default :class:`Recognizer`. Queries:
``STREAMS`` held-out recordings (another seed, about 7000 frames), replayed frame by frame
after one warm-up stream; each ``update`` is timed with ``time.perf_counter``. Every size
runs in a fresh child process with one BLAS thread. Targets (issue 5): median update <= 100
us and 99th percentile <= 1 ms at 1e5 frames; the 1e6 row shows the scaling.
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
import time
from pathlib import Path

import numpy as np
from _machine import cpu_model, load_average

HERE = Path(__file__).resolve().parent
RESULTS_PATH = HERE / "RESULTS_recognition.md"
FRAMES_PER_RECORDING = 225
STREAMS = 30
OBJECTS = ("cup", "box", "pen")


def run_one(n_frames: int) -> dict:
    """Build, replay and time one size (called in a child process)."""
    from motorbase.datasets.handover import make_handover_set
    from motorbase.recognition import Recognizer, build_paired

    per_object = max(2, int(np.ceil(n_frames / FRAMES_PER_RECORDING / len(OBJECTS))))
    t0 = time.perf_counter()
    recs = make_handover_set(per_object, OBJECTS, seed=0)
    t_gen = time.perf_counter() - t0
    t0 = time.perf_counter()
    db = build_paired(recs)
    t_build = time.perf_counter() - t0
    del recs
    t0 = time.perf_counter()
    rec = Recognizer(db)
    t_rec = time.perf_counter() - t0
    streams = make_handover_set(STREAMS // len(OBJECTS), OBJECTS, seed=12345)
    rec.run(streams[0].passer.y)  # warm-up
    lat, cands, depth = [], [], []
    for s in streams:
        rec.reset()
        for row in s.passer.y:
            start = time.perf_counter()
            m = rec.update(row)
            lat.append(time.perf_counter() - start)
            cands.append(m.n_candidates)
    for s in streams[:3]:  # descent length, separately (not timed)
        for z in db.features.states(s.passer.y):
            node, steps = 0, 0
            while not rec._stop[node]:
                node = rec._kids[node][1 if rec._normal[node].dot(z) >= rec._thresh[node] else 0]
                steps += 1
            depth.append(steps)
    us = 1e6 * np.array(lat)
    return {"n_frames": db.n_frames, "recordings": len(db.clip_ids), "t_generate": t_gen,
            "t_build": t_build, "t_recognizer": t_rec, "nodes": db.tree.n_nodes,
            "levels": db.tree.n_levels, "level": rec.level,
            "level_nodes": int(rec.model.nodes.size), "n_state": db.features.n_state,
            "frames_timed": len(lat), "median_us": float(np.median(us)),
            "p90_us": float(np.percentile(us, 90)), "p99_us": float(np.percentile(us, 99)),
            "max_us": float(us.max()), "candidates_median": float(np.median(cands)),
            "candidates_max": int(max(cands)), "descent_steps_mean": float(np.mean(depth)),
            "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "load": load_average()}


def run_child(n_frames: int) -> dict:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, __file__, "--child", str(n_frames)], env=env,
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        sys.exit(f"recognition benchmark over {n_frames} frames failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _version() -> str:
    import motorbase

    try:
        sha = subprocess.run(["git", "-C", str(HERE.parent), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, check=False).stdout.strip()
    except OSError:
        sha = ""
    return f"{motorbase.__version__} ({sha})" if sha else motorbase.__version__


def table(rows: list[dict]) -> str:
    head = ("| frames | recordings | build [s] | nodes / levels | working level (nodes) | "
            "descent steps | candidates median / max | update median [us] | p90 [us] | "
            "p99 [us] | max [us] | peak RSS [MB] | load (1/5/15) |\n|" + "---|" * 13)
    lines = [head]
    for r in rows:
        lines.append(
            f"| {r['n_frames']:,} | {r['recordings']} | {r['t_build']:.1f} | "
            f"{r['nodes']:,} / {r['levels']} | {r['level']} ({r['level_nodes']:,}) | "
            f"{r['descent_steps_mean']:.1f} | {r['candidates_median']:.0f} / "
            f"{r['candidates_max']} | {r['median_us']:.1f} | {r['p90_us']:.1f} | "
            f"{r['p99_us']:.1f} | {r['max_us']:.0f} | {r['rss_mb']:.0f} | {r['load']} |")
    return "\n".join(lines)


def growth(rows: list[dict]) -> str:
    out = []
    for a, b in itertools.pairwise(rows):
        out.append(f"- {a['n_frames']:,} -> {b['n_frames']:,} frames: median update x "
                   f"{b['median_us'] / a['median_us']:.2f}, p99 x {b['p99_us'] / a['p99_us']:.2f}, "
                   f"descent steps {a['descent_steps_mean']:.1f} -> {b['descent_steps_mean']:.1f}")
    return "\n".join(out)


def report(rows: list[dict]) -> str:
    import scipy

    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    load = load_average()
    return f"""# Online recognition benchmark (per-frame `Recognizer.update`)

- **date**: {now}
- **cpu**: {cpu_model()}, **cores**: {os.cpu_count()}
- **python**: {platform.python_version()}, **numpy**: {np.__version__}, **scipy**: {scipy.__version__}, **motorbase**: {_version()}
- **load average at the end (1/5/15 min)**: {load} (the machine is shared; other work running at the same time slows every row)

Workload: the synthetic handover set (cup, box, pen; ~227 frames per recording at 100 Hz), default paired database (W = 5, delta = 2, object-relative marker, velocity weight 5, 16 principal axes; tree defaults) and default `Recognizer` (beam 8). {STREAMS} held-out recordings (another seed) replayed frame by frame after one warm-up stream; every `update` timed with `time.perf_counter`. One child process per size, one BLAS thread. Target at 1e5 frames: median <= 100 us, p99 <= 1 ms.

{table(rows)}

Scaling:
{growth(rows)}

An update is one hyperplane descent (O(depth)), one Viterbi step over the descent node and the graph successors of the beam (independent of the number of nodes), and one gather + product per output; its cost grows only with the depth (log of the database size) and with cache misses on larger arrays. Rerun: `python benchmarks/bench_recognition.py`.
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+")
    parser.add_argument("--quick", action="store_true", help="1e4 and 1e5 frames only")
    parser.add_argument("--results", type=Path, help="write the Markdown table here")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(run_one(args.child)))
        return
    sizes = args.sizes or ([10_000, 100_000] if args.quick else [10_000, 100_000, 1_000_000])
    rows = []
    for n in sizes:
        print(f"{n:,} frames ...", flush=True)
        rows.append(run_child(n))
        r = rows[-1]
        print(f"  median {r['median_us']:.1f} us, p99 {r['p99_us']:.1f} us, build "
              f"{r['t_build']:.1f} s", flush=True)
    text = report(rows)
    print(table(rows))
    print(growth(rows))
    target = args.results or (None if args.quick or args.sizes else RESULTS_PATH)
    if target is not None:
        Path(target).write_text(text)
        print(f"wrote {target}")


if __name__ == "__main__":
    main()
