"""Benchmark motorbase's ProMP / ProDMP against movement_primitives 0.9.1 and MP_PyTorch (CPU).

Usage (from the repository root, in an environment with the ``bench`` extra)::

    python benchmarks/bench_promp.py            # writes benchmarks/RESULTS_promp.md
    python benchmarks/bench_promp.py --quick    # 3 shapes, fewer repeats, writes nothing

Part A -- ProMP on LASA (Khansari-Zadeh & Billard 2011), every shape: learn from demos 0-5,
evaluate on demo 6; 20 basis functions per dimension for both libraries, the same
phase-normalised demonstrations. motorbase: ``ProMP(n_basis=20).fit`` (ridge weights per demo,
shrunk covariance). movement_primitives: ``ProMP(2, 20).imitate`` (its EM). Measured: fit
time, conditioning time on 3 via-points of the held-out demo (phases 1/4, 1/2, 3/4; one
motorbase call, three chained ``condition_position`` calls), held-out RMSE of the mean (mm),
held-out log-likelihood per sample (nats; both models evaluated with the same Gaussian
formula, each with its own basis, weight distribution and noise variance), via-point error
and RMSE elsewhere after conditioning (mm).

Part B -- ProDMP against MP_PyTorch's ``ProDMP`` (float64, CPU, one thread) on LASA shapes:
25 basis functions, alpha_z = 25, the same 6 demonstrations (resampled to one 1000-sample
grid for MP_PyTorch, which needs equal lengths), the same Gaussian over [weights, goal] built
by motorbase's shrinkage estimator from each library's own per-demo parameters. Measured:
time of 1000 sampled rollouts of 1000 steps, time of one mean rollout with a new start
state, held-out RMSE from the held-out start, and the position / velocity jump at a
replanning instant (middle of the movement, from the current state).

Timings: medians of interleaved repeats (``bench_dmp.interleaved_medians``), BLAS and torch
pinned to one thread. The machine is shared with other jobs: absolute times are noisy, the
ratios come from the same repeats.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import bench_dmp as common  # first: it pins BLAS to one thread before numpy loads
import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS_PATH = HERE / "RESULTS_promp.md"
N_PROMP, N_PRODMP = 20, 25
VIA_PHASES = np.array([0.25, 0.5, 0.75])


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


# ------------------------------------------------------------------------ ProMP
def promp_shape(name: str, repeats: int) -> dict[str, float]:
    """Both ProMPs on one LASA shape: accuracy always, timings when ``repeats > 0``."""
    from movement_primitives.promp import ProMP as PeerProMP

    from motorbase import ProMP
    from motorbase.datasets import lasa
    from motorbase.primitives._gaussian import gaussian_log_likelihood

    demos = lasa.load_shape(name)
    train, held = demos[:6], demos[6]
    phases = [(d.t - d.t[0]) / d.duration for d in train]
    ys = [d.y.copy() for d in train]
    z = (held.t - held.t[0]) / held.duration
    idx = np.searchsorted(z, VIA_PHASES)
    rest = np.setdiff1d(np.arange(held.n_steps), idx)

    def fit_ours():
        return ProMP(n_basis=N_PROMP).fit(train)

    def fit_peer():
        peer = PeerProMP(2, N_PROMP)
        peer.imitate([p.copy() for p in phases], ys)   # it normalises T in place
        return peer

    ours, peer = fit_ours(), fit_peer()
    local = ours.with_duration(held.duration)
    t_via, y_via = held.t[idx] - held.t[0], held.y[idx]

    def cond_ours():
        return local.condition(t_via, y_via)

    def cond_peer():
        c = peer
        for zz, yy in zip(z[idx], y_via):
            c = c.condition_position(yy, t=float(zz), t_max=1.0)
        return c

    out: dict[str, float] = {}
    phi_peer = peer._rbfs_1d_sequence(z.copy()).T
    for lib, mean, cond_mean, loglik in (
        ("motorbase", local.mean_at(held.t - held.t[0]), cond_ours().mean_at(held.t - held.t[0]),
         ours.log_likelihood(held)),
        ("movement_primitives", peer.mean_trajectory(z.copy()), cond_peer().mean_trajectory(z.copy()),
         gaussian_log_likelihood(phi_peer, held.y, peer.weight_mean, peer.weight_cov,
                                 np.full(2, peer.variance)))):
        out[f"{lib} rmse"] = _rmse(mean, held.y)
        out[f"{lib} loglik"] = float(loglik) / held.n_steps
        out[f"{lib} via"] = float(np.abs(cond_mean[idx] - y_via).max())
        out[f"{lib} rest"] = _rmse(cond_mean[rest], held.y[rest])
    if repeats:
        fits = common.interleaved_medians({"motorbase": fit_ours, "movement_primitives": fit_peer},
                                          repeats)
        conds = common.interleaved_medians({"motorbase": cond_ours, "movement_primitives": cond_peer},
                                           repeats * 20)
        for lib in fits:
            out[f"{lib} fit"], out[f"{lib} cond"] = fits[lib], conds[lib]
    return out


# ----------------------------------------------------------------------- ProDMP
def prodmp_shape(name: str, repeats: int) -> dict[str, float]:
    """ProDMP vs MP_PyTorch on one shape: sampling, rollout, held-out RMSE, replanning jumps."""
    import torch
    from mp_pytorch.mp import MPFactory

    from motorbase import ProDMP
    from motorbase.datasets import lasa
    from motorbase.primitives._gaussian import fit_weight_gaussian

    torch.set_num_threads(1)
    demos = lasa.load_shape(name)
    train, held = demos[:6], demos[6]
    ours = ProDMP(n_basis=N_PRODMP).fit(train)
    tau, dt = ours.tau_, ours.dt_
    n = int(np.floor(tau / dt + 1e-9)) + 1
    grid = dt * np.arange(n)
    args = dict(num_basis=N_PRODMP, basis_bandwidth_factor=2, num_basis_outside=0, alpha=25.0,
                alpha_phase=float(-np.log(0.01)), dt=dt, weights_scale=1.0, goal_scale=1.0,
                relative_goal=False, auto_scale_basis=False)
    peer = MPFactory.init_mp(mp_type="prodmp", mp_args=args, num_dof=2, tau=tau,
                             dtype=torch.float64)
    resampled = np.stack([np.column_stack([np.interp(grid / tau, (d.t - d.t[0]) / d.duration, d.y[:, j])
                                           for j in range(2)]) for d in train])
    times = torch.tensor(np.tile(grid, (len(train), 1)))
    learned = peer.learn_mp_params_from_trajs(times, torch.tensor(resampled))
    mean, cov = fit_weight_gaussian(learned["params"].numpy(), 1.0, 2)
    params, chol = torch.tensor(mean), torch.tensor(np.linalg.cholesky(cov))
    t_all = torch.tensor(grid)
    y0, yd0 = torch.tensor(ours.y0_), torch.tensor(ours.yd0_)

    def peer_update(y_start, yd_start, t_grid=t_all, t_start=0.0):
        peer.update_inputs(times=t_grid, params=params, params_L=chol,
                           init_time=torch.tensor(float(t_start)), init_pos=y_start,
                           init_vel=yd_start)

    def sample_ours():
        return ours.sample(1000, seed=0)

    def sample_ours_cold():
        ours.__dict__.pop("_basis_cache", None)
        from motorbase.primitives.dmp import clear_caches

        clear_caches()
        return ours.sample(1000, seed=0)

    def sample_peer():
        peer_update(y0, yd0)
        return peer.sample_trajectories(num_smp=1000)[0]

    start_y, start_v = held.y[0], held.start_velocity()

    def rollout_ours():
        return ours.rollout(y0=start_y, yd0=start_v)

    def rollout_peer():
        peer_update(torch.tensor(start_y), torch.tensor(start_v))
        return peer.get_traj_pos(), peer.get_traj_vel()

    out: dict[str, float] = {}
    roll = rollout_ours()
    pos, vel = (a.numpy() for a in rollout_peer())
    m = min(held.n_steps, n)
    heldy = np.column_stack([np.interp(grid[:m], held.t - held.t[0], held.y[:, j]) for j in range(2)])
    out["motorbase rmse"], out["MP_PyTorch rmse"] = _rmse(roll.y[:m], heldy), _rmse(pos[:m], heldy)
    k = n // 2
    new = ours.replan(roll.t[k], roll.y[k], roll.yd[k]).rollout()
    out["motorbase jump_pos"] = float(np.abs(new.y[0] - roll.y[k]).max())
    out["motorbase jump_vel"] = float(np.abs(new.yd[0] - roll.yd[k]).max())
    out["motorbase next"] = float(np.abs(new.y[1] - roll.y[k + 1]).max())
    peer_update(torch.tensor(pos[k]), torch.tensor(vel[k]), torch.tensor(grid[k:]), grid[k])
    pos2, vel2 = peer.get_traj_pos().numpy(), peer.get_traj_vel().numpy()
    out["MP_PyTorch jump_pos"] = float(np.abs(pos2[0] - pos[k]).max())
    out["MP_PyTorch jump_vel"] = float(np.abs(vel2[0] - vel[k]).max())
    out["MP_PyTorch next"] = float(np.abs(pos2[1] - pos[k + 1]).max())
    if repeats:
        samples = common.interleaved_medians({"motorbase": sample_ours,
                                              "motorbase (cold caches)": sample_ours_cold,
                                              "MP_PyTorch": sample_peer}, repeats)
        rolls = common.interleaved_medians({"motorbase": rollout_ours, "MP_PyTorch": rollout_peer},
                                           repeats * 10)
        for lib, value in samples.items():
            out[f"{lib} sample"] = value
        for lib, value in rolls.items():
            out[f"{lib} rollout"] = value
    return out


# --------------------------------------------------------------------- reporting
def tables(promp: dict[str, dict[str, float]], timed: list[str], prodmp: dict[str, dict[str, float]]):
    libs = ["motorbase", "movement_primitives"]
    mean = lambda key, names=None: float(np.mean([promp[s][key] for s in (names or promp)]))
    head = ["library", "fit (ms)", "condition 3 via (us)", "held-out RMSE (mm)",
            "held-out log-lik (nats/sample)", "via error max (mm)", "RMSE elsewhere (mm)"]
    rows = [[lib, f"{1e3 * mean(f'{lib} fit', timed):.2f}", f"{1e6 * mean(f'{lib} cond', timed):.0f}",
             f"{mean(f'{lib} rmse'):.3f}", f"{mean(f'{lib} loglik'):.3f}",
             f"{max(promp[s][f'{lib} via'] for s in promp):.2e}", f"{mean(f'{lib} rest'):.3f}"]
            for lib in libs]
    ratio = [["fit", f"{mean('movement_primitives fit', timed) / mean('motorbase fit', timed):.1f}x"],
             ["condition (3 via-points)",
              f"{mean('movement_primitives cond', timed) / mean('motorbase cond', timed):.1f}x"]]
    plibs = ["motorbase", "MP_PyTorch"]
    pmean = lambda key: float(np.mean([prodmp[s][key] for s in prodmp]))
    phead = ["library", "1000 samples (ms)", "mean rollout (ms)", "held-out RMSE (mm)",
             "replan position jump (mm)", "replan velocity jump (mm/s)", "next-step deviation (mm)"]
    prows = [[lib, f"{1e3 * pmean(f'{lib} sample'):.1f}", f"{1e3 * pmean(f'{lib} rollout'):.3f}",
              f"{pmean(f'{lib} rmse'):.3f}", f"{max(prodmp[s][f'{lib} jump_pos'] for s in prodmp):.1e}",
              f"{max(prodmp[s][f'{lib} jump_vel'] for s in prodmp):.1e}",
              f"{max(prodmp[s][f'{lib} next'] for s in prodmp):.1e}"] for lib in plibs]
    prows.insert(1, ["motorbase (cold caches)", f"{1e3 * pmean('motorbase (cold caches) sample'):.1f}",
                     "", "", "", "", ""])
    ratio += [["ProDMP 1000 samples", f"{pmean('MP_PyTorch sample') / pmean('motorbase sample'):.1f}x"],
              ["ProDMP 1000 samples, cold caches",
               f"{pmean('MP_PyTorch sample') / pmean('motorbase (cold caches) sample'):.1f}x"],
              ["ProDMP mean rollout", f"{pmean('MP_PyTorch rollout') / pmean('motorbase rollout'):.1f}x"]]
    return (head, rows), (phead, prows), (["speed-up (peer time / motorbase time)", "ratio"], ratio)


def markdown(env, quick, repeats, shapes, timed, prodmp_shapes, promp_table, prodmp_table, ratios) -> str:
    from importlib import metadata

    versions = {d: metadata.version(d) for d in ("movement-primitives", "mp_pytorch", "torch")}
    lines = ["## ProMP / ProDMP: motorbase vs movement_primitives and MP_PyTorch", ""]
    lines += [f"- **{k}**: {v}" for k, v in env.items() if k in (
        "date", "cpu", "cores", "python", "motorbase commit", "numpy", "scipy",
        "OPENBLAS_NUM_THREADS", "load average at start (1/5/15 min)")]
    lines += [f"- **{k}**: {v}" for k, v in versions.items()]
    lines += [f"- **mode**: {'quick' if quick else 'full'} (median of {repeats} interleaved fit "
              f"repeats, {repeats * 20} conditioning, {repeats} sampling repeats after 1 warm-up); "
              "the machine was shared with other jobs (load above), so absolute times are noisy", "",
              f"ProMP on LASA, {len(shapes)} shapes (timings on {', '.join(timed)}): 6 demos learn, "
              "demo 6 is held out; 20 basis functions per dimension; 3 via-points at phases 1/4, "
              "1/2, 3/4 of the held-out demo. No cache is used across the timed calls (the "
              "basis object is cached; the fit and the conditioning recompute everything else).",
              "", common.markdown_table(*promp_table), "",
              f"ProDMP on {', '.join(prodmp_shapes)}: 25 basis functions, 1000 samples x 1000 steps "
              "x 2 dims. 'motorbase' reuses the response basis of the grid (it is computed once "
              "per duration, step and start time); 'cold caches' rebuilds it in every call.", "",
              common.markdown_table(*prodmp_table), "",
              common.markdown_table(*ratios), "",
              "Log-likelihoods use each model's own noise variance: movement_primitives' EM "
              "reaches a far smaller one than the residual variance motorbase estimates, which "
              "makes the held-out demo (whose small-scale wiggles no model predicts) far less "
              "likely under it.", "",
              "Rerun: `python benchmarks/bench_promp.py` (needs movement-primitives==0.9.1, "
              "torch==2.13.0 CPU, mp_pytorch 0.1.4)", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 shapes, fewer repeats, no file")
    parser.add_argument("--results", type=Path, default=None, help="write the section here")
    args = parser.parse_args(argv)
    from motorbase.datasets import lasa

    shapes = lasa.shape_names()[:3] if args.quick else lasa.shape_names()
    timed = ["Angle", "GShape", "Sine", "Snake", "Worm"] if not args.quick else shapes
    repeats = 3 if args.quick else 7
    promp = {}
    for name in shapes:
        print(f"ProMP {name}", file=sys.stderr, flush=True)
        promp[name] = promp_shape(name, repeats if name in timed else 0)
    prodmp_shapes = ["Sine", "Angle"] if not args.quick else ["Sine"]
    prodmp = {name: prodmp_shape(name, max(2, repeats // 2)) for name in prodmp_shapes}
    promp_table, prodmp_table, ratios = tables(promp, timed, prodmp)
    common.print_table("ProMP on LASA", *promp_table)
    common.print_table("ProDMP", *prodmp_table)
    common.print_table("Speed-ups", *ratios)
    path = args.results or (None if args.quick else RESULTS_PATH)
    if path is not None:
        path.write_text(markdown(common.environment(), args.quick, repeats, shapes, timed,
                                 prodmp_shapes, promp_table, prodmp_table, ratios))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
