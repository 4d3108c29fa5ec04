"""Loader for the DeepMimic reference motions that pybullet ships (Peng et al. 2018).

X. B. Peng, P. Abbeel, S. Levine, M. van de Panne, "DeepMimic: example-guided deep
reinforcement learning of physics-based character skills", ACM TOG 37(4), 2018. The motions
are retargeted motion capture. pybullet's wheel (``pip install pybullet``, extra
``motorbase[data]``) ships 21 of them in DeepMimic's JSON format under
``pybullet_data.getDataPath() + "/data/motions"``: 15 ``humanoid3d_*`` clips (walk, run,
dance, kicks, get-ups, ...), ``laikago_walk`` (a quadruped) and five ``walker/*`` humanoid
clips (a straight walk and four turns). Nothing is copied into motorbase; the files are read
from the installed wheel, no network.

File format (read from the files and pybullet's ``pybullet_envs/deep_mimic/env``
readers): a JSON object with ``"Loop"`` (``"wrap"``: the clip is one cycle of a cyclic
motion, the frame after the last is the first again; ``"none"``: a one-off motion) and
``"Frames"``, one list of numbers per key frame::

    [duration, root position (3), root rotation (4: w x y z), joint values ...]

``duration`` is the time (s) from this frame to the next (the last frame's is 0 or unused).
Humanoid (44 numbers per frame): after the root come, in this order, ``chest``, ``neck``,
``right_hip`` (quaternions, 4 each), ``right_knee`` (hinge, 1), ``right_ankle``,
``right_shoulder`` (4, 4), ``right_elbow`` (1), ``left_hip`` (4), ``left_knee`` (1),
``left_ankle``, ``left_shoulder`` (4, 4), ``left_elbow`` (1): 9 quaternions and 4 hinge
angles. Each joint quaternion is the rotation of the child link relative to its parent.
Laikago (20 numbers): root, then 12 hinge angles, 3 per leg (FR, FL, RR, RL; hip abduction,
upper leg, lower leg) in the clip's own convention (pybullet's ``testLaikago.py`` maps them to
the URDF with joint directions ``[-1, 1, 1, 1, 1, 1, -1, 1, 1, 1, 1, 1]`` and offsets
``[0, -0.7, 0.7] x 4``).

What :func:`load_clip` returns (conventions)
--------------------------------------------
A :class:`~motorbase.Trajectory` with

* ``t`` (s): ``t_0 = 0``, ``t_k = sum_{j<k} duration_j`` (frame durations need not be equal:
  ``humanoid3d_roll`` mixes 1/60 s and 1/30 s steps);
* ``y`` columns ``root_x, root_y, root_z`` in **metres** in the clip's world frame (the
  humanoid is **y-up**: ``root_y`` is the pelvis height; laikago is z-up), then for every
  joint its quaternion ``[w, x, y, z]`` (**scalar first**, motorbase's convention, the file's
  order) or its hinge angle in **rad**;
* quaternions normalised (several shipped clips store quaternions whose norm is off by up to
  0.42, e.g. ``humanoid3d_kick``'s right hip; DeepMimic and pybullet normalise them too; the
  largest deviation is kept in ``meta["max_quaternion_norm_deviation"]``) and made
  **hemisphere-continuous** along time (``q_k . q_{k-1} >= 0``; ``q`` and ``-q`` are the same
  rotation), the first frame taken with its sign in the file;
* ``meta``: ``name``, ``source``, ``path``, ``skeleton`` (``"humanoid3d"`` | ``"laikago"``),
  ``loop`` (bool, ``"Loop" == "wrap"``), ``loop_mode``, ``up_axis``, ``units``, ``columns``
  (one name per column: ``root_x``, ``root_qw`` ... ``right_knee``), ``joints`` (``{name: [first column, stop column, kind]}`` with
  kind ``"position"`` | ``"quaternion"`` | ``"hinge"``) and ``max_quaternion_norm_deviation``.

Bad files (not JSON, no frames, frames of another width, non-finite numbers, non-positive
durations, zero or wildly non-unit quaternions, an unknown ``Loop``) raise
:class:`~motorbase.errors.DatasetError` naming the file, the frame and what was expected.
"""

from __future__ import annotations

import difflib
import json
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from ..core.quaternion import as_unit_quaternions, canonicalize, make_continuous, rotvec_from_quat
from ..core.trajectory import Trajectory
from ..errors import DatasetError, MissingExtraError

__all__ = [
    "HUMANOID_JOINTS",
    "LAIKAGO_JOINTS",
    "NORM_TOLERANCE",
    "SKELETONS",
    "SOURCE",
    "clip_names",
    "joint_columns",
    "joint_values",
    "joint_vector",
    "load_all",
    "load_clip",
    "load_file",
    "motions_dir",
    "repeat_cycle",
]

SOURCE = ("DeepMimic reference motions (Peng et al. 2018) shipped in pybullet's "
          "pybullet_data/data/motions")

HUMANOID_JOINTS: tuple[tuple[str, str], ...] = (
    ("root", "quaternion"), ("chest", "quaternion"), ("neck", "quaternion"),
    ("right_hip", "quaternion"), ("right_knee", "hinge"), ("right_ankle", "quaternion"),
    ("right_shoulder", "quaternion"), ("right_elbow", "hinge"),
    ("left_hip", "quaternion"), ("left_knee", "hinge"), ("left_ankle", "quaternion"),
    ("left_shoulder", "quaternion"), ("left_elbow", "hinge"))
"""Humanoid joints in file order after the root position, with their kind."""

LAIKAGO_JOINTS: tuple[tuple[str, str], ...] = (("root", "quaternion"),) + tuple(
    (f"{leg}_{part}", "hinge") for leg in ("FR", "FL", "RR", "RL")
    for part in ("hip", "upper", "lower"))
"""Laikago joints in file order after the root position, with their kind."""

_WIDTH = {"quaternion": 4, "hinge": 1}
SKELETONS: dict[str, dict[str, Any]] = {
    "humanoid3d": {"joints": HUMANOID_JOINTS, "up_axis": "y"},
    "laikago": {"joints": LAIKAGO_JOINTS, "up_axis": "z"},
}
"""Skeletons by name; a file's skeleton is recognised by its frame width (44 or 20 numbers)."""

NORM_TOLERANCE = 0.5
"""Largest accepted ``| |q| - 1 |`` of a stored quaternion before it is normalised."""

_LOOP_MODES = {"wrap": True, "none": False}


def _layout(skeleton: str) -> tuple[list[str], dict[str, list[Any]]]:
    """Column names and ``{joint: [start, stop, kind]}`` of a skeleton (without the duration)."""
    columns = ["root_x", "root_y", "root_z"]
    joints: dict[str, list[Any]] = {"root_position": [0, 3, "position"]}
    for name, kind in SKELETONS[skeleton]["joints"]:
        start = len(columns)
        columns += ([f"{name}_q{c}" for c in "wxyz"] if kind == "quaternion" else [name])
        joints[name] = [start, len(columns), kind]
    return columns, joints


_FRAME_WIDTHS = {len(_layout(s)[0]) + 1: s for s in SKELETONS}


def motions_dir() -> Path:
    """The folder ``pybullet_data/data/motions`` of the installed pybullet.

    Raises
    ------
    MissingExtraError
        If pybullet (its ``pybullet_data`` package) is not installed.
    DatasetError
        If it is installed but holds no ``data/motions`` folder.
    """
    try:
        import pybullet_data
    except ImportError:
        raise MissingExtraError("pybullet", "data", "the DeepMimic motion clips") from None
    folder = Path(pybullet_data.getDataPath()) / "data" / "motions"
    if not folder.is_dir():
        raise DatasetError(f"pybullet is installed but {folder} does not exist; reinstall the "
                           "pybullet wheel, which ships the DeepMimic clips there")
    return folder


@cache
def _names() -> tuple[str, ...]:
    folder = motions_dir()
    return tuple(sorted(p.relative_to(folder).with_suffix("").as_posix()
                        for p in folder.rglob("*.txt")))


def clip_names(skeleton: str | None = None) -> list[str]:
    """Names of the shipped clips, sorted: ``"humanoid3d_walk"``, ``"walker/turn_left0"``, ...

    Parameters
    ----------
    skeleton : {"humanoid3d", "laikago"}, optional
        Only clips of this skeleton (by name: ``laikago*`` is the quadruped, all others are
        the humanoid).
    """
    names = list(_names())
    if skeleton is None:
        return names
    if skeleton not in SKELETONS:
        raise DatasetError(f"unknown skeleton {skeleton!r}; choose one of {sorted(SKELETONS)}")
    is_laikago = [n.split("/")[-1].startswith("laikago") for n in names]
    return [n for n, q in zip(names, is_laikago) if q == (skeleton == "laikago")]


def load_clip(name: str) -> Trajectory:
    """One shipped clip by name (see :func:`clip_names`) as a Trajectory (module docstring).

    Raises
    ------
    DatasetError
        Unknown name (with close matches) or a malformed file.
    MissingExtraError
        If pybullet is not installed.
    """
    names = _names()
    if not isinstance(name, str) or name not in names:
        close = difflib.get_close_matches(str(name), names, n=3)
        hint = f" Did you mean {', '.join(close)}?" if close else ""
        raise DatasetError(f"unknown DeepMimic clip {name!r}.{hint} The {len(names)} clips "
                           f"are: {', '.join(names)}")
    return _load_cached(name)


@cache
def _load_cached(name: str) -> Trajectory:
    return load_file(motions_dir() / f"{name}.txt", name=name)


def load_all(skeleton: str | None = "humanoid3d") -> dict[str, Trajectory]:
    """Every shipped clip of ``skeleton`` (``None``: all 21) as ``{name: Trajectory}``."""
    return {n: load_clip(n) for n in clip_names(skeleton)}


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read the file ({exc})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path}: not a DeepMimic motion file, the JSON does not parse "
                           f"({exc})") from None
    if not isinstance(data, dict) or "Frames" not in data:
        raise DatasetError(f"{path}: a DeepMimic motion file is a JSON object with a "
                           "\"Frames\" list; this one has none")
    return data


def _frames(path: Path, raw: Any) -> np.ndarray:
    if not isinstance(raw, list) or len(raw) < 2:
        raise DatasetError(f"{path}: \"Frames\" must be a list of at least 2 frames")
    widths = {len(f) if isinstance(f, list) else -1 for f in raw}
    width = len(raw[0]) if isinstance(raw[0], list) else -1
    if width not in _FRAME_WIDTHS or len(widths) != 1:
        expected = width if width in _FRAME_WIDTHS else None
        k = next(i for i, f in enumerate(raw)
                 if not isinstance(f, list) or len(f) != expected)
        raise DatasetError(
            f"{path}: frame {k} has {len(raw[k]) if isinstance(raw[k], list) else 'no'} numbers; "
            f"all frames must have the same width, "
            f"{' or '.join(f'{w} ({s})' for w, s in _FRAME_WIDTHS.items())}")
    try:
        frames = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise DatasetError(f"{path}: frames must hold numbers only") from None
    if not np.all(np.isfinite(frames)):
        k, c = (int(i) for i in np.argwhere(~np.isfinite(frames))[0])
        raise DatasetError(f"{path}: frame {k}, value {c} is not finite")
    return frames


def load_file(path: str | Path, name: str | None = None) -> Trajectory:
    """Read any DeepMimic-format motion file (humanoid3d or laikago layout).

    Parameters
    ----------
    path : str or Path
        A ``.txt`` / ``.json`` file in DeepMimic's format (module docstring).
    name : str, optional
        ``meta["name"]`` (default: the file's stem).

    Returns
    -------
    Trajectory
        ``y`` shape (T, 43) for the humanoid, (T, 19) for laikago; columns, units and
        conventions as in the module docstring.

    Raises
    ------
    DatasetError
        Naming the file, frame and value for every malformed input.
    """
    path = Path(path)
    data = _read_json(path)
    loop_mode = data.get("Loop", "none")
    if loop_mode not in _LOOP_MODES:
        raise DatasetError(f"{path}: \"Loop\" must be one of {sorted(_LOOP_MODES)}, "
                           f"got {loop_mode!r}")
    frames = _frames(path, data["Frames"])
    skeleton = _FRAME_WIDTHS[frames.shape[1]]
    durations = frames[:-1, 0]
    if np.any(durations <= 0.0):
        k = int(np.argmax(durations <= 0.0))
        raise DatasetError(f"{path}: frame {k} has duration {durations[k]!r} s; every frame "
                           "but the last needs a positive duration (time to the next frame)")
    columns, joints = _layout(skeleton)
    y = frames[:, 1:].copy()
    deviation = 0.0
    for joint, (start, stop, kind) in joints.items():
        if kind != "quaternion":
            continue
        q = y[:, start:stop]
        deviation = max(deviation, float(np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0))))
        y[:, start:stop] = make_continuous(as_unit_quaternions(
            q, f"{path}: {joint} quaternion [frame, component]", tol=NORM_TOLERANCE,
            error=DatasetError))
    t = np.concatenate([[0.0], np.cumsum(durations)])
    meta = {"name": name or path.stem, "source": SOURCE, "path": str(path),
            "skeleton": skeleton, "loop": _LOOP_MODES[loop_mode], "loop_mode": loop_mode,
            "up_axis": SKELETONS[skeleton]["up_axis"],
            "units": "m (root position), rad (hinges), unit quaternions [w, x, y, z]",
            "columns": columns, "joints": joints,
            "max_quaternion_norm_deviation": deviation}
    return Trajectory(t, y, meta=meta)


def _check_clip(clip: Any) -> Trajectory:
    """``clip`` if it is a Trajectory from this loader (with ``meta["joints"]``), else raise."""
    if not isinstance(clip, Trajectory) or not isinstance(clip.meta.get("joints"), dict) \
            or "up_axis" not in clip.meta:
        raise DatasetError(f"expected a DeepMimic clip (a Trajectory from load_clip / load_file, "
                           f"whose meta holds 'joints' and 'up_axis'), got "
                           f"{type(clip).__name__}")
    return clip


def joint_columns(clip: Trajectory, joint: str) -> slice:
    """The columns of ``joint`` (a name of ``clip.meta["joints"]``) in ``clip.y``.

    Raises
    ------
    DatasetError
        If the clip has no such joint (the message lists its joints).
    """
    joints = _check_clip(clip).meta["joints"]
    if not isinstance(joint, str) or joint not in joints:
        raise DatasetError(f"joint {joint!r} is not in clip {clip.meta.get('name')!r}; its "
                           f"joints are {', '.join(joints)}")
    start, stop, _ = joints[joint]
    return slice(start, stop)


def joint_values(clip: Trajectory, joint: str) -> np.ndarray:
    """``clip.y[:, joint_columns(clip, joint)]``: (T, 3) m, (T, 4) quaternions or (T, 1) rad."""
    return clip.y[:, joint_columns(clip, joint)]


def repeat_cycle(clip: Trajectory, n_cycles: int, remove_drift: bool = True) -> Trajectory:
    """A cyclic (``"Loop": "wrap"``) clip played ``n_cycles`` times, as DeepMimic plays it.

    Frames ``0 .. N-2`` are repeated (frame ``N-1`` is the next cycle's frame 0; the period is
    ``T = t[N-1]``); cycle ``k`` is shifted by ``k (p_{N-1} - p_0)`` in the horizontal root
    position (DeepMimic's cycle offset, Peng et al. 2018), and the final frame closes the last
    cycle. With ``remove_drift`` the mean horizontal velocity ``v = (p_{N-1} - p_0) / T`` is
    taken out, ``p(t) - v t``: the root position in a frame moving with the walker, periodic
    but for the clip's own closure error. Quaternions stay hemisphere-continuous.

    Parameters
    ----------
    clip : Trajectory
        From :func:`load_clip` / :func:`load_file` with ``meta["loop"]`` true.
    n_cycles : int
        At least 1.
    remove_drift : bool, default True

    Returns
    -------
    Trajectory
        ``n_cycles (N - 1) + 1`` samples, the clip's columns; ``meta`` adds ``n_cycles``,
        ``period_s`` and ``drift_m_per_s`` (the removed horizontal velocity, m/s).
    """
    if not _check_clip(clip).meta.get("loop"):
        raise DatasetError(f"clip {clip.meta.get('name')!r} is not cyclic (\"Loop\": "
                           f"{clip.meta.get('loop_mode')!r}); only \"wrap\" clips repeat")
    if isinstance(n_cycles, bool) or not isinstance(n_cycles, (int, np.integer)) or n_cycles < 1:
        raise DatasetError(f"n_cycles must be an integer >= 1, got {n_cycles!r}")
    n = clip.n_steps - 1
    period = float(clip.t[-1] - clip.t[0])
    index = np.append(np.tile(np.arange(n), n_cycles), n)
    cycle = np.append(np.repeat(np.arange(n_cycles), n), n_cycles - 1)
    t = np.append(np.tile(clip.t[:-1], n_cycles) + np.repeat(np.arange(n_cycles), n) * period,
                  n_cycles * period)
    y = clip.y[index].copy()
    up = "xyz".index(clip.meta["up_axis"])
    offset = clip.y[-1, :3] - clip.y[0, :3]
    offset[up] = 0.0
    y[:, :3] += cycle[:, None] * offset
    drift = offset / period if remove_drift else np.zeros(3)
    y[:, :3] -= t[:, None] * drift
    for start, stop, kind in clip.meta["joints"].values():
        if kind == "quaternion":
            y[:, start:stop] = make_continuous(y[:, start:stop])
    meta = {**clip.meta, "n_cycles": int(n_cycles), "period_s": period,
            "drift_m_per_s": drift.tolist()}
    return Trajectory(t, y, meta=meta)


def joint_vector(clip: Trajectory, joints: Sequence[str], height: bool = True) -> Trajectory:
    """Joints as one Euclidean vector: [root height (m)], rotation vectors (rad), hinges (rad).

    A joint quaternion ``q`` (taken with ``w >= 0``) becomes its rotation vector
    ``r = 2 log(q)`` (axis times angle, the exponential map of Grassia 1998, "Practical
    parameterization of rotations using the exponential map", J. Graphics Tools 3(3)); it is
    continuous while the joint turns less than pi from its parent's frame, as human joints do.
    This is the representation a Euclidean motion database (tree, graphs, jerk-minimal joins)
    can work in; ``quat_from_rotvec`` maps back.

    Parameters
    ----------
    clip : Trajectory
        From :func:`load_clip` / :func:`load_file`.
    joints : sequence of str
        Joint names of ``clip.meta["joints"]`` (quaternion or hinge joints).
    height : bool, default True
        Put the root height (the up-axis coordinate, m) first.

    Returns
    -------
    Trajectory
        Columns as ``meta["columns"]`` (``root_height``, ``right_hip_rx`` ...), ``meta`` with
        ``name``, ``units``, ``loop`` and ``joints`` (``{name: [start, stop, kind]}``).
    """
    _check_clip(clip)
    if isinstance(joints, str) or not all(isinstance(j, str) for j in joints):
        raise DatasetError(f"joints must be a list of joint names, got {joints!r}")
    cols: list[np.ndarray] = []
    names: list[str] = []
    layout: dict[str, list[Any]] = {}
    if height:
        up = "xyz".index(clip.meta["up_axis"])
        cols.append(clip.y[:, up:up + 1])
        names.append("root_height")
        layout["root_height"] = [0, 1, "position"]
    for joint in joints:
        values = joint_values(clip, joint)
        start = len(names)
        if values.shape[1] == 4:
            cols.append(rotvec_from_quat(canonicalize(values)))
            names += [f"{joint}_r{c}" for c in "xyz"]
            layout[joint] = [start, start + 3, "rotvec"]
        elif values.shape[1] == 1:
            cols.append(values)
            names.append(joint)
            layout[joint] = [start, start + 1, "hinge"]
        else:
            raise DatasetError(f"joint {joint!r} is the root position; pass height=True for "
                               "the root height, rotations and hinges as joints")
    meta = {"name": clip.meta.get("name"), "units": "m (root_height), rad (rotation vectors, "
            "hinges)", "loop": clip.meta.get("loop"), "columns": names, "joints": layout,
            "source": clip.meta.get("source")}
    return Trajectory(clip.t, np.column_stack(cols), meta=meta)
