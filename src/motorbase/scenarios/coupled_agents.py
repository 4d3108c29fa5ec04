"""Coupled agents: a spring-coupled DMP pair carries a tray past an obstacle and learns to help.

Reproduces Kulvicius et al. (2013) in simulation (metres, seconds,
newtons, unit masses). Two agents 0.4 m apart carry an object (spring ``k``, rest length ``d``)
along curved paths; each plan is a :class:`~motorbase.primitives.modified_dmp.ModifiedDMP`
fitted to a synthetic demonstration. The "human" (agent 2) replays a plan that avoids a bar:
its own demonstration rolled out alone with a :class:`~motorbase.agents.PotentialField`
coupling. The "robot" (agent 1) follows its nominal plan and learns ``u^I`` (Y only, as in the
seed) with :class:`~motorbase.agents.InteractionLearner` (``mu = 0.04``): trial T0 is the
control (no learning), then learning trials, then post-learning trials. Metrics:

* ``k0_reproduction_error_m`` -- pair with ``k = 0`` against both ModifiedDMP rollouts;
* ``equilibrium_rel_error_max`` -- simulated end positions (constant targets, a batch over
  ``equilibrium_k``) against :func:`~motorbase.agents.pair_equilibrium`;
  ``stability_max_real_part_per_s`` -- largest eigenvalue real part over those k;
* per trial: ``peak_displacement_mm``, ``displacement_ratio`` (to T0), ``peak_spring_force_n``,
  ``rho_change``, ``tray_clearance_mm`` (tray segment to the bar); ``trials_to_10pct`` (first
  trial with ratio < 0.1), ``rho_frozen_from_trial`` (first trial from which ``rho`` no longer
  changes; None if it still does), ``force_reduction_pct`` (last trial against T0);
* ``all_dofs`` (robot learns X and Y), ``online_avoidance`` (agent 2 reacts to the bar with
  ``u^A`` online instead of replaying), ``variants`` (the other learning rules).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import viz
from ..agents import (
    AgentPlan,
    Box,
    InteractionLearner,
    PotentialField,
    SpringPair,
    pair_equilibrium,
    pair_stability,
    plan_gains,
)
from ..core.trajectory import Trajectory
from ..errors import ParameterError
from ..primitives.modified_dmp import ModifiedDMP
from ._base import ProgressCallback, ScenarioResult, Target, merge_config

__all__ = ["TARGETS", "ABOUT", "CAPTIONS", "DEFAULT_CONFIG", "HEADLINE", "SMALL_CONFIG", "TITLE", "run"]

TITLE = "Coupled agents: spring-coupled DMP pair, obstacle avoidance, interaction learning"
HEADLINE = ["displacement_ratio_last", "force_reduction_pct", "trials_to_10pct",
            "equilibrium_rel_error_max"]

TARGETS = [
    Target("equilibrium_rel_error_max", "<=", 1e-6, "issue 7 (Kulvicius et al. 2013, eq. 2.1-2.5)",
           "simulated end positions against the analytical shared fixed point"),
    Target("stability_max_real_part_per_s", "<", 0.0, "issue 7 (Kulvicius et al. 2013)",
           "largest real part of the linearisation's eigenvalues"),
    Target("k0_reproduction_error_m", "<=", 1e-9, "issue 7",
           "spring k = 0: the pair equals two independent DMPs"),
    Target("trials_to_10pct", "<=", 5, "issue 7 (Kulvicius et al. 2013: 3 trials on hardware)",
           "first trial whose peak displacement is below 10 % of trial T0's"),
    Target("force_reduction_pct", ">=", 50.0, "issue 7 (Kulvicius et al. 2013)",
           "peak spring force after learning, reduction against T0"),
]
ABOUT = (
    "Simulates the tightly coupled agents of Kulvicius et al. (2013): two DMP agents carry a "
    "tray (a linear spring, metres, newtons, unit masses); the partner avoids an obstacle with "
    "a potential field and the robot learns an interaction term from the displacement D and the "
    "force F, with learning rate mu = 0.04. Trial T0 is the control without learning; per-trial "
    "lists follow it. Figures: D, F, rho and u^I over the trials, planned and actual paths, the "
    "simulated against the analytical equilibrium over the spring stiffness, and the learning "
    "curves of the rule variants.")
CAPTIONS = {
    "interaction_signals": "Interaction learning over consecutive trials: displacement D (m), "
                           "spring force F (N), weight rho and the learned term u^I.",
    "paths": "Planned and actual paths of both agents and the tray per trial, x and y in m, "
             "with the obstacle.",
    "equilibrium": "Final separation and relative end-position error against the analytical "
                   "equilibrium over the spring stiffness k (N/m).",
    "variants": "Peak displacement over trials, relative to T0, for the learning-rule variants.",
}

DEFAULT_CONFIG: dict[str, Any] = {
    "dt": 1e-3, "tau": 2.0, "duration": 2.5,          # s: movement time, trial length
    "k": 100.0, "rest_length": 0.4, "m": 1.0,          # N/m, m, kg
    "alpha": 25.0, "beta": 6.25,                       # physical DMP gains (1/s)
    "n_basis": 30,
    "path_length": 1.0, "path_bump": 0.1,              # m: both agents travel +X on a curve
    "bar_center": [0.5, 0.55], "bar_half": [0.04, 0.03],
    "field_strength": 3.0, "field_width": 0.1,         # Gaussian potential A (m^2/s^2), sigma (m)
    "n_trials": 6, "mu": 0.04, "tolerance": 0.1, "window": 0.1,
    "learn_dofs": [1],                                 # robot learns Y only (seed); None = all
    "equilibrium_k": [0.0, 10.0, 30.0, 100.0, 300.0, 1000.0],
    "equilibrium_dt": 0.01, "equilibrium_duration": 12.0,
    "compare": ["all_dofs", "online_avoidance"],        # extra runs of the default rule
    "variants": ["time-gain", "scalar-gain", "ico", "plan-displacement"],
}
SMALL_CONFIG: dict[str, Any] = {**DEFAULT_CONFIG, "dt": 2e-3, "n_trials": 4,
                                "equilibrium_k": [0.0, 100.0, 1000.0], "compare": [],
                                "variants": []}
_COMPARE = {"all_dofs": {"dofs": None}, "online_avoidance": {"human": "human", "online": True}}

_VARIANTS = {"time-gain": {"output": "gain"}, "scalar-gain": {"weights": "scalar", "output": "gain"},
             "ico": {"weights": "ico", "output": "gain"}, "plan-displacement": {"displacement": "plan"}}


def _demo(cfg: dict[str, Any], y0: np.ndarray) -> Trajectory:
    """Minimum-jerk travel of ``path_length`` along X with a ``path_bump`` arc in Y."""
    t = np.arange(int(round(cfg["tau"] / cfg["dt"])) + 1) * cfg["dt"]
    s = t / cfg["tau"]
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    y = y0 + np.c_[cfg["path_length"] * mj, cfg["path_bump"] * np.sin(np.pi * mj) ** 2]
    return Trajectory(t, y, meta={"units": "m"})


def _setup(cfg: dict[str, Any]) -> dict[str, Any]:
    n = int(round(cfg["duration"] / cfg["dt"])) + 1
    tau = cfg["tau"]
    make = lambda: ModifiedDMP(n_basis=cfg["n_basis"], alpha_z=cfg["alpha"] * tau,
                               beta_z=cfg["beta"] * tau)
    robot = make().fit(_demo(cfg, np.zeros(2)))
    human = make().fit(_demo(cfg, np.array([0.0, cfg["rest_length"]])))
    field = PotentialField([Box(cfg["bar_center"], cfg["bar_half"])], strength=cfg["field_strength"],
                           width=cfg["field_width"], tau=tau)
    avoiding = make().fit(human.rollout(coupling=field))      # the human's avoiding plan
    alpha, beta = plan_gains(robot)
    pair = SpringPair(k=cfg["k"], d=cfg["rest_length"], m=cfg["m"], alpha=alpha, beta=beta,
                      dt=cfg["dt"])
    plans = {name: AgentPlan.from_modified_dmp(dmp, n)
             for name, dmp in (("robot", robot), ("human", human), ("avoiding", avoiding))}
    return {"n": n, "pair": pair, "plans": plans, "field": field,
            "dmps": {"robot": robot, "human": human, "avoiding": avoiding},
            "y0": np.stack([robot.y0_, human.y0_])}


def _k0_error(cfg: dict[str, Any], s: dict[str, Any]) -> float:
    pair = SpringPair(k=0.0, d=cfg["rest_length"], alpha=s["pair"].alpha, beta=s["pair"].beta,
                      dt=cfg["dt"])
    out = pair.simulate((s["plans"]["robot"], s["plans"]["avoiding"]), y0=s["y0"])
    ref = [s["dmps"][a].rollout(duration=cfg["duration"], yd0=np.zeros(2)).y
           for a in ("robot", "avoiding")]
    return float(max(np.abs(out.y[:, a] - ref[a]).max() for a in range(2)))


def _equilibrium(cfg: dict[str, Any], s: dict[str, Any]) -> dict[str, Any]:
    ks = np.asarray(cfg["equilibrium_k"], dtype=float)
    h = cfg["equilibrium_dt"]
    n = int(round(cfg["equilibrium_duration"] / h)) + 1
    goals = np.stack([s["dmps"]["robot"].goal_, s["dmps"]["human"].goal_ + [0.0, 0.3]])
    plans = tuple(AgentPlan.constant(goals[a], n, h) for a in range(2))
    p = s["pair"]
    out = SpringPair(k=ks, d=cfg["rest_length"], m=cfg["m"], alpha=p.alpha, beta=p.beta,
                     dt=h).simulate(plans, y0=np.broadcast_to(s["y0"], (ks.size, 2, 2)))
    errs, seps, lam = [], [], []
    for b, k in enumerate(ks):
        eq = pair_equilibrium(goals[0], goals[1], k, cfg["rest_length"], cfg["m"], p.alpha, p.beta)
        target = np.stack([eq.y1, eq.y2])
        errs.append(np.abs(out.y[b, -1] - target).max() / np.abs(target).max())
        seps.append(eq.separation)
        lam.append(pair_stability(goals[0], goals[1], k, cfg["rest_length"], cfg["m"], p.alpha,
                                  p.beta).max_real_part)
    k_line = np.linspace(0.0, ks.max(), 200)
    curve = [pair_equilibrium(goals[0], goals[1], k, cfg["rest_length"], cfg["m"], p.alpha,
                              p.beta).separation for k in k_line]
    return {"k": ks, "errors": np.array(errs), "separation": np.array(seps),
            "sim_separation": out.separation[:, -1], "max_real": np.array(lam),
            "goal_separation": float(np.linalg.norm(goals[0] - goals[1])),
            "rest_length": float(cfg["rest_length"]),
            "k_line": k_line, "curve": np.array(curve)}


def _learn(cfg: dict[str, Any], s: dict[str, Any], human: str = "avoiding",
           online: bool = False, dofs: Any = "config", **rule: Any):
    dofs = cfg["learn_dofs"] if dofs == "config" else dofs
    learner = InteractionLearner(s["pair"], s["n"], 2, mu=cfg["mu"], tolerance=cfg["tolerance"],
                                 window=cfg["window"], learners=(0,), dofs=dofs, **rule)
    avoidance = (None, s["field"]) if online else None
    rollouts = learner.run_trials((s["plans"]["robot"], s["plans"][human]), cfg["n_trials"],
                                  y0=s["y0"], avoidance=avoidance)
    return learner, rollouts


def _tray_clearance(field: PotentialField, y: np.ndarray) -> float:
    """Smallest signed distance (m) of the tray segment between the agents to the obstacle."""
    w = np.linspace(0.0, 1.0, 11)[:, None, None]
    points = (1 - w) * y[None, :, 0] + w * y[None, :, 1]
    return float(field.distance(points).min())


def _trial_metrics(learner: InteractionLearner, rollouts, field) -> dict[str, Any]:
    hist = learner.history
    peak_d = np.array([r.peak_displacement for r in hist])
    peak_f = np.array([r.peak_force for r in hist])
    change = np.array([r.rho_change for r in hist])
    ratio = peak_d / peak_d[0] if peak_d[0] > 0 else np.zeros_like(peak_d)
    below = np.flatnonzero(ratio < 0.1)
    moved = np.flatnonzero(change > 0)
    return {"peak_displacement_mm": 1e3 * peak_d, "displacement_ratio": ratio,
            "peak_spring_force_n": peak_f, "rho_change": change,
            "tray_clearance_mm": [1e3 * _tray_clearance(field, o.y) for o in rollouts],
            "displacement_ratio_last": float(ratio[-1]),
            "trials_to_10pct": int(below[0]) if below.size else None,
            "rho_frozen_from_trial": _frozen_from(moved, len(hist)),
            "force_reduction_pct": float(100.0 * (1.0 - peak_f[-1] / peak_f[0]))}


def _frozen_from(moved: np.ndarray, n_trials: int) -> int | None:
    """First trial from which rho stays unchanged (None if the last trial still changed it)."""
    if moved.size == 0:
        return 0
    return int(moved[-1]) + 1 if moved[-1] + 1 < n_trials else None


def _planned_paths(s: dict[str, Any], learner: InteractionLearner, human: str) -> list[np.ndarray]:
    """Each agent alone (k = 0) with the ``u^I`` it applied in the trial: the dashed plans."""
    alone = SpringPair(k=0.0, d=s["pair"].d, alpha=s["pair"].alpha, beta=s["pair"].beta,
                       dt=s["pair"].dt)
    plans = (s["plans"]["robot"], s["plans"][human])
    return [alone.simulate(plans, y0=s["y0"], feedforward=r.interaction).y for r in learner.history]


def _plot_signals(learner: InteractionLearner, dt: float, dof: int, out: Path) -> Path:
    fig, axes = viz.new_figure(4, 1, size=(10.0, 8.0), sharex=True,
                               title="Interaction learning (as in Kulvicius et al. 2013), robot, "
                                     f"{'XY'[dof]} coordinate")
    series = [("D (mm)", lambda r: 1e3 * r.displacement[:, 0, dof]),
              ("F (N)", lambda r: r.force[:, 0, dof]), ("rho (-)", lambda r: r.rho[:, 0, dof]),
              ("u^I (m/s^2)", lambda r: r.interaction[:, 0, dof])]
    n = learner.n_steps
    for ax, (label, get) in zip(axes[:, 0], series):
        for i, rec in enumerate(learner.history):
            t = (i * n + np.arange(n)) * dt
            ax.plot(t, get(rec), color=viz.PALETTE[0], lw=1.1)
            ax.axvline(i * n * dt, color="0.4", ls="--", lw=0.8)
            if label.startswith("D"):
                ax.text((i + 0.5) * n * dt, 1.0, f"T{i}", transform=ax.get_xaxis_transform(),
                        ha="center", va="bottom")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time over consecutive trials (s)")
    return viz.save_figure(fig, out)


def _plot_paths(s: dict[str, Any], rollouts, planned, out: Path) -> Path:
    cols = min(len(rollouts), 3)
    rows = int(np.ceil(len(rollouts) / cols))
    fig, axes = viz.new_figure(rows, cols, size=(4.2 * cols, 3.2 * rows), sharex=True, sharey=True,
                               title="Planned (dashed) and actual (solid) paths per trial "
                                     "(as in Kulvicius et al. 2013)")
    box = s["field"].obstacles[0]
    for i, ax in enumerate(axes.ravel()):
        if i >= len(rollouts):
            ax.set_visible(False)
            continue
        for a, name in enumerate(("robot", "human")):
            color = viz.PALETTE[a]
            ax.plot(*planned[i][:, a].T, ls="--", lw=1.0, color=color)
            ax.plot(*rollouts[i].y[:, a].T, lw=1.4, color=color, label=name)
        for k in np.linspace(0, rollouts[i].y.shape[0] - 1, 6).astype(int):
            ax.plot(*rollouts[i].y[k].T, color="0.6", lw=2.5, alpha=0.6)   # the tray
        lo = box.center - box.half
        ax.add_patch(_rectangle(lo, 2 * box.half))
        ax.set_title(f"T{i}")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes[0, 0].legend(loc="lower right", fontsize="small")
    return viz.save_figure(fig, out)


def _rectangle(lo: np.ndarray, size: np.ndarray):
    from matplotlib.patches import Rectangle

    return Rectangle(tuple(lo), size[0], size[1], color="#C0392B", alpha=0.8)


def _plot_equilibrium(eq: dict[str, Any], out: Path) -> Path:
    fig, axes = viz.new_figure(1, 2, size=(10.0, 3.6), title="Shared fixed point of the pair")
    ks = eq["k"]
    ax = axes[0, 0]
    ax.plot(eq["k_line"], eq["curve"], color=viz.PALETTE[0], lw=1.0,
            label="L = (m a b G + 2 k d)/(m a b + 2 k)")
    ax.plot(ks, eq["separation"], "o", mfc="none", color=viz.PALETTE[0])
    ax.plot(ks, eq["sim_separation"], "x", color=viz.PALETTE[1], label="simulated")
    ax.axhline(eq["goal_separation"], color="0.5", ls=":", lw=0.8, label="goal separation G")
    ax.axhline(eq["rest_length"], color="0.5", ls="--", lw=0.8, label="rest length d")
    ax.set_xlabel("spring stiffness k (N/m)")
    ax.set_ylabel("final separation (m)")
    ax.legend(fontsize="small")
    ax = axes[0, 1]
    ax.semilogy(ks + 1e-9, np.maximum(eq["errors"], 1e-17), "o-", color=viz.PALETTE[2])
    ax.axhline(1e-6, color="0.4", ls="--", lw=0.8)
    ax.set_xlabel("spring stiffness k (N/m)")
    ax.set_ylabel("relative error of end positions (-)")
    return viz.save_figure(fig, out)


def _plot_variants(curves: dict[str, np.ndarray], out: Path) -> Path:
    fig, axes = viz.new_figure(1, 1, size=(8.5, 3.8), title="Peak displacement over trials")
    ax = axes[0, 0]
    for c, (name, ratio) in enumerate(curves.items()):
        ax.semilogy(np.arange(len(ratio)), np.maximum(ratio, 1e-4), "o-", label=name,
                    color=viz.PALETTE[c % len(viz.PALETTE)])
    ax.axhline(0.1, color="0.4", ls="--", lw=0.8)
    ax.set_xlabel("trial")
    ax.set_ylabel("peak |D| / peak |D| of T0 (-)")
    ax.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.02, 0.5))
    return viz.save_figure(fig, out)


def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the scenario (see the module docstring) and write its figures into ``out_dir``."""
    cfg = merge_config(DEFAULT_CONFIG, config, "coupled_agents")
    if int(cfg["n_trials"]) < 2:
        raise ParameterError(f"coupled_agents: n_trials must be >= 2, got {cfg['n_trials']!r}")
    for key, known in (("variants", _VARIANTS), ("compare", _COMPARE)):
        unknown = sorted(set(cfg[key]) - set(known))
        if unknown:
            raise ParameterError(f"coupled_agents: unknown {key} {unknown}; choose from "
                                 f"{sorted(known)}")
    out_dir = Path(out_dir)
    report = progress or (lambda done, total, what: None)
    total = 3 + len(cfg["compare"]) + len(cfg["variants"])
    report(0, total, "fitting plans")
    s = _setup(cfg)
    metrics: dict[str, Any] = {"mu": cfg["mu"], "k_n_per_m": cfg["k"],
                               "rest_length_m": cfg["rest_length"], "n_trials": cfg["n_trials"]}
    metrics["k0_reproduction_error_m"] = _k0_error(cfg, s)
    report(1, total, "equilibrium")
    eq = _equilibrium(cfg, s)
    metrics["equilibrium_rel_error_max"] = float(eq["errors"].max())
    metrics["stability_max_real_part_per_s"] = float(eq["max_real"].max())
    report(2, total, "human-robot learning")
    learner, rollouts = _learn(cfg, s)
    metrics.update(_trial_metrics(learner, rollouts, s["field"]))
    figures = {"interaction_signals": _plot_signals(learner, cfg["dt"], 1 if cfg["learn_dofs"] else 0,
                                                    out_dir / "interaction_signals.png"),
               "paths": _plot_paths(s, rollouts, _planned_paths(s, learner, "avoiding"),
                                    out_dir / "paths.png"),
               "equilibrium": _plot_equilibrium(eq, out_dir / "equilibrium.png")}
    curves = {"default (feed-forward)": metrics["displacement_ratio"]}
    done = 3
    for name in cfg["compare"]:
        report(done, total, name.replace("_", " "))
        ln, r = _learn(cfg, s, **_COMPARE[name])
        metrics[name] = _trial_metrics(ln, r, s["field"])
        curves[name.replace("_", " ")] = metrics[name]["displacement_ratio"]
        done += 1
    metrics["variants"] = {}
    for name in cfg["variants"]:
        report(done, total, f"variant {name}")
        ln, r = _learn(cfg, s, **_VARIANTS[name])
        metrics["variants"][name] = _trial_metrics(ln, r, s["field"])
        curves[name] = metrics["variants"][name]["displacement_ratio"]
        done += 1
    figures["variants"] = _plot_variants(curves, out_dir / "variants.png")
    report(total, total, "done")
    return ScenarioResult(metrics=metrics, figures=figures)
