"""ILC: coupling terms learned by iterative learning control (Gams et al. 2014, T-RO 30(4)).

Five experiments on the point-mass arms of :mod:`motorbase.sim.point_mass`,
and, when the ``sim`` extra is installed, the force and box tasks on two LWR 4-like arms in
MuJoCo (:mod:`motorbase.sim.mujoco_arms`):

(a) ``wipe`` -- a wiping stroke over a table whose height and tilt differ from the demonstration's
    (unknown to the DMP); a phase-indexed coupling learns the desired 10 N contact force
    (:class:`~motorbase.coupling.ContactForceError`, same-trial force feedback during learning);
(b) ``bimanual`` -- two arms carry a box (stiff spring) while the leader's goal changes during
    the movement; the follower learns to keep the relative position (lf = (0, 1));
(c) the learned force coupling replayed with the force sensor (and its feedback) switched off;
(d) the learned coupling replayed at ``tau_scales`` times the learned duration;
(e) ``obstacle`` -- the leader avoids an obstacle with a potential field; the follower learns
    to follow the detour at the demonstrated distance.

Metrics (units in the names): per-iteration RMS errors, reduction, monotonicity, the lifted
check of each learning run (method, ``rho``, ``||T||_2`` and whether that promises monotone
convergence; whether the loop is shift invariant; the best repetition, the last over the best,
and how far the measured errors were from the lifted model's predictions:
``*_check_*``, ``*_best_iteration``, ``*_final_over_best``, ``*_model_mismatch_max``), replay ratios (RMS over the learned residual), a deliberately
too-large gain (``unstable_gain``) and whether the check flagged it before running, leader
exactness, and wall times (``time_s_*``) of every part.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .. import viz
from ..agents.potential_field import PotentialField, Sphere
from ..coupling.errors_sources import ContactForceError, RelativePositionError
from ..coupling.ilc import ILC, ILCConvergenceWarning, lifted_matrix
from ..coupling.plants import CoupledArmsPlant, GoalChange
from ..core.trajectory import Trajectory
from ..errors import MissingExtraError, ParameterError
from ..primitives import DMP
from ..sim.point_mass import BoxSpring, PointMassArms, Surface
from ._base import ProgressCallback, ScenarioResult, Target, merge_config

__all__ = ["TARGETS", "ABOUT", "CAPTIONS", "run", "DEFAULT_CONFIG", "SMALL_CONFIG", "TITLE", "wipe_task", "bimanual_task",
           "obstacle_task", "mujoco_wipe_task", "mujoco_box_task"]

TITLE = "ILC coupling: contact force, bimanual box, sensorless and time-scaled replay, obstacle"

TARGETS = [
    Target("wipe_force_reduction_pct", ">=", 90.0, "issue 6 (Gams et al. 2014, T-RO 30(4))",
           "RMS contact-force error reduced within 10 repetitions"),
    Target("wipe_monotone_after_first", "==", 1, "issue 6 (Gams et al. 2014)",
           "force error non-increasing after the first repetition (1 = yes)"),
    Target("replay_no_sensor_ratio", "<=", 2.0, "issue 6 (Gams et al. 2014)",
           "replay without the force sensor, RMS over the learned residual"),
    Target("bimanual_rel_rms_mm_final", "<", 1.0, "issue 6 (Gams et al. 2014)",
           "relative position of the two arms after convergence"),
    Target("bimanual_leader_reference_change_m", "==", 0.0, "issue 6",
           "leader/follower (0, 1): the leader's trajectory is exactly its uncoupled DMP"),
    Target("unstable_gain_detected_before_run", "==", 1, "issue 6 (lifted-system check)",
           "a gain outside the convergence region is flagged before the run (1 = yes)"),
]
ABOUT = (
    "Reproduces the coupling terms learned by iterative learning control of Gams et al. (2014): "
    "a phase-indexed term added to a DMP is learned over repetitions so that a desired contact "
    "force (10 N on a table of unknown height and tilt) or a relative position of two arms is "
    "reached. The experiments run on point-mass arms and, with the sim extra, on two arms in "
    "MuJoCo. Ratios compare an RMS error with the learned residual (1 = as good as during "
    "learning). Figures: the RMS error over repetitions for each task, the force profiles of "
    "the wiping task, the paths of the two-arm tasks, and MuJoCo frames.")
CAPTIONS = {
    "learning": "RMS error over ILC repetitions: contact force (N), bimanual and obstacle "
                "relative position (mm).",
    "wipe": "Normal force (N) over time and tool height (mm) along the table, before and after "
            "learning.",
    "pairs": "Leader and follower paths (m) of the bimanual box and the obstacle tasks.",
    "mujoco_frames": "Rendered frames of the MuJoCo two-arm scene.",
}

DEFAULT_CONFIG: dict[str, Any] = {
    "dt": 0.005, "tau": 2.0, "iterations": 10, "n_basis": 40,
    "arm": {"mass": 2.0, "stiffness": 2000.0},
    "wipe": {"surface_offset_m": 0.004, "tilt_deg": 2.0, "stiffness": 5000.0, "force_n": 10.0,
             "penetration_m": 0.007, "gain": 1.0, "feedback": 0.5, "cutoff_hz": 5.0, "lead": 1,
             "mode": "velocity+acceleration", "unstable_gain": 4.0},
    "replay": {"tau_scales": [1.5, 0.7]},
    "bimanual": {"separation_m": 0.3, "box_stiffness": 2000.0, "goal_shift_m": [0.05, 0.0, 0.06],
                 "switch_time_s": 0.6, "lf": [0.0, 1.0], "gain": 1.0, "cutoff_hz": 5.0},
    "obstacle": {"center": [0.25, -0.02, 0.0], "radius": 0.05, "strength": 1.0, "width": 0.04,
                 "separation_m": 0.25, "gain": 1.0, "cutoff_hz": 5.0},
    "mujoco": {"enabled": "auto", "iterations": 8, "render": True, "dt": 0.004,
               "table_offset_m": 0.004, "gain": 0.8, "box_gain": 0.5, "forgetting": 0.99,
               "goal_shift_m": [0.04, 0.0, 0.04], "friction_cone": "elliptic"},
}
SMALL_CONFIG: dict[str, Any] = {**DEFAULT_CONFIG,
                                "mujoco": {**DEFAULT_CONFIG["mujoco"], "enabled": False}}


def _mj(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk ramp 0 -> 1 on [0, 1], clipped outside."""
    u = np.clip(u, 0.0, 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.nanmean(np.asarray(e) ** 2)))


def _fit(t: np.ndarray, y: np.ndarray, n_basis: int) -> DMP:
    return DMP.preset("jsi", n_basis=n_basis).fit(Trajectory(t, y))


def _grid(cfg: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    t = cfg["dt"] * np.arange(int(round(cfg["tau"] / cfg["dt"])) + 1)
    return t, t / cfg["tau"]


def _learn(ilc: ILC, plant: Any, n: int, **kwargs: Any) -> tuple[Any, float]:
    start = time.perf_counter()
    history = ilc.learn(plant, n, **kwargs)
    return history, time.perf_counter() - start


def _monotone(rms: np.ndarray) -> bool:
    return bool(np.all(np.diff(rms[1:]) <= 1e-12 * rms[0]))


def _learning_metrics(prefix: str, history: Any, time_invariant: bool | None = None
                      ) -> dict[str, Any]:
    """What the lifted check claimed and what the repetitions did (``prefix_...``).

    ``check_monotone``: ``||T||_2 < 1`` of the lifted model; ``monotone``: the measured RMS
    never grew; ``best_iteration`` / ``final_over_best``: where the error was smallest and how
    the last repetition compares; ``model_mismatch_max``: the largest distance of a measured
    error from the model's prediction, relative to the first error (``ILCHistory``).
    """
    report = history.report
    mismatch = history.model_mismatch
    out = {f"{prefix}_check_method": report.method,
           f"{prefix}_check_spectral_radius": report.spectral_radius,
           f"{prefix}_check_norm_bound": report.norm_bound,
           f"{prefix}_check_monotone": report.monotone,
           f"{prefix}_monotone": history.monotone,
           f"{prefix}_best_iteration": history.best_iteration,
           f"{prefix}_final_over_best": history.final_over_best,
           f"{prefix}_model_mismatch_max": (float(np.nanmax(mismatch)) if mismatch is not None
                                            else float("nan"))}
    if time_invariant is not None:
        out[f"{prefix}_time_invariant"] = bool(time_invariant)
    return out


# ----------------------------------------------------------------- (a), (c), (d)
def wipe_stroke(t: np.ndarray, s: np.ndarray, top: float, penetration: float, x0: float = 0.0,
                y0: float = 0.0, length: float = 0.3, lift: float = 0.05) -> np.ndarray:
    """Wiping demonstration (T, 3): descend, wipe ``length`` along x at ``top - penetration``."""
    x = x0 + length * _mj((s - 0.15) / 0.7)
    z = top + lift - (lift + penetration) * (_mj(s / 0.25) - _mj((s - 0.8) / 0.2))
    return np.c_[x, np.full_like(x, y0), z]


def force_profile(force: float, alpha_x: float):
    """Desired normal force F_d(phase) (N): ``force`` while wiping, smooth ramps in and out."""
    def fd(phase: np.ndarray) -> np.ndarray:
        u = -np.log(np.asarray(phase)) / alpha_x          # normalised time t / tau
        return force * (_mj((u - 0.25) / 0.1) - _mj((u - 0.75) / 0.08))
    return fd


def wipe_task(cfg: dict[str, Any]) -> dict[str, Any]:
    """(a) learn the contact force, (c) replay without the sensor, (d) replay at other tau."""
    w, arm = cfg["wipe"], cfg["arm"]
    t, s = _grid(cfg)
    dmp = _fit(t, wipe_stroke(t, s, 0.0, w["penetration_m"]), cfg["n_basis"])
    tilt = np.radians(w["tilt_deg"])
    surface = Surface([0.0, 0.0, w["surface_offset_m"]], [np.sin(tilt), 0.0, np.cos(tilt)],
                      w["stiffness"])
    env = PointMassArms(1, 3, arm["mass"], arm["stiffness"], dt=cfg["dt"], surfaces=[surface])
    source = ContactForceError(force_profile(w["force_n"], dmp.phase_system.alpha_x))
    k_eff = arm["stiffness"] * w["stiffness"] / (arm["stiffness"] + w["stiffness"])
    base_gain = dmp.beta / k_eff                     # spec 5.3: L ~ beta_z / k (series stiffness)
    plant = CoupledArmsPlant([dmp], env, source, mode=w["mode"],
                             feedback_gain=w["feedback"] * base_gain)
    start = time.perf_counter()
    lifted = lifted_matrix(plant)
    lift_s = time.perf_counter() - start
    ilc = ILC.for_plant(plant, gain=w["gain"] * base_gain * (1 + w["feedback"]),
                        cutoff_hz=w["cutoff_hz"], lead=w["lead"], on_divergence="raise")
    history, learn_s = _learn(ilc, plant, cfg["iterations"], lifted=lifted)
    coupling = ilc.coupling_.copy()
    residual = float(history.rms[-1])
    start = time.perf_counter()
    first, last = plant.run(np.zeros_like(coupling)), plant.run(coupling)
    no_sensor = plant.run(coupling, feedback=False)
    scaled = {}
    for k in cfg["replay"]["tau_scales"]:
        other = plant.with_tau(float(k) * plant.tau)
        scaled[float(k)] = (other.run(coupling), other.run(coupling, feedback=False))
    replay_s = time.perf_counter() - start
    bad = ILC.for_plant(plant, gain=w["unstable_gain"] * base_gain * (1 + w["feedback"]),
                        cutoff_hz=None, on_divergence="raise")
    start = time.perf_counter()
    try:
        bad_report, detected = bad.check(lifted), False
        bad._verdict(bad_report)
    except ParameterError:
        detected = True
    check_s = time.perf_counter() - start
    return {"dmp": dmp, "plant": plant, "history": history, "coupling": coupling,
            "residual": residual, "first": first, "last": last, "no_sensor": no_sensor,
            "scaled": scaled, "bad_report": bad.report_, "bad_detected": detected,
            "times": {"lift": lift_s, "learn": learn_s, "replay": replay_s, "bad_check": check_s}}


# --------------------------------------------------------------------------- (b)
def bimanual_task(cfg: dict[str, Any], lf: Any = None) -> dict[str, Any]:
    """(b) two arms with a box; the leader's goal changes; the follower learns (lf)."""
    b, arm = cfg["bimanual"], cfg["arm"]
    t, s = _grid(cfg)
    leader = np.c_[0.4 * _mj(s), 0.0 * s, 0.1 * np.sin(np.pi * s)]
    offset = np.array([0.0, b["separation_m"], 0.0])
    dmps = [_fit(t, leader, cfg["n_basis"]), _fit(t, leader + offset, cfg["n_basis"])]
    env = PointMassArms(2, 3, arm["mass"], arm["stiffness"], dt=cfg["dt"],
                        box=BoxSpring(offset, b["box_stiffness"], damping=20.0))
    lf = b["lf"] if lf is None else lf
    source = RelativePositionError(offset, lf=lf)
    change = GoalChange(b["switch_time_s"], dmps[0].goal_ + np.asarray(b["goal_shift_m"]))
    plant = CoupledArmsPlant(dmps, env, source, mode="velocity+acceleration",
                             goal_changes=[change, None])
    dc = (arm["stiffness"] + 2 * b["box_stiffness"]) / arm["stiffness"]   # box shares the motion
    ilc = ILC.for_plant(plant, gain=b["gain"] * dmps[0].beta * dc, cutoff_hz=b["cutoff_hz"],
                        on_divergence="raise")
    history, learn_s = _learn(ilc, plant, cfg["iterations"])
    first, last = plant.run(np.zeros_like(ilc.coupling_)), plant.run(ilc.coupling_)
    tables = plant.tables(ilc.coupling_)
    return {"dmps": dmps, "plant": plant, "history": history, "first": first, "last": last,
            "coupling": ilc.coupling_.copy(), "tables": tables, "time": learn_s}


# --------------------------------------------------------------------------- (e)
def obstacle_task(cfg: dict[str, Any]) -> dict[str, Any]:
    """(e) the leader avoids an obstacle (potential field), the follower learns to follow."""
    o, arm = cfg["obstacle"], cfg["arm"]
    t, s = _grid(cfg)
    leader = np.c_[0.5 * _mj(s), 0.0 * s, 0.0 * s]
    offset = np.array([0.0, o["separation_m"], 0.0])
    dmps = [_fit(t, leader, cfg["n_basis"]), _fit(t, leader + offset, cfg["n_basis"])]
    field = PotentialField([Sphere(o["center"], o["radius"])], strength=o["strength"],
                           width=o["width"], tau=cfg["tau"])
    env = PointMassArms(2, 3, arm["mass"], arm["stiffness"], dt=cfg["dt"])
    plant = CoupledArmsPlant(dmps, env, RelativePositionError(offset, lf=(0.0, 1.0)),
                             mode="velocity+acceleration", extra_couplings=[field, None])
    ilc = ILC.for_plant(plant, gain=o["gain"] * dmps[0].beta, cutoff_hz=o["cutoff_hz"],
                        on_divergence="raise")
    history, learn_s = _learn(ilc, plant, cfg["iterations"])
    first, last = plant.run(np.zeros_like(ilc.coupling_)), plant.run(ilc.coupling_)
    clearance = float(field.distance(last.data["record"].position[0, :, 0]).min())
    return {"dmps": dmps, "plant": plant, "history": history, "first": first, "last": last,
            "field": field, "clearance": clearance, "time": learn_s}


# ------------------------------------------------------------------------ MuJoCo
def mujoco_wipe_task(cfg: dict[str, Any]) -> dict[str, Any]:
    """Force task on the MuJoCo arms: arm 0 wipes a table 4 mm higher, arm 1 holds still.

    No same-trial feedback; ``L = gain / P_dc`` from the measured impulse response. The contact
    slides on MuJoCo's elliptic friction cone (:mod:`motorbase.sim.mujoco_arms`: the pyramidal
    one makes the pad chatter at 52 Hz, which left the reduction at 86.4 %).
    """
    from ..sim.mujoco_arms import MujocoArms

    mc = cfg["mujoco"]
    t, s = _grid({**cfg, "dt": mc["dt"]})
    top = 0.30
    wipe = wipe_stroke(t, s, top, cfg["wipe"]["penetration_m"], x0=0.42, y0=-0.15, length=0.22)
    hold = np.tile([0.5, 0.25, 0.45], (t.size, 1))
    dmps = [_fit(t, wipe, cfg["n_basis"]), _fit(t, hold, cfg["n_basis"])]
    start = time.perf_counter()
    env = MujocoArms("wipe", table_height=top + mc["table_offset_m"], dt=mc["dt"],
                     friction_cone=mc["friction_cone"])
    source = ContactForceError(force_profile(cfg["wipe"]["force_n"], dmps[0].phase_system.alpha_x),
                               agent=0, n_agents=2)
    plant = CoupledArmsPlant(dmps, env, source, mode="velocity+acceleration")
    lifted = lifted_matrix(plant, method="toeplitz", at=t.size // 2)
    gain = mc["gain"] / float(lifted.dc_gain()[0, 0])
    ilc = ILC.for_plant(plant, gain=gain, cutoff_hz=cfg["wipe"]["cutoff_hz"])
    hist = ilc.learn(plant, mc["iterations"], lifted=lifted)
    replay = plant.run(ilc.coupling_, feedback=False)
    return {"history": hist, "gain": gain, "time": time.perf_counter() - start,
            "replay": replay, "first": plant.run(np.zeros_like(ilc.coupling_)),
            "time_invariant": plant.time_invariant}


def mujoco_box_task(cfg: dict[str, Any]) -> dict[str, Any]:
    """Box task on the MuJoCo arms: the leader's goal changes, the follower learns."""
    from ..sim.mujoco_arms import MujocoArms

    mc = cfg["mujoco"]
    t, s = _grid({**cfg, "dt": mc["dt"]})
    start = time.perf_counter()
    leader = np.c_[0.45 + 0.2 * _mj(s), np.full_like(s, -0.15), 0.35 + 0.1 * _mj(s)]
    offset = np.array([0.0, 0.3, 0.0])
    dmps = [_fit(t, leader, cfg["n_basis"]), _fit(t, leader + offset, cfg["n_basis"])]
    env = MujocoArms("box", dt=mc["dt"])
    change = GoalChange(0.3 * cfg["tau"], dmps[0].goal_ + np.asarray(mc["goal_shift_m"]))
    plant = CoupledArmsPlant(dmps, env, RelativePositionError(offset), goal_changes=[change, None],
                             mode="velocity+acceleration")
    lifted = lifted_matrix(plant, method="toeplitz", at=t.size // 4)
    # one scalar gain from the largest DC gain: the stiff box leaves the grasp axis ~unlearnable
    gain = mc["box_gain"] / float(np.abs(np.diag(lifted.dc_gain())).max())
    ilc = ILC.for_plant(plant, gain=gain, cutoff_hz=cfg["bimanual"]["cutoff_hz"],
                        forgetting=mc["forgetting"])
    hist = ilc.learn(plant, mc["iterations"], lifted=lifted)
    return {"history": hist, "gain": gain, "time": time.perf_counter() - start,
            "env": env, "plant": plant, "coupling": ilc.coupling_.copy(),
            "time_invariant": plant.time_invariant}


def mujoco_tasks(cfg: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Force and box tasks on the two MuJoCo arms (see :mod:`motorbase.sim.mujoco_arms`)."""
    from ..sim.mujoco_arms import import_mujoco

    mj = import_mujoco()
    out: dict[str, Any] = {"version": mj.__version__, "wipe": mujoco_wipe_task(cfg)}
    box = mujoco_box_task(cfg)
    out["box"] = {k: box[k] for k in ("history", "gain", "time", "time_invariant")}
    if cfg["mujoco"]["render"]:
        out["frames"] = _render(box["env"], box["plant"], box["coupling"])
    return out


def _render(env: Any, plant: Any, coupling: np.ndarray) -> list[np.ndarray]:
    """Offscreen frames of the learned box task (empty if no GL context)."""
    try:
        renderer = env.renderer()
    except Exception:                      # no EGL/OSMesa context: fall back to matplotlib
        return []
    ref_p, ref_v = plant.references(coupling[None])
    record = env.simulate(ref_p, ref_v, render_every=max(1, ref_p.shape[1] // 4),
                          renderer=renderer)
    renderer.close()
    return record.frames


# ----------------------------------------------------------------------- figures
def _plot_learning(parts: dict[str, Any], out_dir: Path) -> Path:
    fig, axes = viz.new_figure(1, 3, size=(13.5, 3.6), title="ILC: error over repetitions")
    specs = (("wipe", "force RMS (N)", 1.0), ("bimanual", "relative position RMS (mm)", 1e3),
             ("obstacle", "relative position RMS (mm)", 1e3))
    for ax, (name, label, scale) in zip(axes[0], specs):
        h = parts[name]["history"]
        ax.semilogy(np.arange(1, h.rms.size + 1), h.rms * scale, "o-", color=viz.PALETTE[0],
                    label="point mass")
        mj = parts.get("mujoco", {}).get({"wipe": "wipe", "bimanual": "box"}.get(name, ""))
        if mj:
            ax.semilogy(np.arange(1, mj["history"].rms.size + 1), mj["history"].rms * scale,
                        "s--", color=viz.PALETTE[1], label="MuJoCo LWR 4")
        ax.set_xlabel("repetition")
        ax.set_ylabel(label)
        ax.set_title(name, fontsize="medium")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="small")
    return viz.save_figure(fig, out_dir / "learning.png")


def _plot_wipe(res: dict[str, Any], out_dir: Path) -> Path:
    fig, axes = viz.new_figure(1, 2, size=(12, 3.8), title="(a), (c), (d) wiping with a "
                               "learned contact force")
    plant = res["plant"]
    ax = axes[0, 0]
    ax.plot(plant.t, plant.source.desired(plant.phase)[:, 0], "k", lw=2, label="desired")
    for key, label, color in (("first", "repetition 1", 1), ("last", "learned", 0),
                              ("no_sensor", "learned, sensor off", 2)):
        f = res[key].data["record"].contact_force[0, :, 0, 2]
        ax.plot(plant.t, f, color=viz.PALETTE[color], label=label, ls="--" if color == 2 else "-")
    for k, (rep, _) in res["scaled"].items():
        rec = rep.data["record"]
        ax.plot(rec.t / k, rec.contact_force[0, :, 0, 2], lw=1, alpha=0.8,
                label=f"learned at tau, run at {k:g} tau (time / {k:g})")
    ax.set_xlabel("time (s), scaled to the learned duration")
    ax.set_ylabel("normal force (N)")
    ax.legend(fontsize="x-small")
    ax.grid(alpha=0.3)
    ax = axes[0, 1]
    for key, label, color in (("first", "repetition 1", 1), ("last", "learned", 0)):
        rec = res[key].data["record"]
        ax.plot(rec.position[0, :, 0, 0], 1e3 * rec.position[0, :, 0, 2], color=viz.PALETTE[color],
                label=f"tool, {label}")
    ax.plot(plant.dmps[0].rollout().y[:, 0], 1e3 * plant.dmps[0].rollout().y[:, 2], "k:",
            label="demonstration (surface assumed at 0)")
    surf = plant.env.surfaces[0]
    xs = np.linspace(0, 0.35, 2)
    ax.plot(xs, 1e3 * (surf.point[2] - surf.normal[0] / surf.normal[2] * xs), color="0.4", lw=3,
            label="true surface")
    ax.set_ylim(-15, 60)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (mm)")
    ax.legend(fontsize="x-small")
    ax.grid(alpha=0.3)
    return viz.save_figure(fig, out_dir / "wipe.png")


def _plot_pairs(parts: dict[str, Any], out_dir: Path) -> Path:
    fig, axes = viz.new_figure(1, 2, size=(12, 4.2), title="(b) box carried with a changed "
                               "leader goal, (e) following a leader around an obstacle")
    for ax, name in zip(axes[0], ("bimanual", "obstacle")):
        res = parts[name]
        for key, ls in (("first", ":"), ("last", "-")):
            pos = res[key].data["record"].position[0]
            for a in range(2):
                ax.plot(pos[:, a, 0], pos[:, a, 1 if name == "obstacle" else 2], ls=ls,
                        color=viz.PALETTE[a], label=f"arm {a + 1} ({'leader' if a == 0 else 'follower'})"
                        f", {'repetition 1' if key == 'first' else 'learned'}")
        if name == "obstacle":
            c, r = res["field"].obstacles[0].center, res["field"].obstacles[0].radius
            ax.add_patch(__import__("matplotlib.patches", fromlist=["Circle"]).Circle(
                c[:2], r, color="0.6", alpha=0.6))
            ax.set_ylabel("y (m)")
        else:
            ax.set_ylabel("z (m)")
        ax.set_xlabel("x (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize="x-small")
        ax.grid(alpha=0.3)
    return viz.save_figure(fig, out_dir / "pairs.png")


def _save_frames(frames: list[np.ndarray], out_dir: Path) -> Path | None:
    if not frames:
        return None
    fig, axes = viz.new_figure(1, len(frames), size=(3.4 * len(frames), 2.9),
                               title="MuJoCo: two LWR 4 arms carrying the box (learned coupling)")
    for ax, frame in zip(axes[0], frames):
        ax.imshow(frame)
        ax.set_axis_off()
    return viz.save_figure(fig, out_dir / "mujoco_frames.png")


# ----------------------------------------------------------------------- metrics
def _metrics(parts: dict[str, Any], times: dict[str, float]) -> dict[str, Any]:
    w, b, o = parts["wipe"], parts["bimanual"], parts["obstacle"]
    h = w["history"]
    m: dict[str, Any] = {
        "wipe_force_rms_n": h.rms, "wipe_force_reduction_pct": 100 * h.reduction,
        "wipe_monotone_after_first": _monotone(h.rms), "wipe_learned_residual_n": w["residual"],
        "replay_no_sensor_rms_n": _rms(w["no_sensor"].error),
        "replay_no_sensor_ratio": _rms(w["no_sensor"].error) / w["residual"],
        "tau_scale_rms_ratio": {str(k): _rms(r.error) / w["residual"] for k, (r, _) in w["scaled"].items()},
        "tau_scale_rms_ratio_no_sensor": {str(k): _rms(r.error) / w["residual"]
                                          for k, (_, r) in w["scaled"].items()},
        "unstable_gain_factor": parts["cfg"]["wipe"]["unstable_gain"],
        "unstable_gain_spectral_radius": w["bad_report"].spectral_radius,
        "unstable_gain_detected_before_run": w["bad_detected"],
        "bimanual_rel_rms_mm": 1e3 * b["history"].rms,
        "bimanual_rel_rms_mm_final": 1e3 * float(b["history"].rms[-1]),
        "bimanual_check_norm_bound": b["history"].report.norm_bound,
        "bimanual_leader_reference_change_m": float(np.abs(
            b["last"].data["record"].reference[0, :, 0] - b["first"].data["record"].reference[0, :, 0]).max()),
        "obstacle_rel_rms_mm": 1e3 * o["history"].rms,
        "obstacle_rel_rms_mm_final": 1e3 * float(o["history"].rms[-1]),
        "obstacle_leader_clearance_m": o["clearance"],
    }
    m.update(_learning_metrics("wipe", h, w["plant"].time_invariant))
    m.update({f"time_s_{k}": v for k, v in times.items()})
    wt = w["times"]
    m["time_s_wipe_learning"] = wt["lift"] + wt["learn"]        # (a): lifted check + repetitions
    m["time_s_wipe_replays"] = wt["replay"]                     # (c) and (d)
    mj = parts.get("mujoco")
    if mj:
        m["mujoco_version"] = mj["version"]
        for task, scale, unit in (("wipe", 1.0, "n"), ("box", 1e3, "mm")):
            hist = mj[task]["history"]
            m[f"mujoco_{task}_rms_{unit}"] = hist.rms * scale
            m[f"mujoco_{task}_reduction_pct"] = 100 * hist.reduction
            m[f"mujoco_{task}_time_s"] = mj[task]["time"]
            m.update(_learning_metrics(f"mujoco_{task}", hist, mj[task]["time_invariant"]))
        m["mujoco_wipe_no_sensor_ratio"] = (_rms(mj["wipe"]["replay"].error)
                                            / float(mj["wipe"]["history"].rms[-1]))
        m["mujoco_rendered_frames"] = len(mj.get("frames", []))
    return m


def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the ILC scenario; figures ``learning``, ``wipe``, ``pairs`` (+ ``mujoco_frames``).

    Parameters
    ----------
    config : dict, optional
        Overrides of :data:`DEFAULT_CONFIG`. ``mujoco.enabled``: True, False or "auto" (run
        the MuJoCo part when the ``sim`` extra is installed).
    out_dir : Path
        Folder for the figures.
    progress : callable, optional
        ``progress(done, total, what)``.
    """
    cfg = merge_config(DEFAULT_CONFIG, config, where="ilc")
    if cfg["dt"] <= 0 or cfg["tau"] <= 10 * cfg["dt"] or int(cfg["iterations"]) < 2:
        raise ParameterError(f"ilc: need dt > 0, tau > 10 dt and iterations >= 2, got dt="
                             f"{cfg['dt']}, tau={cfg['tau']}, iterations={cfg['iterations']}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    report = progress or (lambda done, total, what: None)
    enabled = cfg["mujoco"]["enabled"]
    steps = [("wipe", wipe_task), ("bimanual", bimanual_task), ("obstacle", obstacle_task)]
    parts: dict[str, Any] = {"cfg": cfg}
    times: dict[str, float] = {}
    total = len(steps) + 2
    for i, (name, task) in enumerate(steps):
        report(i, total, name)
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ILCConvergenceWarning)
            parts[name] = task(cfg)
        times[name] = time.perf_counter() - start
    report(len(steps), total, "mujoco")
    if enabled:
        start = time.perf_counter()
        try:
            with warnings.catch_warnings():     # what they would say is in the metrics
                warnings.simplefilter("ignore", ILCConvergenceWarning)
                parts["mujoco"] = mujoco_tasks(cfg, out_dir)
            times["mujoco"] = time.perf_counter() - start
        except MissingExtraError:
            if enabled is True:
                raise
    report(len(steps) + 1, total, "figures")
    figures = {"learning": _plot_learning(parts, out_dir), "wipe": _plot_wipe(parts["wipe"], out_dir),
               "pairs": _plot_pairs(parts, out_dir)}
    frames = _save_frames(parts.get("mujoco", {}).get("frames", []), out_dir)
    if frames is not None:
        figures["mujoco_frames"] = frames
    report(total, total, "done")
    return ScenarioResult(metrics=_metrics(parts, times), figures=figures)
