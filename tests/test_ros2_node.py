"""The ROS 2 nodes' logic, through a fake rclpy layer and through the real DDS transport."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from motorbase import DMP, Limits
from motorbase.datasets import minimum_jerk
from motorbase.errors import MissingExtraError, ParameterError
from motorbase.ros2 import PrimitiveNode, RecognizerNode, ros_api

sys.path.insert(0, os.path.dirname(__file__))
from fake_rclpy import FollowJointTrajectory, GoalHandle, JointTrajectory, JointTrajectoryPoint, make_ros  # noqa: E402,E501


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("ros2")
    demo = minimum_jerk(y0=[0.0, 0.0], g=[0.3, 0.1], duration=0.4, dt=0.002)
    dmp = DMP(n_basis=15).fit(demo)
    dmp.save(d / "p.json")
    (d / "limits.json").write_text(json.dumps(Limits.from_demonstrations([demo]).to_dict()))
    return d, dmp


def test_without_ros2_the_error_says_what_to_source():
    try:
        import rclpy  # noqa: F401
        pytest.skip("a ROS 2 installation is sourced here")
    except ImportError:
        pass
    with pytest.raises(MissingExtraError, match="source a ROS 2 installation"):
        ros_api()


def test_stream_mode_publishes_the_feasible_plan(files):
    d, dmp = files
    ros = make_ros(primitive=str(d / "p.json"), limits=str(d / "limits.json"), rate_hz=500.0)
    node = PrimitiveNode(ros)
    report = node.stream()
    runner, plan, k = node.plan()
    pub = ros.nodes[0].publishers["/forward_position_controller/commands"]
    sent = np.array([m.data for m in pub.messages])
    n = plan.n_steps - 1
    np.testing.assert_allclose(sent[:n], plan.y[1:], atol=1e-12)
    assert report.stop_reason == "completed" and node.limits.check(plan).ok and k >= 1.0


def test_trajectory_mode_sends_the_whole_plan(files):
    d, dmp = files
    ros = make_ros(primitive=str(d / "p.json"), mode="trajectory", goal=[0.25, 0.05],
                   joint_names=["shoulder", "elbow"])
    node = PrimitiveNode(ros)
    msg = node.send_trajectory()
    _, plan, _ = node.plan()
    assert msg.joint_names == ["shoulder", "elbow"] and len(msg.points) == plan.n_steps
    np.testing.assert_allclose(msg.points[-1].positions, plan.y[-1])
    last = msg.points[-1].time_from_start
    assert abs(last.sec + 1e-9 * last.nanosec - plan.t[-1]) < 1e-9
    assert ros.nodes[0].publishers["/joint_trajectory_controller/joint_trajectory"].messages == [msg]


def test_execute_action_feedback_and_results(files):
    d, dmp = files
    ros = make_ros(primitive=str(d / "p.json"), limits=str(d / "limits.json"), rate_hz=250.0)
    node = PrimitiveNode(ros)
    traj = JointTrajectory(points=[JointTrajectoryPoint(positions=[0.28, 0.09])])
    handle = GoalHandle(FollowJointTrajectory.Goal(trajectory=traj))
    result = ros.nodes[0].action.execute_callback(handle)
    assert handle.status == "succeeded" and result.error_code == 0
    assert len(handle.feedback) == node.last_report.n_commands
    np.testing.assert_allclose(handle.feedback[-1].desired.positions, [0.28, 0.09], atol=2e-3)
    # a goal outside the derived workspace box cannot be planned: INVALID_GOAL, nothing sent
    far = GoalHandle(FollowJointTrajectory.Goal(trajectory=JointTrajectory(
        points=[JointTrajectoryPoint(positions=[3.0, 0.1])])))
    result = ros.nodes[0].action.execute_callback(far)
    assert far.status == "aborted" and result.error_code == -1 and "workspace" in result.error_string
    assert far.feedback == []


def test_bad_parameters(files):
    d, _ = files
    with pytest.raises(ParameterError, match="primitive"):
        PrimitiveNode(make_ros())
    with pytest.raises(ParameterError, match="mode"):
        PrimitiveNode(make_ros(primitive=str(d / "p.json"), mode="fast"))
    with pytest.raises(ParameterError, match="joint_names"):
        PrimitiveNode(make_ros(primitive=str(d / "p.json"), joint_names=["a", "b", "c"]))
    node = PrimitiveNode(make_ros(primitive=str(d / "p.json"), goal=[1.0, 2.0, 3.0]))
    with pytest.raises(ParameterError, match="goal has 3 values"):
        node.plan()


@pytest.mark.service
def test_primitive_node_over_the_dds_transport(files):
    """The node's stream with the DDS sink: a second process receives every command."""
    pytest.importorskip("cyclonedds", reason="the 'dds' extra (cyclonedds) is not installed")
    from motorbase.runtime.dds import DDSSink

    d, _ = files
    topic = f"/motorbase_node_{os.getpid()}/commands"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    proc = subprocess.Popen([sys.executable, "-m", "motorbase.runtime.probe", topic, "--msgtype",
                             "std_msgs/msg/Float64MultiArray"], stdout=subprocess.PIPE,
                            text=True, env=env)
    try:
        sink = DDSSink(topic, "std_msgs/msg/Float64MultiArray")
        assert sink.wait_for_subscribers(1, 10.0)
        assert proc.stdout.readline().strip() == "ready"
        ros = make_ros(primitive=str(d / "p.json"), rate_hz=250.0)
        node = PrimitiveNode(ros, sink=sink)
        report = node.stream()
        out, _ = proc.communicate(timeout=20)
    finally:
        proc.kill()
    got = np.array(json.loads(out)["values"])
    _, plan, _ = node.plan()
    assert got.shape[0] == report.n_commands
    np.testing.assert_allclose(got[:plan.n_steps - 1], plan.y[1:], atol=1e-12)


def test_recognizer_node_publishes_retargeted_commands():
    import threading
    import time

    from motorbase.datasets.handover import make_handover_set
    from motorbase.recognition import Recognizer, build_paired

    recs = make_handover_set(3, ("cup", "box"), seed=0)
    recognizer = Recognizer(build_paired(recs[1:]))
    ros = make_ros(rate_hz=250.0, source_timeout_s=0.3)
    node = RecognizerNode(ros, recognizer=recognizer)
    msg_type, callback = ros.nodes[0].subscriptions["/partner/markers"]
    frames = recs[0].passer.y

    def feed():
        for row in frames:
            callback(msg_type(data=list(row)))
            time.sleep(0.01)

    feeder = threading.Thread(target=feed)
    feeder.start()
    report = node.run(duration=10.0)
    feeder.join()
    pub = ros.nodes[0].publishers["/forward_position_controller/commands"]
    assert report.stop_reason == "source-timeout"
    assert len(pub.messages) == report.n_commands and report.n_messages >= 0.9 * len(frames)
    assert node.controller.matches[-1].labels["object"] == recs[0].labels["object"]
