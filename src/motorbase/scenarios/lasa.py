"""LASA handwriting: fit one DMP per shape, reproduce it, and generalise it.

For every shape of the LASA data set (Khansari-Zadeh & Billard 2011) a
:class:`motorbase.DMP` (Ijspeert et al. 2013) is fitted to one demonstration (demo 0 by
default) and rolled out from that demonstration's start state with goal = its end point.
Metrics (all positions in mm, times in ms):

* ``rmse_mm`` per shape, ``rmse_mm_mean``, ``rmse_mm_max`` -- reproduction error
  ``sqrt(mean_t ||y_rollout(t) - y_demo(t)||^2)``;
* ``heldout_rmse_mm`` per shape (mean over the other 6 demonstrations), with mean and max --
  the same DMP started from each other demonstration's start position and velocity, with its
  duration as ``tau``, against that demonstration: how far one demonstration predicts the
  others (human variability plus generalisation error); ``heldout_rmse_mm_mean_by_scaling``
  repeats it for the DMP forcing scalings in ``compare_scalings``;
* ``fit_time_ms_*``, ``rollout_time_ms_*`` -- wall-clock per call;
* ``lasa_cross`` -- the cross-shape search of issue 11 (:mod:`._lasa_cross`): one database of
  all 210 demonstrations, 900 start-to-start queries (``cross_pairs`` of them in a small run),
  counts of answered / refused queries and the new movements' peak speed over the demos';
* on a few shapes: ``new_goal_end_error_mm_max`` -- distance to a shifted goal at ``t = tau``,
  ``new_goal_excursion_mm_max`` -- the farthest any new-goal path leaves the box swept by the
  demonstration's bounding box translated from its goal to the new one (``scaling="goal-start"`` on Angle: ~100 mm; the default
  ``"pastor"``: ~0), and ``time_scaling_deviation_mm_max`` -- ``rollout(tau = k tau_, dt = k dt_)`` against the
  reproduction at the same phase (the exact discretisation makes them equal to rounding).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import viz
from ..core.trajectory import Trajectory
from ..datasets import lasa
from ..errors import ParameterError
from ..primitives import DMP
from ._base import ProgressCallback, ScenarioResult, Target, merge_config
from ._lasa_cross import build_lasa_index, lasa_cross
from ._series import path_trace

__all__ = ["TARGETS", "ABOUT", "CAPTIONS", "run", "DEFAULT_CONFIG", "SMALL_CONFIG", "TITLE",
           "HEADLINE"]

TITLE = "LASA handwriting: DMP reproduction and generalisation on real recorded shapes"
HEADLINE = ["rmse_mm_mean", "rmse_mm_max", "heldout_rmse_mm_mean", "fit_time_ms_mean"]

TARGETS = [
    Target("rmse_mm_mean", "<=", 0.01, "issue 2 (Ijspeert et al. 2013, DMP with 50 kernels)",
           "mean reproduction RMSE over the shapes, goal = the demonstration's end"),
    Target("rmse_mm_max", "<=", 0.05, "issue 2 (Ijspeert et al. 2013, DMP with 50 kernels)",
           "worst shape's reproduction RMSE"),
    Target("new_goal_end_error_mm_max", "<=", 0.5, "Ijspeert et al. 2013, eqs. 2.1-2.3 (goal "
           "convergence)", "a shifted goal is reached at t = tau"),
    Target("time_scaling_deviation_mm_max", "<=", 1e-6, "Ijspeert et al. 2013, eqs. 2.1-2.3 "
           "(temporal scaling by tau)", "rollout at k tau with step k dt equals the reproduction"),
    Target("n_shapes", ">=", 30, "Khansari-Zadeh & Billard 2011 (the 30 LASA shapes)",
           "every shape of the data set was fitted", small=False),
]
ABOUT = (
    "Fits one discrete DMP (Ijspeert et al. 2013) with 50 kernels to one demonstration of each "
    "shape of the LASA handwriting data set (Khansari-Zadeh & Billard 2011; real recordings, "
    "positions in mm) and rolls it out again. The reproduction error is what the DMP adds; the "
    "held-out error starts the same DMP from each of the other six demonstrations' start states "
    "and compares with those demonstrations, so it measures how much people vary between "
    "repetitions (tens of mm on some shapes, e.g. heldout_rmse_mm_max), not a fitting error. "
    "Figures: the reproduction grid overlays demonstration (black) and rollout per shape; the "
    "error bars show the per-shape RMSE on a log scale; the generalisation panels show new goals "
    "(crosses), new start states and temporal scaling.")
CAPTIONS = {
    "reproduction": "Each LASA shape: the fitted demonstration and the DMP rollout from its start "
                    "(x, y in mm).",
    "errors": "Reproduction RMSE per shape (log scale, mm) and the error against the other six "
              "demonstrations for two forcing scalings.",
    "generalization": "One fitted DMP per row: new goals (crosses), starts of the other "
                      "demonstrations, and rollouts at 0.5, 1 and 2 times the demonstrated "
                      "duration.",
}

DEFAULT_CONFIG: dict[str, Any] = {
    "shapes": "all",                     # "all" or a list of shape names
    "demo": 0,                           # demonstration (0-6) each DMP is fitted to
    "n_basis": 50,
    "dmp": {},                           # further DMP hyper-parameters, e.g. {"scaling": "amplitude"}
    "heldout": True,                     # compare against the other 6 demonstrations
    "compare_scalings": ["goal-start"],  # held-out error also with these DMP scalings
    "generalization_shapes": ["Angle", "Sshape", "Snake"],
    "goal_offsets_mm": [[12.0, 0.0], [-8.0, 10.0], [0.0, -12.0]],
    "tau_scales": [0.5, 2.0],
    "cross_pairs": None,                 # lasa_cross: None = all 30 x 30 queries, 0 = skip
}
SMALL_CONFIG: dict[str, Any] = {**DEFAULT_CONFIG, "shapes": ["Angle", "Sine", "Snake"],
                                "generalization_shapes": ["Angle"], "cross_pairs": 30}


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    n = min(len(a), len(b))
    return float(np.sqrt(np.mean(np.sum((a[:n] - b[:n]) ** 2, axis=1))))


def _check_config(cfg: dict[str, Any]) -> list[str]:
    shapes = lasa.shape_names() if cfg["shapes"] == "all" else cfg["shapes"]
    if isinstance(shapes, str) or not isinstance(shapes, (list, tuple)) or not shapes:
        raise ParameterError(f"lasa: 'shapes' must be \"all\" or a non-empty list of names, "
                             f"got {cfg['shapes']!r}")
    demo = cfg["demo"]
    if isinstance(demo, bool) or not isinstance(demo, int) or not 0 <= demo < lasa.N_DEMOS:
        raise ParameterError(f"lasa: 'demo' must be an integer 0-6, got {demo!r}")
    if not isinstance(cfg["dmp"], dict):
        raise ParameterError(f"lasa: 'dmp' must be an object of DMP parameters, got {cfg['dmp']!r}")
    for key in ("compare_scalings", "generalization_shapes", "tau_scales"):
        if not isinstance(cfg[key], (list, tuple)):
            raise ParameterError(f"lasa: {key!r} must be a list, got {cfg[key]!r}")
    offsets = np.asarray(cfg["goal_offsets_mm"], dtype=float)
    if offsets.ndim != 2 or offsets.shape[1] != 2:
        raise ParameterError(f"lasa: 'goal_offsets_mm' must be a list of [dx, dy] pairs, "
                             f"got shape {offsets.shape}")
    if any(float(k) <= 0 for k in cfg["tau_scales"]):
        raise ParameterError(f"lasa: 'tau_scales' must be positive, got {cfg['tau_scales']!r}")
    return list(shapes)


def _make_dmp(cfg: dict[str, Any]) -> DMP:
    try:
        return DMP(n_basis=cfg["n_basis"], **cfg["dmp"])
    except TypeError as exc:
        raise ParameterError(f"lasa: invalid DMP parameters {cfg['dmp']!r}: {exc}") from None


def _replay_others(dmp: DMP, demos: list[Trajectory], skip: int) -> tuple[list[Trajectory], float]:
    """Roll ``dmp`` out from every other demo's start state and duration; mean RMSE (mm)."""
    replays, errors = [], []
    for k, other in enumerate(demos):
        if k == skip:
            continue
        replay = dmp.rollout(y0=other.y[0], yd0=other.yd[0], goal=other.y[-1],
                             tau=other.duration, dt=other.dt)
        replays.append(replay)
        errors.append(_rmse(replay.y, other.y))
    return replays, float(np.mean(errors))


def _fit_shape(name: str, cfg: dict[str, Any]) -> dict[str, Any]:
    """Fit, reproduce and (optionally) replay one shape from the other demos' starts."""
    demos = lasa.load_shape(name)
    demo = demos[cfg["demo"]]
    start = time.perf_counter()
    dmp = _make_dmp(cfg).fit(demo)
    fit_s = time.perf_counter() - start
    start = time.perf_counter()
    repro = dmp.rollout()
    rollout_s = time.perf_counter() - start
    out = {"name": name, "demos": demos, "demo": demo, "dmp": dmp, "repro": repro,
           "rmse": _rmse(repro.y, demo.y), "fit_s": fit_s, "rollout_s": rollout_s,
           "heldout": [], "heldout_rmse": None, "heldout_by_scaling": {}}
    if cfg["heldout"]:
        out["heldout"], out["heldout_rmse"] = _replay_others(dmp, demos, cfg["demo"])
        for scaling in cfg["compare_scalings"]:
            other = _make_dmp({**cfg, "dmp": {**cfg["dmp"], "scaling": scaling}}).fit(demo)
            out["heldout_by_scaling"][scaling] = _replay_others(other, demos, cfg["demo"])[1]
    return out


def _generalize(fitted: dict[str, Any], cfg: dict[str, Any]) -> dict[str, Any]:
    """New goals (one batched rollout) and temporal scaling on one fitted shape."""
    dmp, repro = fitted["dmp"], fitted["repro"]
    goals = dmp.goal_ + np.asarray(cfg["goal_offsets_mm"], dtype=float)
    paths = dmp.rollout_batch(goals=goals)                      # (B, T, 2)
    end_error = float(np.max(np.linalg.norm(paths[:, -1] - goals, axis=1)))
    # how far each new-goal path leaves the box swept by the demonstration's bounding box
    # when it is translated from the old goal to the new one
    shift = goals - dmp.goal_                                             # (B, 2)
    lo = (fitted["demo"].y.min(axis=0) + np.minimum(shift, 0.0))[:, None, :]   # (B, 1, 2)
    hi = (fitted["demo"].y.max(axis=0) + np.maximum(shift, 0.0))[:, None, :]
    outside = np.maximum(lo - paths, 0.0) + np.maximum(paths - hi, 0.0)
    excursion = float(np.max(np.linalg.norm(outside, axis=2)))
    scaled = {}
    deviation = 0.0
    for k in cfg["tau_scales"]:
        k = float(k)
        out = dmp.rollout(tau=k * dmp.tau_, dt=k * dmp.dt_)
        scaled[k] = out
        n = min(out.n_steps, repro.n_steps)
        deviation = max(deviation, float(np.max(np.abs(out.y[:n] - repro.y[:n]))))
    return {"goals": goals, "paths": paths, "end_error": end_error, "excursion": excursion,
            "scaled": scaled,
            "deviation": deviation}


def _plot_reproduction(fits: list[dict[str, Any]], out_dir: Path, demo_index: int) -> Path:
    n = len(fits)
    n_cols = min(6, n)
    n_rows = -(-n // n_cols)
    fig, axes = viz.new_figure(n_rows, n_cols, size=(2.6 * n_cols, 2.5 * n_rows + 0.6),
                               title=f"LASA: DMP fitted to demo {demo_index} of each shape "
                                     "(positions in mm)")
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    for ax, f in zip(axes.ravel(), fits):
        for d in f["demos"]:
            viz.plot_path_2d(ax, d, color="0.75", lw=0.8, start_marker=False, label_axes=False)
        viz.plot_path_2d(ax, f["demo"], color="k", lw=1.6, label_axes=False)
        viz.plot_path_2d(ax, f["repro"], color=viz.PALETTE[1], lw=1.2, ls="--",
                         start_marker=False, label_axes=False)
        ax.set_title(f"{f['name']}  RMSE {f['rmse']:.2g} mm", fontsize="small")
        ax.tick_params(labelsize="x-small")
    for index, ax in enumerate(axes.ravel()[:n]):
        if index + n_cols >= n:                  # nothing below: bottom of its column
            ax.set_xlabel("x (mm)", fontsize="small")
        if index % n_cols == 0:
            ax.set_ylabel("y (mm)", fontsize="small")
    handles = [axes[0, 0].lines[i] for i in (0, -3, -1)]   # a demo, demo line, repro
    fig.legend(handles, ["all 7 demonstrations", f"demo {demo_index} (fitted)",
                         "DMP reproduction"], loc="outside lower center", ncols=3)
    return viz.save_figure(fig, out_dir / "reproduction.png")


def _plot_errors(fits: list[dict[str, Any]], out_dir: Path) -> Path:
    names = [f["name"] for f in fits]
    heldout = [f["heldout_rmse"] for f in fits]
    n_rows = 2 if heldout[0] is not None else 1
    fig, axes = viz.new_figure(n_rows, 1, size=(max(6.0, 0.33 * len(fits) + 2.5), 3.4 * n_rows),
                               title="LASA: position error per shape")
    rmse = [f["rmse"] for f in fits]
    viz.plot_bars(axes[0, 0], names, rmse, "reproduction RMSE (mm)", log=True)
    axes[0, 0].axhline(float(np.mean(rmse)), color="k", lw=1, ls=":",
                       label=f"mean {np.mean(rmse):.2g} mm")
    axes[0, 0].legend(loc="upper left", fontsize="small")
    axes[0, 0].set_title("fitted demonstration (log scale)", fontsize="medium")
    if n_rows == 2:
        ax = axes[1, 0]
        scaling = fits[0]["dmp"].scaling
        viz.plot_bars(ax, names, heldout, "held-out RMSE (mm)",
                      label=f"scaling={scaling!r} (mean {np.mean(heldout):.2g} mm)")
        for c, other in enumerate(fits[0]["heldout_by_scaling"]):
            values = [f["heldout_by_scaling"][other] for f in fits]
            ax.plot(np.arange(len(fits)), values, "D", ms=5,
                    color=viz.PALETTE[(c + 2) % len(viz.PALETTE)],
                    label=f"scaling={other!r} (mean {np.mean(values):.2g} mm)")
        ax.legend(loc="upper left", fontsize="small")
        ax.set_title("other 6 demonstrations: DMP fitted to one, started from their start "
                     "states", fontsize="medium")
    return viz.save_figure(fig, out_dir / "errors.png")


def _plot_generalization(items: list[tuple[dict[str, Any], dict[str, Any]]],
                         out_dir: Path) -> Path:
    fig, axes = viz.new_figure(len(items), 3, size=(13.5, 3.8 * len(items) + 0.5),
                               title="LASA: generalisation of one fitted DMP")
    for row, (f, g) in enumerate(items):
        ax = axes[row, 0]
        viz.plot_path_2d(ax, f["demo"], label="demonstration", color="k", lw=1.6,
                         units="mm", axis_names=("x", "y"))
        for b, (path, goal) in enumerate(zip(g["paths"], g["goals"])):
            color = viz.PALETTE[(b + 2) % len(viz.PALETTE)]
            offset = np.asarray(goal, dtype=float) - f["demo"].y[-1]
            viz.plot_path_2d(ax, path, color=color, lw=1.2, label_axes=False,
                             label=f"goal moved by ({offset[0]:+.0f}, {offset[1]:+.0f}) mm")
            viz.mark_point(ax, goal, color=color)
        ax.set_title(f"{f['name']}: new goals", fontsize="medium")
        ax.legend(fontsize="small")
        ax = axes[row, 1]
        others = [d for d in f["demos"] if d is not f["demo"]]
        for d in others:
            viz.plot_path_2d(ax, d, color="0.6", lw=1.0, start_marker=False, label_axes=False)
        for r in f["heldout"]:
            viz.plot_path_2d(ax, r, color=viz.PALETTE[0], lw=1.1, ls="--", label_axes=False)
        viz.plot_path_2d(ax, f["demo"], color="k", lw=1.6, units="mm", axis_names=("x", "y"))
        if f["heldout"]:
            ax.legend([ax.lines[0], ax.lines[len(others)], ax.lines[-2]],
                      ["other demonstrations", "DMP from their starts", "fitted demo"],
                      fontsize="small")
        ax.set_title(f"{f['name']}: new start states", fontsize="medium")
        ax = axes[row, 2]
        scaled = {1.0: f["repro"], **g["scaled"]}
        for c, (k, traj) in enumerate(sorted(scaled.items())):
            color = viz.PALETTE[c % len(viz.PALETTE)]
            ax.plot(traj.t, traj.y[:, 0], color=color, lw=1.2, label=f"x, tau = {k:g} tau_demo")
            ax.plot(traj.t, traj.y[:, 1], color=color, lw=1.2, ls="--")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("position (mm); x solid, y dashed")
        ax.set_title(f"{f['name']}: temporal scaling", fontsize="medium")
        ax.legend(fontsize="small")
        ax.grid(alpha=0.3)
    return viz.save_figure(fig, out_dir / "generalization.png")


def _summary(fits: list[dict[str, Any]], gens: list[dict[str, Any]],
             cfg: dict[str, Any]) -> dict[str, Any]:
    rmse = {f["name"]: f["rmse"] for f in fits}
    worst = max(rmse, key=rmse.get)
    fit_ms = np.array([f["fit_s"] for f in fits]) * 1e3
    roll_ms = np.array([f["rollout_s"] for f in fits]) * 1e3
    metrics: dict[str, Any] = {
        "n_shapes": len(fits), "demo_index": cfg["demo"], "n_basis": cfg["n_basis"],
        "rmse_mm_mean": float(np.mean(list(rmse.values()))),
        "rmse_mm_max": rmse[worst], "rmse_mm_max_shape": worst,
        "fit_time_ms_mean": float(fit_ms.mean()), "fit_time_ms_max": float(fit_ms.max()),
        "rollout_time_ms_mean": float(roll_ms.mean()),
        "rollout_time_ms_max": float(roll_ms.max()),
        "dmp_scaling": fits[0]["dmp"].scaling,
    }
    if cfg["heldout"]:
        held = {f["name"]: f["heldout_rmse"] for f in fits}
        metrics["heldout_rmse_mm_mean"] = float(np.mean(list(held.values())))
        metrics["heldout_rmse_mm_max"] = float(max(held.values()))
        by_scaling = {_make_dmp(cfg).scaling: metrics["heldout_rmse_mm_mean"]}
        for scaling in cfg["compare_scalings"]:
            by_scaling[scaling] = float(np.mean([f["heldout_by_scaling"][scaling] for f in fits]))
        metrics["heldout_rmse_mm_mean_by_scaling"] = by_scaling
    if gens:
        metrics["generalization_shapes"] = [g["name"] for g in gens]
        metrics["new_goal_end_error_mm_max"] = max(g["end_error"] for g in gens)
        metrics["new_goal_excursion_mm_max"] = max(g["excursion"] for g in gens)
        metrics["time_scaling_deviation_mm_max"] = max(g["deviation"] for g in gens)
    metrics["rmse_mm"] = rmse
    if cfg["heldout"]:
        metrics["heldout_rmse_mm"] = held
    return metrics


def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the LASA scenario; write ``reproduction.png``, ``errors.png``, ``generalization.png``.

    Parameters
    ----------
    config : dict, optional
        Overrides of :data:`DEFAULT_CONFIG` (keys: ``shapes``, ``demo``, ``n_basis``, ``dmp``,
        ``heldout``, ``compare_scalings``, ``generalization_shapes``, ``goal_offsets_mm``,
        ``tau_scales``).
    out_dir : Path
        Folder for the figures (created).
    progress : callable, optional
        ``progress(done, total, what)``, called after each step.

    Returns
    -------
    ScenarioResult
        Metrics as in the module docstring; figures ``reproduction``, ``errors`` and
        ``generalization`` (the last only when ``generalization_shapes`` is non-empty).
    """
    cfg = merge_config(DEFAULT_CONFIG, config, where="lasa")
    names = _check_config(cfg)
    gen_names = list(cfg["generalization_shapes"])
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    total = len(names) + len(gen_names) + 3
    report = progress or (lambda done, total, what: None)
    fits, done = [], 0
    for name in names:
        report(done, total, f"fit {name}")
        fits.append(_fit_shape(name, cfg))
        done += 1
    by_name = {f["name"]: f for f in fits}
    items = []
    for name in gen_names:
        report(done, total, f"generalise {name}")
        fitted = by_name.get(name) or _fit_shape(name, cfg)
        gen = _generalize(fitted, cfg)
        gen["name"] = name
        items.append((fitted, gen))
        done += 1
    report(done, total, "plot reproduction")
    figures = {"reproduction": _plot_reproduction(fits, out_dir, cfg["demo"])}
    report(done + 1, total, "plot errors")
    figures["errors"] = _plot_errors(fits, out_dir)
    report(done + 2, total, "plot generalisation")
    if items:
        figures["generalization"] = _plot_generalization(items, out_dir)
    metrics = _summary(fits, [g for _, g in items], cfg)
    if cfg["cross_pairs"] != 0:
        report(total - 1, total, "cross-shape search (limits)")
        index, demo_speed = build_lasa_index(lasa.load_all())
        metrics["lasa_cross"] = lasa_cross(index, lasa.load_all(), demo_speed, cfg["cross_pairs"])
    report(total, total, "done")
    return ScenarioResult(metrics=metrics, figures=figures, series=_series(fits))


# the cross-shape search of issue 11 (``lasa_cross``, see :mod:`._lasa_cross`)
TARGETS += [
    Target("lasa_cross.answered_beyond_limits", "==", 0, "issue 11",
           "no new LASA movement breaks the limits derived from the demonstrations"),
    Target("lasa_cross.max_speed_ratio", "<=", 1.5, "issue 11",
           "peak speed of every new movement <= 1.5 x the demonstrations' peak"),
    Target("lasa_cross.n_queries", "==", 900, "issue 11",
           "all 30 x 30 shape-to-shape queries answered or refused", small=False),
]


def _series(fits: list[dict[str, Any]]) -> dict[str, Any]:
    """Interactive figure: every demonstration of a shape and the DMP, one shape per slider step."""
    traces = []
    for f in fits:
        others = [d for d in f["demos"] if d is not f["demo"]]
        for k, d in enumerate(others):
            traces.append(path_trace(d.y, "other demonstrations", step=f["name"],
                                     color="#aaaaaa", width=1.0, showlegend=k == 0))
        traces.append(path_trace(f["demo"].y, "fitted demonstration", step=f["name"],
                                 color="#000000"))
        traces.append(path_trace(f["repro"].y, "DMP rollout", step=f["name"], dash=True,
                                 color="#D55E00"))
    return {"trajectories": {
        "title": "LASA shapes: demonstrations and the DMP rollout", "xlabel": "x (mm)",
        "ylabel": "y (mm)", "equal": True, "step_label": "shape", "traces": traces,
        "caption": "Pick a shape with the slider; zoom in to see the DMP (dashed) on the "
                   "fitted demonstration (black) and the other six demonstrations (grey)."}}
