"""Periodic: a wiping motion that starts from rest, learned with its transient in one DMP.

A synthetic demonstration (metres, seconds) starts at rest away from the table spot, moves to it
while a figure-8 wiping pattern ramps up over ``transient_s``, then wipes steadily. A
:class:`~motorbase.primitives.transient_rhythmic_dmp.TransientRhythmicDMP` (Ernesti et al. 2012,
reconstructed) learns it with the period and the transient end estimated from the data. Metrics:

(a) ``period_error_rel``, ``rmse_transient_rel`` / ``rmse_steady_rel`` (RMSE of the Euclidean
    position error over ``t <= T_tr`` / after it, relative to the amplitude ``amplitude_m`` =
    largest half peak-to-peak of the learned cycle) and the same in mm;
(b) from a grid of rest starts in a box of +-2 amplitudes around the centre:
    ``grid_orbital_distance_rel_max`` (state-space distance to the learned cycle after 5 periods)
    and ``grid_convergence_periods_max`` (time until it stays below 1 %);
(c) a push (velocity impulse) during steady wiping: ``push_peak_deviation_rel``,
    ``push_recovery_periods`` (until back within 1 %), ``push_canonical_state_unaffected``;
(d) period and amplitude changed while running: ``change_period_measured_s`` against
    ``change_period_commanded_s``, ``change_amplitude_ratio_measured`` against the command,
    ``change_orbital_distance_rel`` to the exact new cycle;
(e) the standard rhythmic DMP (fitted to the steady part) started from the same rest state:
    ``startup_rmse_rhythmic_rel`` next to ``startup_rmse_learned_rel`` over the transient;
plus a Cartesian version with a tilting tool (``cartesian_*``) and fit / rollout times.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import viz
from ..core.quaternion import quat_from_rotvec, quat_multiply, rotation_angle
from ..core.trajectory import Trajectory
from ..errors import ParameterError
from ..primitives.frequency import estimate_period
from ..primitives.periodic_cartesian import PeriodicCartesianDMP, pose_trajectory
from ..primitives.rhythmic_dmp import RhythmicDMP, orbital_distance
from ..primitives.transient_rhythmic_dmp import TransientRhythmicDMP
from ._base import ProgressCallback, ScenarioResult, Target, merge_config
from ._series import time_traces

__all__ = ["TARGETS", "ABOUT", "CAPTIONS", "run", "DEFAULT_CONFIG", "SMALL_CONFIG", "TITLE", "HEADLINE", "wiping_demo"]

TITLE = "Periodic: wiping from rest -- transient and cycle in one DMP"
HEADLINE = ["rmse_transient_rel", "rmse_steady_rel", "grid_orbital_distance_rel_max",
            "startup_rmse_rhythmic_rel"]

TARGETS = [
    Target("rmse_transient_rel", "<=", 0.05, "issue 3 (Ernesti et al. 2012)",
           "reproduction RMSE over the start-up transient, relative to the amplitude"),
    Target("rmse_steady_rel", "<=", 0.02, "issue 3 (Ernesti et al. 2012)",
           "reproduction RMSE over steady wiping, relative to the amplitude"),
    Target("grid_orbital_distance_rel_max", "<=", 0.01, "issue 3 (Ernesti et al. 2012, "
           "limit-cycle attractor)", "from rest starts in +-2 amplitudes: distance to the cycle "
           "after 5 periods"),
    Target("period_error_rel", "<=", 0.01, "issue 3", "period estimated from the demonstration"),
    Target("change_orbital_distance_rel", "<=", 0.01, "Ijspeert et al. 2013 "
           "(rhythmic DMP: period and amplitude as parameters)",
           "after an online change of period and amplitude: distance to the exact new cycle"),
    Target("startup_improvement_factor", ">=", 10, "issue 3 (Ernesti et al. 2012: the "
           "standard rhythmic DMP cannot start from rest)",
           "start-up RMSE of the standard rhythmic DMP over the learned transient DMP's"),
]
ABOUT = (
    "Reproduces the idea of Ernesti et al. (2012): one DMP whose phase lives on a "
    "two-dimensional limit cycle encodes both the start-up from rest (the transient) and the "
    "periodic wiping pattern. The demonstration is synthetic (metres, seconds): it starts at "
    "rest away from the table spot and ramps up a figure-8. Relative errors (suffix _rel) are "
    "fractions of the amplitude (largest half peak-to-peak of the cycle, amplitude_m). "
    "startup_rmse_rhythmic_rel (about 1.3) is the standard rhythmic DMP (Ijspeert et al. 2013) "
    "started from the same rest state: it is the comparison the learned DMP beats, not a "
    "failure. Figures: demonstration against rollout, the canonical (phase) system, "
    "convergence from a grid of starts, and the response to a push and to a change of period "
    "and amplitude.")
CAPTIONS = {
    "reproduction": "Demonstration (from rest, then wiping) against the rollout of the "
                    "transient-rhythmic DMP, x and y in m over time in s.",
    "canonical": "The two-dimensional canonical system: radius over time and the phase-plane "
                 "orbits (dimensionless) from several starts.",
    "convergence": "Rest starts on a grid of +-2 amplitudes: paths and distance to the learned "
                   "cycle (m) over periods.",
    "push_and_change": "A velocity push during wiping and an online change of period and "
                       "amplitude: position (m) and deviation from the undisturbed motion.",
}

DEFAULT_CONFIG: dict[str, Any] = {
    "period_s": 1.2, "dt_s": 0.004, "n_periods": 8, "transient_s": 2.5,
    "centre_m": [0.45, 0.0], "rest_m": [0.30, -0.15], "amplitude_m": [0.12, 0.06],
    "noise_m": 2e-4, "seed": 0,
    "dmp": {"n_phase_basis": 25, "n_rings": 5},     # TransientRhythmicDMP hyper-parameters
    "grid_n": 7, "push_at_periods": 5.0, "push_velocity_mps": [3.0, -2.0], "push_s": 0.01,
    "change_at_periods": 5.0, "period_scale": 0.75, "amplitude_scale": 1.5,
    "cartesian": True,
}
SMALL_CONFIG: dict[str, Any] = {**DEFAULT_CONFIG, "dt_s": 0.01, "n_periods": 7, "grid_n": 3,
                                "cartesian": False}


def _smoothstep(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def wiping_demo(cfg: dict[str, Any]) -> Trajectory:
    """The synthetic demonstration (T, 2) in metres (see module docstring)."""
    dt, period = float(cfg["dt_s"]), float(cfg["period_s"])
    t = np.arange(0.0, cfg["n_periods"] * period + dt / 2, dt)
    w = 2 * np.pi / period
    s = _smoothstep(t / cfg["transient_s"])[:, None]
    ax, ay = cfg["amplitude_m"]
    pattern = np.c_[ax * np.sin(w * t), ay * np.sin(2 * w * t)]
    rest, centre = np.asarray(cfg["rest_m"], float), np.asarray(cfg["centre_m"], float)
    noise = cfg["noise_m"] * np.random.default_rng(cfg["seed"]).standard_normal((t.size, 2))
    return Trajectory(t, rest + (centre - rest) * s + s * pattern + noise,
                      meta={"name": "wiping", "units": "m"})


def _check(cfg: dict[str, Any]) -> None:
    for key in ("period_s", "dt_s", "transient_s", "push_s", "period_scale", "amplitude_scale"):
        if not float(cfg[key]) > 0:
            raise ParameterError(f"periodic: {key!r} must be positive, got {cfg[key]!r}")
    if cfg["n_periods"] * cfg["period_s"] < cfg["transient_s"] + 3 * cfg["period_s"]:
        raise ParameterError("periodic: the demonstration needs at least 3 steady periods after "
                             "the transient; raise 'n_periods' or lower 'transient_s'")
    if not isinstance(cfg["grid_n"], int) or cfg["grid_n"] < 1:
        raise ParameterError(f"periodic: 'grid_n' must be a positive integer, got {cfg['grid_n']!r}")


def _state(traj: Trajectory, tau: float) -> np.ndarray:
    return np.c_[traj.y, tau * traj.yd]


def _settle_periods(t: np.ndarray, dist: np.ndarray, tol: float, period: float,
                    t0: float = 0.0) -> float:
    """Periods after ``t0`` from which on ``dist <= tol`` at every later sample (inf: never)."""
    bad = np.flatnonzero((t >= t0) & (dist > tol))
    if bad.size == 0:
        return 0.0
    return math.inf if bad[-1] + 1 >= t.size else float(t[bad[-1] + 1] - t0) / period


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e**2)))


def _peak_acc(traj: Trajectory, t_end: float) -> float:
    return float(np.linalg.norm(traj.ydd[traj.t <= t_end], axis=1).max())


def _reproduction(model: TransientRhythmicDMP, demo: Trajectory, cfg, amp: float) -> dict:
    out = model.rollout(y0=cfg["rest_m"], yd0=np.zeros(2))     # at rest (the demo's start is noisy)
    clean = wiping_demo({**cfg, "noise_m": 0.0}).y[: out.n_steps]
    err = np.linalg.norm(out.y - demo.y[: out.n_steps], axis=1)
    err_clean = np.linalg.norm(out.y - clean, axis=1)
    tr = out.t <= cfg["transient_s"]
    return {"out": out, "rmse_transient_rel": _rms(err[tr]) / amp,
            "rmse_steady_rel": _rms(err[~tr]) / amp, "rmse_transient_mm": 1e3 * _rms(err[tr]),
            "rmse_steady_mm": 1e3 * _rms(err[~tr]),
            "rmse_transient_noise_free_rel": _rms(err_clean[tr]) / amp,
            "rmse_steady_noise_free_rel": _rms(err_clean[~tr]) / amp,
            "startup_peak_acc_learned_mps2": _peak_acc(out, cfg["transient_s"])}


def _grid(model, cfg, amp, ref) -> dict:
    n, period, tau = cfg["grid_n"], model.period_, model.tau_
    offsets = np.linspace(-2, 2, n) * amp if n > 1 else np.zeros(1)
    starts = np.array([[x, y] for x in offsets for y in offsets]) + model.goal_
    runs, worst, settle = [], 0.0, 0.0
    for y0 in starts:
        out = model.rollout(y0=y0, yd0=np.zeros(2), duration=6 * period)
        dist = orbital_distance(_state(out, tau), ref)
        worst = max(worst, float(dist[out.t >= 5 * period].max()))
        settle = max(settle, _settle_periods(out.t, dist, 0.01 * amp, period))
        runs.append(out)
    return {"runs": runs, "grid_n_starts": len(starts), "grid_orbital_distance_rel_max": worst / amp,
            "grid_convergence_periods_max": settle}


def _push(model, cfg, amp, ref) -> dict:
    period, tau, dt = model.period_, model.tau_, model.dt_
    free, pushed = model.runner(), model.runner()
    n = int(round((cfg["push_at_periods"] + 4) * period / dt))
    k0, k1 = int(round(cfg["push_at_periods"] * period / dt)), 0
    k1 = k0 + max(1, int(round(cfg["push_s"] / dt)))
    c_a = tau**2 * np.asarray(cfg["push_velocity_mps"], float) / (dt * (k1 - k0))
    ys, yds, ref_y = [], [], []
    for k in range(n):
        ref_y.append(free.step()[0].copy())
        y, yd = pushed.step((None, c_a) if k0 <= k < k1 else None)
        ys.append(y.copy())
        yds.append(yd.copy())
    t = dt * np.arange(1, n + 1)
    ys, ref_y = np.array(ys), np.array(ref_y)
    dist = orbital_distance(np.c_[ys, tau * np.array(yds)], ref)
    return {"t": t, "y": ys, "free": ref_y, "push_time_s": k0 * dt,
            "push_peak_deviation_rel": float(np.linalg.norm(ys - ref_y, axis=1).max()) / amp,
            "push_recovery_periods": _settle_periods(t, dist, 0.01 * amp, period, k0 * dt),
            "push_canonical_state_unaffected": bool(np.allclose(pushed.canonical_state,
                                                                free.canonical_state, atol=1e-12))}


def _change(model, cfg, amp) -> dict:
    period, dt = model.period_, model.dt_
    runner = model.runner()
    k0 = int(round(cfg["change_at_periods"] * period / dt))
    new_tau, scale = model.tau_ * cfg["period_scale"], float(cfg["amplitude_scale"])
    n = k0 + int(round(8 * 2 * math.pi * new_tau / dt))
    ys, yds = [], []
    for k in range(n):
        if k == k0:
            runner.tau, runner.amplitude = new_tau, scale
        y, yd = runner.step()
        ys.append(y.copy())
        yds.append(yd.copy())
    t, ys, yds = dt * np.arange(1, n + 1), np.array(ys), np.array(yds)
    tail = t > t[-1] - 4 * 2 * math.pi * new_tau
    before = (t > t[k0] - period) & (t <= t[k0])
    cycle = model.cycle(tau=new_tau, amplitude=scale)
    dist = orbital_distance(np.c_[ys[tail], new_tau * yds[tail]], _state(cycle, new_tau))
    return {"t": t, "y": ys, "change_time_s": float(t[k0]),
            "change_period_commanded_s": 2 * math.pi * new_tau,
            "change_period_measured_s": estimate_period(t[tail], ys[tail]).period,
            "change_amplitude_ratio_commanded": scale,
            "change_amplitude_ratio_measured": float(np.ptp(ys[tail, 0]) / np.ptp(ys[before, 0])),
            "change_orbital_distance_rel": float(dist.max()) / (scale * amp)}


def _startup(model, demo, cfg, amp) -> dict:
    steady = demo.slice(demo.t[0] + model.transient_ends_[0], demo.t[-1])
    rhythmic = RhythmicDMP(n_basis=model.n_phase_basis).fit(steady, period=model.period_)
    phase0 = -(steady.t[0] - demo.t[0]) / rhythmic.tau_      # in phase with the demonstration
    out = rhythmic.rollout(y0=cfg["rest_m"], yd0=np.zeros(2), phase0=phase0,
                           duration=demo.duration)
    err = np.linalg.norm(out.y - demo.y[: out.n_steps], axis=1)
    tr = out.t <= cfg["transient_s"]
    return {"out": out, "startup_rmse_rhythmic_rel": _rms(err[tr]) / amp,
            "startup_peak_acc_rhythmic_mps2": _peak_acc(out, cfg["transient_s"]),
            "startup_peak_acc_demo_mps2": _peak_acc(wiping_demo({**cfg, "noise_m": 0.0}),
                                                    cfg["transient_s"])}


def _cartesian(cfg) -> dict:
    demo2 = wiping_demo({**cfg, "noise_m": 0.0})
    w = 2 * np.pi / cfg["period_s"]
    s = _smoothstep(demo2.t / cfg["transient_s"])[:, None]
    tilt = s * np.c_[0.25 * np.sin(w * demo2.t), 0.15 * np.sin(2 * w * demo2.t), 0 * demo2.t]
    q = quat_multiply(quat_from_rotvec(tilt), quat_from_rotvec([np.pi, 0.0, 0.0]))
    pos = np.c_[demo2.y, np.full(demo2.n_steps, 0.1)]
    demo = pose_trajectory(demo2.t, pos, q)
    model = PeriodicCartesianDMP("transient", dict(cfg["dmp"])).fit(demo)
    out = model.rollout()
    n = min(out.n_steps, demo.n_steps)
    ang = rotation_angle(out.y[:n, 3:], demo.y[:n, 3:])
    return {"cartesian_position_rmse_mm": 1e3 * float(np.sqrt(np.mean(np.sum(
                (out.y[:n, :3] - demo.y[:n, :3]) ** 2, axis=1)))),
            "cartesian_orientation_rmse_deg": float(np.degrees(np.sqrt(np.mean(ang**2)))),
            "cartesian_orientation_range_deg": float(np.degrees(2 * np.max(np.linalg.norm(tilt, axis=1))))}


# ----------------------------------------------------------------------------- figures
def _plot_reproduction(demo, rep, start, model, out_dir: Path) -> Path:
    fig, axes = viz.new_figure(1, 3, size=(14.0, 3.8),
                               title="(a) reproduction and (e) standard rhythmic start-up")
    for d, ax in enumerate(axes[0, :2]):
        ax.plot(demo.t, demo.y[:, d], color="k", lw=1.6, label="demonstration")
        ax.plot(rep["out"].t, rep["out"].y[:, d], color=viz.PALETTE[0], ls="--",
                label="TransientRhythmicDMP")
        ax.plot(start["out"].t, start["out"].y[:, d], color=viz.PALETTE[1], lw=0.9,
                label="RhythmicDMP from rest")
        ax.axvline(model.transient_ends_[0], color="0.6", ls=":", label="detected transient end")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{'xy'[d]} (m)")
    axes[0, 0].legend(fontsize="small")
    ax = axes[0, 2]
    viz.plot_path_2d(ax, demo, label="demonstration", units="m", axis_names=("x", "y"), color="k")
    viz.plot_path_2d(ax, rep["out"], label="learned", units="m", axis_names=("x", "y"),
                     color=viz.PALETTE[0], ls="--")
    viz.plot_path_2d(ax, start["out"], label="RhythmicDMP from rest", units="m",
                     axis_names=("x", "y"), color=viz.PALETTE[1], lw=0.8)
    ax.legend(fontsize="small")
    return viz.save_figure(fig, out_dir / "reproduction.png")


def _plot_canonical(model, out_dir: Path) -> Path:
    fig, axes = viz.new_figure(1, 2, size=(9.0, 3.8), title="2-D canonical system")
    t = np.linspace(0, model.duration_, 2000)
    rho, phi = model.canonical_system.state(t, model.tau_, *model.starts_[0])
    axes[0, 0].plot(t, rho, color=viz.PALETTE[0])
    for b in model.ring_centers_:
        axes[0, 0].axhline(b, color="0.8", lw=0.7)
    axes[0, 0].set_xlabel("time (s)")
    axes[0, 0].set_ylabel("radius rho (1), rings in grey")
    xi = model.canonical_system.cartesian(rho, phi)
    axes[0, 1].plot(xi[:, 0], xi[:, 1], color=viz.PALETTE[0])
    axes[0, 1].set_aspect("equal")
    axes[0, 1].set_xlabel("xi_1 (1)")
    axes[0, 1].set_ylabel("xi_2 (1)")
    return viz.save_figure(fig, out_dir / "canonical.png")


def _plot_grid(grid, model, cycle, out_dir: Path) -> Path:
    fig, axes = viz.new_figure(1, 2, size=(10.5, 4.0),
                               title="(b) convergence from a grid of rest starts (+-2 amplitudes)")
    ref = _state(cycle, model.tau_)
    for out in grid["runs"]:
        viz.plot_path_2d(axes[0, 0], out, units="m", axis_names=("x", "y"), color="0.6", lw=0.6)
        dist = orbital_distance(_state(out, model.tau_), ref)
        axes[0, 1].semilogy(out.t / model.period_, np.maximum(dist, 1e-12), color="0.5", lw=0.7)
    viz.plot_path_2d(axes[0, 0], cycle, units="m", axis_names=("x", "y"), color=viz.PALETTE[1],
                     lw=2.0, label="learned cycle", start_marker=False)
    axes[0, 0].legend(fontsize="small")
    axes[0, 1].set_xlabel("time (periods)")
    axes[0, 1].set_ylabel("distance to the cycle in (y, tau dy/dt) (m)")
    return viz.save_figure(fig, out_dir / "convergence.png")


def _plot_push_and_change(push, change, period: float, out_dir: Path) -> Path:
    fig, axes = viz.new_figure(1, 3, size=(15.0, 3.8),
                               title="(c) recovery after a push, (d) period and amplitude change")
    t0 = push["push_time_s"]
    near = (push["t"] > t0 - 0.5 * period) & (push["t"] < t0 + period)
    ax = axes[0, 0]
    ax.plot(push["t"][near], push["free"][near, 0], color="k", lw=1.4, label="undisturbed")
    ax.plot(push["t"][near], push["y"][near, 0], color=viz.PALETTE[1], ls="--", label="pushed")
    ax.set_ylabel("x (m)")
    ax = axes[0, 1]
    dev = np.linalg.norm(push["y"] - push["free"], axis=1)
    ax.semilogy((push["t"] - t0) / period, np.maximum(dev, 1e-12), color=viz.PALETTE[1])
    ax.set_xlim(-0.2, 2.0)
    ax.set_xlabel("time after the push (periods)")
    ax.set_ylabel("|y_pushed - y_undisturbed| (m)")
    axes[0, 2].plot(change["t"], change["y"][:, 0], color=viz.PALETTE[0])
    axes[0, 2].set_ylabel("x (m)")
    for ax, t_mark, label in ((axes[0, 0], t0, "push"),
                              (axes[0, 2], change["change_time_s"], "period x0.75, amplitude x1.5")):
        ax.axvline(t_mark, color="0.6", ls=":", label=label)
        ax.set_xlabel("time (s)")
        ax.legend(fontsize="small")
    return viz.save_figure(fig, out_dir / "push_and_change.png")


# --------------------------------------------------------------------------------- run
def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the periodic scenario; write ``reproduction``, ``canonical``, ``convergence`` and
    ``push_and_change`` PNGs into ``out_dir``.

    Parameters
    ----------
    config : dict, optional
        Overrides of :data:`DEFAULT_CONFIG`.
    out_dir : Path
        Folder for the figures (created).
    progress : callable, optional
        ``progress(done, total, what)``.

    Returns
    -------
    ScenarioResult
        Metrics as in the module docstring (lengths in m or mm, times in s or periods).
    """
    cfg = merge_config(DEFAULT_CONFIG, config, where="periodic")
    _check(cfg)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    report = progress or (lambda done, total, what: None)
    total = 8
    report(0, total, "fit")
    demo = wiping_demo(cfg)
    t0 = time.perf_counter()
    model = TransientRhythmicDMP(**cfg["dmp"]).fit(demo)
    fit_ms = 1e3 * (time.perf_counter() - t0)
    t0 = time.perf_counter()
    model.rollout()
    rollout_ms = 1e3 * (time.perf_counter() - t0)
    cycle = model.cycle()
    amp = float(np.max(0.5 * np.ptp(cycle.y, axis=0)))
    ref = _state(cycle, model.tau_)
    report(1, total, "reproduce")
    rep = _reproduction(model, demo, cfg, amp)
    report(2, total, "grid of starts")
    grid = _grid(model, cfg, amp, ref)
    report(3, total, "push")
    push = _push(model, cfg, amp, ref)
    report(4, total, "change period and amplitude")
    change = _change(model, cfg, amp)
    report(5, total, "standard rhythmic start-up")
    start = _startup(model, demo, cfg, amp)
    report(6, total, "cartesian")
    cart = _cartesian(cfg) if cfg["cartesian"] else {}
    report(7, total, "figures")
    figures = {"reproduction": _plot_reproduction(demo, rep, start, model, out_dir),
               "canonical": _plot_canonical(model, out_dir),
               "convergence": _plot_grid(grid, model, cycle, out_dir),
               "push_and_change": _plot_push_and_change(push, change, model.period_, out_dir)}
    report(total, total, "done")
    drop = ("out", "runs", "t", "y", "free")
    metrics: dict[str, Any] = {
        "period_true_s": float(cfg["period_s"]), "period_estimated_s": model.period_,
        "period_error_rel": abs(model.period_ / cfg["period_s"] - 1.0),
        "transient_true_s": float(cfg["transient_s"]),
        "transient_detected_s": float(model.transient_ends_[0]), "amplitude_m": amp,
        "gamma": model.gamma_, "fit_time_ms": fit_ms, "rollout_time_ms": rollout_ms,
        "n_samples": demo.n_steps,
    }
    for part in (rep, grid, push, change, start):
        metrics.update({k: v for k, v in part.items() if k not in drop})
    metrics["startup_rmse_learned_rel"] = rep["rmse_transient_rel"]
    metrics["startup_improvement_factor"] = (start["startup_rmse_rhythmic_rel"]
                                             / max(rep["rmse_transient_rel"], 1e-300))
    metrics.update(cart)
    series = {"reproduction": {
        "title": "Wiping from rest: demonstration, learned DMP, standard rhythmic DMP",
        "xlabel": "time (s)", "ylabel": "position (m)",
        "caption": "x and y over time: the demonstration, the transient-rhythmic DMP's rollout "
                   "(dashed) and the standard rhythmic DMP started from the same rest state; "
                   "zoom into the first seconds to see the start-up.",
        "traces": (time_traces(demo.t, demo.y, ["demonstration x", "demonstration y"])
                   + time_traces(rep["out"].t, rep["out"].y, ["learned DMP x", "learned DMP y"],
                                 dash=True)
                   + time_traces(start["out"].t, start["out"].y,
                                 ["rhythmic DMP x", "rhythmic DMP y"]))}}
    return ScenarioResult(metrics=metrics, figures=figures, series=series)
