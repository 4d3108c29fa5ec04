"""ROS 2 nodes on the stream loop (needs a sourced ROS 2: rclpy is not on PyPI).

:class:`PrimitiveNode` streams a saved primitive to a ros2_control forward command
controller (``std_msgs/Float64MultiArray`` on ``/<controller>/commands``) or sends it whole as
a ``trajectory_msgs/JointTrajectory`` to a joint trajectory controller, and serves an
``execute`` action (``control_msgs/action/FollowJointTrajectory``) with per-tick feedback.
:class:`RecognizerNode` subscribes to a partner's pose, recognises it online and publishes
the retargeted robot command. rclpy and the message packages are imported when a node is
made (pass ``ros=`` to use another implementation, as the tests do). Launching: see
``docs/runtime.md``.
"""

from .node import PrimitiveNode, RecognizerNode, main, ros_api

__all__ = ["PrimitiveNode", "RecognizerNode", "ros_api", "main"]
