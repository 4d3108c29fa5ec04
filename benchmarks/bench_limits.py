"""Cost of movement limits (issue 11): per rollout and per synthesize, with and without.

Usage::

    python benchmarks/bench_limits.py             # full run, writes benchmarks/RESULTS_limits.md
    python benchmarks/bench_limits.py --quick     # fewer repeats, writes nothing by default

Rollout (the DMP workload of ``bench_dmp.py``: 7-D, 1000 samples, dt = 1 ms, 50 kernels):

* ``baseline`` -- ``DMP.rollout()`` of motorbase *before* limits existed (git revision
  ``--baseline``, default ``908fa1e``, exported with ``git archive`` and imported under the
  name ``motorbase_baseline`` in this process; no cache can help either version: the same
  call on the same fitted weights);
* ``limits=None`` -- today's ``rollout()``: must stay within 10 % of the baseline;
* ``limits, within`` -- a check that passes (velocity, acceleration, jerk, box);
* ``limits, stretched`` -- bounds at half the peak velocity: check, a second rollout at
  ``tau' = k tau`` and its check.

Synthesize (the LASA cross-shape database of the ``lasa`` scenario: 210 clips, dt = 0.01 s;
20 seeded start -> start queries): ``limits=None`` against the index's derived limits
(``"index"``), each query's two variants interleaved, medians over the queries of the
per-query medians and ratios, and the time of one ``Limits.check`` of the result.

All timings are interleaved (one repeat times every variant before the next), medians,
BLAS pinned to one thread. The machine is shared (about 8 jobs on 2 cores): absolute times
are noisy, the ratios in one run less so.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
from _machine import cpu_model, load_average
from bench_dmp import interleaved_medians, workload_a_demo

HERE = Path(__file__).resolve().parent
RESULTS_PATH = HERE / "RESULTS_limits.md"


def import_baseline(rev: str):
    """motorbase at git revision ``rev`` as the package ``motorbase_baseline`` (or None)."""
    tmp = Path(tempfile.mkdtemp(prefix="mb_baseline_"))
    try:
        data = subprocess.run(["git", "-C", str(HERE.parent), "archive", rev, "src/motorbase"],
                              check=True, capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"baseline {rev} unavailable: {exc}", file=sys.stderr)
        return None
    archive = tmp / "src.tar"
    archive.write_bytes(data)
    with tarfile.open(archive) as tar:
        tar.extractall(tmp, filter="data")
    (tmp / "src" / "motorbase").rename(tmp / "motorbase_baseline")
    sys.path.insert(0, str(tmp))
    import motorbase_baseline

    return motorbase_baseline


def rollout_rows(repeats: int, rev: str) -> list[list[str]]:
    from motorbase import DMP, Limits, Trajectory

    t, y = workload_a_demo()
    demo = Trajectory(t, y)
    dmp = DMP(n_basis=50).fit(demo)
    plain = dmp.rollout()
    v, a = np.abs(plain.yd).max(axis=0), np.abs(plain.ydd).max(axis=0)
    jerk = np.abs(np.gradient(plain.ydd, plain.t, axis=0)).max(axis=0)
    within = Limits(velocity=2 * v, acceleration=2 * a, jerk=2 * jerk,
                    lower=y.min(axis=0) - 1, upper=y.max(axis=0) + 1)
    tight = Limits(velocity=v / 2)
    # one fitted instance per variant: a DMP memoises its regressors for the last (t, tau),
    # which the stretched variant's second rollout (another tau) would evict for the others
    within_dmp, tight_dmp = DMP(n_basis=50).fit(demo), DMP(n_basis=50).fit(demo)
    fns = {"limits=None": dmp.rollout,
           "limits, within": lambda: within_dmp.rollout(limits=within),
           "limits, stretched (k = 2)": lambda: tight_dmp.rollout(limits=tight)}
    base = import_baseline(rev)
    if base is not None:
        old = base.DMP(n_basis=50).fit(base.Trajectory(t, y))
        np.testing.assert_array_equal(old.rollout().y, plain.y)      # same numbers
        fns = {f"baseline ({rev})": old.rollout, **fns}
    med = interleaved_medians(fns, repeats)
    ref = med.get(f"baseline ({rev})", med["limits=None"])
    return [[name, f"{1e3 * s:.3f}", f"{s / ref:.3f}"] for name, s in med.items()]


def synthesize_rows(repeats: int, n_queries: int) -> tuple[list[list[str]], dict]:
    from motorbase.database.synthesize import synthesize
    from motorbase.datasets import lasa
    from motorbase.scenarios._lasa_cross import build_lasa_index

    shapes = lasa.load_all()
    index, _ = build_lasa_index(shapes)
    names = sorted(shapes)
    rng = np.random.default_rng(5)
    queries = [(shapes[names[i]][0].y[0], shapes[names[j]][1].y[0])
               for i, j in rng.integers(0, len(names), size=(n_queries, 2))]

    per_query = []           # each query: both variants interleaved, then its check alone
    for start, goal in queries:
        traj = synthesize(index, start, goal)[0]
        per_query.append({**interleaved_medians(
            {"limits=None": lambda: synthesize(index, start, goal, limits=None),
             "limits='index'": lambda: synthesize(index, start, goal)}, repeats),
            "check": interleaved_medians({"c": lambda: index.limits.check(traj)}, repeats)["c"],
            "n": traj.n_steps})
    base = np.array([q["limits=None"] for q in per_query])
    rows = []
    for key, label in (("limits=None", "limits=None"), ("limits='index'", "limits='index'"),
                       ("check", "of which Limits.check")):
        vals = np.array([q[key] for q in per_query])
        rows.append([label, f"{1e3 * np.median(vals):.2f}", f"{np.median(vals / base):.3f}"])
    return rows, {"n_queries": n_queries,
                  "samples_median": int(np.median([q["n"] for q in per_query]))}


def table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, no file")
    parser.add_argument("--baseline", default="908fa1e", help="git revision before limits")
    parser.add_argument("--output", type=Path, default=None)
    args = parser.parse_args(argv)
    repeats = 5 if args.quick else 41
    load = load_average()
    start = time.perf_counter()
    roll = rollout_rows(repeats, args.baseline)
    syn, info = synthesize_rows(3 if args.quick else 9, 20)
    text = "\n".join([
        "# Movement-limit benchmark results (issue 11)", "",
        f"- **date**: {_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M UTC}",
        f"- **cpu**: {cpu_model()}, {os.cpu_count()} cores, shared by about 8 jobs (noisy)",
        f"- **python / numpy**: {platform.python_version()} / {np.__version__}",
        f"- **OPENBLAS_NUM_THREADS**: {os.environ.get('OPENBLAS_NUM_THREADS')}",
        f"- **load average at start**: {load}",
        f"- **mode**: {'quick' if args.quick else 'full'} (interleaved medians of {repeats} "
        f"rollouts; synthesize: per query, both variants interleaved, medians of "
        f"{3 if args.quick else 9}, over {info['n_queries']} queries)", "",
        "### DMP rollout, 7-D, 1000 samples (no cache can help: same call, same weights)", "",
        table(["variant", "median [ms]", "ratio to first row"], roll), "",
        "`limits=None` must stay within 1.10x of the baseline (issue 11); it runs the same "
        "lines as the baseline (one `if limits is None` more), so a ratio below 1 is the "
        "noise of the shared machine, not a speed-up. `within`: the check (velocity, "
        "acceleration, finite-difference jerk, box on 1000 x 7 samples). `stretched`: the "
        "check, a second rollout at a new tau -- cold, its kernels recomputed, as any "
        "rollout at a new tau -- and its check.", "",
        f"### synthesize on the LASA cross-shape index (210 clips; joins of median "
        f"{info['samples_median']} samples)", "",
        table(["variant", "median per query [ms]", "median per-query ratio to limits=None"],
              syn), "",
        "`limits='index'` checks the joined trajectory and, where a bound breaks, stretches "
        "the timeline and solves the join again (the time share above the check is those "
        "re-solves).", "",
        f"Run time {time.perf_counter() - start:.0f} s: `python benchmarks/bench_limits.py`.",
    ]) + "\n"
    print(text)
    out = args.output or (None if args.quick else RESULTS_PATH)
    if out is not None:
        Path(out).write_text(text)
        print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
