"""The ROS 2 message types the stream loop speaks, as Cyclone DDS structures.

ROS 2 maps a message ``pkg/msg/Type`` to the DDS type ``pkg::msg::dds_::Type_`` and a topic
``/name`` to the DDS topic ``rt/name`` (ROS 2 design article "Topic and Service name mapping
to DDS"); messages travel as XCDR1 (plain CDR) with a 4-byte encapsulation header. The
classes below declare the fields in the order of the ROS 2 Humble ``.msg`` files, so their
serialisation is byte-identical to rosbags' ``serialize_cdr`` for the same type (a test
holds them equal). They are built on first use, because ``cyclonedds`` is an optional
extra (``pip install 'motorbase[dds]'``).

Array layouts used by :mod:`motorbase.runtime`:

* ``sensor_msgs/JointState`` -- ``position`` (D,) and ``velocity`` (D,), joint ``name`` list;
* ``std_msgs/Float64MultiArray`` -- ``data`` (D,): a ros2_control forward command controller;
* ``geometry_msgs/PoseStamped`` -- 7 values ``x, y, z, qw, qx, qy, qz`` (m; scalar-first
  quaternion, as motorbase's importers read poses);
* ``trajectory_msgs/JointTrajectory`` -- a whole plan: points with positions, velocities and
  ``time_from_start``.
"""

# no "from __future__ import annotations": cyclonedds resolves the field types at run time

import functools
import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..errors import MissingExtraError, ParameterError

__all__ = ["MESSAGE_TYPES", "ros_types", "dds_topic", "stamp", "to_message", "from_message"]

MESSAGE_TYPES = ("sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray",
                 "geometry_msgs/msg/PoseStamped", "trajectory_msgs/msg/JointTrajectory")


def dds_topic(topic: str) -> str:
    """ROS 2 topic ``/a/b`` (or ``a/b``) -> DDS topic ``rt/a/b``."""
    if not isinstance(topic, str) or not topic.strip("/"):
        raise ParameterError(f"a ROS 2 topic name like '/joint_states' is needed, got {topic!r}")
    return "rt/" + topic.strip("/")


@functools.lru_cache(maxsize=1)
def ros_types() -> SimpleNamespace:
    """The Cyclone DDS structure classes, by ROS 2 type name (and short name)."""
    try:
        from cyclonedds.idl import IdlStruct
        from cyclonedds.idl.types import float64, int32, sequence, uint32
    except ImportError:  # pragma: no cover - exercised where the extra is absent
        raise MissingExtraError("cyclonedds", "dds", "ROS 2 topics over DDS") from None

    @dataclass
    class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
        sec: int32
        nanosec: uint32

    @dataclass
    class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
        sec: int32
        nanosec: uint32

    @dataclass
    class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
        stamp: Time
        frame_id: str

    @dataclass
    class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
        header: Header
        name: sequence[str]
        position: sequence[float64]
        velocity: sequence[float64]
        effort: sequence[float64]

    @dataclass
    class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
        label: str
        size: uint32
        stride: uint32

    @dataclass
    class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
        dim: sequence[MultiArrayDimension]
        data_offset: uint32

    @dataclass
    class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
        layout: MultiArrayLayout
        data: sequence[float64]

    @dataclass
    class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
        x: float64
        y: float64
        z: float64

    @dataclass
    class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
        x: float64
        y: float64
        z: float64
        w: float64

    @dataclass
    class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
        position: Point
        orientation: Quaternion

    @dataclass
    class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
        header: Header
        pose: Pose

    @dataclass
    class JointTrajectoryPoint(IdlStruct,
                               typename="trajectory_msgs::msg::dds_::JointTrajectoryPoint_"):
        positions: sequence[float64]
        velocities: sequence[float64]
        accelerations: sequence[float64]
        effort: sequence[float64]
        time_from_start: Duration

    @dataclass
    class JointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectory_"):
        header: Header
        joint_names: sequence[str]
        points: sequence[JointTrajectoryPoint]

    ns = SimpleNamespace(Time=Time, Duration=Duration, Header=Header, JointState=JointState,
                         MultiArrayDimension=MultiArrayDimension,
                         MultiArrayLayout=MultiArrayLayout, Float64MultiArray=Float64MultiArray,
                         Point=Point, Quaternion=Quaternion, Pose=Pose, PoseStamped=PoseStamped,
                         JointTrajectoryPoint=JointTrajectoryPoint,
                         JointTrajectory=JointTrajectory)
    ns.by_name = {"sensor_msgs/msg/JointState": JointState,
                  "std_msgs/msg/Float64MultiArray": Float64MultiArray,
                  "geometry_msgs/msg/PoseStamped": PoseStamped,
                  "trajectory_msgs/msg/JointTrajectory": JointTrajectory}
    return ns


def _check_type(msgtype: str) -> None:
    if msgtype not in MESSAGE_TYPES:
        raise ParameterError(f"unsupported message type {msgtype!r}; supported: "
                             f"{', '.join(MESSAGE_TYPES)}")


def stamp(t: float) -> tuple[int, int]:
    """Seconds -> ``(sec, nanosec)`` of ``builtin_interfaces/Time``."""
    ns = int(round(float(t) * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def to_message(msgtype: str, t: float, y: np.ndarray, yd: np.ndarray | None = None,
               names: list[str] | None = None, frame_id: str = "") -> Any:
    """A Cyclone DDS message of ``msgtype`` carrying the command ``y`` (and ``yd``).

    ``t`` (s) becomes the header stamp. For a PoseStamped ``y`` holds the 7 pose values.
    For a JointTrajectory ``y`` (n, D) and ``yd`` (n, D) are its points and ``t`` (n,) their
    times from start.
    """
    _check_type(msgtype)
    T = ros_types()
    y = np.asarray(y, dtype=float)
    if msgtype == "trajectory_msgs/msg/JointTrajectory":
        times = np.atleast_1d(np.asarray(t, dtype=float))
        vel = np.zeros_like(y) if yd is None else np.asarray(yd, dtype=float)
        points = [T.JointTrajectoryPoint(list(map(float, y[i])), list(map(float, vel[i])), [], [],
                                         T.Duration(*stamp(times[i])))
                  for i in range(y.shape[0])]
        joint_names = names or [f"joint_{j}" for j in range(y.shape[1])]
        return T.JointTrajectory(T.Header(T.Time(0, 0), frame_id), joint_names, points)
    header = T.Header(T.Time(*stamp(t)), frame_id)
    if msgtype == "sensor_msgs/msg/JointState":
        joint_names = names or [f"joint_{j}" for j in range(y.size)]
        vel = [] if yd is None else list(map(float, yd))
        return T.JointState(header, list(joint_names), list(map(float, y)), vel, [])
    if msgtype == "std_msgs/msg/Float64MultiArray":
        return T.Float64MultiArray(T.MultiArrayLayout([], 0), list(map(float, y)))
    if y.size != 7:
        raise ParameterError(f"a PoseStamped carries 7 values (x, y, z, qw, qx, qy, qz), got "
                             f"{y.size}")
    x, yy, z, qw, qx, qy, qz = map(float, y)
    return T.PoseStamped(header, T.Pose(T.Point(x, yy, z), T.Quaternion(qx, qy, qz, qw)))


def from_message(msgtype: str, msg: Any) -> tuple[float, np.ndarray]:
    """``(t, values)`` of a received message (stamp in s; the array layout above).

    Works for Cyclone DDS messages and for rosbags' deserialised messages alike (same
    field names). A JointState gives its positions; a PoseStamped its 7 pose values.
    """
    _check_type(msgtype)
    if msgtype == "trajectory_msgs/msg/JointTrajectory":
        raise ParameterError("a JointTrajectory is a whole plan, not an observation")
    if msgtype == "std_msgs/msg/Float64MultiArray":
        return math.nan, np.asarray(msg.data, dtype=float)
    st = msg.header.stamp
    t = float(st.sec) + 1e-9 * float(st.nanosec)
    if msgtype == "sensor_msgs/msg/JointState":
        return t, np.asarray(msg.position, dtype=float)
    p, q = msg.pose.position, msg.pose.orientation
    return t, np.array([p.x, p.y, p.z, q.w, q.x, q.y, q.z], dtype=float)
