"""LASA with probabilistic primitives: ProMP / ProDMP learned from 6 demonstrations per shape.

For every shape of the LASA data set (Khansari-Zadeh & Billard 2011; 7 demonstrations of
1000 samples, mm) a :class:`motorbase.ProMP` (Paraschos et al. 2013, 2018) is learned from 6
demonstrations and evaluated on the held-out one (demo ``heldout``). Metrics (mm, ms, nats):

* ``heldout_rmse_mm`` per shape (+ mean, max) -- the mean trajectory, on the held-out demo's
  own phase, against it: ``sqrt(mean_t ||mu(t) - y(t)||^2)``; ``single_demo_rmse_mm_mean``
  the same for one training demonstration as the predictor (mean over the 6), and
  ``heldout_rmse_ratio_to_single_demo`` their ratio;
* ``heldout_loglik_per_sample`` per shape (+ mean) -- ``log p(y_held) / T`` (nats per sample,
  both dimensions jointly), and ``likelihood_classification_accuracy`` -- the fraction of
  shapes whose held-out demo is most likely under its own shape's ProMP (among all run);
* for ``k`` = 1, 2, 3 via-points at phases ``j / (k + 1)`` of the held-out demo:
  ``via_error_mm_max_k`` (conditioned mean at the via-points), ``conditioned_rmse_mm_mean_k``
  (everywhere) and ``conditioned_rmse_ratio_k`` (conditioned / unconditioned mean RMSE);
* ``fit_time_ms_mean``, ``condition_time_ms_mean`` -- per call;
* ProDMP (Li et al. 2023) on the same split: ``prodmp_heldout_rmse_mm_mean`` from the held-out
  start state, ``prodmp_replan_position_jump_mm_max`` / ``..._velocity_jump_mm_s_max`` -- the
  jump at a replanning instant in the middle of the movement from the current state, and
  ``prodmp_sample_time_ms_1000`` -- 1000 sampled rollouts in one call.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import viz
from ..datasets import lasa
from ..errors import ParameterError
from ..primitives import ProDMP, ProMP
from ._base import ProgressCallback, ScenarioResult, Target, merge_config

__all__ = ["DEFAULT_CONFIG", "HEADLINE", "SMALL_CONFIG", "TARGETS", "TITLE", "run", "ABOUT",
           "CAPTIONS"]

TITLE = "LASA ProMP / ProDMP: learn from 6 demonstrations, predict and condition the 7th"
HEADLINE = ["heldout_rmse_mm_mean", "heldout_loglik_per_sample_mean", "via_error_mm_max_3",
            "conditioned_rmse_ratio_3"]

DEFAULT_CONFIG: dict[str, Any] = {
    "shapes": "all",            # "all" or a list of LASA shape names
    "heldout": 6,               # index of the held-out demonstration (0-6)
    "n_basis": 20,
    "prior_strength": 1.0,
    "via_counts": [1, 2, 3],
    "prodmp_basis": 25,
    "n_plot_samples": 15,
    "plot_shapes": 6,           # shapes shown in the sample figure
}
SMALL_CONFIG: dict[str, Any] = {**DEFAULT_CONFIG, "shapes": ["Angle", "Sine", "Snake"],
                                "plot_shapes": 3}

TARGETS = [
    Target("heldout_rmse_ratio_to_single_demo", "<", 1.0, "issue 15",
           "the ProMP mean of 6 demonstrations predicts the 7th better than one demonstration"),
    Target("via_error_mm_max_3", "<=", 0.05, "Paraschos et al. 2013, eqs. 5-7",
           "conditioned on 3 via-points, the mean passes through them"),
    Target("conditioned_rmse_ratio_3", "<", 1.0, "issue 15",
           "conditioning on 3 points of the held-out demo brings the whole mean closer to it"),
    Target("prodmp_replan_position_jump_mm_max", "<=", 1e-9, "Li et al. 2023, sec. IV-C",
           "ProDMP replanning from the current state: no position jump"),
    Target("prodmp_replan_velocity_jump_mm_s_max", "<=", 1e-6, "Li et al. 2023, sec. IV-C",
           "ProDMP replanning from the current state: no velocity jump"),
    Target("likelihood_classification_accuracy", ">=", 0.8, "issue 15",
           "held-out demo most likely under its own shape's ProMP (30 shapes)", small=False),
]


ABOUT = (
    "Learns a probabilistic movement primitive (ProMP, Paraschos et al. 2013) per LASA shape "
    "from six real demonstrations and tests it on the seventh: the error of its mean, the "
    "held-out log-likelihood (does the right shape explain the demonstration best?), and "
    "conditioning on one to three via-points taken from the held-out demonstration, which the "
    "conditioned mean passes exactly while moving closer to that demonstration elsewhere. The "
    "ProDMP (Li et al. 2023) part checks the same on the DMP's closed form and that replanning "
    "from the current state is continuous in position and velocity. Positions in mm.")
CAPTIONS = {
    "samples": "Per shape: training demonstrations (grey), ProMP samples and the held-out "
               "demonstration (black), x and y in mm.",
    "bands": "One shape over time: the ProMP mean with its +-2 standard deviation band, and the "
             "mean conditioned on via-points (dots) of the held-out demonstration (mm vs s).",
    "errors": "Held-out RMSE per shape (mm) of the ProMP mean, of one training demonstration "
              "used as the predictor, and after conditioning on 1-3 via-points.",
}

def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def _check_config(cfg: dict[str, Any]) -> list[str]:
    names = lasa.shape_names() if cfg["shapes"] == "all" else list(cfg["shapes"])
    unknown = sorted(set(names) - set(lasa.shape_names()))
    if unknown or not names:
        raise ParameterError(f"unknown LASA shapes {unknown}; choose from lasa.shape_names()")
    if cfg["heldout"] not in range(7):
        raise ParameterError(f"'heldout' must be an integer 0-6, got {cfg['heldout']!r}")
    if not cfg["via_counts"] or any(int(k) != k or k < 1 for k in cfg["via_counts"]):
        raise ParameterError(f"'via_counts' must be positive integers, got {cfg['via_counts']!r}")
    return names


def _via_indices(held, k: int) -> np.ndarray:
    return np.searchsorted(held.t, held.t[0] + held.duration * np.arange(1, k + 1) / (k + 1))


def _evaluate_shape(name: str, cfg: dict[str, Any]) -> dict[str, Any]:
    demos = lasa.load_shape(name)
    held = demos[cfg["heldout"]]
    train = [d for i, d in enumerate(demos) if i != cfg["heldout"]]
    start = time.perf_counter()
    promp = ProMP(n_basis=cfg["n_basis"], prior_strength=cfg["prior_strength"]).fit(train)
    fit_s = time.perf_counter() - start
    local = promp.with_duration(held.duration)              # the held-out demo's time frame
    t = held.t - held.t[0]
    mean = local.mean_at(t)
    single = [_rmse(np.column_stack([np.interp(t / held.duration, (d.t - d.t[0]) / d.duration,
                                                 d.y[:, j]) for j in range(d.n_dims)]), held.y)
              for d in train]                            # one demonstration as the predictor
    out = {"name": name, "demos": train, "held": held, "promp": local, "fit_s": fit_s,
           "rmse": _rmse(mean, held.y), "loglik": promp.log_likelihood(held) / held.n_steps,
           "single_rmse": float(np.mean(single)), "via": {}}
    cond_s = []
    for k in cfg["via_counts"]:
        idx = _via_indices(held, k)
        start = time.perf_counter()
        cond = local.condition(t[idx], held.y[idx])
        cond_s.append(time.perf_counter() - start)
        cmean = cond.mean_at(t)
        rest = np.setdiff1d(np.arange(held.n_steps), idx)
        out["via"][k] = {"error": float(np.abs(cmean[idx] - held.y[idx]).max()),
                         "rmse": _rmse(cmean[rest], held.y[rest]), "cond": cond, "idx": idx}
    out["condition_s"] = float(np.mean(cond_s))
    pd = ProDMP(n_basis=cfg["prodmp_basis"], prior_strength=cfg["prior_strength"]).fit(train)
    roll = pd.rollout(y0=held.y[0], yd0=held.start_velocity(), tau=held.duration, dt=held.dt)
    n = min(roll.n_steps, held.n_steps)
    out["prodmp_rmse"] = _rmse(roll.y[:n], held.y[:n])
    k = roll.n_steps // 2
    new = pd.replan(roll.t[k], roll.y[k], roll.yd[k], tau=held.duration).rollout(dt=held.dt)
    out["jump_pos"] = float(np.abs(new.y[0] - roll.y[k]).max())
    out["jump_vel"] = float(np.abs(new.yd[0] - roll.yd[k]).max())
    start = time.perf_counter()
    pd.sample(1000, seed=0)
    out["sample_s"] = time.perf_counter() - start
    out["prodmp"] = pd
    return out


def _classification(results: list[dict[str, Any]]) -> float:
    hits = 0
    for r in results:
        scores = [q["promp"].log_likelihood(r["held"]) for q in results]
        hits += int(np.argmax(scores)) == results.index(r)
    return hits / len(results)


def _plot_samples(results: list[dict[str, Any]], cfg: dict[str, Any], out_dir: Path) -> Path:
    shown = results[:max(1, int(cfg["plot_shapes"]))]
    fig, axes = viz.new_figure(2, len(shown), size=(2.9 * len(shown), 5.6),
                               title="ProMP samples (grey) and mean (blue) from 6 demos; "
                                     "held-out demo (black); bottom: 3 via-points (x)")
    for col, r in enumerate(shown):
        for row, promp in enumerate((r["promp"], r["via"][max(r["via"])]["cond"])):
            ax = axes[row, col]
            samples = promp.sample(int(cfg["n_plot_samples"]), seed=col, n_points=200)
            for s in samples:
                viz.plot_path_2d(ax, s, color="0.7", lw=0.6, start_marker=False, label_axes=False)
            viz.plot_path_2d(ax, r["held"], color="k", lw=1.4, label_axes=False)
            viz.plot_path_2d(ax, promp.mean_trajectory(n_points=200), color=viz.PALETTE[0],
                             lw=1.4, start_marker=False, label_axes=False)
            if row == 1:
                for i in r["via"][max(r["via"])]["idx"]:
                    viz.mark_point(ax, r["held"].y[i], color=viz.PALETTE[1])
            ax.set_title(f"{r['name']}" + ("" if row == 0 else " | via-points"), fontsize="small")
            ax.tick_params(labelsize="x-small")
    return viz.save_figure(fig, out_dir / "samples.png")


def _plot_bands(r: dict[str, Any], out_dir: Path) -> Path:
    fig, axes = viz.new_figure(2, 2, size=(9.0, 5.6), sharex=True,
                               title=f"{r['name']}: mean +- 2 std over time, prior (left) "
                                     "and conditioned on 3 via-points (right)")
    held = r["held"]
    t = held.t - held.t[0]
    for col, promp in enumerate((r["promp"], r["via"][max(r["via"])]["cond"])):
        mean, std = promp.mean_at(t), np.sqrt(promp.var_trajectory(t))
        for d in range(2):
            ax = axes[d, col]
            ax.fill_between(t, mean[:, d] - 2 * std[:, d], mean[:, d] + 2 * std[:, d],
                            color=viz.PALETTE[0], alpha=0.25, lw=0)
            ax.plot(t, mean[:, d], color=viz.PALETTE[0], lw=1.3)
            ax.plot(t, held.y[:, d], color="k", lw=1.0)
            if col == 1:
                idx = r["via"][max(r["via"])]["idx"]
                ax.plot(t[idx], held.y[idx, d], "x", color=viz.PALETTE[1], ms=7, mew=2)
            ax.set_ylabel(f"y{d} (mm)", fontsize="small")
    for ax in axes[1]:
        ax.set_xlabel("t (s)", fontsize="small")
    return viz.save_figure(fig, out_dir / "bands.png")


def _plot_errors(results: list[dict[str, Any]], cfg: dict[str, Any], out_dir: Path) -> Path:
    fig, axes = viz.new_figure(1, 1, size=(max(6.0, 0.35 * len(results) + 2), 3.4),
                               title="held-out RMSE per shape: ProMP mean vs conditioned on 3 via-points")
    names = [r["name"] for r in results]
    k = max(cfg["via_counts"])
    x = np.arange(len(results))
    ax = axes[0, 0]
    ax.bar(x - 0.2, [r["rmse"] for r in results], 0.4, label="ProMP mean", color=viz.PALETTE[0])
    ax.bar(x + 0.2, [r["via"][k]["rmse"] for r in results], 0.4, label=f"{k} via-points",
           color=viz.PALETTE[1])
    ax.set_xticks(x, names, rotation=60, ha="right", fontsize="x-small")
    ax.set_ylabel("RMSE (mm)")
    ax.legend(fontsize="small")
    return viz.save_figure(fig, out_dir / "errors.png")


def _summary(results: list[dict[str, Any]], cfg: dict[str, Any]) -> dict[str, Any]:
    rmse = {r["name"]: r["rmse"] for r in results}
    loglik = {r["name"]: r["loglik"] for r in results}
    m: dict[str, Any] = {
        "n_shapes": len(results), "n_basis": cfg["n_basis"], "heldout_index": cfg["heldout"],
        "heldout_rmse_mm_mean": float(np.mean(list(rmse.values()))),
        "heldout_rmse_mm_max": float(max(rmse.values())),
        "single_demo_rmse_mm_mean": float(np.mean([r["single_rmse"] for r in results])),
        "heldout_loglik_per_sample_mean": float(np.mean(list(loglik.values()))),
        "likelihood_classification_accuracy": _classification(results),
        "fit_time_ms_mean": 1e3 * float(np.mean([r["fit_s"] for r in results])),
        "condition_time_ms_mean": 1e3 * float(np.mean([r["condition_s"] for r in results])),
        "prodmp_heldout_rmse_mm_mean": float(np.mean([r["prodmp_rmse"] for r in results])),
        "prodmp_replan_position_jump_mm_max": max(r["jump_pos"] for r in results),
        "prodmp_replan_velocity_jump_mm_s_max": max(r["jump_vel"] for r in results),
        "prodmp_sample_time_ms_1000": 1e3 * float(np.median([r["sample_s"] for r in results])),
    }
    m["heldout_rmse_ratio_to_single_demo"] = (m["heldout_rmse_mm_mean"]
                                              / m["single_demo_rmse_mm_mean"])
    for k in cfg["via_counts"]:
        m[f"via_error_mm_max_{k}"] = max(r["via"][k]["error"] for r in results)
        cond = float(np.mean([r["via"][k]["rmse"] for r in results]))
        m[f"conditioned_rmse_mm_mean_{k}"] = cond
        m[f"conditioned_rmse_ratio_{k}"] = cond / m["heldout_rmse_mm_mean"]
    m["heldout_rmse_mm"] = rmse
    m["heldout_loglik_per_sample"] = loglik
    return m


def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the ProMP scenario; write ``samples.png``, ``bands.png`` and ``errors.png``.

    Parameters
    ----------
    config : dict, optional
        Overrides of :data:`DEFAULT_CONFIG`.
    out_dir : Path
        Folder for the figures (created).
    progress : callable, optional
        ``progress(done, total, what)``.
    """
    cfg = merge_config(DEFAULT_CONFIG, config, where="promp")
    names = _check_config(cfg)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    report = progress or (lambda done, total, what: None)
    total = len(names) + 1
    results = []
    for i, name in enumerate(names):
        report(i, total, f"ProMP {name}")
        results.append(_evaluate_shape(name, cfg))
    report(len(names), total, "plots")
    figures = {"samples": _plot_samples(results, cfg, out_dir),
               "bands": _plot_bands(results[0], out_dir),
               "errors": _plot_errors(results, cfg, out_dir)}
    metrics = _summary(results, cfg)
    report(total, total, "done")
    return ScenarioResult(metrics=metrics, figures=figures)
