"""Limits: checks against analytic derivatives, the time-scaling law, workspace refusal, I/O."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import Limits, Trajectory
from motorbase.core.limits import jerk_of, time_scaled, time_scaled_copy
from motorbase.errors import InfeasibleMovementError, ParameterError, SerializationError


def min_jerk_traj(dist=(1.0, -0.5), duration=2.0, n=2001) -> Trajectory:
    """Rest-to-rest minimum-jerk reach with analytic derivatives (Flash & Hogan 1985)."""
    t = np.linspace(0.0, duration, n)
    s = t / duration
    d = np.asarray(dist)
    y = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None] * d
    yd = ((30 * s**2 - 60 * s**3 + 30 * s**4) / duration)[:, None] * d
    ydd = ((60 * s - 180 * s**2 + 120 * s**3) / duration**2)[:, None] * d
    return Trajectory(t, y, yd, ydd)


def test_check_matches_analytic_peaks():
    duration, d = 2.0, np.array([1.0, -0.5])
    traj = min_jerk_traj(d, duration)
    v_peak = 1.875 * np.abs(d) / duration            # 30/16 at s = 1/2
    a_peak = 10 / np.sqrt(3) * np.abs(d) / duration**2   # at s = 1/2 -+ sqrt(3)/6
    j_peak = 60 * np.abs(d) / duration**3              # at s = 0 and 1
    lim = Limits(velocity=v_peak, acceleration=a_peak, jerk=j_peak)
    rep = lim.check(traj)
    assert rep.ratios["velocity"] == pytest.approx(1.0, rel=1e-9)
    assert rep.ratios["acceleration"] == pytest.approx(1.0, rel=1e-5)
    assert rep.ratios["jerk"] == pytest.approx(1.0, rel=2e-3)     # finite-difference jerk
    assert rep.times["velocity"] == pytest.approx(1.0)
    s = traj.t / duration
    exact = ((60 - 360 * s + 360 * s**2) / duration**3)[:, None] * d
    np.testing.assert_allclose(jerk_of(traj)[1:-1], exact[1:-1], atol=1e-5)   # O(dt^2) inside


def test_scale_factor_law_and_enforce():
    traj = min_jerk_traj()
    v = np.abs(traj.yd).max(axis=0)
    a = np.abs(traj.ydd).max(axis=0)
    j = np.abs(jerk_of(traj)).max(axis=0)
    assert Limits(velocity=v / 3).scale_factor(traj) == pytest.approx(3.0)
    assert Limits(acceleration=a / 4).scale_factor(traj) == pytest.approx(2.0)
    assert Limits(jerk=j / 8).scale_factor(traj) == pytest.approx(2.0)
    lim = Limits(velocity=v / 1.5, acceleration=a / 4, jerk=j / 27)   # k = max(1.5, 2, 3)
    assert lim.scale_factor(traj) == pytest.approx(3.0)
    out = lim.enforce(traj)
    assert out.duration == pytest.approx(3.0 * traj.duration)
    assert out.meta["time_scale"] == pytest.approx(3.0)
    np.testing.assert_array_equal(out.y, traj.y)
    assert lim.check(out).ok
    # the stretch is the smallest: one percent less and the jerk bound breaks
    assert not lim.check(time_scaled_copy(traj, 0.99 * 3.0)).ok
    with pytest.raises(InfeasibleMovementError) as err:
        lim.enforce(traj, policy="raise")
    assert err.value.limit == "jerk" and err.value.factor == pytest.approx(3.0)
    assert lim.enforce(out) is out


def test_speed_bound_uses_the_norm():
    traj = min_jerk_traj((3.0, 4.0), duration=1.0)
    peak_speed = 1.875 * 5.0
    rep = Limits(speed=peak_speed / 2).check(traj)
    assert rep.ratios["speed"] == pytest.approx(2.0, rel=1e-9) and rep.dims["speed"] == -1


def test_workspace_violation_raises_with_dim_time_and_distance():
    traj = min_jerk_traj((1.0, -0.5), duration=2.0)
    lim = Limits(lower=[-1.0, -0.4], upper=[2.0, 1.0], velocity=100.0)
    with pytest.raises(InfeasibleMovementError) as err:
        lim.enforce(traj)
    e = err.value
    assert e.limit == "workspace" and e.dim == 1 and e.time_s == pytest.approx(2.0)
    assert "0.1" in str(e)
    assert not lim.check(traj).ok


def test_from_demonstrations_box_margin_factor():
    demos = [min_jerk_traj((1.0 + 0.1 * i, -0.5), 2.0) for i in range(3)]
    lim = Limits.from_demonstrations(demos, factor=1.5, margin=0.1, units="m")
    np.testing.assert_allclose(lim.lower, [-0.12, -0.55])
    np.testing.assert_allclose(lim.upper, [1.32, 0.05])
    np.testing.assert_allclose(lim.velocity, 1.5 * 1.875 * np.array([1.2, 0.5]) / 2.0, rtol=1e-9)
    for demo in demos:
        assert lim.check(demo).ok          # the demos themselves are within their limits
        assert lim.check(time_scaled_copy(demo, 1 / 1.6)).ratios["velocity"] <= 1.6 / 1.5 + 1e-9
    assert not lim.check(time_scaled_copy(demos[-1], 1 / 1.6)).ok


def test_dict_round_trip_and_bad_input():
    lim = Limits(velocity=[1.0, 2.0], jerk=5.0, lower=-1.0, upper=[1.0, 3.0], units="m", speed=2.0)
    back = Limits.from_dict(json.loads(json.dumps(lim.to_dict())))
    assert back == lim
    with pytest.raises(ParameterError, match="velocity"):
        Limits(velocity=-1.0)
    with pytest.raises(ParameterError, match="lower"):
        Limits(lower=2.0, upper=1.0)
    with pytest.raises(ParameterError, match="3 entries"):
        Limits(velocity=[1.0, 1.0, 1.0]).check(min_jerk_traj())
    with pytest.raises(SerializationError):
        Limits.from_dict({"format": "motorbase.limits", "version": 1, "velocity": -2})
    with pytest.raises(ParameterError, match="policy"):
        Limits().enforce(min_jerk_traj(), policy="clip")


def test_time_scaled_iterates_for_approximately_self_similar_generators():
    """A generator whose result is not exactly self-similar is re-checked after scaling."""
    base = min_jerk_traj()
    v = np.abs(base.yd).max()
    lim = Limits(velocity=v / 2.5)

    def make(k):   # duration k * 2 s, but 1 % faster than exact scaling would give
        return min_jerk_traj((1.0 * 1.01, -0.5 * 1.01), 2.0 * k)

    traj, k = time_scaled(make, lim)
    assert lim.check(traj).ok and k > 2.5 * 1.01 - 1e-6
    with pytest.raises(InfeasibleMovementError):
        time_scaled(make, lim, policy="raise")
    same, k1 = time_scaled(make, None)
    assert k1 == 1.0 and same.duration == 2.0


@settings(max_examples=40, deadline=None)
@given(st.floats(0.2, 5.0), st.floats(0.05, 3.0), st.floats(0.05, 3.0), st.floats(0.05, 3.0))
def test_enforced_movement_respects_every_bound(duration, fv, fa, fj):
    """Property: after enforce, all ratios <= 1, and the stretch equals the closed form."""
    traj = min_jerk_traj((0.7, 0.2), duration, n=401)
    v = np.abs(traj.yd).max(axis=0)
    a = np.abs(traj.ydd).max(axis=0)
    j = np.abs(jerk_of(traj)).max(axis=0)
    lim = Limits(velocity=fv * v, acceleration=fa * a, jerk=fj * j)
    k = lim.scale_factor(traj)
    assert k == pytest.approx(max(1.0, 1 / fv, (1 / fa) ** 0.5, (1 / fj) ** (1 / 3)), rel=1e-9)
    out = lim.enforce(traj)
    assert lim.check(out).ok
