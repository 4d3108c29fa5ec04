"""The learning tasks as cost functions: analytic values, and learning on each of them."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import min_jerk

from motorbase import DMP, Trajectory
from motorbase.errors import ParameterError
from motorbase.learning import (
    Box,
    ObstacleTask,
    PolicyParameters,
    ShapeViaPointTask,
    Sphere,
    ViaPointTask,
    improve,
    rollout_samples,
)


def test_viapoint_cost_on_a_straight_line_equals_the_formula():
    t = np.linspace(0.0, 1.0, 201)
    y = np.c_[t, 2 * t]                                   # zero acceleration
    task = ViaPointTask([0.5, 1.0 + 0.3], time=0.5, radius=0.1)
    assert task(t, y) == pytest.approx(0.2, abs=1e-12)    # |gap| 0.3 minus radius 0.1
    assert ViaPointTask([0.5, 1.0], time=None)(t, y) == pytest.approx(0.0, abs=1e-12)
    # closest approach of the line (s, 2 s) to (1, 0): |(1, 0) x (1, 2)| / sqrt(5)
    assert ViaPointTask([1.0, 0.0], acceleration_weight=0)(t, y) == pytest.approx(
        2 / np.sqrt(5), abs=1e-3)
    # acceleration term: y = t^2 has ydd = 2 away from the two edge samples
    q = np.c_[t ** 2]
    acc = ViaPointTask([0.0], time=0.0, viapoint_weight=0, acceleration_weight=1.0)(t, q)
    assert acc == pytest.approx(4.0, rel=0.02)
    with pytest.raises(ParameterError, match="outside the rollout"):
        ViaPointTask([0.0, 0.0], time=2.0)(t, y)
    with pytest.raises(ParameterError, match=r"viapoint must have shape \(2,\)"):
        ViaPointTask([0.0, 0.0, 0.0])(t, y)


def test_obstacle_penetration_integral_and_length_are_analytic():
    t = np.linspace(0.0, 2.0, 4001)
    y = np.c_[t - 1.0, np.zeros_like(t), np.zeros_like(t)]   # through the centre at 1 m/s
    sphere = ObstacleTask([Sphere((0.0, 0.0, 0.0), 0.25)], penetration_weight=1.0,
                          length_weight=0.0)
    assert sphere(t, y) == pytest.approx(0.25 ** 2, rel=1e-5)  # int (r - |s|) ds = r^2
    box = ObstacleTask([Box((0.0, 0.0, 0.0), (0.25, 0.1, 0.1))], penetration_weight=1.0,
                       length_weight=0.0)
    # inside the box the depth is min(0.25 - |s|, 0.1): a trapezoid of area 0.1 (0.5 - 0.1)
    assert box(t, y) == pytest.approx(0.1 * 0.4, rel=1e-4)
    length = ObstacleTask([Sphere((5.0, 5.0, 5.0), 0.1)], length_weight=1.0)
    assert length(t, y) == pytest.approx(2.0, rel=1e-12)
    assert length.depths(y[None]).max() == 0.0
    with pytest.raises(ParameterError, match="non-empty list of Sphere / Box"):
        ObstacleTask([])


def test_obstacle_avoidance_is_learned_in_3d():
    t = np.linspace(0.0, 1.0, 201)
    y = np.array([-1.0, 0.0, 0.0]) + np.array([2.0, 0.2, 0.1]) * min_jerk(t)[:, None]
    dmp = DMP(n_basis=8, scaling="none").fit(Trajectory(t, y))
    task = ObstacleTask([Sphere((0.0, 0.1, 0.05), 0.2)], penetration_weight=100.0)
    best, hist = improve(dmp, task, n_updates=25, n_samples=10, sigma=50.0, seed=0)
    depth_before = task.depths(dmp.rollout().y[None]).max()
    depth_after = task.depths(best.rollout().y[None]).max()
    assert depth_before > 0.15 and depth_after < 0.01
    straight = np.linalg.norm(y[-1] - y[0])
    length = np.linalg.norm(np.diff(best.rollout().y, axis=0), axis=1).sum()
    assert straight < length < 1.3 * straight                 # a detour, not a wild loop
    assert hist.mean_costs[-1] < hist.mean_costs[0] - 0.9     # the penetration term was ~1


def test_shape_task_keeps_a_reference_and_passes_a_new_viapoint():
    t = np.linspace(0.0, 1.0, 201)
    ref = np.c_[t, np.sin(np.pi * t)]
    dmp = DMP(n_basis=10, scaling="none").fit(Trajectory(t, ref))
    task = ShapeViaPointTask(dmp.rollout().y, [0.5, 1.2], time=0.5, radius=0.02)
    assert task.shape_errors(dmp.rollout().y[None])[0] == 0.0
    best, _ = improve(dmp, task, n_updates=30, n_samples=10, sigma=30.0, seed=1)
    out = best.rollout().y
    assert task.via.distances(t, out[None])[0] < 0.05                      # was 0.2 away
    assert task.shape_errors(out[None])[0] < 0.15
    with pytest.raises(ParameterError, match="reference must be a finite"):
        ShapeViaPointTask(np.zeros(5), [0.0])


# --------------------------------------------------------------------- ball in cup
mujoco = pytest.importorskip("mujoco", reason="ball-in-cup needs the 'sim' extra")

from motorbase.learning import BallInCupTask
from motorbase.sim.ball_in_cup import CUP, simulate_ball_in_cup


def ball_in_cup_demo() -> DMP:
    """A swing that misses: the cup sways 12 cm left and right while rising 10 cm."""
    t = np.arange(0.0, 1.5 + 1e-9, 0.01)
    s = t / 1.5
    y = np.c_[0.12 * np.sin(3 * np.pi * s) * np.sin(np.pi * s), 0.1 * min_jerk(s)]
    return DMP(n_basis=10, scaling="none").fit(Trajectory(t, y))


def test_ball_on_string_is_a_pendulum_of_the_string_length():
    dt = 0.002
    n = 2001
    refs = np.zeros((n, 2))
    refs[5:, 0] = 0.02                                    # a 2 cm side step, then hold
    cup, ball = simulate_ball_in_cup(refs, dt)
    rel = ball[500:, 0] - cup[500:, 0]                    # after the step has settled
    crossings = np.flatnonzero(np.diff(np.sign(rel)) != 0)
    period = 2 * np.mean(np.diff(crossings)) * dt
    length = CUP["string"] + 2 * CUP["wall"]              # anchor below the bottom plate
    assert period == pytest.approx(2 * np.pi * np.sqrt(length / 9.81), rel=0.02)
    hang = ball[-1] - cup[-1]
    assert hang[1] == pytest.approx(-length, abs=2e-3)    # taut string, ball below the cup


def test_ball_in_cup_learned_from_a_demonstration_that_misses():
    dmp = ball_in_cup_demo()
    task = BallInCupTask()
    demo = dmp.rollout(duration=2.0)
    assert not task.success(demo.t, demo.y)
    _, hist = improve(dmp, task, n_updates=12, n_samples=10, sigma=100.0, seed=1,
                         duration=2.0, updater_options={"covariance": "decay", "decay": 0.85})
    t, ys = rollout_samples(PolicyParameters(dmp), hist.means, duration=2.0)
    ok = task.success(t, ys)
    assert ok[-1] and not ok[0]                            # in the cup at the end
    assert hist.mean_costs[-1] < 0.2 * hist.mean_costs[0]
    with pytest.raises(ParameterError, match=r"shape \(K, T, 2\)"):
        task.batch(t, ys[..., :1])
