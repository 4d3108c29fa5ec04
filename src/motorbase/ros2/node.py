"""The ROS 2 nodes: parameters, publishers, the ``execute`` action, all on :class:`StreamLoop`.

Parameters of :class:`PrimitiveNode` (``ros2 run ... --ros-args -p name:=value``):

=====================  ==========================================================  =========
``primitive``          path of a primitive JSON (``motorbase fit``)                 required
``rate_hz``            command rate                                                 250.0
``goal``               new goal (``[nan]``: the primitive's)                        [nan]
``limits``             path of a ``Limits.to_dict()`` JSON (empty: none)            ""
``mode``               ``stream`` (step-wise commands) or ``trajectory`` (whole)    stream
``command_topic``      forward command controller input                             /forward_position_controller/commands
``trajectory_topic``   joint trajectory controller input                            /joint_trajectory_controller/joint_trajectory
``joint_names``        names in JointTrajectory / feedback (``[""]``: joint_0 ..)  [""]
``priority``           SCHED_FIFO priority of the loop thread (0: normal)           0
=====================  ==========================================================  =========

The ``execute`` action (``control_msgs/action/FollowJointTrajectory``): the goal's last
trajectory point, when given, is the new goal of the primitive; the plan is made feasible
(:func:`motorbase.runtime.plan.feasible_runner`) and streamed; every tick publishes feedback
(``desired`` = the command sent); the result's ``error_code`` is ``SUCCESSFUL`` (0), or
``INVALID_GOAL`` (-1) when the goal cannot be planned within the limits, or
``PATH_TOLERANCE_VIOLATED`` (-4) when the loop stopped early (limit, overrun policy).
"""

from __future__ import annotations

import json
import threading
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..errors import MissingExtraError, MotorbaseError, ParameterError

__all__ = ["PrimitiveNode", "RecognizerNode", "ros_api", "main", "DEFAULTS"]

DEFAULTS: dict[str, Any] = {
    # array defaults hold one sentinel (NaN / "") because ROS 2 infers a parameter's type
    # from its default and cannot from an empty list
    "primitive": "", "rate_hz": 250.0, "goal": [float("nan")], "limits": "", "mode": "stream",
    "command_topic": "/forward_position_controller/commands",
    "trajectory_topic": "/joint_trajectory_controller/joint_trajectory",
    "joint_names": [""], "priority": 0,
}
SUCCESSFUL, INVALID_GOAL, PATH_TOLERANCE_VIOLATED = 0, -1, -4


def ros_api() -> SimpleNamespace:
    """rclpy and the message classes the nodes use, from a sourced ROS 2 installation."""
    try:
        import rclpy
        import rclpy.action
        from builtin_interfaces.msg import Duration
        from control_msgs.action import FollowJointTrajectory
        from geometry_msgs.msg import PoseStamped
        from std_msgs.msg import Float64MultiArray
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    except ImportError:
        err = MissingExtraError("rclpy", "dds", "the ROS 2 node")
        err.msg = ("the ROS 2 node needs rclpy, control_msgs and trajectory_msgs, which are "
                    "not on PyPI: source a ROS 2 installation (e.g. 'source "
                    "/opt/ros/humble/setup.bash') and run with its Python; without ROS 2, "
                    "'motorbase serve --transport dds' publishes the same topics")
        err.args = (err.msg,)
        raise err from None
    return SimpleNamespace(rclpy=rclpy, ActionServer=rclpy.action.ActionServer,
                           Float64MultiArray=Float64MultiArray, JointTrajectory=JointTrajectory,
                           JointTrajectoryPoint=JointTrajectoryPoint, Duration=Duration,
                           PoseStamped=PoseStamped, FollowJointTrajectory=FollowJointTrajectory)


def _duration(ros: Any, t: float) -> Any:
    ns = int(round(t * 1e9))
    return ros.Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class _PublisherSink:
    """StreamLoop sink publishing Float64MultiArray commands on an rclpy publisher."""

    def __init__(self, ros: Any, publisher: Any) -> None:
        self.ros, self.publisher = ros, publisher
        self.n_written = 0

    def write(self, t: float, y: np.ndarray, yd: np.ndarray) -> None:
        self.publisher.publish(self.ros.Float64MultiArray(data=[float(v) for v in y]))
        self.n_written += 1

    def close(self) -> None:
        pass


class _Tee:
    """Send each command to a sink and report it to a hook (action feedback)."""

    def __init__(self, sink: Any, on_command: Any) -> None:
        self.sink, self.on_command = sink, on_command

    def write(self, t: float, y: np.ndarray, yd: np.ndarray) -> None:
        self.sink.write(t, y, yd)
        self.on_command(t, y, yd)

    def close(self) -> None:
        self.sink.close()


class _NodeBase:
    def __init__(self, name: str, ros: Any, parameters: dict[str, Any]) -> None:
        self.ros = ros if ros is not None else ros_api()
        self.node = self.ros.rclpy.create_node(name)
        for key, default in parameters.items():
            self.node.declare_parameter(key, default)

    def param(self, name: str) -> Any:
        return self.node.get_parameter(name).value

    def _limits(self) -> Any:
        path = self.param("limits")
        if not path:
            return None
        from ..core.limits import Limits

        try:
            return Limits.from_dict(json.loads(Path(path).read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            raise ParameterError(f"parameter limits: cannot read {path!r} ({exc})") from None

    def _priority(self) -> int | None:
        p = int(self.param("priority") or 0)
        return p if p > 0 else None


class PrimitiveNode(_NodeBase):
    """Stream or send a saved primitive (parameters: see the module docstring).

    Parameters
    ----------
    ros : namespace, optional
        rclpy and message classes as :func:`ros_api` returns them (default: the real ones).
    name : str
        Node name.
    sink : object with write/close, optional
        Where streamed commands go instead of the rclpy publisher (e.g. a
        :class:`~motorbase.runtime.dds.DDSSink`: the same topic without rclpy).
    """

    def __init__(self, ros: Any = None, name: str = "motorbase_primitive",
                 sink: Any = None) -> None:
        super().__init__(name, ros, DEFAULTS)
        from ..primitives import load_primitive

        path = self.param("primitive")
        if not path:
            raise ParameterError("parameter primitive: the path of a primitive JSON is required")
        self.primitive = load_primitive(path)
        self.rate_hz = float(self.param("rate_hz"))
        if not self.rate_hz > 0:
            raise ParameterError(f"parameter rate_hz must be > 0, got {self.rate_hz}")
        mode = self.param("mode")
        if mode not in ("stream", "trajectory"):
            raise ParameterError(f"parameter mode must be 'stream' or 'trajectory', got {mode!r}")
        self.mode = mode
        self.limits = self._limits()
        n = self.primitive.n_dims_
        names = [s for s in (self.param("joint_names") or []) if s]
        self.joint_names = names or [f"joint_{j}" for j in range(n)]
        if len(self.joint_names) != n:
            raise ParameterError(f"parameter joint_names has {len(self.joint_names)} names, the "
                                 f"primitive {n} dimensions")
        self.command_pub = self.node.create_publisher(self.ros.Float64MultiArray,
                                                      self.param("command_topic"), 10)
        self.trajectory_pub = self.node.create_publisher(self.ros.JointTrajectory,
                                                         self.param("trajectory_topic"), 10)
        self.sink = sink
        self.action = self.ros.ActionServer(self.node, self.ros.FollowJointTrajectory, "execute",
                                            execute_callback=self._execute)
        self._lock = threading.Lock()
        self.last_report = None

    def _goal(self, goal: Any = None) -> np.ndarray | None:
        if goal is None:
            g = [float(v) for v in (self.param("goal") or [])]
            if not g or (len(g) == 1 and np.isnan(g[0])):
                return None                  # the declared default: the primitive's goal
            goal = g
        goal = np.asarray(goal, dtype=float).reshape(-1)
        if goal.size != self.primitive.n_dims_:
            raise ParameterError(f"goal has {goal.size} values, the primitive "
                                 f"{self.primitive.n_dims_} dimensions")
        return goal

    def plan(self, goal: Any = None):
        """``(runner, plan, k)`` for ``goal`` (default: the parameter's), feasible for the limits."""
        from ..runtime.plan import feasible_runner

        return feasible_runner(self.primitive, 1.0 / self.rate_hz, self.limits, goal=self._goal(goal))

    def trajectory_message(self, goal: Any = None) -> Any:
        """The whole plan as a ``trajectory_msgs/JointTrajectory``."""
        _, plan, _ = self.plan(goal)
        points = [self.ros.JointTrajectoryPoint(positions=[float(v) for v in plan.y[i]],
                                                velocities=[float(v) for v in plan.yd[i]],
                                                time_from_start=_duration(self.ros, plan.t[i]))
                  for i in range(plan.n_steps)]
        return self.ros.JointTrajectory(joint_names=list(self.joint_names), points=points)

    def send_trajectory(self, goal: Any = None) -> Any:
        """Publish the whole plan on ``trajectory_topic``; return the message."""
        msg = self.trajectory_message(goal)
        self.trajectory_pub.publish(msg)
        return msg

    def stream(self, goal: Any = None, on_command: Any = None):
        """Stream the plan on ``command_topic`` (or ``sink``); return the LoopReport."""
        from ..runtime import PrimitiveController, StreamLoop

        runner, plan, _ = self.plan(goal)
        sink = _PublisherSink(self.ros, self.command_pub) if self.sink is None else self.sink
        if on_command is not None:
            sink = _Tee(sink, on_command)
        with self._lock:
            loop = StreamLoop(None, PrimitiveController(runner, n_steps=plan.n_steps - 1), sink,
                              self.rate_hz, limits=self.limits, priority=self._priority())
            self.last_report = loop.run()
        return self.last_report

    def _execute(self, goal_handle: Any) -> Any:
        Action = self.ros.FollowJointTrajectory
        result = Action.Result()
        points = list(getattr(goal_handle.request.trajectory, "points", []) or [])
        goal = list(points[-1].positions) if points else None

        def feedback(t, y, yd):
            fb = Action.Feedback()
            fb.joint_names = list(self.joint_names)
            fb.desired = self.ros.JointTrajectoryPoint(
                positions=[float(v) for v in y], velocities=[float(v) for v in yd],
                time_from_start=_duration(self.ros, t))
            goal_handle.publish_feedback(fb)

        try:
            report = self.stream(goal, on_command=feedback)
        except MotorbaseError as exc:
            result.error_code, result.error_string = INVALID_GOAL, str(exc)
            goal_handle.abort()
            return result
        if report.stop_reason in ("completed",):
            result.error_code, result.error_string = SUCCESSFUL, ""
            goal_handle.succeed()
        else:
            result.error_code = PATH_TOLERANCE_VIOLATED
            result.error_string = f"stopped early: {report.stop_reason} {report.error}".strip()
            goal_handle.abort()
        return result


class RecognizerNode(_NodeBase):
    """Recognise a partner online and publish the retargeted robot command.

    Parameters (besides ``rate_hz``, ``command_topic``, ``priority``): ``database`` (a motion
    store with paired recordings), ``index`` (its paired index name, default ``handover``),
    ``partner_topic`` (``std_msgs/Float64MultiArray`` frames of the partner's markers, or
    ``geometry_msgs/PoseStamped`` with ``partner_type`` = ``pose``).
    """

    PARAMETERS = {"database": "", "index": "handover", "partner_topic": "/partner/markers",
                  "partner_type": "array", "rate_hz": 250.0,
                  "command_topic": "/forward_position_controller/commands", "priority": 0,
                  "source_timeout_s": 1.0}

    def __init__(self, ros: Any = None, name: str = "motorbase_recognizer",
                 recognizer: Any = None, sink: Any = None) -> None:
        super().__init__(name, ros, self.PARAMETERS)
        from ..recognition import Recognizer, RetargetStream
        from ..runtime import QueueSource

        if recognizer is None:
            from ..database import MotionStore
            from ..recognition import load_paired

            path = self.param("database")
            if not path:
                raise ParameterError("parameter database: a motion store with paired "
                                     "recordings is required")
            with MotionStore(path, readonly=True) as store:
                recognizer = Recognizer(load_paired(store, self.param("index")))
        self.recognizer = recognizer
        self.rate_hz = float(self.param("rate_hz"))
        self.source = QueueSource()
        kind = self.param("partner_type")
        if kind not in ("array", "pose"):
            raise ParameterError(f"parameter partner_type must be 'array' or 'pose', got {kind!r}")
        msg_type = self.ros.Float64MultiArray if kind == "array" else self.ros.PoseStamped
        self.subscription = self.node.create_subscription(msg_type, self.param("partner_topic"),
                                                          self._on_partner, 10)
        self._kind = kind
        self.command_pub = self.node.create_publisher(self.ros.Float64MultiArray,
                                                      self.param("command_topic"), 10)
        self.stream_ = RetargetStream(rate_hz=self.rate_hz)
        self.stream_.reset(recognizer.rest_pose)
        self.sink = sink

    def _on_partner(self, msg: Any) -> None:
        if self._kind == "array":
            self.source.push(msg.data)
        else:
            p, q = msg.pose.position, msg.pose.orientation
            self.source.push([p.x, p.y, p.z, q.w, q.x, q.y, q.z])

    def run(self, duration: float | None = None):
        """Run the loop until the partner stream stops (``source_timeout_s``) or ``duration``."""
        from ..runtime import RecognizerController, StreamLoop

        self.controller = RecognizerController(self.recognizer, self.stream_)
        sink = _PublisherSink(self.ros, self.command_pub) if self.sink is None else self.sink
        loop = StreamLoop(self.source, self.controller, sink, self.rate_hz,
                          source_timeout=float(self.param("source_timeout_s")),
                          priority=self._priority())
        return loop.run(duration=duration)


def main(args: list[str] | None = None) -> None:  # pragma: no cover - needs a ROS 2 install
    """Entry point for ``ros2 run`` / ``python -m motorbase.ros2.node``: a PrimitiveNode.

    ``mode:=trajectory`` publishes the plan once; ``mode:=stream`` streams it once at start
    and then serves ``execute`` goals until shut down.
    """
    ros = ros_api()
    ros.rclpy.init(args=args)
    node = PrimitiveNode(ros)
    try:
        if node.mode == "trajectory":
            node.send_trajectory()
        else:
            threading.Thread(target=node.stream, daemon=True).start()
        ros.rclpy.spin(node.node)
    finally:
        node.node.destroy_node()
        ros.rclpy.shutdown()


if __name__ == "__main__":  # pragma: no cover
    main()
