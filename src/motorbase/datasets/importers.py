"""Read recordings into :class:`~motorbase.core.Trajectory` objects for the motion database.

=================  ==================================================  ================
function           format                                              needs
=================  ==================================================  ================
``read_npz``       NumPy ``.npz`` with ``t`` + ``y`` (or ``y`` + ``dt``)   --
``read_csv``       CSV, a time column (or ``dt``) and value columns    --
``read_lasa``      the LASA handwriting shapes (mm)                    ``motorbase[data]``
``read_c3d``       C3D motion capture markers                          ``ezc3d`` (``io``)
``read_bvh``       BVH motion capture (own parser, no dependency)      --
``read_rosbag``    ROS 1 ``.bag`` / ROS 2 bag folders: ``JointState``   ``rosbags`` (``io``)
                   and ``PoseStamped`` topics
``read_any``       any of the above, chosen by file suffix
=================  ==================================================  ================

Every reader checks its input and raises :class:`~motorbase.errors.DatasetError` naming the
file, the place (row, marker, frame, message) and what was expected. Non-finite samples are
errors unless a reader offers a ``missing`` policy. The readers return trajectories; put them
into a store with ``MotionStore.add_clips`` (one transaction: all or nothing). Modules here
use :mod:`motorbase.core` only.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.csvfile import TIME_NAMES, read_csv_table, time_column_index
from ..core.trajectory import Trajectory
from ..core.validation import as_path
from ..errors import DatasetError, MissingExtraError, SerializationError, TrajectoryError
from ._rosbag import JOINT_STATE, POSE_STAMPED

__all__ = [
    "JOINT_STATE",
    "POSE_STAMPED",
    "read_any",
    "read_bvh",
    "read_c3d",
    "read_csv",
    "read_lasa",
    "read_npz",
    "read_rosbag",
    "rosbag_topics",
]



def _finite(path: Path, values: np.ndarray, names: Sequence[str], what: str = "row") -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        r, c = (int(i) for i in np.argwhere(bad)[0])
        raise DatasetError(f"{path}: {what} {r}, column {names[c]!r} is not finite "
                           f"({values[r, c]!r}); every sample must be a finite number")


def _trajectory(path: Path, t: np.ndarray, y: np.ndarray, meta: dict[str, Any],
                yd: np.ndarray | None = None) -> Trajectory:
    try:
        return Trajectory(t, y, yd, meta=meta)
    except TrajectoryError as exc:
        raise DatasetError(f"{path}: {exc}") from None


# ------------------------------------------------------------------- NPZ / CSV
def read_npz(path: str | Path) -> Trajectory:
    """Read an ``.npz`` written by ``Trajectory.to_npz``, or any NPZ with arrays ``t`` (T,)
    and ``y`` (T, D), or ``y`` and a scalar ``dt`` (s). Never unpickles."""
    path = Path(as_path(path))
    try:
        with np.load(path, allow_pickle=False) as data:
            keys = set(data.files)
            if "t" not in keys and {"y", "dt"} <= keys:
                y = np.asarray(data["y"], dtype=float)
                t = float(data["dt"]) * np.arange(y.shape[0])
                _finite(path, y.reshape(y.shape[0], -1), [f"y{i}" for i in range(y[0].size)])
                return _trajectory(path, t, y, {"name": path.stem, "source": str(path)})
    except (OSError, ValueError) as exc:
        raise DatasetError(f"{path}: cannot read NPZ: {exc}") from None
    try:
        traj = Trajectory.from_npz(path)
    except (SerializationError, TrajectoryError) as exc:
        raise DatasetError(f"{path}: {exc}") from None
    meta = traj.meta
    if "name" not in meta:
        traj = traj.with_meta(name=path.stem, source=str(path))
    return traj


def read_csv(path: str | Path, *, time_column: str | int | None = "auto",
             columns: Sequence[str | int] | None = None, dt: float | None = None,
             delimiter: str = ",", units: str = "") -> Trajectory:
    """Read a CSV file: one row per sample, a time column (s) and value columns.

    Parameters
    ----------
    time_column : str, int, None or "auto"
        Column holding time in seconds. ``"auto"``: the one CSV rule of
        :mod:`motorbase.core.csvfile` (a header named ``t``/``time``/``times``/``timestamp``/
        ``time_s``, case-insensitive, else the first column), except that with ``dt`` given
        and no column named like time there is no time column. ``None``: no time column, then
        ``dt`` (s) gives the times ``0, dt, 2 dt ...``.
    columns : sequence of str or int, optional
        Value columns to keep (names need a header row); default all but the time column.
    """
    path = Path(as_path(path))
    table = read_csv_table(path, delimiter=delimiter, error=DatasetError)
    data, names, header, width = table.data, table.names, table.header, table.data.shape[1]
    tcol = _time_column(path, time_column, names, header, dt)
    keep = [i for i in range(width) if i != tcol] if columns is None else \
        [_column(path, c, names, header) for c in columns]
    if not keep:
        raise DatasetError(f"{path}: no value columns besides the time column")
    if tcol is None:
        if dt is None or not dt > 0:
            raise DatasetError(f"{path}: without a time column pass dt > 0 (s), got {dt!r}")
        t = dt * np.arange(data.shape[0])
    else:
        t = data[:, tcol]
    meta = {"name": path.stem, "source": str(path), "units": units,
            "columns": [names[i] for i in keep]}
    return _trajectory(path, t, data[:, keep], meta)


def _column(path: Path, col: str | int, names: list[str], header: list[str] | None) -> int:
    if isinstance(col, (int, np.integer)):
        if not 0 <= int(col) < len(names):
            raise DatasetError(f"{path}: column {col} out of range (0 .. {len(names) - 1})")
        return int(col)
    if header is None or col not in header:
        raise DatasetError(f"{path}: no column named {col!r}; columns: {names}")
    return header.index(col)


def _time_column(path: Path, time_column: Any, names: list[str], header: list[str] | None,
                 dt: float | None) -> int | None:
    if time_column is None:
        return None
    if time_column == "auto":
        if dt is not None and (header is None or not any(
                n.strip().lower() in TIME_NAMES for n in header)):
            return None          # "auto" with dt and no named time column: no time column
        return time_column_index(header)
    return _column(path, time_column, names, header)


# ------------------------------------------------------------------------ LASA
def read_lasa(shapes: Sequence[str] | None = None) -> list[Trajectory]:
    """The LASA handwriting demonstrations (7 per shape, 2-D, mm) of ``shapes`` (default all).

    Each trajectory's ``meta`` has ``name`` (the shape), ``index`` (0-6), ``units`` "mm".
    The demonstrations have different sampling steps: resample them onto one step
    (``frame_states(..., dt=...)``) before building an index.
    """
    from . import lasa

    if shapes is not None and (isinstance(shapes, (str, bytes)) or not np.iterable(shapes)
                               or not all(isinstance(s, str) for s in shapes)):
        raise DatasetError(f"shapes must be a list of LASA shape names, got {shapes!r:.60}")
    names = lasa.shape_names() if shapes is None else list(shapes)
    return [traj for name in names for traj in lasa.load_shape(name)]


# ------------------------------------------------------------------------- C3D
def read_c3d(path: str | Path, *, markers: Sequence[str] | None = None,
             missing: str = "error") -> Trajectory:
    """Marker trajectories of a C3D file (read with ``ezc3d``): ``y`` shape (T, 3 K).

    Columns are ``x, y, z`` of each selected marker (default all, file order), in the file's
    ``POINT:UNITS`` (``meta["units"]``; when the file leaves it empty, as ezc3d does by default,
    the C3D default ``"mm"`` is used and ``meta["units_note"]`` says so); times
    ``0, 1/rate, ...`` s from ``POINT:RATE``.

    Parameters
    ----------
    markers : sequence of str, optional
        Marker labels to keep.
    missing : {"error", "interpolate"}
        Occluded samples (NaN in ezc3d): raise a ``DatasetError`` naming marker and frame,
        or fill each gap by linear interpolation in time (ends held constant).
    """
    try:
        import ezc3d
    except ImportError:
        raise MissingExtraError("ezc3d", "io", "reading C3D motion capture files") from None
    path = Path(as_path(path))
    if not isinstance(missing, str) or missing not in ("error", "interpolate"):
        raise DatasetError(f"missing must be 'error' or 'interpolate', got {missing!r}")
    try:
        c3d = ezc3d.c3d(str(path))
        point = c3d["parameters"]["POINT"]
        labels = [str(s).strip() for s in point["LABELS"]["value"]]
        rate = float(np.asarray(point["RATE"]["value"]).ravel()[0])
        units_value = list(point["UNITS"]["value"]) if "UNITS" in point else []
        pts = np.asarray(c3d["data"]["points"], dtype=float)[:3]  # (3, M, T)
    except (RuntimeError, KeyError, IndexError, ValueError, OSError) as exc:
        raise DatasetError(f"{path}: cannot read C3D: {exc!r}") from None
    units = str(units_value[0]).strip() if units_value else ""
    units_note = None
    if not units:            # the C3D default (and ezc3d's when writing): millimetres
        units, units_note = "mm", "POINT:UNITS empty or absent in the file: the C3D default mm"
    chosen = list(range(len(labels))) if markers is None else [
        _marker(path, m, labels) for m in markers]
    if not chosen or not rate > 0:
        raise DatasetError(f"{path}: need at least one marker and POINT:RATE > 0, got "
                           f"{len(chosen)} markers, rate {rate}")
    y = pts[:, chosen, :].transpose(2, 1, 0).reshape(pts.shape[2], 3 * len(chosen))
    names = [f"{labels[m]}_{ax}" for m in chosen for ax in "xyz"]
    if missing == "interpolate":
        y = _fill_gaps(path, y, names)
    _finite(path, y, names, "frame")
    meta = {"name": path.stem, "source": str(path), "units": units, "columns": names,
            "markers": [labels[m] for m in chosen], "rate_hz": rate}
    if units_note:
        meta["units_note"] = units_note
    return _trajectory(path, np.arange(y.shape[0]) / rate, y, meta)


def _marker(path: Path, label: str, labels: list[str]) -> int:
    if label not in labels:
        raise DatasetError(f"{path}: no marker {label!r}; markers: {labels}")
    return labels.index(label)


def _fill_gaps(path: Path, y: np.ndarray, names: list[str]) -> np.ndarray:
    y = y.copy()
    frames = np.arange(y.shape[0])
    for c in range(y.shape[1]):
        good = np.isfinite(y[:, c])
        if not good.any():
            raise DatasetError(f"{path}: column {names[c]!r} has no valid sample to interpolate")
        y[~good, c] = np.interp(frames[~good], frames[good], y[good, c])
    return y


# ------------------------------------------------------------------------- BVH
def read_bvh(path: str | Path, *, output: str = "channels", unwrap: bool = True) -> Trajectory:
    """Read a BVH (Biovision hierarchy) motion capture file.

    ``output="channels"``: ``y`` = the channel values as written (T, C): positions in file
    units, rotations in degrees (unwrapped across +-180 deg if ``unwrap``).
    ``output="positions"``: ``y`` = world positions of every joint and end site (T, 3 J) by
    forward kinematics: a joint's local transform is translation ``OFFSET`` (+ its position
    channels) and rotation ``R = R_c1 R_c2 R_c3`` for its rotation channels in the listed
    order (intrinsic Euler angles, the BVH convention); ``p_child = p_parent +
    R_parent OFFSET_child``. Times ``0, dt, ...`` with ``dt`` the ``Frame Time``.
    """
    from ._bvh import forward_kinematics, parse_bvh

    path = Path(as_path(path))
    try:
        joints, dt, motion = parse_bvh(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DatasetError(f"{path}: cannot read BVH: {exc}") from None
    names = [f"{j.name}_{c}" for j in joints for c in j.channels]
    _finite(path, motion, names, "frame")
    if output == "channels":
        y = motion.copy()
        rot = [i for i, n in enumerate(names) if n.endswith("rotation")]
        if unwrap and rot:
            y[:, rot] = np.unwrap(y[:, rot], period=360.0, axis=0)
        columns = names
    elif output == "positions":
        y = forward_kinematics(joints, motion)
        columns = [f"{j.name}_{ax}" for j in joints for ax in "xyz"]
    else:
        raise DatasetError(f"output must be 'channels' or 'positions', got {output!r}")
    meta = {"name": path.stem, "source": str(path), "columns": columns, "output": output,
            "joints": [j.name for j in joints], "parents": [j.parent for j in joints],
            "offsets": [list(j.offset) for j in joints]}
    return _trajectory(path, dt * np.arange(y.shape[0]), y, meta)


# -------------------------------------------------------------------- ROS bags
def _anyreader(path: Path) -> Any:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise MissingExtraError("rosbags", "io", "reading ROS 1 / ROS 2 bags") from None
    if path.is_file() and path.suffix in (".db3", ".mcap"):
        path = path.parent
    if not path.exists():
        raise DatasetError(f"{path}: no such bag file or folder")
    return AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))


def rosbag_topics(path: str | Path) -> list[tuple[str, str, int]]:
    """``(topic, message type, message count)`` of every topic of a ROS 1 or ROS 2 bag."""
    path = Path(as_path(path))
    try:
        with _anyreader(path) as reader:
            return [(name, info.msgtype or "", int(info.msgcount))
                    for name, info in sorted(reader.topics.items())]
    except (MissingExtraError, DatasetError):
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises many unrelated types on bad files
        raise DatasetError(f"{path}: cannot read bag: {exc!r}") from None


def read_rosbag(path: str | Path, topic: str | None = None, *,
                joints: Sequence[str] | None = None, time: str = "header") -> Trajectory:
    """One topic of a ROS 1 ``.bag`` or ROS 2 bag folder (via ``rosbags``) as a trajectory.

    ``sensor_msgs/JointState``: ``y`` = positions of ``joints`` (default: the first message's
    names, in its order; later messages may order them differently), rad or m.
    ``geometry_msgs/PoseStamped``: ``y`` = ``[x, y, z, qw, qx, qy, qz]`` (m; unit quaternion,
    scalar first, signs made continuous).

    Parameters
    ----------
    topic : str, optional
        Needed when the bag has more than one JointState/PoseStamped topic.
    time : {"header", "log"}
        Sample times from ``header.stamp`` (falls back to the log time if every stamp is
        zero) or from the bag's receive time. Times start at 0 s; ``meta["t0_ns"]`` keeps
        the absolute start.
    """
    from ._rosbag import collect_messages

    path = Path(as_path(path))
    if not isinstance(time, str) or time not in ("header", "log"):
        raise DatasetError(f"time must be 'header' or 'log', got {time!r}")
    try:
        with _anyreader(path) as reader:
            return collect_messages(path, reader, topic, joints, time, _trajectory)
    except (MissingExtraError, DatasetError):
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises many unrelated types on bad files
        raise DatasetError(f"{path}: cannot read bag: {exc!r}") from None


# ------------------------------------------------------------------- dispatch
def read_any(path: str | Path, **options: Any) -> list[Trajectory]:
    """Read one file (or ROS 2 bag folder) with the reader its suffix names.

    ``.npz``, ``.csv``, ``.c3d``, ``.bvh``, ``.bag``, ``.mcap``/``.db3`` or a folder with
    ``metadata.yaml`` (ROS 2 bag). ``options`` go to that reader.
    """
    path = Path(as_path(path))
    suffix = path.suffix.lower()
    readers = {".npz": read_npz, ".csv": read_csv, ".c3d": read_c3d, ".bvh": read_bvh,
               ".bag": read_rosbag, ".mcap": read_rosbag, ".db3": read_rosbag}
    if path.is_dir() and (path / "metadata.yaml").exists():
        return [read_rosbag(path, **options)]
    if suffix not in readers:
        raise DatasetError(f"{path}: unknown file type {suffix!r}; readable: "
                           f"{sorted(readers)} or a ROS 2 bag folder")
    return [readers[suffix](path, **options)]
