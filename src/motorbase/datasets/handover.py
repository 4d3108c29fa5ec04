"""SYNTHETIC handover recordings (passer + receiver arms), and reading real paired motion capture.

**Everything :func:`make_handover_set` returns is synthetic** -- generated in code from the
model below (spec §3.6, Yamane, Revfi & Asfour 2013 reproduced in simulation); every clip's
``meta`` says ``"synthetic": True``. It is not a recording of people.

Geometry (metres, seconds; the *receiver frame*): origin at the receiver's right shoulder,
``x`` towards the passer, ``y`` to the receiver's left, ``z`` up. Both arms are two-link
chains (upper arm 0.33 m, forearm to palm 0.36 m); elbows come from analytic two-link IK
with the elbow pointing down and outwards.

Per recording (``dt`` = 0.01 s by default):

* **Passer** rests holding the object (``passer_start_s`` ~ U(0.5, 0.9) s), then moves its
  hand by a minimum-jerk reach (Flash & Hogan 1985, eq. 2) of object-dependent duration
  (0.8-1.5 s) and carrying arc (the object is lifted by ``arc sin(pi s)``) to a hand-over
  point drawn per clip, and holds there. Markers: shoulder, elbow, hand and one object
  marker at an object-specific offset from the hand, with a slow breathing sway.
* **Receiver** starts after a reaction delay ~ U(0.2, 0.4) s, reaches (minimum jerk, small
  arc) to the hand-over point plus an object-specific grasp offset, arriving with the
  passer (-0.05 to +0.1 s after it: the hands meet), pre-shapes the hand to an
  object-specific grasp aperture and wrist roll during the reach, and closes to the object
  width after arrival. Pose columns: hand xyz, elbow xyz, ``aperture`` (m), ``wrist_roll``
  (rad).
* Actions (for classification): ``"handover"``; ``"place"`` (the passer puts the object down
  at its side) and ``"show"`` (lifts it to eye height); the receiver stays at rest in both.
* White sensor noise: ``noise_m`` (default 3 mm) on passer markers, half of it on receiver
  markers, ``noise_m / 3`` on the aperture and ``10/3 rad/m x noise_m`` on the wrist roll.

:func:`read_paired_mocap` is the importer path for real data: one C3D or BVH file holding
both subjects (or one file per subject), split into the passer's markers expressed in the
receiver frame and the receiver's pose. Modules here use :mod:`motorbase.core` only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.trajectory import Trajectory
from ..errors import DatasetError, ParameterError

__all__ = ["ACTIONS", "OBJECTS", "PASSER_MARKERS", "RECEIVER_COLUMNS", "HandoverRecording",
           "ObjectSpec", "make_handover_set", "make_recording", "make_rest_clip",
           "noise_sigma", "passer_progress", "read_paired_mocap", "two_link_elbow"]

PASSER_MARKERS = ("shoulder", "elbow", "hand", "object")
RECEIVER_COLUMNS = ("hand_x", "hand_y", "hand_z", "elbow_x", "elbow_y", "elbow_z",
                    "aperture", "wrist_roll")
ACTIONS = ("handover", "place", "show")
UPPER_ARM, FOREARM = 0.33, 0.36
RECEIVER_REST_HAND = np.array([0.10, -0.03, -0.50])
REST_APERTURE, REST_ROLL = 0.03, -0.3
_SOURCE = "motorbase.datasets.handover (SYNTHETIC)"


@dataclass(frozen=True)
class ObjectSpec:
    """How one object type is carried, handed over and grasped (lengths m, times s, rad).

    ``height``: hand-over height (z) mean; ``marker_offset``: object marker minus passer
    hand; ``rest_offset``: change of the passer's rest hand; ``arc``: lift of the carrying
    path; ``duration``: range of the passer reach time; ``aperture``: receiver pre-shape;
    ``width``: aperture after closing on the object; ``roll``: receiver wrist roll of the
    grasp; ``grasp_offset``: receiver hand minus hand-over point at the end of its reach.
    """

    height: float
    marker_offset: tuple[float, float, float]
    rest_offset: tuple[float, float, float]
    arc: float
    duration: tuple[float, float]
    aperture: float
    width: float
    roll: float
    grasp_offset: tuple[float, float, float]


OBJECTS: dict[str, ObjectSpec] = {
    "cup": ObjectSpec(-0.18, (0.0, 0.0, 0.09), (0.0, 0.0, 0.0), 0.06, (1.1, 1.4),
                      0.09, 0.075, 0.0, (-0.05, 0.0, 0.04)),
    "box": ObjectSpec(-0.28, (-0.07, 0.0, 0.03), (0.03, 0.0, 0.05), 0.0, (1.0, 1.3),
                      0.14, 0.11, 1.3, (-0.13, 0.0, 0.03)),
    "pen": ObjectSpec(-0.10, (-0.02, 0.07, 0.0), (0.0, 0.0, 0.0), 0.10, (0.85, 1.1),
                      0.035, 0.012, 0.7, (-0.03, -0.05, 0.0)),
    "ball": ObjectSpec(-0.22, (-0.05, 0.0, 0.05), (0.0, 0.02, 0.02), 0.03, (0.9, 1.2),
                       0.11, 0.085, -0.6, (-0.09, 0.0, 0.05)),
}


@dataclass(frozen=True)
class HandoverRecording:
    """Two synchronised clips and their labels (``{"object": .., "action": ..}``)."""

    passer: Trajectory
    receiver: Trajectory
    labels: dict[str, str]


def _min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile ``10 s^3 - 15 s^4 + 6 s^5`` of ``s`` clipped to [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def two_link_elbow(shoulder: np.ndarray, hand: np.ndarray, upper: float = UPPER_ARM,
                   fore: float = FOREARM, hint: Sequence[float] = (0.0, -1.0, -1.0)) -> np.ndarray:
    """Elbow position of a two-link arm from shoulder and hand positions (analytic IK).

    With ``d = |h - s|`` (clipped to the reachable range), ``u = (h - s) / d`` and
    ``a = (l1^2 - l2^2 + d^2) / (2 d)``, the elbow is ``s + a u + sqrt(l1^2 - a^2) w``,
    ``w`` the unit part of ``hint`` orthogonal to ``u`` (law of cosines).

    Parameters
    ----------
    shoulder, hand : ndarray, shape (T, 3) or (3,)
    upper, fore : float
        Link lengths l1, l2 (m).
    hint : (3,)
        Direction the elbow points to (in the same frame).

    Returns
    -------
    ndarray, shape like ``hand``
    """
    s, h = np.broadcast_arrays(np.asarray(shoulder, float), np.asarray(hand, float))
    v = h - s
    d = np.linalg.norm(v, axis=-1, keepdims=True)
    d_ok = np.clip(d, abs(upper - fore) + 1e-6, (upper + fore) * (1 - 1e-6))
    u = v / np.maximum(d, 1e-12)
    a = (upper**2 - fore**2 + d_ok**2) / (2 * d_ok)
    w = np.asarray(hint, float) - np.sum(np.asarray(hint, float) * u, axis=-1, keepdims=True) * u
    w /= np.maximum(np.linalg.norm(w, axis=-1, keepdims=True), 1e-12)
    return s + a * u + np.sqrt(np.maximum(upper**2 - a**2, 0.0)) * w


def _reach(t: np.ndarray, start: np.ndarray, goal: np.ndarray, t0: float, duration: float,
           arc: float) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk path ``start -> goal`` from ``t0`` with an upward arc; (path, profile)."""
    prog = _min_jerk((t - t0) / duration)
    path = start + np.outer(prog, goal - start)
    path[:, 2] += arc * np.sin(np.pi * prog)
    return path, prog


def _passer_goal(action: str, shoulder: np.ndarray, handover: np.ndarray) -> np.ndarray:
    if action == "handover":
        return handover
    if action == "place":
        return shoulder + np.array([-0.25, 0.30, -0.40])
    return shoulder + np.array([-0.30, -0.02, 0.02])  # "show"


def make_recording(obj: str = "cup", action: str = "handover", *, rng: np.random.Generator,
                   dt: float = 0.01, noise_m: float = 0.003, name: str = "") -> HandoverRecording:
    """One SYNTHETIC recording (see the module docstring for the model).

    Parameters
    ----------
    obj : str
        A key of :data:`OBJECTS`.
    action : str
        One of :data:`ACTIONS`.
    rng : numpy.random.Generator
        Source of every random draw (hand-over point, timing, noise).
    dt : float
        Sampling step (s).
    noise_m : float
        Standard deviation of the passer marker noise (m); receiver markers get half.

    Returns
    -------
    HandoverRecording
        ``passer.y`` (T, 12): shoulder, elbow, hand, object xyz; ``receiver.y`` (T, 8):
        :data:`RECEIVER_COLUMNS`.
    """
    if not isinstance(obj, str) or obj not in OBJECTS:
        raise ParameterError(f"unknown object {obj!r}; known objects: {sorted(OBJECTS)}")
    if not isinstance(action, str) or action not in ACTIONS:
        raise ParameterError(f"unknown action {action!r}; known actions: {list(ACTIONS)}")
    if not (np.isfinite(dt) and 0 < dt <= 0.05) or not (np.isfinite(noise_m) and noise_m >= 0):
        raise ParameterError(f"need 0 < dt <= 0.05 s and noise_m >= 0, got {dt}, {noise_m}")
    spec = OBJECTS[obj]
    shoulder = np.array([rng.uniform(0.90, 0.98), 0.18 + rng.uniform(-0.03, 0.03),
                         rng.uniform(-0.04, 0.04)])
    handover = np.array([rng.uniform(0.38, 0.48), rng.uniform(-0.06, 0.20),
                         spec.height + rng.uniform(-0.06, 0.06)])
    t0, t_p = rng.uniform(0.5, 0.9), rng.uniform(*spec.duration)
    delay, late = rng.uniform(0.2, 0.4), rng.uniform(-0.05, 0.1)
    arrival = t0 + t_p + late
    t_end = arrival + rng.uniform(0.3, 0.5) if action == "handover" else t0 + t_p + 0.7
    t = dt * np.arange(round(t_end / dt) + 1)
    rest = shoulder + np.array([-0.20, -0.04, -0.42]) + np.asarray(spec.rest_offset)
    goal = _passer_goal(action, shoulder, handover)
    hand, _prog = _reach(t, rest, goal, t0, t_p, spec.arc)
    sway = 0.004 * np.sin(2 * np.pi * 0.25 * t + rng.uniform(0, 2 * np.pi))[:, None] * [0, 0, 1]
    hand = hand + sway
    sh = np.broadcast_to(shoulder, hand.shape) + 0.5 * sway
    elbow = two_link_elbow(sh, hand, hint=(0.0, 1.0, -1.0))
    passer = np.hstack([sh, elbow, hand, hand + np.asarray(spec.marker_offset)])
    passer = passer + rng.normal(0.0, noise_m, passer.shape)

    receiver, onset = _receiver(t, spec, action, handover, t0 + delay, arrival)
    receiver[:, :6] += rng.normal(0.0, 0.5 * noise_m, (t.size, 6))
    receiver[:, 6] += rng.normal(0.0, noise_m / 3.0, t.size)          # 1 mm at the default
    receiver[:, 7] += rng.normal(0.0, 10.0 * noise_m / 3.0, t.size)   # 0.01 rad
    common = {"synthetic": True, "source": _SOURCE, "units": "m", "object": obj,
              "action": action, "passer_start_s": t0, "passer_duration_s": t_p}
    p_meta = {**common, "name": f"{name}/passer" if name else "passer",
              "columns": [f"{m}_{a}" for m in PASSER_MARKERS for a in "xyz"],
              "markers": list(PASSER_MARKERS), "hand_marker": 2, "relative_markers": [[3, 2]],
              "passer_goal": goal.tolist()}
    r_meta = {**common, "name": f"{name}/receiver" if name else "receiver",
              "columns": list(RECEIVER_COLUMNS), "hand_position_columns": [0, 1, 2],
              "hand_config_columns": [6, 7], "onset_s": onset,
              "delay_s": delay if action == "handover" else None,
              "arrival_s": arrival if action == "handover" else None,
              "handover_point": handover.tolist()}
    return HandoverRecording(Trajectory(t, passer, meta=p_meta),
                             Trajectory(t, receiver, meta=r_meta),
                             {"object": obj, "action": action})


def _receiver(t: np.ndarray, spec: ObjectSpec, action: str, handover: np.ndarray,
              onset: float, arrival: float) -> tuple[np.ndarray, float | None]:
    """Noise-free receiver pose (T, 8) and its onset time (None when it does not move)."""
    n = t.size
    if action != "handover":
        hand = np.broadcast_to(RECEIVER_REST_HAND, (n, 3)).copy()
        config = np.tile([REST_APERTURE, REST_ROLL], (n, 1))
        return np.hstack([hand, two_link_elbow(np.zeros(3), hand), config]), None
    t_r = arrival - onset
    target = handover + np.asarray(spec.grasp_offset)
    hand, _prog = _reach(t, RECEIVER_REST_HAND, target, onset, t_r, 0.04)
    elbow = two_link_elbow(np.zeros(3), hand)
    open_ = _min_jerk((t - onset - 0.25 * t_r) / (0.65 * t_r))
    close = _min_jerk((t - arrival) / 0.15)
    aperture = REST_APERTURE + (spec.aperture - REST_APERTURE) * open_ \
        - (spec.aperture - spec.width) * close
    roll = REST_ROLL + (spec.roll - REST_ROLL) * _min_jerk((t - onset) / (0.8 * t_r))
    return np.hstack([hand, elbow, aperture[:, None], roll[:, None]]), float(onset)


def make_rest_clip(obj: str = "cup", duration: float = 3.0, *, rng: np.random.Generator,
                   dt: float = 0.01, noise_m: float = 0.003) -> HandoverRecording:
    """A SYNTHETIC recording in which the passer only rests (holding ``obj``) for
    ``duration`` s: breathing sway and sensor noise, no reach; the receiver rests too.
    For checking that nothing is extended while the partner rests."""
    rec = make_recording(obj, "show", rng=rng, dt=dt, noise_m=noise_m, name="rest")
    t = dt * np.arange(round(duration / dt) + 1)
    start = duration + 1.0  # the reach would start after the clip has ended
    spec = OBJECTS[obj]
    shoulder = rec.passer.y[0, :3]
    rest = shoulder + np.array([-0.20, -0.04, -0.42]) + np.asarray(spec.rest_offset)
    sway = 0.004 * np.sin(2 * np.pi * 0.25 * t + rng.uniform(0, 2 * np.pi))[:, None] * [0, 0, 1]
    hand = rest + sway
    sh = shoulder + 0.5 * sway
    passer = np.hstack([sh, two_link_elbow(sh, hand, hint=(0.0, 1.0, -1.0)), hand,
                        hand + np.asarray(spec.marker_offset)])
    passer = passer + rng.normal(0.0, noise_m, passer.shape)
    receiver, _ = _receiver(t, spec, "rest", np.zeros(3), start, start + 1.0)
    receiver[:, :6] += rng.normal(0.0, 0.5 * noise_m, (t.size, 6))
    meta = {**rec.passer.meta, "name": "rest/passer", "action": "rest", "passer_start_s": start}
    r_meta = {**rec.receiver.meta, "name": "rest/receiver", "action": "rest"}
    return HandoverRecording(Trajectory(t, passer, meta=meta), Trajectory(t, receiver, meta=r_meta),
                             {"object": obj, "action": "rest"})


def make_handover_set(n_per_object: int = 20, objects: Sequence[str] = ("cup", "box", "pen"),
                      actions: Sequence[str] = ("handover",), *, dt: float = 0.01,
                      noise_m: float = 0.003, seed: int = 0) -> list[HandoverRecording]:
    """A SYNTHETIC set: ``n_per_object`` recordings per (object, action), seeded.

    Recordings are ordered by action, then object, then repetition; recording ``i`` is
    named ``f"{action}-{object}-{rep:03d}"``. Same seed, same set.
    """
    if isinstance(n_per_object, bool) or not isinstance(n_per_object, (int, np.integer)) \
            or n_per_object < 1:
        raise ParameterError(f"n_per_object must be an integer >= 1, got {n_per_object!r}")
    if not objects or not actions:
        raise ParameterError("need at least one object and one action")
    rng = np.random.default_rng(seed)
    return [make_recording(o, a, rng=rng, dt=dt, noise_m=noise_m, name=f"{a}-{o}-{i:03d}")
            for a in actions for o in objects for i in range(int(n_per_object))]


def passer_progress(passer: Trajectory) -> np.ndarray:
    """Fraction of the way the passer has covered at each sample, shape (T,), in [0, 1].

    For a synthetic clip: the minimum-jerk profile ``s^3 (10 - 15 s + 6 s^2)`` of
    ``s = (t - passer_start_s) / passer_duration_s`` (clipped). Otherwise (real data, e.g.
    :func:`read_paired_mocap`) rest is detected from the data: with ``d_n`` the hand's distance
    from its initial rest position (median of the first 0.1 s) and the dead band
    ``b = max(RESTING_SIGMAS * sigma, RESTING_FRACTION * max d)`` (``sigma``: the robust
    sensor-noise estimate of :func:`noise_sigma`),

        progress_n = max_{m <= n} max(d_m - b, 0) / (max d - b)

    so the passer counts as resting (progress 0) until the hand first leaves the band, and
    a clip that never leaves it (a resting passer) has progress 0 throughout.
    ``meta["hand_marker"]`` selects the marker (default the first).
    """
    meta = passer.meta
    if "passer_start_s" in meta and "passer_duration_s" in meta:
        return _min_jerk((passer.t - float(meta["passer_start_s"]))
                         / float(meta["passer_duration_s"]))
    k = int(meta.get("hand_marker", 0))
    hand = passer.y[:, 3 * k:3 * k + 3]
    n0 = int(np.searchsorted(passer.t, passer.t[0] + 0.1)) + 1
    dist = np.linalg.norm(hand - np.median(hand[:max(n0, 1)], axis=0), axis=1)
    top = float(dist.max())
    band = max(RESTING_SIGMAS * noise_sigma(hand), RESTING_FRACTION * top)
    if top <= band:
        return np.zeros(passer.n_steps)
    return np.maximum.accumulate(np.maximum(dist - band, 0.0) / (top - band))


#: Dead band of :func:`passer_progress` on real data: noise standard deviations of the
#: hand's distance (3-D: ``|noise|`` has mean ~1.6 sigma, 5 sigma is rarely crossed) ...
RESTING_SIGMAS = 5.0
#: ... or this fraction of the largest distance the hand reaches, whichever is larger.
RESTING_FRACTION = 0.05


def noise_sigma(y: np.ndarray) -> float:
    """Robust per-coordinate sensor-noise standard deviation of samples ``y`` (T, k).

    White noise of variance ``sigma^2`` gives second differences of variance ``6 sigma^2``,
    while a smooth movement sampled at 100 Hz contributes ``|ydd| dt^2``, far less; the median
    absolute deviation (``sigma = 1.4826 MAD``, Hampel 1974) ignores the rare large ones.
    Returns the median over coordinates (0 for fewer than 3 samples).
    """
    y = np.asarray(y, dtype=float)
    if y.shape[0] < 3:
        return 0.0
    d2 = y[2:] - 2.0 * y[1:-1] + y[:-2]
    mad = np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0)
    return float(np.median(1.4826 * mad / np.sqrt(6.0)))


# ------------------------------------------------------------- real paired capture
def _frame_from(positions: np.ndarray, right: int, left: int) -> tuple[np.ndarray, np.ndarray]:
    """Receiver frame from the first sample's shoulders: origin right, y to left, z up."""
    origin = positions[0, 3 * right:3 * right + 3]
    y_axis = positions[0, 3 * left:3 * left + 3] - origin
    y_axis[2] = 0.0
    if np.linalg.norm(y_axis) < 1e-9:
        raise DatasetError("the shoulder markers coincide in the horizontal plane; cannot "
                           "define the receiver frame")
    y_axis /= np.linalg.norm(y_axis)
    z_axis = np.array([0.0, 0.0, 1.0])
    return origin, np.column_stack([np.cross(y_axis, z_axis), y_axis, z_axis])


def read_paired_mocap(path: str | Path | Sequence[str | Path], passer: Sequence[str],
                      receiver: Sequence[str], *, shoulders: tuple[str, str],
                      aperture: tuple[str, str] | None = None, scale: float = 1.0,
                      missing: str = "interpolate") -> HandoverRecording:
    """Split a real paired recording into passer markers (receiver frame) and receiver pose.

    Parameters
    ----------
    path : path or (passer_path, receiver_path)
        One ``.c3d`` / ``.bvh`` file with both subjects, or one file per subject sampled at
        the same rate (the shorter length is kept).
    passer, receiver : sequence of str
        Marker labels (C3D) or joint names (BVH, world positions by forward kinematics).
        The passer's become ``y`` of the passer clip (3 columns each); the receiver's first
        marker must be the receiving hand.
    shoulders : (right, left)
        Receiver markers defining the receiver frame at the first sample: origin at the
        right one, ``y`` towards the left one (horizontal), ``z`` up (the file's z axis).
    aperture : (thumb, index), optional
        Receiver markers whose distance becomes the ``aperture`` column (hand configuration).
    scale : float
        Multiplies positions (e.g. 0.001 for mm files).
    missing : str
        C3D occlusion policy passed to :func:`motorbase.datasets.importers.read_c3d`.
    """
    from .importers import read_bvh, read_c3d

    paths = [Path(path)] if isinstance(path, (str, Path)) else [Path(p) for p in path]
    wanted = list(passer) + list(receiver) + list(shoulders) + list(aperture or ())
    columns: dict[str, np.ndarray] = {}
    times = None
    for p in paths:
        if p.suffix.lower() == ".c3d":
            traj = read_c3d(p, missing=missing)
            names = list(traj.meta["markers"])
        elif p.suffix.lower() == ".bvh":
            traj = read_bvh(p, output="positions")
            names = list(traj.meta["joints"])
        else:
            raise DatasetError(f"{p}: paired capture must be .c3d or .bvh, got {p.suffix!r}")
        times = traj.t if times is None or traj.t.size < times.size else times
        for i, n in enumerate(names):
            columns.setdefault(n, traj.y[:, 3 * i:3 * i + 3] * scale)
    absent = [w for w in wanted if w not in columns]
    if absent:
        raise DatasetError(f"{[str(p) for p in paths]}: no marker/joint {absent}; "
                           f"available: {sorted(columns)}")
    n = times.size
    pos = np.hstack([columns[w][:n] for w in wanted])
    origin, rot = _frame_from(pos, len(passer) + len(receiver), len(passer) + len(receiver) + 1)
    local = ((pos.reshape(n, -1, 3) - origin) @ rot).reshape(n, -1)
    p_y = local[:, :3 * len(passer)]
    r_y = local[:, 3 * len(passer):3 * (len(passer) + len(receiver))]
    r_cols = [f"{m}_{a}" for m in receiver for a in "xyz"]
    if aperture is not None:
        a0 = 3 * (len(passer) + len(receiver) + 2)
        r_y = np.hstack([r_y, np.linalg.norm(local[:, a0:a0 + 3] - local[:, a0 + 3:a0 + 6],
                                             axis=1, keepdims=True)])
        r_cols.append("aperture")
    source = ", ".join(str(p) for p in paths)
    p_meta = {"name": f"{paths[0].stem}/passer", "source": source, "units": "m",
              "columns": [f"{m}_{a}" for m in passer for a in "xyz"], "markers": list(passer),
              "hand_marker": 0, "synthetic": False}
    r_meta = {"name": f"{paths[0].stem}/receiver", "source": source, "units": "m",
              "columns": r_cols, "hand_position_columns": [0, 1, 2],
              "hand_config_columns": [r_y.shape[1] - 1] if aperture is not None else [],
              "synthetic": False}
    return HandoverRecording(Trajectory(times[:n], p_y, meta=p_meta),
                             Trajectory(times[:n], r_y, meta=r_meta), {})
