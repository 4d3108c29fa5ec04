"""Benchmark the spring-coupled agent pair: batch speed and accuracy, written to RESULTS_agents.md.

Usage::

    python benchmarks/bench_agents.py            # full run, writes benchmarks/RESULTS_agents.md
    python benchmarks/bench_agents.py --quick    # fewer repeats, writes nothing by default

Rows:

* batch -- ``SpringPair.simulate`` of B = 1000 pairs x T = 1000 steps (dt = 1 ms), every pair
  with its own plans (random goals, curved paths), its own stiffness k in [0, 300] N/m and rest
  length, 2-D and 3-D, without and with a potential-field obstacle for agent 2. Target < 5 s.
* single pair -- one pair, 2500 steps: wall time and time per step.
* reference -- ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) on the same equations, a few
  pairs timed and scaled to B, and the position error of the pair's ETDRK4 at 1 kHz
  against ``solve_ivp`` at rtol 1e-12.

Timings: ``time.perf_counter``, one warm-up call, median of the repeats, garbage collector off,
BLAS pinned to one thread (set before numpy is imported).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import gc
import os
import platform
import statistics
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
from _machine import load_average
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from motorbase.agents import AgentPlan, PotentialField, Sphere, SpringPair

HERE = Path(__file__).resolve().parent
RESULTS_PATH = HERE / "RESULTS_agents.md"
DT, ALPHA, BETA = 1e-3, 25.0, 6.25


def _timed(fn, repeats: int) -> float:
    fn()
    gc.disable()
    try:
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            fn()
            times.append(time.perf_counter() - start)
    finally:
        gc.enable()
    return statistics.median(times)


def _batch_problem(bsz: int, n_steps: int, n_dims: int, seed: int = 0):
    """Per-pair curved plans (r = path, f = path'' + alpha path'), k and d."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps) * DT
    s = np.clip(t / (0.8 * t[-1]), 0, 1)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    start = rng.uniform(-0.2, 0.2, (bsz, 2, n_dims))
    start[:, 1, 1] += 0.4
    goal = start + rng.uniform(0.5, 1.0, (bsz, 1, n_dims)) * np.eye(n_dims)[0]
    bump = rng.uniform(-0.1, 0.1, (bsz, 2, 1)) * np.eye(n_dims)[1]
    path = (start[:, :, None] + (goal - start)[:, :, None] * mj[:, None]
            + bump[:, :, None] * np.sin(np.pi * s)[:, None] ** 2)          # (B, 2, T, n)
    vel = np.gradient(path, DT, axis=2, edge_order=2)
    acc = np.gradient(vel, DT, axis=2, edge_order=2)
    plans = tuple(AgentPlan(path[:, a], acc[:, a] + ALPHA * vel[:, a], DT) for a in range(2))
    k = rng.uniform(0.0, 300.0, bsz)
    d = np.linalg.norm(start[:, 0] - start[:, 1], axis=-1)
    return plans, start, k, d


def bench_batch(repeats: int, bsz: int = 1000, n_steps: int = 1000) -> list[dict]:
    rows = []
    for n_dims in (2, 3):
        plans, start, k, d = _batch_problem(bsz, n_steps, n_dims)
        pair = SpringPair(k=k, d=d, alpha=ALPHA, beta=BETA, dt=DT)
        center = np.r_[0.5, 0.75, np.zeros(n_dims - 2)]
        field = PotentialField([Sphere(center, 0.05)], strength=1.0, width=0.1)
        for label, kwargs in (("no obstacle", {}), ("obstacle for agent 2",
                                                    {"avoidance": (None, field)})):
            def call(pair=pair, plans=plans, start=start, kwargs=kwargs):
                return pair.simulate(plans, y0=start, **kwargs)

            sec = _timed(call, repeats)
            rows.append({"case": f"{bsz} pairs x {n_steps} steps, {n_dims}-D, {label}",
                         "seconds": sec, "us_per_pair_step": 1e6 * sec / (bsz * (n_steps - 1))})
    return rows


def _rhs_factory(plans, k, d, b):
    """Right-hand side of eqs. 2.1-2.5 for pair ``b``, plans as C2 cubic splines of the samples."""
    t_grid = np.arange(plans[0].n_steps) * DT
    n = plans[0].n_dims
    spline = CubicSpline(t_grid, np.concatenate([np.stack([p.r[b] for p in plans], 1),
                                                  np.stack([p.f[b] for p in plans], 1)], 1), axis=0)

    def rhs(t, state):
        y, z = state[: 2 * n].reshape(2, n), state[2 * n:].reshape(2, n)
        vals = spline(t)
        rt, ft = vals[:2], vals[2:]
        delta = y[0] - y[1]
        f1 = -k[b] * (1 - d[b] / np.linalg.norm(delta)) * delta
        acc = ALPHA * (BETA * (rt - y) - z) + ft + np.stack([f1, -f1])
        return np.concatenate([z.ravel(), acc.ravel()])

    return rhs, t_grid


def bench_reference(n_ref: int, bsz: int = 1000, n_steps: int = 1000) -> dict:
    """solve_ivp per pair (timed on n_ref pairs, scaled to bsz)."""
    plans, start, k, d = _batch_problem(n_ref, n_steps, 2, seed=1)
    start_t = time.perf_counter()
    for b in range(n_ref):
        rhs, t_grid = _rhs_factory(plans, k, d, b)
        solve_ivp(rhs, (0, t_grid[-1]), np.concatenate([start[b].ravel(), np.zeros(4)]),
                  t_eval=t_grid, rtol=1e-10, atol=1e-12, method="DOP853")
    per_pair = (time.perf_counter() - start_t) / n_ref
    return {"per_pair_s": per_pair, "scaled_s": per_pair * bsz}


def accuracy() -> dict:
    """ETDRK4 at 1 kHz against solve_ivp (rtol 1e-12) on an analytic plan, 1.2 s, k = 100."""
    t = np.arange(1201) * DT
    s = np.clip(t, 0, 1)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    dmj = (30 * s**2 - 60 * s**3 + 30 * s**4) * (t < 1)
    r = [np.c_[mj, 0.2 * np.sin(3 * t)], np.c_[mj + 0.1, 0.5 + 0.3 * mj]]
    dr = [np.c_[dmj, 0.6 * np.cos(3 * t)], np.c_[dmj, 0.3 * dmj]]
    f = [np.c_[2 * np.cos(5 * t), 0 * t], np.c_[0 * t, np.sin(4 * t)]]
    df = [np.c_[-10 * np.sin(5 * t), 0 * t], np.c_[0 * t, 4 * np.cos(4 * t)]]
    plans = tuple(AgentPlan(r[a], f[a], DT, dr[a], df[a]) for a in range(2))
    y0 = np.stack([r[0][0], r[1][0]])
    k, d = 100.0, 0.4
    out = SpringPair(k=k, d=d, alpha=ALPHA, beta=BETA, dt=DT).simulate(plans, y0=y0)

    def rhs(tt, state):
        y, z = state[:4].reshape(2, 2), state[4:].reshape(2, 2)
        q = np.clip(tt, 0, 1)
        m = 10 * q**3 - 15 * q**4 + 6 * q**5
        rt = np.array([[m, 0.2 * np.sin(3 * tt)], [m + 0.1, 0.5 + 0.3 * m]])
        ft = np.array([[2 * np.cos(5 * tt), 0.0], [0.0, np.sin(4 * tt)]])
        delta = y[0] - y[1]
        f1 = -k * (1 - d / np.linalg.norm(delta)) * delta
        acc = ALPHA * (BETA * (rt - y) - z) + ft + np.stack([f1, -f1])
        return np.concatenate([z.ravel(), acc.ravel()])

    sol = solve_ivp(rhs, (0, t[-1]), np.concatenate([y0.ravel(), np.zeros(4)]), t_eval=t,
                    rtol=1e-12, atol=1e-13, method="DOP853")
    err = np.abs(out.y - sol.y[:4].T.reshape(-1, 2, 2)).max()
    single = _timed(lambda: SpringPair(k=k, d=d, dt=DT).simulate(
        tuple(AgentPlan(np.tile(p.r[:1], (2500, 1)), np.zeros((2500, 2)), DT) for p in plans),
        y0=y0), 3)
    return {"error_m": float(err), "single_pair_2500_s": single}


def _markdown(batch, ref, acc, mode: str) -> str:
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = ["# Coupled-agent benchmark results", "",
             f"- **date**: {now}", f"- **python**: {platform.python_version()}",
             f"- **numpy**: {np.__version__}", f"- **cores**: {os.cpu_count()}",
             f"- **OPENBLAS_NUM_THREADS**: {os.environ.get('OPENBLAS_NUM_THREADS')}",
             f"- **load average at start**: {load_average()}",
             f"- **mode**: {mode}", "",
             ("Scheme: exact linear DMP flow (cubic input hold) + ETDRK4 for spring, obstacle and "
              "interaction terms, dt = 1 ms. Target: 1000 pairs x 1000 steps in < 5 s."), "",
             "## Batch (`SpringPair.simulate`)", "", "| case | time [s] | per pair-step [us] |",
             "|---|---|---|"]
    lines += [f"| {r['case']} | {r['seconds']:.3f} | {r['us_per_pair_step']:.3f} |" for r in batch]
    lines += ["", "## Reference and accuracy", "", "| quantity | value |", "|---|---|",
              f"| solve_ivp (DOP853, rtol 1e-10), per pair, 1000 steps | {ref['per_pair_s']:.3f} s |",
              f"| solve_ivp scaled to 1000 pairs | {ref['scaled_s']:.1f} s |",
              f"| speed-up of the batch (2-D, no obstacle) | {ref['scaled_s'] / batch[0]['seconds']:.0f}x |",
              f"| position error at 1 kHz vs solve_ivp (rtol 1e-12), k = 100 N/m | {acc['error_m']:.2e} m |",
              (f"| one pair, 2500 steps | {acc['single_pair_2500_s'] * 1e3:.1f} ms "
               f"({acc['single_pair_2500_s'] / 2499 * 1e6:.1f} us/step) |"), ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, no file by default")
    parser.add_argument("--results", type=Path, default=None, help="where to write the table")
    args = parser.parse_args()
    repeats, n_ref = (1, 2) if args.quick else (5, 5)
    batch = bench_batch(repeats)
    ref = bench_reference(n_ref)
    acc = accuracy()
    text = _markdown(batch, ref, acc, "quick" if args.quick else f"full (median of {repeats})")
    print(text)
    path = args.results or (None if args.quick else RESULTS_PATH)
    if path is not None:
        Path(path).write_text(text)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
