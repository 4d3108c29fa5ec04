"""A stand-in for rclpy and the ROS 2 message packages, for testing motorbase.ros2 without ROS.

It implements exactly the calls the nodes make (create_node, declare/get_parameter,
create_publisher/subscription, ActionServer, goal handles) and plain message classes with the
ROS 2 field names; publishers record what they were given.
"""

from __future__ import annotations

from types import SimpleNamespace


class _Msg:
    _fields: dict = {}

    def __init__(self, **kwargs):
        for k, v in self._fields.items():
            setattr(self, k, v() if callable(v) else v)
        for k, v in kwargs.items():
            if k not in self._fields:
                raise AttributeError(f"{type(self).__name__} has no field {k!r}")
            setattr(self, k, v)


class Duration(_Msg):
    _fields = {"sec": 0, "nanosec": 0}


class Float64MultiArray(_Msg):
    _fields = {"data": list}


class JointTrajectoryPoint(_Msg):
    _fields = {"positions": list, "velocities": list, "accelerations": list, "effort": list,
               "time_from_start": Duration}


class JointTrajectory(_Msg):
    _fields = {"joint_names": list, "points": list}


class PoseStamped(_Msg):
    _fields = {"pose": None}


class FollowJointTrajectory:
    class Goal(_Msg):
        _fields = {"trajectory": JointTrajectory}

    class Feedback(_Msg):
        _fields = {"joint_names": list, "desired": JointTrajectoryPoint,
                   "actual": JointTrajectoryPoint, "error": JointTrajectoryPoint}

    class Result(_Msg):
        _fields = {"error_code": 0, "error_string": ""}


class Publisher:
    def __init__(self, msg_type, topic):
        self.msg_type, self.topic, self.messages = msg_type, topic, []

    def publish(self, msg):
        assert isinstance(msg, self.msg_type), f"{type(msg)} published on a {self.msg_type} topic"
        self.messages.append(msg)


class Node:
    def __init__(self, name, overrides):
        self.name, self.overrides = name, overrides
        self.parameters, self.publishers, self.subscriptions = {}, {}, {}

    def declare_parameter(self, name, default):
        if name in self.parameters:
            raise RuntimeError(f"parameter {name} declared twice")
        value = self.overrides.get(name, default)
        if type(value) is not type(default) and not (isinstance(default, float)
                                                      and isinstance(value, int)):
            raise TypeError(f"parameter {name}: {value!r} does not have the type of {default!r}")
        self.parameters[name] = value

    def get_parameter(self, name):
        return SimpleNamespace(value=self.parameters[name])

    def create_publisher(self, msg_type, topic, qos):
        self.publishers[topic] = Publisher(msg_type, topic)
        return self.publishers[topic]

    def create_subscription(self, msg_type, topic, callback, qos):
        self.subscriptions[topic] = (msg_type, callback)
        return callback


class ActionServer:
    def __init__(self, node, action_type, name, execute_callback):
        self.node, self.action_type, self.name = node, action_type, name
        self.execute_callback = execute_callback
        node.action = self


class GoalHandle:
    def __init__(self, request):
        self.request, self.feedback, self.status = request, [], "executing"

    def publish_feedback(self, fb):
        self.feedback.append(fb)

    def succeed(self):
        self.status = "succeeded"

    def abort(self):
        self.status = "aborted"


def make_ros(**overrides):
    """The namespace :func:`motorbase.ros2.node.ros_api` returns, over fake nodes."""
    nodes = []

    def create_node(name):
        nodes.append(Node(name, overrides))
        return nodes[-1]

    return SimpleNamespace(rclpy=SimpleNamespace(create_node=create_node), nodes=nodes,
                           ActionServer=ActionServer, Float64MultiArray=Float64MultiArray,
                           JointTrajectory=JointTrajectory, JointTrajectoryPoint=JointTrajectoryPoint,
                           Duration=Duration, PoseStamped=PoseStamped,
                           FollowJointTrajectory=FollowJointTrajectory)
