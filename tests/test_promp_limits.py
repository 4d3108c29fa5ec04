"""limits= on the probabilistic generators: a too-fast mean or sample is slowed down by the
smallest time stretch (or refused), a workspace violation is refused."""

import numpy as np
import pytest

from motorbase import Limits, ProDMP, ProMP, Trajectory
from motorbase.errors import InfeasibleMovementError


def _demos():
    out = []
    for k, a in enumerate((0.9, 1.0, 1.1, 1.05)):
        t = np.linspace(0.0, 1.0 + 0.05 * k, 201 + 10 * k)
        s = t / t[-1]
        out.append(Trajectory(t, np.c_[a * (10 * s**3 - 15 * s**4 + 6 * s**5), 0.3 * a * np.sin(np.pi * s)]))
    return out


def test_promp_rollout_is_stretched_by_the_velocity_ratio():
    promp = ProMP(n_basis=10).fit(_demos())
    free = promp.rollout(dt=0.002)
    peak = np.abs(free.yd).max()
    limits = Limits(velocity=0.5 * peak)
    slow = promp.rollout(dt=0.002, limits=limits)
    k = slow.meta["time_scale"]
    assert 2.0 <= k <= 2.0 * 1.0021             # r_v = 2, times time_scaled's small overshoot
    assert limits.check(slow).ok
    np.testing.assert_allclose(slow.y, promp.rollout(tau=k * promp.duration_, dt=0.002).y)
    assert promp.rollout(dt=0.002, limits=None).meta.get("time_scale") is None
    with pytest.raises(InfeasibleMovementError) as err:
        promp.rollout(dt=0.002, limits=limits, policy="raise")
    assert err.value.limit == "velocity"
    with pytest.raises(InfeasibleMovementError) as err:
        promp.rollout(limits=Limits(upper=[0.5, 10.0]))            # the reach leaves the box
    assert err.value.limit == "workspace"


def test_promp_samples_share_one_stretch():
    promp = ProMP(n_basis=10).fit(_demos())
    y, duration = promp.sample(40, seed=0, n_points=200, return_duration=True)
    limits = Limits(velocity=1.0, acceleration=5.0)
    ys, slow = promp.sample(40, seed=0, n_points=200, limits=limits, return_duration=True)
    assert slow > duration and np.array_equal(ys, y)             # same phases, slower clock
    factors, excess = limits.check_batch(ys, np.full(40, slow / 199))
    assert factors.max() <= 1 + 1e-6 and excess.max() == 0
    with pytest.raises(InfeasibleMovementError):
        promp.sample(40, seed=0, n_points=200, limits=limits, policy="raise")


def test_prodmp_rollout_and_samples_within_limits():
    pd = ProDMP(n_basis=10).fit(_demos())
    free = pd.rollout()
    limits = Limits(velocity=0.6 * np.abs(free.yd).max(axis=0))
    slow = pd.rollout(limits=limits)
    assert slow.meta["time_scale"] > 1.0 and limits.check(slow).ok
    assert slow.duration > free.duration
    ys = pd.sample(30, seed=1, limits=limits)
    factors, _ = limits.check_batch(ys, np.full(30, pd.dt_))
    assert factors.max() <= 1 + 1e-6
    assert pd.sample(30, seed=1).shape[1] < ys.shape[1]            # the stretch made them longer
    with pytest.raises(InfeasibleMovementError):
        pd.rollout(limits=limits, policy="raise")
