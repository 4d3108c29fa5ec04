"""ROS 2 topics over DDS (Cyclone DDS), confined to this machine by default.

:class:`DDSSink` publishes each command of a :class:`~motorbase.runtime.StreamLoop` and
:class:`DDSSource` subscribes to observations, under ROS 2's naming (topic ``/joint_states``
is the DDS topic ``rt/joint_states``, type ``sensor_msgs::msg::dds_::JointState_``; see
:mod:`motorbase.runtime.ros2_msgs`), so a ROS 2 node on the same domain -- e.g. a
ros2_control ``forward_command_controller`` listening on ``/<controller>/commands`` -- reads
them without a bridge.

Quality of service (ROS 2's ``rmw_qos_profile_default`` and ``rmw_qos_profile_sensor_data``):
commands are **reliable**, keep-last 10, volatile; observations use the **sensor-data**
profile, best effort, keep-last 5, volatile.

Network. :func:`loopback_config` is the default configuration: the loopback interface only,
multicast off, and 127.0.0.1 as the only unicast discovery peer, so nothing leaves the
machine. Pass ``config=`` (a Cyclone XML string) to :func:`domain` to reach a robot on a
network -- and set the same ``ROS_DOMAIN_ID`` on both sides.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from ..errors import MissingExtraError, ParameterError
from .ros2_msgs import MESSAGE_TYPES, dds_topic, from_message, ros_types, to_message

__all__ = ["loopback_config", "domain", "DDSSink", "DDSSource", "COMMAND_QOS", "SENSOR_QOS"]

COMMAND_QOS = "reliable"
SENSOR_QOS = "sensor-data"

_DOMAINS: dict[int, Any] = {}
_LOCK = threading.Lock()


def loopback_config(max_participants: int = 64) -> str:
    """Cyclone DDS XML: loopback interface, no multicast, 127.0.0.1 as the only peer.

    ``max_participants`` bounds the participant indices probed on 127.0.0.1 (unicast
    discovery sends to one port per possible participant).
    """
    return (
        '<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any"><General>'
        '<Interfaces><NetworkInterface address="127.0.0.1" multicast="false"/></Interfaces>'
        '<AllowMulticast>false</AllowMulticast></General><Discovery>'
        '<ParticipantIndex>auto</ParticipantIndex>'
        f'<MaxAutoParticipantIndex>{int(max_participants)}</MaxAutoParticipantIndex>'
        '<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>')


def _dds() -> Any:
    try:
        import cyclonedds.domain
        import cyclonedds.pub
        import cyclonedds.qos
        import cyclonedds.sub
        import cyclonedds.topic
        import cyclonedds.util
    except ImportError:
        raise MissingExtraError("cyclonedds", "dds", "ROS 2 topics over DDS") from None
    return cyclonedds


def domain(domain_id: int = 0, config: str | None = None) -> Any:
    """The process's participant on ``domain_id`` (created once, with ``config``).

    The first call for a domain fixes its configuration (default :func:`loopback_config`);
    a later call with another ``config`` raises, because Cyclone reads it only once.
    """
    dds = _dds()
    if not isinstance(domain_id, int) or not 0 <= domain_id <= 232:
        raise ParameterError(f"domain_id must be an integer in 0..232 (ROS_DOMAIN_ID), got "
                             f"{domain_id!r}")
    cfg = loopback_config() if config is None else config
    with _LOCK:
        if domain_id in _DOMAINS:
            dom, participant, used = _DOMAINS[domain_id]
            if used != cfg:
                raise ParameterError(f"DDS domain {domain_id} is already configured in this "
                                     "process with another config")
            return participant
        dom = dds.domain.Domain(domain_id, config=cfg)
        participant = dds.domain.DomainParticipant(domain_id)
        _DOMAINS[domain_id] = (dom, participant, cfg)
        return participant


def _qos(kind: str) -> Any:
    dds = _dds()
    Policy, Qos, duration = dds.qos.Policy, dds.qos.Qos, dds.util.duration
    if kind == COMMAND_QOS:
        return Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10),
                   Policy.Durability.Volatile)
    if kind == SENSOR_QOS:
        return Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5),
                   Policy.Durability.Volatile)
    raise ParameterError(f"qos must be {COMMAND_QOS!r} or {SENSOR_QOS!r}, got {kind!r}")


def _check(msgtype: str) -> None:
    if msgtype not in MESSAGE_TYPES:
        raise ParameterError(f"unsupported message type {msgtype!r}; supported: "
                             f"{', '.join(MESSAGE_TYPES)}")


class DDSSink:
    """Publish commands on a ROS 2 topic.

    Parameters
    ----------
    topic : str
        ROS 2 topic, e.g. ``"/forward_position_controller/commands"``.
    msgtype : str, default ``"std_msgs/msg/Float64MultiArray"``
        Or ``"sensor_msgs/msg/JointState"`` (position + velocity, joint ``names``).
    names : list of str, optional
        Joint names (JointState).
    qos : {"reliable", "sensor-data"}, default "reliable"
    domain_id : int, default 0
    """

    def __init__(self, topic: str, msgtype: str = "std_msgs/msg/Float64MultiArray",
                 names: list[str] | None = None, qos: str = COMMAND_QOS,
                 domain_id: int = 0) -> None:
        _check(msgtype)
        dds = _dds()
        participant = domain(domain_id)
        cls = ros_types().by_name[msgtype]
        self.topic, self.msgtype, self.names = topic, msgtype, names
        self._topic = dds.topic.Topic(participant, dds_topic(topic), cls)
        self._writer = dds.pub.DataWriter(participant, self._topic, qos=_qos(qos))
        self.n_written = 0

    @property
    def n_matched(self) -> int:
        """Subscribers currently matched (0 when a subscriber vanished)."""
        return len(self._writer.get_matched_subscriptions())

    def wait_for_subscribers(self, n: int = 1, timeout: float = 5.0) -> bool:
        """Block until ``n`` subscribers match or ``timeout`` s pass; True when they did."""
        import time

        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.n_matched >= n:
                return True
            time.sleep(0.01)
        return self.n_matched >= n

    def publish(self, message: Any) -> None:
        """Write one ready-made message (e.g. a whole JointTrajectory)."""
        self._writer.write(message)
        self.n_written += 1

    def write(self, t: float, y: np.ndarray, yd: np.ndarray) -> None:
        self.publish(to_message(self.msgtype, t, y, yd, self.names))

    def close(self) -> None:
        """Nothing to release per sink (the participant lives as long as the process)."""


class DDSSource:
    """Subscribe to observations on a ROS 2 topic; ``read`` returns the newest one.

    Parameters
    ----------
    topic : str
        ROS 2 topic, e.g. ``"/partner/pose"``.
    msgtype : str, default ``"geometry_msgs/msg/PoseStamped"``
    qos : {"sensor-data", "reliable"}, default "sensor-data"
        Must be compatible with the publisher's (a reliable reader does not match a
        best-effort writer).
    domain_id : int, default 0
    """

    def __init__(self, topic: str, msgtype: str = "geometry_msgs/msg/PoseStamped",
                 qos: str = SENSOR_QOS, domain_id: int = 0) -> None:
        _check(msgtype)
        if msgtype == "trajectory_msgs/msg/JointTrajectory":
            raise ParameterError("DDSSource reads observations; a JointTrajectory is a plan")
        dds = _dds()
        participant = domain(domain_id)
        cls = ros_types().by_name[msgtype]
        self.topic, self.msgtype = topic, msgtype
        self._topic = dds.topic.Topic(participant, dds_topic(topic), cls)
        self._reader = dds.sub.DataReader(participant, self._topic, qos=_qos(qos))
        self.n_received = 0
        self.exhausted = False
        self.last_stamp = float("nan")

    @property
    def n_matched(self) -> int:
        """Publishers currently matched."""
        return len(self._reader.get_matched_publications())

    def take(self) -> list[tuple[float, np.ndarray]]:
        """Every message that arrived since the last call, oldest first: ``(stamp s, values)``."""
        out = []
        for sample in self._reader.take(N=256):
            out.append(from_message(self.msgtype, sample))
        self.n_received += len(out)
        return out

    def read(self, t: float) -> np.ndarray | None:
        """The newest observation that arrived since the last read (older ones are dropped)."""
        got = self.take()
        if not got:
            return None
        self.last_stamp = got[-1][0]
        return got[-1][1]
