"""ROS 2 transports: DDS bytes equal rosbags', a second process receives, bags round-trip.

DDS traffic stays on this machine: :func:`motorbase.runtime.dds.loopback_config` binds the
loopback interface, disables multicast and lists 127.0.0.1 as the only peer.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from motorbase import DMP
from motorbase.datasets import minimum_jerk
from motorbase.errors import DatasetError, ParameterError
from motorbase.runtime import ListSink, PrimitiveController, StreamLoop
from motorbase.runtime.bag import BagSink, BagSource

from motorbase.runtime.dds import DDSSink, loopback_config
from motorbase.runtime.ros2_msgs import dds_topic, from_message, ros_types, to_message

try:
    import cyclonedds  # noqa: F401
    HAVE_DDS = True
except ImportError:
    HAVE_DDS = False
rosbags_typesys = pytest.importorskip("rosbags.typesys")

# DDS tests are service tests: they may skip locally without the 'dds' extra, never in CI
dds = [pytest.mark.service,
       pytest.mark.skipif(not HAVE_DDS, reason="the 'dds' extra (cyclonedds) is not installed")]


def _rosbags(msgtype, t, y, yd=None, names=None):
    ts = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_HUMBLE)
    T = ts.types
    sec, nsec = (0, 0) if np.ndim(t) else (int(t), int(round((t - int(t)) * 1e9)))
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                      frame_id="")
    if msgtype == "sensor_msgs/msg/JointState":
        msg = T[msgtype](header=header, name=names, position=np.asarray(y), velocity=np.asarray(yd),
                         effort=np.zeros(0))
    elif msgtype == "std_msgs/msg/Float64MultiArray":
        msg = T[msgtype](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                         data=np.asarray(y))
    elif msgtype == "geometry_msgs/msg/PoseStamped":
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=y[0], y=y[1], z=y[2]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=y[4], y=y[5], z=y[6], w=y[3]))
        msg = T[msgtype](header=header, pose=pose)
    else:
        pts = [T["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=np.asarray(y[i]), velocities=np.asarray(yd[i]), accelerations=np.zeros(0),
            effort=np.zeros(0), time_from_start=T["builtin_interfaces/msg/Duration"](
                sec=int(t[i]), nanosec=int(round((t[i] - int(t[i])) * 1e9))))
            for i in range(len(t))]
        msg = T[msgtype](header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""),
            joint_names=names, points=pts)
    return bytes(ts.serialize_cdr(msg, msgtype))


@pytest.mark.parametrize("msgtype", ["sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray",
                                     "geometry_msgs/msg/PoseStamped"])
@dds[0]
@dds[1]
def test_dds_bytes_equal_rosbags_ros2_serialisation(msgtype):
    y = np.array([0.1, -2.5, 3.0, 0.5, 0.5, -0.5, 0.5])
    yd = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    names = [f"j{i}" for i in range(7)]
    ours = to_message(msgtype, 12.345678901, y, yd, names).serialize(use_version_2=False)
    assert ours == _rosbags(msgtype, 12.345678901, y, yd, names)
    back = ros_types().by_name[msgtype].deserialize(ours)
    t, values = from_message(msgtype, back)
    np.testing.assert_array_equal(values, y)


@dds[0]
@dds[1]
def test_joint_trajectory_bytes_equal_rosbags():
    t = np.array([0.0, 0.004, 1.5])
    y = np.arange(6.0).reshape(3, 2)
    msg = to_message("trajectory_msgs/msg/JointTrajectory", t, y, -y, ["a", "b"])
    assert msg.serialize(use_version_2=False) == _rosbags(
        "trajectory_msgs/msg/JointTrajectory", t, y, -y, ["a", "b"])


def test_topic_names_and_the_loopback_config():
    assert dds_topic("/joint_states") == "rt/joint_states"
    assert dds_topic("controller/commands") == "rt/controller/commands"
    with pytest.raises(ParameterError):
        dds_topic("/")
    cfg = loopback_config()
    assert '<NetworkInterface address="127.0.0.1"' in cfg
    assert "<AllowMulticast>false</AllowMulticast>" in cfg
    assert '<Peer address="127.0.0.1"/>' in cfg


SUBSCRIBER = textwrap.dedent("""
    import json, sys, time
    from motorbase.runtime.dds import DDSSource
    src = DDSSource(sys.argv[1], "sensor_msgs/msg/JointState", qos="reliable")
    end = time.monotonic() + 10.0
    while src.n_matched == 0 and time.monotonic() < end:
        time.sleep(0.005)
    print("ready", flush=True)
    got, last = [], time.monotonic()
    while time.monotonic() < end and time.monotonic() - last < 1.0:
        for t, v in src.take():
            got.append([t, *v.tolist()])
            last = time.monotonic()
        time.sleep(0.0005)
    print(json.dumps(got))
""")


@dds[0]
@dds[1]
def test_a_primitive_streamed_over_dds_reaches_a_second_process(tmp_path):
    rate = 250.0
    demo = minimum_jerk(y0=[0.0, 0.0], g=[0.3, 0.1], duration=0.6, dt=0.002)
    dmp = DMP(n_basis=20).fit(demo)
    ref = dmp.rollout(dt=1 / rate)
    topic = f"/motorbase_test_{os.getpid()}/joint_command"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen([sys.executable, "-c", SUBSCRIBER, topic], stdout=subprocess.PIPE,
                            text=True, env=env)
    try:
        sink = DDSSink(topic, "sensor_msgs/msg/JointState", names=["x", "y"])
        assert sink.wait_for_subscribers(1, 10.0), "the subscriber process did not match"
        assert proc.stdout.readline().strip() == "ready"
        report = StreamLoop(None, PrimitiveController(dmp.runner(dt=1 / rate),
                                                      n_steps=ref.n_steps - 1),
                            sink, rate).run()
        out, _ = proc.communicate(timeout=20)
    finally:
        proc.kill()
    got = np.array(json.loads(out))
    assert got.shape[0] == report.n_commands == sink.n_written          # reliable: every one
    n = ref.n_steps - 1
    np.testing.assert_allclose(got[:n, 1:], ref.y[1:], atol=1e-12)
    np.testing.assert_allclose(got[:n, 0], ref.t[1:], atol=1e-9)


def test_bag_record_and_replay_round_trip(tmp_path):
    demo = minimum_jerk(y0=[0.0, 0.0], g=[0.3, 0.1], duration=0.3, dt=0.002)
    dmp = DMP(n_basis=20).fit(demo)
    sink = BagSink(tmp_path / "cmd", "/cmd", "sensor_msgs/msg/JointState")
    StreamLoop(None, PrimitiveController(dmp.runner(dt=0.004), n_steps=75), sink, 250.0).run()
    src = BagSource(tmp_path / "cmd", "/cmd")
    assert src.msgtype == "sensor_msgs/msg/JointState" and len(src.observations) == sink.n_written
    np.testing.assert_allclose(src.t, np.arange(sink.n_written) * 0.004, atol=1e-9)
    replayed = ListSink()

    class Echo:
        n_dims = 2
        start = (np.zeros(2), np.zeros(2))
        last = np.zeros(2)

        def step(self, obs):
            if obs is not None:
                self.last = obs
            return self.last, np.zeros(2)

    StreamLoop(src, Echo(), replayed, 250.0).run()
    n = len(src.observations)                    # message i is read at tick i (t = i * 4 ms)
    np.testing.assert_array_equal(replayed.y[:n], np.array(src.observations))
    with pytest.raises(ParameterError, match="never overwritten"):
        BagSink(tmp_path / "cmd", "/cmd")
    with pytest.raises(DatasetError, match="no topic"):
        BagSource(tmp_path / "cmd", "/other")


def test_serve_cli_streams_to_stdout_and_a_bag(tmp_path):
    import json as _json

    from typer.testing import CliRunner

    from motorbase import Limits
    from motorbase.cli import app

    demo = minimum_jerk(y0=[0.0, 0.0], g=[0.3, 0.1], duration=0.3, dt=0.002)
    DMP(n_basis=15).fit(demo).save(tmp_path / "p.json")
    (tmp_path / "l.json").write_text(_json.dumps(Limits.from_demonstrations([demo]).to_dict()))
    runner = CliRunner()
    res = runner.invoke(app, ["serve", str(tmp_path / "p.json"), "--rate", "250",
                              "--limits", str(tmp_path / "l.json")])
    assert res.exit_code == 0, res.output
    rows = [r for r in res.stdout.splitlines() if r and r[0].isdigit()]
    values = np.array([[float(v) for v in r.split(",")] for r in rows])
    assert values.shape[1] == 5 and np.all(values[-1, 3:] == 0.0)    # t, y(2), yd(2); at rest
    res = runner.invoke(app, ["serve", str(tmp_path / "p.json"), "--transport", "bag",
                              "--bag", str(tmp_path / "bag"), "--msgtype", "joint-state"])
    assert res.exit_code == 0, res.output
    assert len(BagSource(tmp_path / "bag", "/forward_position_controller/commands").t) > 70
    res = runner.invoke(app, ["serve", str(tmp_path / "p.json"), "--transport", "bag"])
    assert res.exit_code == 2 and "--bag" in res.output


@dds[0]
@dds[1]
def test_recognize_live_over_dds(tmp_path):
    """``motorbase recognize --live dds:TOPIC``: frames published over DDS are recognised."""
    import threading
    import time

    from typer.testing import CliRunner

    from motorbase.cli import app
    from motorbase.database import MotionStore
    from motorbase.datasets.handover import make_handover_set
    from motorbase.recognition import build_paired, save_paired, store_recordings

    recs = make_handover_set(3, ("cup", "box"), seed=0)
    with MotionStore(tmp_path / "h.db") as store:
        store_recordings(store, recs[1:])
        save_paired(store, build_paired(store))
    topic = f"/motorbase_live_{os.getpid()}/partner"
    sink = DDSSink(topic, "std_msgs/msg/Float64MultiArray")
    frames = recs[0].passer.y

    def publish():
        time.sleep(1.0)                                  # let the CLI's reader match first
        for i, row in enumerate(frames):
            sink.write(i * 0.01, row, np.zeros_like(row))
            time.sleep(0.01)

    feeder = threading.Thread(target=publish)
    feeder.start()
    res = CliRunner().invoke(app, ["recognize", "--db", str(tmp_path / "h.db"), "--live",
                                   f"dds:{topic}", "--rate", "100", "--timeout", "1.5"])
    feeder.join()
    assert res.exit_code == 0, res.output
    assert f"object={recs[0].labels['object']}" in res.output
    assert "source-timeout" in res.output
    n = int(res.output.split(" frames; last match")[0].split()[-1])
    assert n >= 0.9 * len(frames)
    bad = CliRunner().invoke(app, ["recognize", "--db", str(tmp_path / "h.db"), "--live", "x"])
    assert bad.exit_code == 2 and "dds:TOPIC" in bad.output


@dds[0]
@dds[1]
def test_a_vanishing_subscriber_does_not_stall_the_loop():
    """The subscriber process is killed mid-stream: the loop keeps its schedule to the end
    (keep-last history: a reliable writer does not block on a dead reader) and stops cleanly."""
    import time

    topic = f"/motorbase_vanish_{os.getpid()}/cmd"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    proc = subprocess.Popen([sys.executable, "-m", "motorbase.runtime.probe", topic],
                            stdout=subprocess.PIPE, text=True, env=env)
    demo = minimum_jerk(y0=[0.0, 0.0], g=[0.3, 0.1], duration=1.0, dt=0.002)
    dmp = DMP(n_basis=15).fit(demo)
    sink = DDSSink(topic, "sensor_msgs/msg/JointState")
    try:
        assert sink.wait_for_subscribers(1, 10.0)
        assert proc.stdout.readline().strip() == "ready"
        import threading

        threading.Timer(0.3, proc.kill).start()
        t0 = time.monotonic()
        report = StreamLoop(None, PrimitiveController(dmp.runner(dt=0.004), n_steps=250), sink,
                            250.0).run()
        wall = time.monotonic() - t0
    finally:
        proc.kill()
    assert report.stop_reason == "completed" and report.n_commands >= 250
    assert wall < 1.0 + report.n_stop_commands * 0.004 + 1.0          # no stall
    assert np.linalg.norm(report.final_velocity) == 0.0


def test_serve_refuses_a_broken_primitive_file(tmp_path):
    from typer.testing import CliRunner

    from motorbase.cli import app

    (tmp_path / "bad.json").write_text('{"format": "motorbase-primitive", "version": 99}')
    res = CliRunner().invoke(app, ["serve", str(tmp_path / "bad.json")])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert len([ln for ln in res.output.splitlines() if ln.strip()]) <= 3
