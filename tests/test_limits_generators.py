"""limits= on every generator: uniform tau scaling (re-checked), period scaling, refusal.

Oracles: a limited rollout equals the plain rollout at ``tau' = k tau`` (the definition of
uniform time scaling); the runner built with the same limits steps through the same
samples; the checked ratios are <= 1; a path outside the box is refused, never clipped.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_demo

from motorbase import (DMP, CartesianDMP, JoinedModifiedDMP, Limits, ModifiedDMP,
                       PeriodicCartesianDMP, QuaternionDMP, RhythmicDMP, TransientRhythmicDMP,
                       Trajectory)
from motorbase.core.limits import pose_view
from motorbase.core.quaternion import quat_exp
from motorbase.errors import InfeasibleMovementError, ParameterError


def _bounds(traj: Trajectory, frac: float) -> Limits:
    return Limits(velocity=frac * np.abs(traj.yd).max(axis=0),
                  acceleration=frac * np.abs(traj.ydd).max(axis=0))


@pytest.fixture(scope="module")
def demo():
    return make_demo(n_dims=2, n_steps=301, duration=1.5, seed=3)


@pytest.mark.parametrize("cls", [DMP, ModifiedDMP])
def test_rollout_is_the_rollout_at_k_tau(cls, demo):
    prim = cls(n_basis=20).fit(demo)
    plain = prim.rollout()
    lim = _bounds(plain, 0.5)                      # velocity needs k = 2, acceleration sqrt(2)
    out = prim.rollout(limits=lim)
    k = out.meta["time_scale"]
    assert 2.0 <= k < 2.01
    assert lim.check(out).ok
    again = prim.rollout(tau=k * prim.tau_, yd0=prim.yd0_ / k)
    np.testing.assert_array_equal(out.y, again.y)
    assert prim.rollout(limits=None) == plain       # no limits: today's rollout, bit for bit
    loose = prim.rollout(limits=_bounds(plain, 1.5))
    np.testing.assert_array_equal(loose.y, plain.y)
    assert "time_scale" not in loose.meta
    with pytest.raises(InfeasibleMovementError) as err:
        prim.rollout(limits=lim, policy="raise")
    assert err.value.limit == "velocity" and err.value.factor == pytest.approx(2.0, rel=1e-3)
    runner = prim.runner(limits=lim)
    steps = np.array([runner.step()[0] for _ in range(50)])
    np.testing.assert_allclose(steps, out.y[1:51], rtol=0, atol=1e-9 * np.ptp(out.y))


@pytest.mark.parametrize("cls", [DMP, ModifiedDMP])
def test_batch_members_stretched_alone(cls, demo):
    prim = cls(n_basis=20).fit(demo)
    lim = _bounds(prim.rollout(), 1.2)
    goals = np.stack([prim.goal_, prim.goal_ + 3.0 * (prim.goal_ - prim.y0_)])
    y, taus = prim.rollout_batch(goals=goals, limits=lim, return_taus=True)
    assert taus[0] == prim.tau_ and taus[1] > 2.0 * prim.tau_
    factors, excess = lim.check_batch(y, prim.dt_ * taus / prim.tau_)
    assert np.all(factors <= 1 + 1e-6) and np.all(excess == 0)
    np.testing.assert_array_equal(prim.rollout_batch(goals=goals), prim.rollout_batch(
        goals=goals, limits=None))
    with pytest.raises(InfeasibleMovementError):
        prim.rollout_batch(goals=goals, limits=lim, policy="raise")


def test_workspace_is_refused_not_clipped(demo):
    prim = DMP(n_basis=20).fit(demo)
    box = Limits(lower=demo.y.min(axis=0) - 0.05, upper=demo.y.max(axis=0) + 0.05)
    assert prim.rollout(limits=box).meta.get("time_scale") is None
    with pytest.raises(InfeasibleMovementError) as err:
        prim.rollout(goal=prim.goal_ + 5.0, limits=box)
    assert err.value.limit == "workspace" and err.value.factor == np.inf
    with pytest.raises(InfeasibleMovementError):
        prim.runner(goal=prim.goal_ + 5.0, limits=box)
    with pytest.raises(ParameterError, match="Limits"):
        prim.rollout(limits={"velocity": 1.0})


def test_joined_modified_dmp_scales_every_segment(demo):
    joined = JoinedModifiedDMP.from_demonstration(demo, [0.7])
    plain = joined.rollout()
    lim = _bounds(plain, 0.5)
    out = joined.rollout(limits=lim)
    k = out.meta["time_scale"]
    assert lim.check(out).ok and k >= 2.0
    again = joined.rollout(yd0=joined.yd0 / k, durations=k * joined.durations)
    np.testing.assert_array_equal(out.y, again.y)
    batch = joined.rollout_batch(y0s=np.stack([joined.y0, joined.y0]), limits=lim)
    assert abs(batch.shape[1] - out.n_steps) <= 1     # one shared stretch, same k to 1e-5
    factors, _ = lim.check_batch(batch, np.full(2, joined.segments[0].dt_))
    assert np.all(factors <= 1 + 1e-6)
    assert joined.runner(limits=lim) is not None


@pytest.mark.parametrize("cls", [RhythmicDMP, TransientRhythmicDMP])
def test_periodic_period_is_stretched(cls):
    t = np.arange(0.0, 6.0, 0.01)
    ramp = np.clip(t / 1.5, 0, 1)[:, None] ** 2 if cls is TransientRhythmicDMP else 1.0
    y = np.c_[np.sin(2 * np.pi * t), 0.5 * np.sin(4 * np.pi * t)] * ramp
    prim = (cls(n_basis=25) if cls is RhythmicDMP else cls()).fit(Trajectory(t, y))
    plain = prim.rollout()
    lim = Limits(velocity=np.abs(plain.yd).max(axis=0) / 1.5)
    out = prim.rollout(limits=lim)
    k = out.meta["time_scale"]
    assert 1.5 <= k < 1.55 and lim.check(out).ok   # <= 2 rounds of re-checking
    assert out.duration == pytest.approx(k * plain.duration, abs=prim.dt_)
    again = prim.rollout(tau=k * prim.tau_, yd0=prim.yd0_ / k)
    np.testing.assert_array_equal(out.y, again.y)
    y, taus = prim.rollout_batch(goals=np.zeros((2, 2)), limits=lim, return_taus=True)
    assert np.all(taus >= 1.4 * prim.tau_)
    assert np.all(lim.check_batch(y, prim.dt_ * taus / prim.tau_)[0] <= 1 + 1e-6)


def _rotation_demo():
    t = np.linspace(0.0, 1.0, 201)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    return t, s, quat_exp(0.5 * np.outer(s, [1.0, 0.5, 0.2]))


def test_quaternion_dmp_bounds_the_angular_velocity():
    t, _, q = _rotation_demo()
    prim = QuaternionDMP(n_basis=20).fit(Trajectory(t, q))
    omega = pose_view(prim.rollout()).yd
    # analytic peak of |omega| for q = exp(0.5 s(t) a): 1.875 |a| / T
    assert np.linalg.norm(omega, axis=1).max() == pytest.approx(1.875 * np.linalg.norm(
        [1.0, 0.5, 0.2]), rel=0.02)
    lim = Limits(speed=np.linalg.norm(omega, axis=1).max() / 2)
    out = prim.rollout(limits=lim)
    assert lim.check(pose_view(out)).ok and out.meta["time_scale"] >= 2.0
    assert prim.runner(limits=lim) is not None
    with pytest.raises(ParameterError, match="workspace box"):
        prim.rollout(limits=Limits(lower=-1.0, upper=1.0))


def test_cartesian_dmps_bound_position_and_angular_parts():
    t, s, q = _rotation_demo()
    pose = np.hstack([np.c_[t, 0.5 * t, s], q])
    prim = CartesianDMP(n_basis=20).fit(Trajectory(t, pose))
    view = pose_view(prim.rollout(), 3)
    inf = np.inf
    lim = Limits(velocity=np.abs(view.yd).max(axis=0) / 2, lower=[-1, -1, -1, -inf, -inf, -inf],
                 upper=[2, 2, 2, inf, inf, inf])
    out = prim.rollout(limits=lim)
    assert lim.check(pose_view(out, 3)).ok and out.meta["time_scale"] >= 2.0
    assert prim.runner(limits=lim) is not None
    tp = np.arange(0.0, 3.0, 0.01)
    cyc = np.hstack([np.c_[np.sin(2 * np.pi * tp), np.cos(2 * np.pi * tp), 0 * tp],
                     quat_exp(0.3 * np.outer(np.sin(2 * np.pi * tp), [0.0, 0.0, 1.0]))])
    per = PeriodicCartesianDMP().fit(Trajectory(tp, cyc))
    view = pose_view(per.rollout(), 3)
    peaks = np.abs(view.yd).max(axis=0)
    lim = Limits(velocity=np.where(peaks > 1e-9, peaks / 1.3, np.inf))   # inf: no bound
    out = per.rollout(limits=lim)
    assert lim.check(pose_view(out, 3)).ok and out.meta["time_scale"] >= 1.3


def test_spring_pair_refuses_paths_beyond_the_limits():
    from test_spring_pair import ALPHA, BETA, D, K, M, _plans

    from motorbase.agents import SpringPair

    _, plans = _plans(1e-3)
    pair = SpringPair(k=K, d=D, m=M, alpha=ALPHA, beta=BETA, dt=1e-3)
    free = pair.simulate(plans)
    peak = np.abs(np.gradient(free.y, 1e-3, axis=0)).max(axis=(0, 1))
    same = pair.simulate(plans, limits=Limits(velocity=1.01 * peak))
    np.testing.assert_array_equal(same.y, free.y)
    with pytest.raises(InfeasibleMovementError) as err:
        pair.simulate(plans, limits=Limits(velocity=0.5 * peak))
    assert err.value.limit == "velocity" and err.value.factor == pytest.approx(2.0, rel=0.02)


def test_ilc_plants_stretch_the_plan_and_refuse_excessive_commands():
    from motorbase.core.quaternion import quat_from_rotvec, quat_multiply
    from motorbase.coupling.errors_sources import OrientationError
    from motorbase.coupling.plants import KinematicPlant

    t = np.linspace(0.0, 1.0, 151)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    qdmp = QuaternionDMP.preset("jsi", n_basis=20, scaling="none").fit(
        Trajectory(t, quat_from_rotvec(np.outer(s, [0.0, 0.0, 1.2]))))
    desired = quat_multiply(quat_from_rotvec([0.1, 0.0, 0.0]), qdmp.rollout().y)
    grid = qdmp.phase_system.value(t, 1.0)
    source = OrientationError(
        lambda x: desired[np.abs(grid[None] - np.asarray(x)[:, None]).argmin(1)])
    speed = np.linalg.norm(pose_view(qdmp.rollout()).yd, axis=1).max()
    plant = KinematicPlant(qdmp, source, limits=Limits(speed=speed / 1.5))
    assert plant.tau == pytest.approx(1.5 * qdmp.tau_, rel=1e-3)
    assert KinematicPlant(qdmp, source).tau == qdmp.tau_
    zero = np.zeros((plant.phase_grid.size, plant.n_channels))
    assert plant.run(zero).completed
    with pytest.raises(InfeasibleMovementError):
        plant.run(zero + 50.0)          # a learned coupling asking for far more speed


def test_coupled_arms_plant_stretches_tau_and_refuses_fast_commands():
    from motorbase.coupling.errors_sources import RelativePositionError
    from motorbase.coupling.plants import CoupledArmsPlant
    from motorbase.sim import BoxSpring, PointMassArms

    demos = [make_demo(n_dims=3, n_steps=201, duration=1.0, seed=s) for s in (1, 2)]
    dmps = [DMP(n_basis=15).fit(d) for d in demos]
    env = PointMassArms(2, 3, dt=0.005, box=BoxSpring([0.0, 0.3, 0.0]))
    source = RelativePositionError([0.0, 0.3, 0.0], lf=(0, 1))
    peak = max(np.abs(d.rollout(dt=0.005).yd).max() for d in dmps)
    plant = CoupledArmsPlant(dmps, env, source, limits=Limits(velocity=peak / 2))
    assert plant.tau == pytest.approx(2.0 * dmps[0].tau_, rel=0.01)
    assert plant.nominal_tau == dmps[0].tau_               # the ILC grid is unchanged
    zero = np.zeros((plant.phase_grid.size, plant.n_channels))
    assert plant.run(zero).completed
    with pytest.raises(InfeasibleMovementError):
        plant.run(zero + 200.0)
    with pytest.raises(InfeasibleMovementError):
        CoupledArmsPlant(dmps, env, source, limits=Limits(velocity=peak / 2), policy="raise")
