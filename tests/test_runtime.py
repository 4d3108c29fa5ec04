"""The stream loop: commands equal the plan, absolute scheduling, policies, limits, stop."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from motorbase import DMP, Limits
from motorbase.datasets import minimum_jerk
from motorbase.errors import ParameterError
from motorbase.runtime import (ArraySource, CommandGuard, ListSink, PrimitiveController,
                               StreamLoop, plan_stop, stop_profile)


@pytest.fixture(scope="module")
def dmp():
    demo = minimum_jerk(y0=[0.0, 0.0, 0.0], g=[0.3, 0.1, -0.2], duration=0.4, dt=0.002)
    return DMP(n_basis=20, scaling="goal-start").fit(demo)     # the shuttle mirrors its legs


def _plan(dmp, rate):
    ref = dmp.rollout(dt=1.0 / rate)
    return ref, PrimitiveController(dmp.runner(dt=1.0 / rate), n_steps=ref.n_steps - 1)


def test_streamed_commands_equal_the_rollout_and_end_at_rest(dmp):
    ref, ctrl = _plan(dmp, 500)
    sink = ListSink()
    report = StreamLoop(None, ctrl, sink, 500.0).run()
    n = ref.n_steps - 1
    assert report.stop_reason == "completed" and sink.closed
    np.testing.assert_allclose(sink.y[:n], ref.y[1:], atol=1e-12)
    np.testing.assert_allclose(sink.yd[:n], ref.yd[1:], atol=1e-10)
    np.testing.assert_allclose(sink.t[:n], ref.t[1:], atol=1e-12)
    assert np.all(sink.yd[-1] == 0.0) and report.final_velocity.tolist() == [0.0, 0.0, 0.0]
    assert report.n_commands == n + report.n_stop_commands == sink.t.size


def test_schedule_is_absolute(dmp):
    """Tick k is due at t0 + k P: the run cannot be shorter than its ticks, and sleeping on
    the previous wake-up (relative scheduling) would accumulate the jitter instead."""
    rate, n = 500.0, 250
    ref, ctrl = _plan(dmp, rate)
    report = StreamLoop(None, ctrl, ListSink(), rate).run(n_ticks=n)
    ticks = report.n_ticks
    assert report.wall_s >= (ticks - 1) / rate
    assert report.wall_s < ticks / rate + 0.5                   # bounded: no drift
    assert np.all(report.jitter_us >= 0.0)


class _Slow:
    """A controller that takes ``pause`` s at tick ``at`` (an overrun) and counts its steps."""

    def __init__(self, n_dims=2, at=10, pause=0.02, speed=0.1):
        self.n_dims, self.at, self.pause, self.speed = n_dims, at, pause, speed
        self.k = 0
        self.seen = []

    @property
    def start(self):
        return np.zeros(self.n_dims), np.full(self.n_dims, self.speed)

    def step(self, obs):
        self.seen.append(obs)
        self.k += 1
        if self.k == self.at:
            time.sleep(self.pause)
        return np.full(self.n_dims, self.speed * self.k * 0.002), np.full(self.n_dims, self.speed)


@pytest.mark.parametrize("policy", ["hold", "skip", "stop"])
def test_overrun_policies(policy):
    ctrl = _Slow()
    sink = ListSink()
    report = StreamLoop(None, ctrl, sink, 500.0, overrun=policy).run(n_ticks=40)
    assert report.n_overruns >= 1
    # (a loaded machine may add overruns of its own: the assertions hold either way)
    if policy == "stop":
        assert report.stop_reason == "overrun" and ctrl.k <= 10
    elif policy == "skip":
        assert report.n_skipped_ticks >= 9          # 20 ms pause at 2 ms per tick
        assert ctrl.k >= 40 and sink.t.size - report.n_stop_commands == ctrl.k - report.n_skipped_ticks
    else:
        assert report.n_held_ticks >= 9 and ctrl.k == 40
        np.testing.assert_allclose(np.diff(sink.y[:40, 0]), 0.1 * 0.002, rtol=1e-9)
    assert np.all(sink.yd[-1] == 0.0)


class _Wire:
    """Messages as they come off a wire: any size, one per tick, then silence."""

    def __init__(self, rows):
        self.rows = list(rows)

    @property
    def exhausted(self):
        return not self.rows

    def read(self, t):
        return self.rows.pop(0) if self.rows else None


def test_bad_messages_are_counted_and_never_used():
    rows = list(np.arange(20, dtype=float).reshape(10, 2))
    rows[3] = np.array([6.0, np.nan])
    rows[6] = np.array([1.0, 2.0, 3.0])                          # wrong size
    ctrl = _Slow(at=-1)
    source = _Wire(rows)
    report = StreamLoop(source, ctrl, ListSink(), 500.0).run(n_ticks=30)
    used = [o for o in ctrl.seen if o is not None]
    assert report.n_messages == 10 and report.n_bad_messages == 2
    assert len(used) == 8 and all(np.all(np.isfinite(o)) and o.size == 2 for o in used)
    assert report.stop_reason == "source-exhausted"


def test_source_timeout_policies():
    source = ArraySource(np.zeros((3, 2)), t=[0.0, 0.002, 0.004])
    report = StreamLoop(source, _Slow(at=-1), ListSink(), 500.0, source_timeout=0.01,
                        on_timeout="hold").run(n_ticks=20)
    assert report.stop_reason == "duration"
    source = ArraySource(np.zeros((3, 2)), t=[0.0, 0.002, 0.1])
    report = StreamLoop(source, _Slow(at=-1), ListSink(), 500.0,
                        source_timeout=0.01).run(n_ticks=100)
    assert report.stop_reason == "source-timeout" and report.n_messages == 2


class _Jump(_Slow):
    def step(self, obs):
        y, yd = super().step(obs)
        if self.k >= 15:
            y = y + 0.05                                         # a 25 m/s step
        return y, yd


def test_limit_violation_is_not_sent_and_the_stop_respects_the_limits():
    limits = Limits(velocity=1.0, acceleration=20.0, jerk=2000.0)
    sink = ListSink()
    report = StreamLoop(None, _Jump(), sink, 500.0, limits=limits).run(n_ticks=50)
    assert report.stop_reason == "limit" and "velocity" in report.error
    assert sink.y.shape[0] == 14 + report.n_stop_commands
    assert np.all(np.abs(np.diff(sink.y[:, 0])) < 0.01)          # the jump was never sent
    a = np.diff(np.r_[[0.1], sink.yd[:, 0]]) / 0.002
    assert np.max(np.abs(a[1:])) <= 20.0 * 1.02
    assert sink.yd[-1, 0] == 0.0


def test_stop_profile_is_the_analytic_hermite_ramp():
    v0, T, dt = np.array([0.4, -0.2]), 0.5, 1e-4
    y, v = stop_profile(np.zeros(2), v0, np.zeros(2), T, dt)
    assert np.all(v[-1] == 0.0)
    np.testing.assert_allclose(y[-1], v0 * T / 2, rtol=1e-12)   # stopping distance v0 T / 2
    a = np.gradient(v[:, 0], dt)
    assert abs(np.max(np.abs(a)) - 1.5 * 0.4 / T) < 1e-3        # peak |a| = 1.5 |v0| / T


def test_plan_stop_finds_the_shortest_compliant_stop():
    guard = CommandGuard(Limits(acceleration=2.0, jerk=50.0), 0.002, np.zeros(1),
                         v0=np.array([0.5]))                     # moving at 0.5 units/s
    y, v, ok = plan_stop(guard, 0.002, 0.0)
    T = y.shape[0] * 0.002
    assert ok and v[-1, 0] == 0.0
    assert T >= 1.5 * 0.5 / 2.0 and T <= 1.6 * max(1.5 * 0.5 / 2.0, np.sqrt(6 * 0.5 / 50.0))


def test_stop_request_from_another_thread(dmp):
    ref, ctrl = _plan(dmp, 500)
    loop = StreamLoop(None, ctrl, ListSink(), 500.0)
    threading.Timer(0.05, loop.stop).start()
    report = loop.run(duration=5.0)
    assert report.stop_reason == "requested" and report.n_ticks < 200
    assert np.linalg.norm(report.final_velocity) == 0.0


def test_bad_arguments():
    with pytest.raises(ParameterError, match="rate_hz"):
        StreamLoop(None, _Slow(), ListSink(), 0.0)
    with pytest.raises(ParameterError, match="overrun"):
        StreamLoop(None, _Slow(), ListSink(), 100.0, overrun="ignore")
    with pytest.raises(ParameterError, match="sink"):
        StreamLoop(None, _Slow(), object(), 100.0)


def test_runner_period_must_match_the_rate(dmp):
    with pytest.raises(ParameterError, match="dt=1/rate_hz"):
        StreamLoop(None, PrimitiveController(dmp.runner(dt=0.004)), ListSink(), 500.0)


def test_shuttle_runs_there_and_back_within_the_limits(dmp):
    from motorbase.runtime import ShuttleController

    demo = minimum_jerk(y0=[0.0, 0.0, 0.0], g=[0.3, 0.1, -0.2], duration=0.4, dt=0.002)
    limits = Limits.from_demonstrations([demo])
    ctrl = ShuttleController(dmp, 0.002, limits=limits)
    sink = ListSink()
    n = ctrl.leg_steps
    report = StreamLoop(None, ctrl, sink, 500.0, limits=limits).run(n_ticks=4 * n)
    assert report.stop_reason == "duration" and ctrl.legs >= 2, report.error
    assert all(k >= 1.0 for k in ctrl.stretches)
    assert np.max(np.abs(np.diff(sink.y, axis=0))) < 0.01          # continuous across legs
    back = sink.y[n + ctrl.leg_steps - 1]                             # end of the way back
    np.testing.assert_allclose(back, dmp.y0_, atol=0.01)


def test_a_controller_error_stops_the_loop_safely():
    from motorbase.errors import InfeasibleMovementError

    class Fails(_Slow):
        def step(self, obs):
            if self.k == 12:
                raise InfeasibleMovementError("the next leg leaves the workspace", "workspace")
            return super().step(obs)

    sink = ListSink()
    report = StreamLoop(None, Fails(at=-1), sink, 500.0).run(n_ticks=50)
    assert report.stop_reason == "controller-error" and "workspace" in report.error
    assert sink.t.size == 12 + report.n_stop_commands and sink.yd[-1, 0] == 0.0
