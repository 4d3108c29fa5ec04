"""Policy improvement from a cost: PI-BB, CEM and CMA-ES on four tasks (issue 14).

Each task starts from a DMP fitted to a demonstration and improves its weights with
:func:`motorbase.learning.improve` over several seeds (:mod:`motorbase.learning.tasks`):

* ``viapoint`` -- dmpbbo's 2-D via-point demo: min-jerk from (1.8, 2.0) to (4.0, 3.0) in
  0.5 s, 10 basis functions per dimension, 10 samples per update, 40 updates, via-point
  (3, 3) at any time with radius 0.1, rollouts of 1.5 tau at 10 ms;
* ``obstacle`` -- a 3-D reach through a sphere: penetration depth + path length;
* ``synthesized`` -- a movement the motion database synthesized (the discovery scenario's
  demonstrations, an undemonstrated start-goal pair, encoded as a 20-kernel DMP) that must
  keep its shape and pass a new via-point 8 cm beside it;
* ``ball_in_cup`` -- MuJoCo (``sim`` extra; skipped without it): a cup on a planar
  two-slide mechanism, the ball on a 0.3 m string, starting from a swing that misses.

Metrics (per task and method): the cost of the distribution mean per update (median and
quartiles over seeds, ``curve_*``), the final cost, the task measure (via-point distance,
penetration depth, success), updates until the measure is met (``updates_to_*``, ``None``
when never), the wall time per update (ms), and the peak velocity and acceleration of the
start and the learned movement (``peak_*``, finite differences, units of the task per s and
s^2; the ball-in-cup cup moves in m). Figures: learning curves and before / after
movements.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import viz
from ..core.trajectory import Trajectory
from ..errors import ParameterError
from ..learning import (
    BallInCupTask,
    ObstacleTask,
    PolicyParameters,
    ShapeViaPointTask,
    Sphere,
    ViaPointTask,
    improve,
    rollout_samples,
)
from ..primitives import DMP
from ._base import ProgressCallback, ScenarioResult, Target, merge_config

__all__ = ["DEFAULT_CONFIG", "SMALL_CONFIG", "TARGETS", "TITLE", "make_task", "run", "ABOUT",
           "CAPTIONS"]

TITLE = "Policy improvement: PI-BB / CEM / CMA-ES from via-points to MuJoCo ball-in-cup"

DEFAULT_CONFIG: dict[str, Any] = {
    "seeds": 10,
    "methods": ["pibb", "cem", "cmaes"],
    "viapoint": {"enabled": True, "n_updates": 40, "n_samples": 10, "sigma": 200.0},
    "obstacle": {"enabled": True, "n_updates": 40, "n_samples": 10, "sigma": 50.0},
    "synthesized": {"enabled": True, "n_updates": 40, "n_samples": 10, "sigma": 30.0},
    "ball_in_cup": {"enabled": "auto", "n_updates": 25, "n_samples": 10, "sigma": 100.0,
                    "methods": ["pibb"], "seeds": 10,
                    "updater": {"covariance": "decay", "decay": 0.85}},
}
SMALL_CONFIG: dict[str, Any] = {
    **DEFAULT_CONFIG, "seeds": 2, "methods": ["pibb", "cem"],
    "viapoint": {**DEFAULT_CONFIG["viapoint"], "n_updates": 25},
    "obstacle": {**DEFAULT_CONFIG["obstacle"], "n_updates": 20},
    "synthesized": {**DEFAULT_CONFIG["synthesized"], "n_updates": 25},
    "ball_in_cup": {**DEFAULT_CONFIG["ball_in_cup"], "n_updates": 20, "seeds": 2},
}
TARGETS = [
    Target("viapoint.pibb.updates_to_radius_max", "<=", 40, "issue 14 (dmpbbo demo: 40 updates)",
           "PI-BB brings the via-point within its 0.1 radius in <= 40 updates for every seed"),
    Target("obstacle.pibb.measure_final_max", "<=", 0.01, "issue 14",
           "PI-BB leaves the sphere: penetration depth <= 1 cm for every seed"),
    Target("synthesized.pibb.measure_final_max", "<=", 0.02, "issue 14",
           "the synthesized movement passes the new via-point within 2 cm"),
    Target("ball_in_cup.pibb.success_rate", ">=", 0.8, "issue 14 (Kober & Peters 2009)",
           "ball in the cup at the end of the learned movement for >= 80 % of the seeds"),
]
_TASKS = ("viapoint", "obstacle", "synthesized", "ball_in_cup")


ABOUT = (
    "Learns from a cost instead of a demonstration: a DMP's weights are improved by sampling "
    "(PI-BB, Stulp & Sigaud 2013; cross-entropy; CMA-ES, Hansen 2016) on four tasks -- dmpbbo's "
    "via-point task, a 3-D reach around a spherical obstacle, a database-synthesized movement "
    "that must keep its shape and pass a new via-point, and ball-in-cup in MuJoCo starting "
    "from a swing that misses. The learning curves show the cost of the distribution's mean "
    "per update (median and quartiles over seeds); the before / after panels show the movements.")
CAPTIONS = {
    "learning_curves": "Cost of the sampling distribution's mean per update for each task and "
                       "method: median over seeds (line) and quartiles (band), log scale.",
    "before_after": "Each task's starting movement and the learned one (task units: the via-point "
                    "and obstacle tasks are unitless, ball-in-cup in m).",
}

def _viapoint_task() -> dict[str, Any]:
    t = np.linspace(0.0, 0.5, 101)
    s = t / 0.5
    y = np.array([1.8, 2.0]) + np.array([2.2, 1.0]) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    dmp = DMP(n_basis=10, scaling="none").fit(Trajectory(t, y))
    task = ViaPointTask([3.0, 3.0], time=None, radius=0.1)
    return {"dmp": dmp, "cost": task, "rollout": {"dt": 0.01, "duration": 0.75},
            "measure": task.distances, "threshold": 0.1, "measure_name": "viapoint_distance"}


def _obstacle_task() -> dict[str, Any]:
    t = np.linspace(0.0, 1.0, 201)
    s = t
    y = np.array([-1.0, 0.0, 0.0]) + np.array([2.0, 0.2, 0.1]) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    dmp = DMP(n_basis=8, scaling="none").fit(Trajectory(t, y))
    task = ObstacleTask([Sphere((0.0, 0.1, 0.05), 0.2)], penetration_weight=100.0)
    return {"dmp": dmp, "cost": task, "rollout": {}, "threshold": 0.01,
            "measure": lambda t, ys: task.depths(ys).max(axis=1), "measure_name": "penetration"}


def _synthesized_task() -> dict[str, Any]:
    from ..database.search import SearchIndex
    from ..database.synthesize import synthesize
    from . import discovery
    cfg = merge_config(discovery.DEFAULT_CONFIG, discovery.SMALL_CONFIG)
    demos, starts, goals, pairs = discovery.make_demonstrations(cfg)
    index = SearchIndex.build(demos)
    new_pair = next((r, g) for r in range(len(starts)) for g in range(len(goals))
                    if (r, g) not in set(pairs))
    # 20 kernels and no goal-start scaling: a compact policy whose weights move both
    # coordinates alike (g - y0 = (0.9, 0.05) m would scale the y forcing 18x down)
    _, dmp, _ = synthesize(index, starts[new_pair[0]], goals[new_pair[1]], primitive="dmp",
                           dmp=DMP(n_basis=20, scaling="none"))
    ref = dmp.rollout()
    mid = ref.n_steps // 2
    via = ref.y[mid] + np.array([0.0, 0.08])          # 8 cm beside the synthesized path
    task = ShapeViaPointTask(ref.y, via, time=float(ref.t[mid]), radius=0.01)
    return {"dmp": dmp, "cost": task, "rollout": {}, "threshold": 0.02,
            "measure": task.via.distances, "measure_name": "viapoint_distance",
            "pair": list(new_pair)}


def _ball_in_cup_task() -> dict[str, Any]:
    t = np.arange(0.0, 1.5 + 1e-9, 0.01)
    s = t / 1.5
    y = np.c_[0.12 * np.sin(3 * np.pi * s) * np.sin(np.pi * s),
              0.1 * (10 * s**3 - 15 * s**4 + 6 * s**5)]
    dmp = DMP(n_basis=10, scaling="none").fit(Trajectory(t, y))
    task = BallInCupTask()
    return {"dmp": dmp, "cost": task, "rollout": {"duration": 2.0}, "threshold": 0.5,
            "measure": lambda t, ys: 1.0 - task.success(t, ys), "measure_name": "miss"}


def make_task(name: str) -> dict[str, Any]:
    """The start DMP, cost, rollout arguments and success measure of a task (module docstring)."""
    builders = {"viapoint": _viapoint_task, "obstacle": _obstacle_task,
                "synthesized": _synthesized_task, "ball_in_cup": _ball_in_cup_task}
    if name not in builders:
        raise ParameterError(f"policy: unknown task {name!r}; choose one of {sorted(builders)}")
    return builders[name]()


def _first(mask: np.ndarray) -> int | None:
    return int(np.argmax(mask)) if mask.any() else None


def _run_method(task: dict[str, Any], method: str, tc: dict[str, Any], seeds: int) -> dict[str, Any]:
    dmp, start_view = task["dmp"], PolicyParameters(task["dmp"])
    curves, measures, firsts, walls, finals, peaks = [], [], [], [], [], []
    for seed in range(seeds):
        t0 = time.perf_counter()
        best, hist = improve(dmp, task["cost"], method=method, n_updates=tc["n_updates"],
                             n_samples=tc["n_samples"], sigma=tc["sigma"], seed=seed,
                             updater_options=tc.get("updater") if method == "pibb" else None,
                             **task["rollout"])
        walls.append((time.perf_counter() - t0) / max(tc["n_updates"], 1))
        t, ys = rollout_samples(start_view, hist.means, **task["rollout"])
        measure = np.asarray(task["measure"](t, ys), dtype=float)
        step = float(t[1] - t[0])
        peaks.append([float(np.abs(np.gradient(ys[i], step, axis=0)).max()) for i in (0, -1)]
                     + [float(np.abs(np.gradient(np.gradient(ys[i], step, axis=0), step,
                                                 axis=0)).max()) for i in (0, -1)])
        curves.append(hist.mean_costs)
        measures.append(measure)
        firsts.append(_first(measure <= task["threshold"]))
        finals.append(best)
    curves_arr = np.array(curves)
    reached = [f for f in firsts if f is not None]
    q25, q50, q75 = np.percentile(curves_arr, [25, 50, 75], axis=0)
    final_measure = np.array([m[-1] for m in measures])
    out = {"curve_median": q50, "curve_q25": q25, "curve_q75": q75,
           "cost_final_median": float(q50[-1]), "cost_start": float(curves_arr[0, 0]),
           "measure_start": float(measures[0][0]), "measure_final_median": float(np.median(final_measure)),
           "measure_final_max": float(final_measure.max()),
           "success_rate": float(np.mean(final_measure <= task["threshold"])),
           "updates_to_threshold": firsts,
           "updates_to_threshold_median": float(np.median(reached)) if reached else None,
           "updates_to_threshold_max": (max(reached) if len(reached) == seeds else None),
           "wall_ms_per_update_median": 1e3 * float(np.median(walls)),
           # peak |yd| (units/s) and |ydd| (units/s^2) per dimension by finite differences,
           # start movement and learned movement (median over seeds): what a robot must do
           "peak_velocity_start": float(np.median([q[0] for q in peaks])),
           "peak_velocity_final_median": float(np.median([q[1] for q in peaks])),
           "peak_acceleration_start": float(np.median([q[2] for q in peaks])),
           "peak_acceleration_final_median": float(np.median([q[3] for q in peaks]))}
    if task["measure_name"] == "viapoint_distance":
        out["updates_to_radius_max"] = out["updates_to_threshold_max"]
    return {"metrics": out, "best": finals[int(np.argmin(curves_arr[:, -1]))]}


def _enabled(name: str, tc: dict[str, Any]) -> bool:
    if tc["enabled"] == "auto" and name == "ball_in_cup":
        try:
            import mujoco  # noqa: F401
        except ImportError:
            return False
        return True
    return bool(tc["enabled"])


def _plot(results: dict[str, Any], tasks: dict[str, Any], out_dir: Path) -> dict[str, Path]:
    names = list(results)
    fig, axes = viz.new_figure(1, len(names), size=(4.2 * len(names), 3.4),
                               title="Learning curves: cost of the mean (median, quartiles over seeds)")
    for ax, name in zip(axes[0], names):
        for k, (method, res) in enumerate(results[name].items()):
            m = res["metrics"]
            x = np.arange(len(m["curve_median"]))
            ax.plot(x, m["curve_median"], color=viz.PALETTE[k % len(viz.PALETTE)], label=method)
            ax.fill_between(x, m["curve_q25"], m["curve_q75"], alpha=0.25,
                            color=viz.PALETTE[k % len(viz.PALETTE)])
        ax.set_yscale("log")
        ax.set_xlabel("update")
        ax.set_ylabel("cost")
        ax.set_title(name)
        ax.legend(fontsize="small")
    figures = {"learning_curves": viz.save_figure(fig, out_dir / "learning_curves.png")}
    fig, axes = viz.new_figure(1, len(names), size=(4.2 * len(names), 3.6),
                               title="Before (grey) and after (colour) learning, best seed")
    for ax, name in zip(axes[0], names):
        task = tasks[name]
        before = task["dmp"].rollout(**task["rollout"]).y
        method, res = next(iter(results[name].items()))
        after = res["best"].rollout(**task["rollout"]).y
        dims = (0, 1)
        if name == "ball_in_cup":
            tt = task["dmp"].rollout(**task["rollout"]).t
            for y, style in ((before, {"color": "0.6"}), (after, {"color": viz.PALETTE[0]})):
                cup, ball = task["cost"].simulate(tt, y[None])
                ax.plot(cup[0, :, 0], cup[0, :, 1], lw=1.0, **style)
                ax.plot(ball[0, :, 0], ball[0, :, 1], ls="--", lw=0.8, **style)
            ax.set_xlabel("x (m)")
            ax.set_ylabel("z (m)")
            ax.set_title("ball in cup: cup (solid), ball (dashed)")
            continue
        cost = task["cost"]
        if isinstance(cost, ObstacleTask):          # 3-D: clearance over time, not a projection
            sphere = cost.obstacles[0]
            tt = task["dmp"].rollout(**task["rollout"]).t
            for y, label, color in ((before, "before", "0.6"),
                                    (after, f"after ({method})", viz.PALETTE[0])):
                gap = np.linalg.norm(y - np.asarray(sphere.center), axis=1) - sphere.radius
                ax.plot(tt, gap, color=color, label=label)
            ax.axhline(0.0, color="tab:red", lw=0.8, label="sphere surface")
            ax.set_xlabel("t (s)")
            ax.set_ylabel("clearance (m)")
            ax.set_title("obstacle (3-D): distance to the sphere")
            ax.legend(fontsize="small")
            continue
        viz.plot_path_2d(ax, before, label="before", color="0.6", dims=dims)
        viz.plot_path_2d(ax, after, label=f"after ({method})", color=viz.PALETTE[0], dims=dims)
        if isinstance(cost, ViaPointTask):
            viz.mark_point(ax, cost.viapoint, label="via-point", color="k")
        elif isinstance(cost, ShapeViaPointTask):
            viz.mark_point(ax, cost.via.viapoint, label="new via-point", color="k")
        ax.set_title(name)
        ax.legend(fontsize="small")
    figures["before_after"] = viz.save_figure(fig, out_dir / "before_after.png")
    return figures


def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the policy-improvement scenario (module docstring); figures go to ``out_dir``."""
    cfg = merge_config(DEFAULT_CONFIG, config, where="policy")
    seeds = cfg["seeds"]
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ParameterError(f"policy: 'seeds' must be a positive integer, got {seeds!r}")
    todo = [n for n in _TASKS if _enabled(n, cfg[n])]
    results: dict[str, dict[str, Any]] = {}
    tasks: dict[str, Any] = {}
    metrics: dict[str, Any] = {"seeds": seeds, "tasks": todo}
    for i, name in enumerate(todo):
        tc = cfg[name]
        tasks[name] = make_task(name)
        results[name] = {}
        for method in tc.get("methods", cfg["methods"]):
            if method == "cmaes" and not _has_cma():
                continue
            results[name][method] = _run_method(tasks[name], method, tc, tc.get("seeds", seeds))
        metrics[name] = {m: r["metrics"] for m, r in results[name].items()}
        metrics[name]["measure"] = tasks[name]["measure_name"]
        if progress is not None:
            progress(i + 1, len(todo), name)
    figures = _plot(results, tasks, Path(out_dir)) if results else {}
    return ScenarioResult(metrics=metrics, figures=figures)


def _has_cma() -> bool:
    try:
        import cma  # noqa: F401
    except ImportError:
        return False
    return True

