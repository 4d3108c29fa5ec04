"""Benchmark motorbase's RhythmicDMP against pydmps' ``DMPs_rhythmic`` on one periodic demo.

Usage (from the repository root, in the benchmark venv that has pydmps==0.2)::

    /work/bench-venv/bin/python benchmarks/bench_rhythmic.py           # writes RESULTS_rhythmic.md
    /work/bench-venv/bin/python benchmarks/bench_rhythmic.py --quick   # fewer repeats, no file

Demonstration: a 2-D figure-8-like periodic signal (harmonics 1-3), period 1 s, sampled at
1 kHz. pydmps' rhythmic DMP maps its whole input onto one canonical cycle (2 pi), so both
libraries get exactly one period (M = 1000 samples; motorbase is told ``period = 1 s``). A second
motorbase row fits three periods and estimates the period itself.

Measured: fit time (building the library's objects inside the timed call), rollout time for
10 periods (10 000 steps), and the steady-state RMSE: the 10th period of the rollout against the
demonstration period at the same phase, ``sqrt(mean ||y - y_demo||^2)``. Same number of basis
functions for both (25, and 50). Timings: median of interleaved repeats (bench_dmp's helpers).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import bench_dmp as common  # first: it pins BLAS to one thread before numpy loads
import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS_PATH = HERE / "RESULTS_rhythmic.md"
PERIOD, M, N_PERIODS = 1.0, 1000, 10


def demo(n_periods: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """``t`` (n M + 1,) s and ``Y`` (n M + 1, 2) m; one period is samples 0 .. M-1."""
    t = np.arange(n_periods * M + 1) * PERIOD / M
    w = 2 * np.pi / PERIOD
    y = np.c_[0.3 + np.sin(w * t) + 0.3 * np.sin(2 * w * t + 0.5),
              -0.2 + 0.5 * np.sin(2 * w * t) + 0.1 * np.sin(3 * w * t)]
    return t, y


class Motorbase:
    """``RhythmicDMP(n_basis).fit(Trajectory(t, Y), period)`` and a 10-period rollout."""

    def __init__(self, t, y, n_basis, period):
        self.t, self.y, self.n_basis, self.period = t, y, n_basis, period
        self.name = "motorbase" + ("" if period else " (3 periods, period estimated)")

    def fit(self):
        from motorbase import Trajectory
        from motorbase.primitives.rhythmic_dmp import RhythmicDMP

        self.dmp = RhythmicDMP(n_basis=self.n_basis).fit(Trajectory(self.t, self.y),
                                                         period=self.period)

    def rollout(self) -> np.ndarray:
        return self.dmp.rollout(dt=PERIOD / M, duration=N_PERIODS * PERIOD).y

    def last_period(self, y: np.ndarray) -> np.ndarray:
        return y[(N_PERIODS - 1) * M: N_PERIODS * M]


class Pydmps:
    """``pydmps.DMPs_rhythmic`` on one period: ``dt = 2 pi / M``, ``timesteps = M`` set explicitly.

    Its canonical phase advances ``dt`` per step, so step ``k`` is at phase ``(k + 1) dt``
    (it records the state after each step); the 10th period is ``y_track[9M - 1 : 10M - 1]``.
    Gains (25, 6.25) and kernel widths (``h = N``) are the library's defaults.
    """

    name = "pydmps (DMPs_rhythmic)"

    def __init__(self, t, y, n_basis, period):
        self.y, self.n_basis = y[:M], n_basis

    def fit(self):
        from pydmps import DMPs_rhythmic

        dmp = DMPs_rhythmic(n_dmps=2, n_bfs=self.n_basis, dt=2 * np.pi / M)
        dmp.timesteps = M
        dmp.cs.timesteps = M
        dmp.imitate_path(y_des=self.y.T)
        self.dmp = dmp

    def rollout(self) -> np.ndarray:
        return self.dmp.rollout(timesteps=N_PERIODS * M)[0]

    def last_period(self, y: np.ndarray) -> np.ndarray:
        return y[(N_PERIODS - 1) * M - 1: N_PERIODS * M - 1]


def run(n_basis: int, repeats: int) -> dict[str, dict]:
    """Fit / rollout medians and steady-state RMSE for every library at ``n_basis``."""
    t1, y1 = demo(1)
    t3, y3 = demo(3)
    libs = [Motorbase(t1, y1, n_basis, PERIOD), Motorbase(t3, y3, n_basis, None),
            Pydmps(t1, y1, n_basis, None)]
    fits = common.interleaved_medians({lib.name: lib.fit for lib in libs}, repeats)
    rolls = common.interleaved_medians({lib.name: lib.rollout for lib in libs}, repeats)
    out = {}
    for lib in libs:
        y = lib.rollout()
        out[lib.name] = {"fit": fits[lib.name], "rollout": rolls[lib.name],
                         "rmse": common.rmse(lib.last_period(y), y1[:M])}
    return out


def tables(results: dict[int, dict[str, dict]]):
    head = ["bases", "library", "fit [ms]", "rollout 10 periods [ms]", "steady-state RMSE"]
    rows, ratio_rows = [], []
    for n, res in results.items():
        for name, r in res.items():
            rows.append([str(n), name, f"{1e3 * r['fit']:.3f}", f"{1e3 * r['rollout']:.3f}",
                         f"{r['rmse']:.3e}"])
        ours, peer = res["motorbase"], res[Pydmps.name]
        ratio_rows.append([str(n), f"{peer['fit'] / ours['fit']:.1f}x",
                           f"{peer['rollout'] / ours['rollout']:.1f}x",
                           f"{peer['rmse'] / ours['rmse']:.0f}x"])
    ratio_head = ["bases", "fit time pydmps/motorbase", "rollout time pydmps/motorbase",
                  "steady-state RMSE pydmps/motorbase"]
    return (head, rows), (ratio_head, ratio_rows)


def markdown(env: dict[str, str], quick: bool, repeats: int, main, ratios) -> str:
    lines = ["## Rhythmic DMP: motorbase vs pydmps", ""]
    lines += [f"- **{k}**: {v}" for k, v in env.items() if k in (
        "date", "cpu", "cores", "python", "motorbase commit", "pydmps", "numpy", "scipy",
        "OPENBLAS_NUM_THREADS", "load average at start (1/5/15 min)")]
    mode = "quick" if quick else "full"
    intro = ("Demo: 2-D periodic signal (harmonics 1-3), period 1 s, 1000 samples per period; "
             "both libraries fit one period (motorbase told the period), the second motorbase "
             "row fits three periods and estimates the period. Rollout: 10 periods (10 000 "
             "steps). Steady-state RMSE: 10th period against the demonstration at the same "
             "phase.")
    lines += [f"- **mode**: {mode} (median of {repeats} interleaved repeats after 1 warm-up)", "",
              intro, "", common.markdown_table(*main), "",
              "Ratios (pydmps / motorbase, first motorbase row):", "",
              common.markdown_table(*ratios), "",
              "Rerun: `/work/bench-venv/bin/python benchmarks/bench_rhythmic.py`", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, write no file")
    parser.add_argument("--results", type=Path, default=None, help="write the section here")
    args = parser.parse_args(argv)
    repeats = 3 if args.quick else 11
    results = {n: run(n, repeats) for n in (25, 50)}
    main_table, ratio_table = tables(results)
    common.print_table("Rhythmic DMP: fit, 10-period rollout, steady-state RMSE", *main_table)
    common.print_table("Ratios pydmps / motorbase", *ratio_table)
    path = args.results or (None if args.quick else RESULTS_PATH)
    if path is not None:
        path.write_text(markdown(common.environment(), args.quick, repeats, main_table,
                                 ratio_table))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
