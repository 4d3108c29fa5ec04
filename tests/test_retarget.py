"""Robot arm model, damped-least-squares IK, low-pass smoothing and the controller stream."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase.errors import ParameterError
from motorbase.recognition.retarget import ArmModel, RetargetStream, low_pass_gain

ARM = ArmModel()


def test_forward_kinematics_closed_forms():
    l1, l2 = ARM.upper, ARM.fore
    elbow, hand = ARM.forward([0.0, 0.0, 0.0, 0.0])  # straight forward along +x
    np.testing.assert_allclose(hand, [l1 + l2, 0, 0], atol=1e-15)
    _, hand = ARM.forward([np.pi / 2, 0.0, 0.0, 0.0])  # yaw 90 deg: along +y
    np.testing.assert_allclose(hand, [0, l1 + l2, 0], atol=1e-15)
    elbow, hand = ARM.forward([0.0, np.pi / 2, 0.0, np.pi / 2])  # hanging, forearm forward
    np.testing.assert_allclose(elbow, [0, 0, -l1], atol=1e-15)
    np.testing.assert_allclose(hand, [l2, 0, -l1], atol=1e-15)
    _, hand = ARM.forward([0.0, 0.0, np.pi / 2, np.pi / 2])  # roll 90: the elbow bends sideways
    np.testing.assert_allclose(hand, [l1, -l2, 0], atol=1e-15)
    for q in np.random.default_rng(0).uniform(ARM.lower, ARM.upper_limit, (20, 4)):
        elbow, hand = ARM.forward(q)
        assert np.linalg.norm(elbow - ARM.base) == pytest.approx(l1)
        assert np.linalg.norm(hand - elbow) == pytest.approx(l2)


@settings(max_examples=25, deadline=None)
@given(q=st.lists(st.floats(-1.5, 1.5), min_size=4, max_size=4))
def test_jacobian_matches_central_differences(q):
    q = np.array(q)
    eps = 1e-6
    num = np.stack([(ARM.forward(q + eps * e)[1] - ARM.forward(q - eps * e)[1]) / (2 * eps)
                    for e in np.eye(4)], axis=1)
    np.testing.assert_allclose(ARM.jacobian(q), num, atol=1e-8)


@settings(max_examples=25, deadline=None)
@given(q=st.tuples(st.floats(-1.2, 1.2), st.floats(-0.8, 2.0), st.floats(-1.5, 1.5),
                   st.floats(0.3, 2.2)))
def test_ik_reaches_every_reachable_target(q):
    """Damped least squares is a local method: warm-started near a configuration that reaches
    the target (as the retargeting stream is, tick by tick) it converges to the target; from
    the rest posture it reaches it or stops at a joint limit (a random batch found
    q = (0, -0.75, 0, 2.0) ending 0.5 m away at a limit -- the 0.1.0 claim 'every reachable
    target from rest' does not hold)."""
    q = np.array(q)
    target = ARM.forward(q)[1]
    near = np.clip(q + 0.1 * np.sin(np.arange(1.0, 5.0)), ARM.lower, ARM.upper_limit)
    sol = ARM.solve(target, q0=near, iterations=300, tol=1e-7)
    assert np.linalg.norm(ARM.forward(sol)[1] - target) < 1e-6
    assert np.all(sol >= ARM.lower - 1e-12) and np.all(sol <= ARM.upper_limit + 1e-12)
    cold = ARM.solve(target, iterations=300, tol=1e-7)
    at_limit = np.isclose(cold, ARM.lower, atol=1e-6) | np.isclose(cold, ARM.upper_limit, atol=1e-6)
    assert np.linalg.norm(ARM.forward(cold)[1] - target) < 1e-6 or np.any(at_limit)


def test_ik_out_of_reach_stretches_towards_the_target():
    target = np.array([1.0, 0.2, -0.1])  # 1.02 m away, the arm reaches 0.62 m
    sol = ARM.solve(target, iterations=300)
    hand = ARM.forward(sol)[1]
    assert np.all(np.isfinite(sol))
    # nearly straight (DLS slows down at the stretched singularity) and aimed at the target
    assert np.linalg.norm(hand - ARM.base) > 0.99 * ARM.reach
    assert hand @ target / (np.linalg.norm(hand) * np.linalg.norm(target)) > 0.99
    assert np.linalg.norm(hand - target) < np.linalg.norm(target) - ARM.reach + 0.01


def test_low_pass_step_response_is_exact():
    stream = RetargetStream(rate_hz=200.0, tau=0.1, max_joint_speed=100.0, iterations=20)
    start, goal = np.array([0.3, 0.0, -0.3]), np.array([0.35, 0.05, -0.25])
    pose0 = np.r_[start, np.zeros(3), 0.02, 0.0]
    stream.reset(pose0)
    stream.set_target(np.r_[goal, np.zeros(3), 0.08, 1.0])
    cmds = [stream.step() for _ in range(100)]
    t = np.array([c.t for c in cmds])
    expect = goal + np.exp(-t / 0.1)[:, None] * (start - goal)  # 1 - exp(-t / tau)
    np.testing.assert_allclose([c.target for c in cmds], expect, atol=1e-12)
    np.testing.assert_allclose([c.aperture for c in cmds], 0.08 - 0.06 * np.exp(-t / 0.1))
    np.testing.assert_allclose([c.hand for c in cmds], expect, atol=2e-4)  # IK keeps up
    assert low_pass_gain(0.005, 0.0) == 1.0


def test_joint_speed_limit_and_controller_rate():
    poses = np.zeros((100, 8))
    poses[:, :3] = [0.1, -0.03, -0.5]
    poses[25:, :3] = [0.4, 0.1, -0.1]  # a jump of 0.55 m
    stream = RetargetStream(rate_hz=500.0, tau=0.0, max_joint_speed=2.0)
    run = stream.run(poses, input_dt=0.01)
    assert run.t.size == 500
    np.testing.assert_allclose(np.diff(run.t), 0.002)
    assert np.abs(run.qd).max() <= 2.0 + 1e-9
    assert np.abs(run.qd).max() > 1.9  # the limit is what slows the arm down
    assert np.linalg.norm(run.hand[-1] - poses[-1, :3]) < 1e-3


def test_stream_is_causal():
    rng = np.random.default_rng(1)
    poses = np.c_[np.array([0.2, 0.0, -0.4]) + 0.05 * rng.normal(size=(40, 3)),
                  np.zeros((40, 3)), np.full(40, 0.05), np.zeros(40)]
    later = poses.copy()
    later[20:, :3] += 0.1
    a = RetargetStream(rate_hz=300.0).run(poses, 0.01)
    b = RetargetStream(rate_hz=300.0).run(later, 0.01)
    before = a.t <= 0.2 + 1e-9  # ticks before pose 20 is due
    np.testing.assert_array_equal(a.q[before], b.q[before])
    assert not np.allclose(a.q[~before], b.q[~before])


def test_gripper_clipped_and_bad_input():
    stream = RetargetStream()
    stream.reset(np.r_[0.3, 0.0, -0.3, np.zeros(3), 0.5, 0.0])
    assert stream.step().aperture == ARM.gripper_max
    with pytest.raises(ParameterError, match="finite"):
        stream.set_target(np.r_[np.nan, 0.0, 0.0, np.zeros(5)])
    with pytest.raises(ParameterError, match="at least 8"):
        stream.set_target([0.1, 0.2])
    with pytest.raises(ParameterError, match="rate_hz"):
        RetargetStream(rate_hz=0.0)
    with pytest.raises(ParameterError, match="shape"):
        stream.run(np.zeros(8), 0.01)
