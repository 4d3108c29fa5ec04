"""ROS 2 bags as a source (replay) and a sink (recording) of the stream loop, via rosbags.

:class:`BagSource` replays one topic of a bag on the loop's clock: the message logged
``dt`` seconds after the topic's first message is available from loop time ``dt`` on (the
newest one wins, as with a subscriber). :class:`BagSink` records every command as a ROS 2
message (``std_msgs/msg/Float64MultiArray`` or ``sensor_msgs/msg/JointState``) stamped with the
loop time, into a new bag that ``ros2 bag play`` and rosbags read. Messages are serialised
by rosbags with the ROS 2 Humble type store (the same bytes as on a DDS wire).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DatasetError, MissingExtraError, ParameterError
from .ros2_msgs import stamp

__all__ = ["BagSource", "BagSink", "BAG_COMMAND_TYPES", "BAG_OBSERVATION_TYPES"]

BAG_COMMAND_TYPES = ("std_msgs/msg/Float64MultiArray", "sensor_msgs/msg/JointState")
BAG_OBSERVATION_TYPES = ("sensor_msgs/msg/JointState", "geometry_msgs/msg/PoseStamped",
                         "std_msgs/msg/Float64MultiArray")


def _rosbags() -> Any:
    try:
        import rosbags.rosbag2
        import rosbags.typesys
    except ImportError:
        raise MissingExtraError("rosbags", "io", "ROS 2 bag replay and recording") from None
    return rosbags


def _typestore() -> Any:
    rb = _rosbags()
    return rb.typesys.get_typestore(rb.typesys.Stores.ROS2_HUMBLE)


def _observation(msgtype: str, msg: Any) -> np.ndarray:
    if msgtype == "sensor_msgs/msg/JointState":
        return np.asarray(msg.position, dtype=float)
    if msgtype == "std_msgs/msg/Float64MultiArray":
        return np.asarray(msg.data, dtype=float)
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z, q.w, q.x, q.y, q.z], dtype=float)


class BagSource:
    """Replay one topic of a ROS 2 bag, paced by the loop's clock.

    Parameters
    ----------
    path : path
        Bag folder (rosbag2, sqlite3 or mcap storage).
    topic : str
        Topic of ``sensor_msgs/JointState``, ``geometry_msgs/PoseStamped`` or
        ``std_msgs/Float64MultiArray`` messages.
    """

    def __init__(self, path: str | Path, topic: str) -> None:
        rb = _rosbags()
        path = Path(path)
        store = _typestore()
        try:
            with rb.rosbag2.Reader(path) as reader:
                conns = [c for c in reader.connections if c.topic == topic]
                if not conns:
                    found = sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections})
                    raise DatasetError(f"{path}: no topic {topic!r}; topics: {found}")
                msgtype = conns[0].msgtype
                if msgtype not in BAG_OBSERVATION_TYPES:
                    raise DatasetError(f"{path}: topic {topic!r} has type {msgtype}; replay "
                                       f"supports {', '.join(BAG_OBSERVATION_TYPES)}")
                times, rows = [], []
                for conn, log_ns, raw in reader.messages(connections=conns):
                    rows.append(_observation(msgtype, store.deserialize_cdr(raw, conn.msgtype)))
                    times.append(log_ns)
        except DatasetError:
            raise
        except Exception as exc:  # rosbags' own errors: unreadable or not a bag
            raise DatasetError(f"{path}: cannot read the bag ({type(exc).__name__}: {exc})") \
                from None
        if not rows:
            raise DatasetError(f"{path}: topic {topic!r} has no messages")
        self.msgtype = msgtype
        self.t = (np.asarray(times, dtype=np.int64) - times[0]) * 1e-9
        self.observations = rows
        self._next = 0

    @property
    def exhausted(self) -> bool:
        return self._next >= len(self.observations)

    def read(self, t: float) -> np.ndarray | None:
        if self.exhausted:
            return None
        i = int(np.searchsorted(self.t, t + 1e-12, side="right")) - 1
        if i < self._next:
            return None
        self._next = i + 1
        return self.observations[i]


class BagSink:
    """Record commands into a new ROS 2 bag (one topic).

    Parameters
    ----------
    path : path
        Bag folder to create; it must not exist (nothing is overwritten).
    topic : str
        e.g. ``"/forward_position_controller/commands"``.
    msgtype : {"std_msgs/msg/Float64MultiArray", "sensor_msgs/msg/JointState"}
    names : list of str, optional
        Joint names (JointState).
    """

    def __init__(self, path: str | Path, topic: str,
                 msgtype: str = "std_msgs/msg/Float64MultiArray",
                 names: list[str] | None = None) -> None:
        rb = _rosbags()
        if msgtype not in BAG_COMMAND_TYPES:
            raise ParameterError(f"BagSink: msgtype must be one of {BAG_COMMAND_TYPES}, "
                                 f"got {msgtype!r}")
        self.path = Path(path)
        if self.path.exists():
            raise ParameterError(f"BagSink: {self.path} exists; choose a new folder (a bag is "
                                 "never overwritten)")
        self.msgtype, self.names = msgtype, names
        self._store = _typestore()
        self._writer = rb.rosbag2.Writer(self.path, version=8)
        self._writer.open()
        self._conn = self._writer.add_connection(topic, msgtype, typestore=self._store)
        self.n_written = 0
        self._open = True

    def _message(self, t: float, y: np.ndarray, yd: np.ndarray) -> Any:
        T = self._store.types
        if self.msgtype == "std_msgs/msg/Float64MultiArray":
            layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
            return T["std_msgs/msg/Float64MultiArray"](layout=layout,
                                                        data=np.asarray(y, dtype=np.float64))
        sec, nsec = stamp(t)
        header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec,
                                                                               nanosec=nsec),
                                          frame_id="")
        names = self.names or [f"joint_{j}" for j in range(len(y))]
        return T["sensor_msgs/msg/JointState"](header=header, name=list(names),
                                               position=np.asarray(y, dtype=np.float64),
                                               velocity=np.asarray(yd, dtype=np.float64),
                                               effort=np.zeros(0))

    def write(self, t: float, y: np.ndarray, yd: np.ndarray) -> None:
        raw = self._store.serialize_cdr(self._message(t, y, yd), self.msgtype)
        self._writer.write(self._conn, int(round(t * 1e9)), raw)
        self.n_written += 1

    def close(self) -> None:
        if self._open:
            self._writer.close()
            self._open = False
