"""Gait: periodic and transient DMPs and database transitions on DeepMimic's motion capture.

Real motion no one here recorded: the DeepMimic reference clips pybullet ships (Peng et al.
2018; :mod:`motorbase.datasets.deepmimic`, extra ``data``). Three parts:

1. **Periodic** (Ijspeert et al. 2013 rhythmic DMP; Ude et al. 2014 orientation): each cyclic
   clip of ``periodic.clips`` (walk, run, the walker's straight walk) is played ``n_cycles`` times
   (:func:`~motorbase.datasets.deepmimic.repeat_cycle`, root position with the mean forward
   velocity removed) and every joint of ``periodic.joints`` gets a
   :class:`~motorbase.PeriodicCartesianDMP` over ``[root position (m), joint quaternion]``
   with period = the clip's cycle; the hinges (knees, elbows) one :class:`~motorbase.RhythmicDMP`.
   ``n_basis`` is below the frames per cycle (walk 38, run 24), so the DMP compresses, it
   does not interpolate. Metrics: reproduction error at the key frames, ``*_deg`` (rotation
   angle between reproduced and recorded quaternions; hinge angle error) and ``*_m`` (root).
   What a robot would execute: the same rollout with ``limits=`` the limits derived from the
   recording itself (:meth:`~motorbase.Limits.from_demonstrations`, ``limit_factor`` 1.5,
   orientations through :func:`~motorbase.core.limits.pose_view`); ``time_scale`` is the
   period stretch that needed, ``worst_limit`` the bound that set it.
2. **Transient** (:class:`~motorbase.TransientRhythmicDMP`, Ernesti et al. 2012): no shipped
   clip starts from rest and settles into a gait (walk and run are single cycles, the
   get-ups end standing but stop there), so the start-up is *constructed*, and said so: the
   standing posture at the end of ``humanoid3d_getup_facedown`` blended into the repeated walk
   with a minimum-jerk ramp ``s(t) = 10 u^3 - 15 u^4 + 6 u^5``, ``u = t / T_ramp``,
   ``y(t) = y_rest + s(t) (y_walk(t) - y_rest)``, which starts at rest
   (``y'(0) = y''(0) = 0``), in the Euclidean joint vector of
   :func:`~motorbase.datasets.deepmimic.joint_vector` (pelvis height m, rotation vectors and
   knee angles rad). Metrics: error during the ramp and on the steady cycles (deg, m).
3. **Database** (Denisa & Ude 2015 search + jerk-minimal join): the 15 ``humanoid3d`` clips,
   as lower-body joint vectors resampled to ``database.dt``, in a
   :class:`~motorbase.database.MotionStore`; :func:`~motorbase.database.build_index` builds the
   tree and graphs and derives the limits (:meth:`~motorbase.Limits.from_demonstrations`:
   bounding box + ``margin``, peak velocity / acceleration / jerk x ``speed_factor``). For each
   ordered pair (a, b) of ``database.transitions`` (``"all"``: 210),
   :func:`~motorbase.database.synthesize` makes a new rest-to-rest movement from a's last frame
   to b's first frame within those limits (or refuses it); the primitive's rollout is
   stretched to meet them too. ``database.random_queries`` more (seeded) go from a random
   frame of a random clip to a random frame of another (``random_*`` metrics). Each query is
   answered or refused (the error type is counted). The peak speed ratio of an answered one is ``max_d max_t |v_d(t)| / vmax_d``
   with ``vmax_d`` the demonstrations' peak speed in dimension d (rad/s, m/s); it is
   computed here from the velocities, independently of the limit code.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..core.limits import Limits, pose_view
from ..core.quaternion import quat_from_rotvec, rotation_angle
from ..core.trajectory import Trajectory
from ..datasets import deepmimic
from ..errors import InfeasibleMovementError
from ..primitives import PeriodicCartesianDMP, RhythmicDMP, TransientRhythmicDMP
from ._base import ProgressCallback, ScenarioResult, Target, merge_config
from ._gait_database import run_transitions, transition_metrics

__all__ = [
    "DEFAULT_CONFIG",
    "HEADLINE",
    "SMALL_CONFIG",
    "TARGETS",
    "TITLE",
    "joint_angle_errors",
    "run",
    "start_up_demo", "ABOUT", "CAPTIONS"]

TITLE = "Gait: periodic / transient DMPs and new transitions on DeepMimic motion capture"
HEADLINE = ["periodic_rms_deg_max", "transient_steady_rms_deg", "transitions_answered",
            "transitions_refused", "random_answered", "peak_speed_ratio_max"]

LOWER_BODY = ["right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle"]
QUATERNION_JOINTS = ["root", "chest", "neck", "right_hip", "right_ankle", "right_shoulder",
                     "left_hip", "left_ankle", "left_shoulder"]
HINGES = ["right_knee", "right_elbow", "left_knee", "left_elbow"]

DEFAULT_CONFIG: dict[str, Any] = {
    "periodic": {"clips": ["humanoid3d_walk", "humanoid3d_run", "walker/0walk_forward",
                           "laikago_walk"],
                 "joints": QUATERNION_JOINTS,
                 "hinges": HINGES, "n_cycles": 4, "n_basis": 20, "seam_frames": 2,
                 "limit_factor": 1.5, "limit_margin": 0.1},
    "transient": {"rest_clip": "humanoid3d_getup_facedown", "cycle_clip": "humanoid3d_walk",
                  "joints": LOWER_BODY, "ramp_cycles": 1.0, "n_cycles": 5,
                  "n_phase_basis": 25, "n_rings": 5, "limit_factor": 1.5, "limit_margin": 0.1},
    "database": {"joints": LOWER_BODY, "dt": 1.0 / 30.0, "transitions": "all",
                 "speed_factor": 1.5, "margin": 0.1, "random_queries": 100, "seed": 0},
}
SMALL_CONFIG: dict[str, Any] = {
    "periodic": {"clips": ["humanoid3d_walk", "humanoid3d_run"],
                 "joints": ["root", "right_hip", "right_ankle"], "n_cycles": 3},
    "transient": {"n_cycles": 4},
    "database": {"transitions": [["humanoid3d_walk", "humanoid3d_run"],
                                 ["humanoid3d_run", "humanoid3d_walk"],
                                 ["humanoid3d_getup_facedown", "humanoid3d_walk"],
                                 ["humanoid3d_walk", "humanoid3d_dance_a"],
                                 ["humanoid3d_crawl", "humanoid3d_getup_faceup"]],
                 "random_queries": 10},
}

TARGETS = [
    Target("periodic_rms_deg_max", "<=", 3.0, "issue 11 (bound set by this scenario)",
           "periodic Cartesian / rhythmic DMPs (min(20, frames - 4) kernels per cycle) "
           "reproduce every walk / run / trot joint to 3 deg RMS, the clips' loop seams (up to "
           "29 deg) included"),
    Target("periodic_off_seam_rms_deg_max", "<=", 2.0, "issue 11 (bound set by this scenario)",
           "the same away from the loop seam (2 frames either side)"),
    Target("periodic_root_rms_m_max", "<=", 0.005, "issue 11 (bound set by this scenario)",
           "root position (forward drift removed) reproduced to 5 mm RMS"),
    Target("periodic_outside_limits", "==", 0, "issue 11",
           "every periodic rollout, run with limits=, respects the limits derived from its "
           "own recording (factor 1.5; the period is stretched where needed)"),
    Target("transient_within_limits", "==", 1, "issue 11",
           "the transient rollout, run with limits=, respects its recording's derived limits"),
    Target("transient_ramp_rms_deg", "<=", 2.0, "issue 11 (bound set by this scenario)",
           "transient DMP follows the constructed start-up from rest to 2 deg RMS"),
    Target("transient_steady_rms_deg", "<=", 2.0, "issue 11 (bound set by this scenario)",
           "transient DMP settles onto the walk cycle to 2 deg RMS"),
    Target("queries_unexplained", "==", 0, "issue 11",
           "every database query (clip-end transitions and random frame pairs) is answered or "
           "refused with a motorbase error"),
    Target("queries_outside_limits", "==", 0, "issue 11",
           "no answered query (joined path or primitive rollout) breaks the derived limits"),
    Target("peak_speed_ratio_max", "<=", 1.5, "issue 11",
           "no new movement from the database is faster than the stated factor 1.5 x the "
           "demonstrations' peak speed in any joint"),
]


# ----------------------------------------------------------------------------- errors
ABOUT = (
    "Real motion capture no one here recorded: the DeepMimic reference clips pybullet ships "
    "(Peng et al. 2018). Periodic Cartesian / quaternion DMPs reproduce walking and running per "
    "joint (errors in degrees and metres), each rollout checked against limits derived from the "
    "clip itself; a transient DMP (Ernesti et al. 2012) learns a constructed start-up from "
    "standing into the walk (no shipped clip starts from rest); and a motion database of the "
    "15 humanoid clips is searched for new transitions between them (Denisa & Ude 2015), every "
    "answer within the database's derived limits or refused with a named error.")
CAPTIONS = {
    "periodic": "Recorded (black) and reproduced (colour) joint angles over two cycles of walk "
                "and run (deg vs s).",
    "transient": "The constructed start-up from standing into the walk and the transient DMP's "
                 "reproduction (deg, m vs s).",
    "transitions": "New transitions between clips found in the database: peak speed relative to "
                   "the demonstrations' and which were answered or refused.",
}

def joint_angle_errors(a: np.ndarray, b: np.ndarray, joints: dict[str, list[Any]]
                       ) -> dict[str, np.ndarray]:
    """Per-sample error of each joint of a joint vector (:func:`deepmimic.joint_vector`).

    Rotation vectors: the rotation angle between ``exp(a/2)`` and ``exp(b/2)`` (deg);
    hinges: ``|a - b|`` (deg); the root height ``|a - b|`` (m).
    """
    out = {}
    for name, (start, stop, kind) in joints.items():
        if kind == "rotvec":
            out[name] = np.degrees(rotation_angle(quat_from_rotvec(a[:, start:stop]),
                                                  quat_from_rotvec(b[:, start:stop])))
        elif kind == "hinge":
            out[name] = np.degrees(np.abs(a[:, start] - b[:, start]))
        else:
            out[name] = np.abs(a[:, start] - b[:, start])
    return out


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


# --------------------------------------------------------------------------- periodic
def _executable(rollout: Any, demo: Trajectory, cfg: dict[str, Any], view: Any = None
                ) -> dict[str, Any]:
    """Run ``rollout(limits)`` within the limits derived from the demonstration it reproduces.

    ``Limits.from_demonstrations([view(demo)], factor, margin)`` (``view``: what the limits
    see, :func:`~motorbase.core.limits.pose_view` for poses); the primitive stretches its
    period by ``k`` where it would break them. Returns ``k`` (``time_scale``), the kind of
    bound that set it (``worst_limit``: the largest ratio of the unstretched rollout,
    ``None`` if within) and whether the stretched rollout passes :meth:`Limits.check`; a
    rollout refused with :class:`~motorbase.errors.InfeasibleMovementError` (a workspace
    violation) gets ``refused`` = the limit and no ``time_scale``.
    """
    view = view or (lambda tr: tr)
    limits = Limits.from_demonstrations([view(demo)], factor=cfg["limit_factor"],
                                        margin=cfg["limit_margin"])
    first = limits.check(view(rollout(None)))
    worst = None if first.ok else first.worst()
    try:
        out = rollout(limits)
    except InfeasibleMovementError as exc:          # e.g. the box: no stretch repairs it
        return {"time_scale": None, "worst_limit": worst, "within_limits": None,
                "refused": exc.limit}
    return {"time_scale": float(out.meta.get("time_scale", 1.0)), "worst_limit": worst,
            "within_limits": bool(limits.check(view(out)).ok), "refused": None}


def _periodic_clip(name: str, cfg: dict[str, Any]) -> dict[str, Any]:
    """Fit one PeriodicCartesianDMP per joint and one RhythmicDMP for the hinges.

    Humanoid clips: the joints and hinges of ``cfg``; laikago: the root and its 12 hinges.
    Kernels: ``min(n_basis, frames per cycle - 4)``, so the fit compresses every clip.
    """
    clip = deepmimic.load_clip(name)
    demo = deepmimic.repeat_cycle(clip, cfg["n_cycles"])
    period = demo.meta["period_s"]
    frames = clip.n_steps - 1
    n_basis = min(cfg["n_basis"], frames - 4)
    if clip.meta["skeleton"] == "laikago":
        joint_names = ["root"]
        hinges = [j for j, (_, _, kind) in clip.meta["joints"].items() if kind == "hinge"]
    else:
        joint_names, hinges = list(cfg["joints"]), list(cfg["hinges"])
    root = deepmimic.joint_values(demo, "root_position")
    joints: dict[str, Any] = {}
    start = time.perf_counter()
    for joint in joint_names:
        pose = Trajectory(demo.t, np.column_stack([root, deepmimic.joint_values(demo, joint)]))
        dmp = PeriodicCartesianDMP("rhythmic", {"n_basis": n_basis}).fit(pose, period=period)
        out = dmp.rollout(duration=demo.duration, dt=demo.dt)
        executable = _executable(lambda lim, d=dmp: d.rollout(duration=demo.duration,
                                                                dt=demo.dt, limits=lim),
                                 pose, cfg, lambda tr: pose_view(tr, 3))
        n = min(out.n_steps, demo.n_steps)
        deg = np.degrees(rotation_angle(out.y[:n, 3:], pose.y[:n, 3:]))
        metres = np.linalg.norm(out.y[:n, :3] - root[:n], axis=1)
        joints[joint] = {"deg": deg, "m": metres, "rollout": out, "demo": pose, **executable}
    hinge_demo = Trajectory(demo.t, np.column_stack([deepmimic.joint_values(demo, h)
                                                     for h in hinges]))
    hinge_dmp = RhythmicDMP(n_basis=n_basis).fit(hinge_demo, period=period)
    hinge_out = hinge_dmp.rollout(duration=demo.duration, dt=demo.dt)
    hinge_exec = _executable(lambda lim: hinge_dmp.rollout(duration=demo.duration, dt=demo.dt,
                                                           limits=lim), hinge_demo, cfg)
    n = min(hinge_out.n_steps, demo.n_steps)
    hinge_deg = np.degrees(np.abs(hinge_out.y[:n] - hinge_demo.y[:n]))
    fit_s = time.perf_counter() - start
    phase = np.arange(demo.n_steps) % frames
    off_seam = np.minimum(phase, frames - phase) > cfg["seam_frames"]
    closure = {j: float(np.degrees(rotation_angle(deepmimic.joint_values(clip, j)[0],
                                                  deepmimic.joint_values(clip, j)[-1])))
               for j in joint_names}
    return {"name": name, "period": period, "joints": joints, "hinges": hinge_deg,
            "hinge_names": hinges, "n_basis": n_basis, "up": "xyz".index(clip.meta["up_axis"]),
            "hinge_rollout": hinge_out, "hinge_demo": hinge_demo, "fit_s": fit_s,
            "hinge_exec": hinge_exec,
            "closure_deg": closure, "frames_per_cycle": frames, "off_seam": off_seam,
            "speed": float(np.linalg.norm(demo.meta["drift_m_per_s"]))}


def _periodic_metrics(fits: list[dict[str, Any]], cfg: dict[str, Any]) -> dict[str, Any]:
    per_clip = {}
    for f in fits:
        short = f["name"].replace("humanoid3d_", "")
        per_clip[short] = {
            "period_s": f["period"], "frames_per_cycle": f["frames_per_cycle"],
            "forward_speed_m_per_s": f["speed"],
            "rms_deg": {j: _rms(v["deg"]) for j, v in f["joints"].items()},
            "max_deg": {j: float(v["deg"].max()) for j, v in f["joints"].items()},
            "off_seam_rms_deg": {j: _rms(v["deg"][f["off_seam"][:v["deg"].size]])
                                 for j, v in f["joints"].items()},
            "hinge_rms_deg": dict(zip(f["hinge_names"],
                                      np.sqrt(np.mean(f["hinges"] ** 2, axis=0)).tolist())),
            "n_basis": f["n_basis"],
            "root_rms_m": max(_rms(v["m"]) for v in f["joints"].values()),
            "time_scale": {**{j: v["time_scale"] for j, v in f["joints"].items()},
                           "hinges": f["hinge_exec"]["time_scale"]},
            "worst_limit": {**{j: v["worst_limit"] for j, v in f["joints"].items()},
                            "hinges": f["hinge_exec"]["worst_limit"]},
            "loop_closure_deg": f["closure_deg"], "fit_time_s": f["fit_s"]}
    rms = [v for c in per_clip.values()
           for v in (*c["rms_deg"].values(), *c["hinge_rms_deg"].values())]
    off = [v for c in per_clip.values() for v in c["off_seam_rms_deg"].values()]
    executed = [v for f in fits for v in (*f["joints"].values(), f["hinge_exec"])]
    stretches = [float(v["time_scale"]) for v in executed if v["time_scale"] is not None]
    return {"periodic": per_clip, "periodic_rms_deg_max": float(max(rms)),
            "periodic_off_seam_rms_deg_max": float(max(off)),
            "periodic_rms_deg_mean": float(np.mean(rms)),
            "periodic_max_deg": float(max(max(c["max_deg"].values()) for c in per_clip.values())),
            "periodic_root_rms_m_max": float(max(c["root_rms_m"] for c in per_clip.values())),
            "periodic_time_scale_max": max(stretches) if stretches else None,
            "periodic_outside_limits": sum(v["within_limits"] is False for v in executed),
            "periodic_refused": {f"{f['name']}:{j}": v["refused"] for f in fits
                                 for j, v in (*f["joints"].items(), ("hinges", f["hinge_exec"]))
                                 if v["refused"]},
            "periodic_n_basis_max": cfg["n_basis"]}


# -------------------------------------------------------------------------- transient
def start_up_demo(rest: np.ndarray, cycle: Trajectory, ramp_s: float) -> Trajectory:
    """``y(t) = rest + s(t) (cycle(t) - rest)``, minimum-jerk ramp ``s`` over ``ramp_s`` s.

    ``s(u) = 10 u^3 - 15 u^4 + 6 u^5`` (Flash & Hogan 1985), ``u = min(t / ramp_s, 1)``: the
    result starts at ``rest`` with zero velocity and acceleration and equals ``cycle`` after
    the ramp. ``rest`` shape (D,), ``cycle`` (T, D).
    """
    u = np.clip((cycle.t - cycle.t[0]) / ramp_s, 0.0, 1.0)[:, None]
    s = u**3 * (10.0 - 15.0 * u + 6.0 * u**2)
    return Trajectory(cycle.t, rest + s * (cycle.y - rest), meta=dict(cycle.meta))


def start_speeds() -> dict[str, dict[str, float]]:
    """Speeds over the first frame step of every humanoid clip: is any of them at rest?

    ``joints_deg_per_s``: the largest ``|r_1 - r_0| / (t_1 - t_0)`` over all coordinates of
    all joints but the root (:func:`deepmimic.joint_vector`: rotation vectors, hinges);
    ``root_m_per_s``: ``|p_1 - p_0| / (t_1 - t_0)`` of the root position.
    """
    out = {}
    for name in deepmimic.clip_names("humanoid3d"):
        clip = deepmimic.load_clip(name)
        joints = [j for j, (_, _, kind) in clip.meta["joints"].items()
                  if kind != "position" and j != "root"]
        vec = deepmimic.joint_vector(clip, joints, height=False)
        step = clip.t[1] - clip.t[0]
        out[name] = {"joints_deg_per_s": float(np.degrees(np.max(np.abs(vec.y[1] - vec.y[0])))
                                               / step),
                     "root_m_per_s": float(np.linalg.norm(clip.y[1, :3] - clip.y[0, :3]) / step)}
    return out


def _transient(cfg: dict[str, Any]) -> dict[str, Any]:
    rest_clip = deepmimic.joint_vector(deepmimic.load_clip(cfg["rest_clip"]), cfg["joints"])
    walk = deepmimic.repeat_cycle(deepmimic.load_clip(cfg["cycle_clip"]), cfg["n_cycles"])
    period = walk.meta["period_s"]
    ramp = cfg["ramp_cycles"] * period
    demo = start_up_demo(rest_clip.y[-1], deepmimic.joint_vector(walk, cfg["joints"]), ramp)
    start = time.perf_counter()
    dmp = TransientRhythmicDMP(n_phase_basis=cfg["n_phase_basis"], n_rings=cfg["n_rings"]
                               ).fit(demo, period=period, transient_ends=ramp)
    out = dmp.rollout(duration=demo.duration, dt=demo.dt)
    fit_s = time.perf_counter() - start
    executable = _executable(lambda lim: dmp.rollout(duration=demo.duration, dt=demo.dt,
                                                     limits=lim), demo, cfg)
    n = min(out.n_steps, demo.n_steps)
    errors = joint_angle_errors(out.y[:n], demo.y[:n], demo.meta["joints"])
    in_ramp = demo.t[:n] < ramp
    angles = np.column_stack([e for j, e in errors.items() if j != "root_height"])
    return {"demo": demo, "rollout": out, "ramp": ramp, "period": period, "fit_s": fit_s,
            "metrics": {
                "transient_rest_clip": cfg["rest_clip"], "transient_cycle_clip": cfg["cycle_clip"],
                "clip_start_speeds": start_speeds(),
                "transient_constructed": True, "transient_ramp_s": ramp,
                "transient_ramp_rms_deg": _rms(angles[in_ramp]),
                "transient_steady_rms_deg": _rms(angles[~in_ramp]),
                "transient_max_deg": float(angles.max()),
                "transient_height_rms_m": _rms(errors["root_height"]),
                "transient_start_speed_rad_per_s": float(np.max(np.abs(out.yd[0, 1:]))),
                "transient_demo_start_speed_rad_per_s": float(np.max(np.abs(demo.yd[0, 1:]))),
                "transient_fit_time_s": fit_s,
                "transient_time_scale": executable["time_scale"],
                "transient_worst_limit": executable["worst_limit"],
                "transient_within_limits": executable["within_limits"],
                "transient_refused": executable["refused"],
                "transient_rms_deg_by_joint": {j: _rms(e) for j, e in errors.items()
                                               if j != "root_height"}}}


# -------------------------------------------------------------------------------- run
def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the gait scenario; write ``periodic.png``, ``transient.png``, ``transitions.png``.

    Parameters
    ----------
    config : dict, optional
        Overrides of :data:`DEFAULT_CONFIG` (sections ``periodic``, ``transient``, ``database``).
    out_dir : Path
        Folder for the figures (created).
    progress : callable, optional
        ``progress(done, total, what)``.

    Raises
    ------
    MissingExtraError
        Without pybullet (extra ``data``), which ships the clips.
    """
    from . import _gait_figures as figures

    cfg = merge_config(DEFAULT_CONFIG, config, where="gait")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    report = progress or (lambda done, total, what: None)
    deepmimic.motions_dir()                               # MissingExtraError first
    report(0, 4, "periodic DMPs")
    fits = [_periodic_clip(name, cfg["periodic"]) for name in cfg["periodic"]["clips"]]
    metrics = _periodic_metrics(fits, cfg["periodic"])
    report(1, 4, "transient DMP")
    transient = _transient(cfg["transient"])
    metrics.update(transient["metrics"])
    report(2, 4, "database transitions")
    with tempfile.TemporaryDirectory() as work:
        db = run_transitions(cfg["database"], Path(work), lambda d, t, w: report(2, 4, w))
    metrics.update(transition_metrics(db, cfg["database"]))
    report(3, 4, "figures")
    figs = {"periodic": figures.plot_periodic(fits, out_dir),
            "transient": figures.plot_transient(transient, out_dir),
            "transitions": figures.plot_transitions(db, cfg["database"], out_dir)}
    report(4, 4, "done")
    return ScenarioResult(metrics=metrics, figures=figs)
