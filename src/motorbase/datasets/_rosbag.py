"""Turn the messages of one bag topic (``rosbags.highlevel.AnyReader``) into a trajectory.

Handles ``sensor_msgs/msg/JointState`` (joint positions, matched by name) and
``geometry_msgs/msg/PoseStamped`` (position + scalar-first quaternion). Used by
:func:`motorbase.datasets.importers.read_rosbag`; ``rosbags`` itself is imported there.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.quaternion import make_continuous
from ..errors import DatasetError

__all__ = ["JOINT_STATE", "POSE_STAMPED", "SUPPORTED", "collect_messages"]

JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
SUPPORTED = (JOINT_STATE, POSE_STAMPED)


def _pick_topic(path: Path, reader: Any, topic: str | None) -> Any:
    usable = {c.topic: c for c in reader.connections if c.msgtype in SUPPORTED}
    if topic is None:
        if len(usable) != 1:
            raise DatasetError(f"{path}: pass topic=...; the bag has {len(usable)} JointState/"
                               f"PoseStamped topics: {sorted(usable)}")
        topic = next(iter(usable))
    if topic not in usable:
        found = sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections})
        raise DatasetError(f"{path}: no JointState or PoseStamped topic {topic!r}; topics: "
                           f"{found}")
    return [c for c in reader.connections if c.topic == topic]


def _joint_row(path: Path, msg: Any, joints: list[str], i: int) -> np.ndarray:
    names = list(msg.name)
    pos = np.asarray(msg.position, dtype=float)
    if len(names) != pos.size:
        raise DatasetError(f"{path}: message {i} has {len(names)} joint names but "
                           f"{pos.size} positions")
    try:
        return pos[[names.index(j) for j in joints]]
    except ValueError:
        missing = [j for j in joints if j not in names]
        raise DatasetError(f"{path}: message {i} lacks joint(s) {missing}; it has {names}") \
            from None


def _pose_row(msg: Any) -> np.ndarray:
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z, q.w, q.x, q.y, q.z], dtype=float)


def _times(path: Path, stamps: np.ndarray, logs: np.ndarray, time: str) -> np.ndarray:
    use = logs if time == "log" or not stamps.any() else stamps
    steps = np.diff(use)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise DatasetError(f"{path}: message {i} is not later than message {i - 1} "
                           f"({use[i]} ns vs {use[i - 1]} ns); drop duplicates or use "
                           f"time='log'")
    return use


def collect_messages(path: Path, reader: Any, topic: str | None,
                     joints: Sequence[str] | None, time: str, make: Callable) -> Any:
    """Read every message of ``topic`` and build the trajectory with ``make``."""
    conns = _pick_topic(path, reader, topic)
    msgtype = conns[0].msgtype
    names = None if joints is None else list(joints)
    rows, stamps, logs = [], [], []
    for i, (conn, log_ns, raw) in enumerate(reader.messages(connections=conns)):
        msg = reader.deserialize(raw, conn.msgtype)
        if msgtype == JOINT_STATE:
            if names is None:
                names = list(msg.name)
            rows.append(_joint_row(path, msg, names, i))
        else:
            rows.append(_pose_row(msg))
        stamps.append(int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec))
        logs.append(int(log_ns))
    if len(rows) < 2:
        raise DatasetError(f"{path}: topic {conns[0].topic!r} holds {len(rows)} message(s); "
                           "a trajectory needs at least 2")
    ns = _times(path, np.asarray(stamps, np.int64), np.asarray(logs, np.int64), time)
    y = np.stack(rows)
    if msgtype == POSE_STAMPED:
        norms = np.linalg.norm(y[:, 3:], axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-3):
            i = int(np.argmax(np.abs(norms - 1.0)))
            raise DatasetError(f"{path}: message {i} has a non-unit quaternion (norm "
                               f"{norms[i]:.6g})")
        y[:, 3:] = make_continuous(y[:, 3:] / norms[:, None])
        columns, units = ["x", "y", "z", "qw", "qx", "qy", "qz"], "m; quaternion (w, x, y, z)"
    else:
        columns, units = list(names or []), "rad or m (per joint)"
    bad = ~np.isfinite(y)
    if bad.any():
        r, c = (int(v) for v in np.argwhere(bad)[0])
        raise DatasetError(f"{path}: message {r}, field {columns[c]!r} is not finite")
    meta = {"name": conns[0].topic.strip("/").replace("/", "_") or path.stem,
            "source": str(path), "topic": conns[0].topic, "msgtype": msgtype,
            "columns": columns, "units": units, "t0_ns": int(ns[0])}
    return make(path, (ns - ns[0]) * 1e-9, y, meta)
