"""Cartesian DMP: its parts equal DMP and QuaternionDMP, one phase, step loop, batch, files, bad input."""

import numpy as np
import pytest
from conftest import make_demo, min_jerk

from motorbase import DMP, Trajectory
from motorbase.core.quaternion import (
    angular_velocity,
    quat_exp,
    quat_from_rotvec,
    quat_multiply,
    rotation_angle,
)
from motorbase.errors import NotFittedError, ParameterError, SerializationError, TrajectoryError
from motorbase.primitives.cartesian_dmp import CartesianDMP
from motorbase.primitives.quaternion_dmp import QuaternionDMP

T = np.linspace(0.0, 1.0, 801)
RNG = np.random.default_rng(3)


def pose_demo(t=T):
    s = min_jerk(t / t[-1])
    position = make_demo(n_dims=3, n_steps=t.size, duration=t[-1]).y
    rv = np.c_[0.8 * np.sin(2 * s), 0.5 * s**2 + 0.3 * np.sin(np.pi * s), -s]
    q = quat_multiply(quat_from_rotvec(rv), quat_exp([0.1, -0.2, 0.3]))
    return Trajectory(t, np.hstack([position, q]))


@pytest.fixture(scope="module")
def demo():
    return pose_demo()


@pytest.fixture(scope="module")
def fitted(demo):
    return CartesianDMP().fit(demo)


def test_parts_equal_dmp_and_quaternion_dmp(demo):
    cart = CartesianDMP(n_basis=25, position_fit="forcing-ls").fit(demo)
    pos = DMP(n_basis=25, fit_method="forcing-ls").fit(Trajectory(T, demo.y[:, :3]))
    ori = QuaternionDMP(n_basis=25).fit(Trajectory(T, demo.y[:, 3:]))
    goal = np.r_[pos.goal_ + 0.3, quat_multiply(quat_from_rotvec([0.2, 0.4, -0.3]), ori.goal_)]
    for kw in ({}, {"goal": goal, "tau": 1.3, "dt": 0.004, "duration": 2.5}):
        out = cart.rollout(**kw)
        kp = {k: (v[:3] if k == "goal" else v) for k, v in kw.items()}
        ko = {k: (v[3:] if k == "goal" else v) for k, v in kw.items()}
        np.testing.assert_array_equal(out.y[:, :3], pos.rollout(**kp).y)
        np.testing.assert_array_equal(out.y[:, 3:], ori.rollout(**ko).y)
    np.testing.assert_array_equal(cart.position.weights_, pos.weights_)
    np.testing.assert_array_equal(cart.orientation.weights_, ori.weights_)


def test_shared_tau_and_phase(fitted):
    assert fitted.position.tau_ == fitted.orientation.tau_ == fitted.tau_
    assert fitted.phase_system == fitted.orientation.phase_system
    np.testing.assert_array_equal(fitted.basis.centers, fitted.orientation.basis.centers)
    runner = fitted.runner(tau=0.8)
    for _ in range(137):
        runner.step()
    assert runner.position.phase == runner.orientation.phase == runner.phase
    assert runner.phase == pytest.approx(fitted.phase_system.value(137 * fitted.dt_, 0.8))


def test_goal_reached_and_unit_norm(fitted):
    goal = np.r_[[0.5, -0.4, 1.0], quat_multiply(quat_from_rotvec([0.3, -0.5, 0.9]),
                                                 fitted.orientation.goal_)]
    out = fitted.rollout(goal=goal, duration=3 * fitted.tau_)
    assert np.abs(np.linalg.norm(out.y[:, 3:], axis=1) - 1).max() < 1e-12
    assert np.abs(out.y[-1, :3] - goal[:3]).max() < 1e-3 * np.abs(goal[:3] - out.y[0, :3]).max()
    assert rotation_angle(out.y[-1, 3:], goal[3:]) < 1e-3


def test_step_loop_equals_rollout(fitted):
    ref = fitted.rollout(duration=1.4)
    runner = fitted.runner()
    poses, twists = [runner.y], [runner.yd]
    for _ in range(ref.n_steps - 1):
        pose, twist = runner.step()
        poses.append(pose)
        twists.append(twist)
    np.testing.assert_allclose(np.array(poses), ref.y, atol=1e-10)
    twists = np.array(twists)
    np.testing.assert_allclose(twists[:, :3], ref.yd[:, :3], atol=1e-8)
    np.testing.assert_allclose(twists[:, 3:], angular_velocity(ref.y[:, 3:], ref.yd[:, 3:]),
                               atol=1e-10)


def test_rollout_batch_equals_single_rollouts(fitted):
    g0 = np.r_[fitted.position.goal_, fitted.orientation.goal_]
    goals = np.tile(g0, (4, 1))
    goals[:, :3] += RNG.normal(size=(4, 3))
    goals[:, 3:] = quat_multiply(quat_from_rotvec(0.5 * RNG.normal(size=(4, 3))), goals[:, 3:])
    taus = np.array([0.5, 1.0, 1.5, 2.0])
    batch = fitted.rollout_batch(goals=goals, taus=taus)
    for b in range(4):
        single = fitted.rollout(goal=goals[b], tau=taus[b], dt=fitted.dt_ * taus[b] / fitted.tau_)
        np.testing.assert_allclose(batch[b], single.y, atol=1e-10)


def test_coupling_is_split_by_part(fitted):
    free = fitted.rollout()
    push = np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 2.0]
    pushed = fitted.rollout(coupling=(None, push))
    np.testing.assert_allclose(pushed.y[:, :3], free.y[:, :3], atol=1e-12)
    assert rotation_angle(pushed.y[:, 3:], free.y[:, 3:]).max() > 1e-3
    calls = []

    def term(t, phase, pose, twist):
        calls.append((pose.shape, twist.shape))
        return np.r_[1.0, 0, 0, 0, 0, 0], None

    moved = fitted.rollout(coupling=term)
    assert calls[0] == ((7,), (6,))
    np.testing.assert_allclose(moved.y[:, 3:], free.y[:, 3:], atol=1e-12)
    assert np.abs(moved.y[:, 0] - free.y[:, 0]).max() > 1e-3


def test_runner_goal_and_tau_change(fitted):
    runner = fitted.runner()
    goal = np.r_[[1.0, 1.0, 1.0], quat_multiply(quat_from_rotvec([0, 0, 1.0]),
                                                fitted.orientation.goal_)]
    for k in range(4000):
        if k == 200:
            runner.goal = goal
        if k == 400:
            before = runner.yd
            runner.tau = 1.5 * runner.tau
            np.testing.assert_allclose(runner.yd, before, atol=1e-12)
        pose, _ = runner.step()
    np.testing.assert_allclose(runner.goal, goal)
    assert np.abs(pose[:3] - goal[:3]).max() < 1e-3
    assert rotation_angle(pose[3:], goal[3:]) < 1e-3


def test_save_load_exact(fitted, tmp_path):
    path = fitted.save(tmp_path / "cart.json")
    loaded = CartesianDMP.load(path)
    assert loaded.to_dict() == fitted.to_dict()
    np.testing.assert_allclose(loaded.rollout().y, fitted.rollout().y, atol=1e-12)
    text = path.read_text().replace('"tau": 1.0', '"tau": 2.0', 1)
    path.write_text(text)
    with pytest.raises(SerializationError):
        CartesianDMP.load(path)


def test_non_uniform_demo_shares_one_grid(tmp_path):
    t = 2.0 + np.sort(np.r_[0.0, RNG.uniform(0, 1, 500), 1.0])
    demo = pose_demo(t)
    cart = CartesianDMP().fit(demo)
    assert cart.position.tau_ == cart.orientation.tau_ and cart.position.dt_ == cart.orientation.dt_
    out = cart.rollout()
    assert rotation_angle(out.y[-1, 3:], demo.y[-1, 3:]) < 1e-2
    assert CartesianDMP.load(cart.save(tmp_path / "c.json")).tau_ == cart.tau_


def test_bad_input(demo):
    cart = CartesianDMP()
    with pytest.raises(NotFittedError):
        cart.rollout()
    with pytest.raises(TrajectoryError, match=r"shape \(T, 7\)"):
        cart.fit(Trajectory(T, demo.y[:, :6]))
    bad = demo.y.copy()
    bad[:, 3:] *= 2.0
    with pytest.raises(TrajectoryError, match="not a unit quaternion"):
        cart.fit(Trajectory(T, bad))
    cart.fit(demo)
    for kwargs in ({"tau": 0.0}, {"goal": np.ones(6)}, {"yd0": np.zeros(7)},
                   {"y0": np.r_[0, 0, 0, 3.0, 0, 0, 0]}):
        with pytest.raises(ParameterError):
            cart.rollout(**kwargs)
    with pytest.raises(ParameterError):
        cart.rollout_batch(goals=np.ones((2, 7)), taus=[1.0, 1.0, 1.0])
    with pytest.raises(ParameterError):
        cart.rollout_batch(goals=np.ones((2, 4)))
