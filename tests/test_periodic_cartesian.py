"""Periodic Cartesian DMP: position + unit quaternion for both rhythmic classes."""

import numpy as np
import pytest

from motorbase import Trajectory, load_primitive
from motorbase.core.quaternion import (
    angular_velocity,
    quat_from_rotvec,
    quat_multiply,
    rotation_angle,
)
from motorbase.errors import ParameterError, TrajectoryError
from motorbase.primitives.periodic_cartesian import (
    PeriodicCartesianDMP,
    left_jacobian,
    pose_trajectory,
)

PERIOD, DT = 1.2, 2e-3
BASE = quat_from_rotvec([0.9 * np.pi, 0.0, 0.0])     # tool pointing down, near the double cover


def wiping_pose(t, transient):
    s = np.clip(t / (2 * PERIOD), 0, 1) if transient else np.ones_like(t)
    ramp = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    w = 2 * np.pi / PERIOD
    p = np.c_[0.5, 0.0, 0.2] + ramp * np.c_[0.1 * np.sin(w * t), 0.08 * np.sin(2 * w * t), 0 * t]
    rv = ramp * np.c_[0.3 * np.sin(w * t), 0.2 * np.cos(w * t) - 0.2, 0.1 * np.sin(2 * w * t)]
    return p, quat_multiply(quat_from_rotvec(rv), BASE)


@pytest.fixture(scope="module", params=["rhythmic", "transient"])
def case(request):
    transient = request.param == "transient"
    t = np.arange(0, 6 * PERIOD + DT / 2, DT)
    p, q = wiping_pose(t, transient)
    demo = pose_trajectory(t, p, -q if transient else q)     # sign of q must not matter
    return request.param, demo, PeriodicCartesianDMP(request.param).fit(demo)


def test_left_jacobian_gives_world_angular_velocity():
    rng = np.random.default_rng(0)
    for e, ed in zip(rng.normal(size=(5, 3)), rng.normal(size=(5, 3))):
        h = 1e-6
        q1, q0 = quat_from_rotvec(e + h * ed), quat_from_rotvec(e - h * ed)
        omega = angular_velocity(quat_from_rotvec(e), (q1 - q0) / (2 * h))
        np.testing.assert_allclose(left_jacobian(e, ed), omega, atol=1e-8)
    np.testing.assert_allclose(left_jacobian(np.full(3, 1e-5), [1.0, 2.0, 3.0]),
                               [1.0, 2.0, 3.0], atol=1e-4)


def test_reproduces_position_and_orientation(case):
    _, demo, model = case
    out = model.rollout(duration=demo.duration)
    n = min(out.n_steps, demo.n_steps)
    pos = np.sqrt(np.mean(np.sum((out.y[:n, :3] - demo.y[:n, :3]) ** 2, axis=1)))
    ang = rotation_angle(out.y[:n, 3:], demo.y[:n, 3:])
    assert pos < 0.01 * 0.1                    # 1 % of the 0.1 m amplitude
    assert np.degrees(np.sqrt(np.mean(ang**2))) < 0.2
    np.testing.assert_allclose(np.linalg.norm(out.y[:, 3:], axis=1), 1.0, atol=1e-14)


def test_quaternion_velocity_is_the_derivative(case):
    _, _, model = case
    out = model.rollout(dt=1e-4, duration=0.3)
    numeric = np.gradient(out.y[:, 3:], out.t, axis=0)[2:-2]
    np.testing.assert_allclose(out.yd[2:-2, 3:], numeric, atol=1e-5)
    np.testing.assert_allclose(out.yd[2:-2, :3], np.gradient(out.y[:, :3], out.t, axis=0)[2:-2],
                               atol=1e-5)


def _twist(traj, turn):
    """Start ``[v, omega]`` of ``traj`` with omega rotated by ``turn``."""
    omega = angular_velocity(traj.y[0, 3:], traj.yd[0, 3:])
    pure = np.r_[0.0, omega]
    rotated = quat_multiply(quat_multiply(turn, pure), turn * [1, -1, -1, -1])[1:]
    return np.r_[traj.yd[0, :3], rotated]


def test_centres_shift_and_rotate_the_pattern(case):
    _, _, model = case
    base = model.rollout()
    turn = quat_from_rotvec([0.0, 0.0, 0.6])
    shift = np.array([0.1, -0.2, 0.3])
    start = np.concatenate([base.y[0, :3] + shift, quat_multiply(turn, base.y[0, 3:])])
    moved = model.rollout(y0=start, yd0=_twist(base, turn), goal=model.primitive_.goal_[:3] + shift,
                          orientation_centre=quat_multiply(turn, model.orientation_centre_))
    np.testing.assert_allclose(moved.y[:, :3] - base.y[:, :3], np.tile([0.1, -0.2, 0.3],
                                                                       (base.n_steps, 1)), atol=1e-12)
    assert rotation_angle(moved.y[:, 3:], quat_multiply(turn, base.y[:, 3:])).max() < 1e-12


def test_runner_batch_and_files_agree(case, tmp_path):
    _, _, model = case
    ref = model.rollout(duration=1.0)
    runner = model.runner()
    poses = [runner.pose] + [runner.step()[0] for _ in range(ref.n_steps - 1)]
    np.testing.assert_allclose(np.array(poses), ref.y, atol=1e-12)
    batch = model.rollout_batch(goals=np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.2]]), duration=1.0)
    np.testing.assert_allclose(batch[0, :, 3:], ref.y[:, 3:], atol=1e-12)
    back = load_primitive(model.save(tmp_path / "cartesian.json"))
    np.testing.assert_allclose(back.rollout().y, model.rollout().y, atol=1e-13, rtol=0)


def test_online_period_and_amplitude_change(case):
    _, _, model = case
    runner = model.runner()
    for _ in range(1000):
        runner.step()
    runner.tau, runner.amplitude = 0.8 * runner.tau, 1.5
    poses = np.array([runner.step()[0] for _ in range(4000)])
    cycle = model.rollout(tau=0.8 * model.primitive_.tau_, amplitude=1.5, duration=16.0).y
    late_amp = np.ptp(poses[-1000:, 0])
    assert late_amp == pytest.approx(np.ptp(cycle[-1000:, 0]), rel=1e-3)


def test_bad_input_messages():
    t = np.arange(0, 3.0, DT)
    with pytest.raises(TrajectoryError, match="7 columns"):
        PeriodicCartesianDMP().fit(Trajectory(t, np.zeros((t.size, 3))))
    bad = np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (t.size, 1))
    bad[5, 3:] = [2.0, 0.0, 0.0, 0.0]
    with pytest.raises(TrajectoryError, match="not a unit quaternion"):
        PeriodicCartesianDMP().fit(Trajectory(t, bad))
    spin = quat_from_rotvec(np.c_[0 * t, 0 * t, 2 * np.pi * t / 1.5])   # full turns: no centre
    with pytest.raises(TrajectoryError, match="from the mean orientation"):
        PeriodicCartesianDMP().fit(pose_trajectory(t, np.zeros((t.size, 3)), spin))
    with pytest.raises(ParameterError, match="kind"):
        PeriodicCartesianDMP(kind="discrete")


def test_angular_velocity_matches_analytic(case):
    """Issue 11 item 6: on the cyclic part the world angular velocity of a default fit is within
    1 % RMS of the demonstration's analytic one (0.1.0 default width: 2.1 %; measured 7e-5)."""
    kind, demo, model = case
    out = model.rollout(duration=demo.duration)
    sel = out.t > 3 * PERIOD
    h = 1e-6                                            # central difference of the analytic pose
    qp, qm = wiping_pose(out.t[sel] + h, kind == "transient")[1], \
        wiping_pose(out.t[sel] - h, kind == "transient")[1]
    q = wiping_pose(out.t[sel], kind == "transient")[1]
    ref = angular_velocity(q, (qp - qm) / (2 * h))
    got = angular_velocity(out.y[sel, 3:], out.yd[sel, 3:])
    assert np.sqrt(np.mean((got - ref) ** 2)) < 1e-2 * np.sqrt(np.mean(ref**2))
