"""Rhythmic DMP: von Mises basis, reference integrator, limit cycle, modulation, files, bad input."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from motorbase import Trajectory, load_primitive
from motorbase.core.vonmises import VonMisesBasis
from motorbase.errors import NotFittedError, ParameterError, SerializationError, TrajectoryError
from motorbase.primitives.rhythmic_dmp import RhythmicDMP, orbital_distance

PERIOD = 0.8
DT = 2e-3


def pattern(t, period=PERIOD):
    w = 2 * np.pi / period
    return np.c_[0.3 + np.sin(w * t) + 0.3 * np.sin(2 * w * t + 0.5),
                 -0.2 + 0.5 * np.cos(w * t) + 0.1 * np.sin(3 * w * t)]


@pytest.fixture(scope="module")
def demo():
    t = np.arange(0, 3 * PERIOD + DT / 2, DT)
    return Trajectory(t, pattern(t))


@pytest.fixture(scope="module")
def dmp(demo):
    return RhythmicDMP(n_basis=25).fit(demo)


def _amplitude(cycle):
    return float(np.max(0.5 * np.ptp(cycle.y, axis=0)))


# ------------------------------------------------------------------ basis
def test_von_mises_basis_normalised_periodic_and_slope():
    basis = VonMisesBasis.uniform(12)
    phi = np.linspace(-7, 7, 301)
    values, slope = basis.normalized_with_slope(phi)
    np.testing.assert_allclose(values.sum(axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(basis.normalized(phi + 2 * np.pi), values, atol=1e-12)
    h = 1e-6
    numeric = (basis.normalized(phi + h) - basis.normalized(phi - h)) / (2 * h)
    np.testing.assert_allclose(slope, numeric, atol=1e-7)
    assert basis.widths[0] == pytest.approx(1.0 * 12)          # default width_factor 1.0
    np.testing.assert_allclose(basis.activations(basis.centers)[np.arange(12), np.arange(12)], 1.0)


# --------------------------------------------------------------- dynamics
def test_rollout_matches_reference_integrator(dmp):
    goal, amp, tau = dmp.goal_ + [0.2, -0.1], np.array([1.5, 0.7]), 0.9 * dmp.tau_
    y0, yd0 = np.array([1.0, -1.0]), np.array([0.5, 2.0])
    out = dmp.rollout(y0=y0, yd0=yd0, goal=goal, amplitude=amp, tau=tau, dt=1e-3, duration=1.0)
    k = dmp.alpha_z * dmp.beta

    def rhs(t, s):
        y, z = s[:2], s[2:]
        f = dmp.basis.normalized(t / tau) @ dmp.weights_
        return np.concatenate([z / tau, (k * (goal - y) - dmp.alpha_z * z + amp * f) / tau])

    sol = solve_ivp(rhs, (0, 1.0), np.concatenate([y0, tau * yd0]), t_eval=out.t,
                    method="DOP853", rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out.y, sol.y[:2].T, atol=1e-8)


def test_step_loop_equals_rollout(dmp):
    ref = dmp.rollout(duration=2.5 * PERIOD)
    runner = dmp.runner()
    ys = [runner.y]
    for _ in range(ref.n_steps - 1):
        ys.append(runner.step()[0].copy())
    np.testing.assert_allclose(np.array(ys), ref.y, atol=1e-10)


def test_period_is_two_pi_tau_and_orbit_closes(dmp):
    out = dmp.rollout(duration=6 * PERIOD)
    n = int(round(dmp.period_ / DT))
    np.testing.assert_allclose(out.y[-1], out.y[-1 - n], atol=1e-6)   # P estimated to ~1e-9
    assert dmp.period_ == pytest.approx(2 * np.pi * dmp.tau_)
    cycle = dmp.cycle()
    np.testing.assert_allclose(cycle.y[0], cycle.y[-1], atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(r=st.floats(-3, 3), shift=st.floats(-2, 2))
def test_amplitude_scales_and_goal_shifts_cycle_exactly(dmp, r, shift):
    base = dmp.cycle(n_samples=200)
    goal = dmp.goal_ + shift
    scaled = dmp.cycle(n_samples=200, amplitude=r, goal=goal)
    np.testing.assert_allclose(scaled.y - goal, r * (base.y - dmp.goal_), atol=1e-9)


def test_converges_to_cycle_from_box_of_two_amplitudes(dmp):
    cycle = dmp.cycle()
    amp, tau = _amplitude(cycle), dmp.tau_
    ref = np.c_[cycle.y[:-1], tau * cycle.yd[:-1]]
    rng = np.random.default_rng(1)
    y0s = dmp.goal_ + rng.uniform(-2, 2, (30, 2)) * amp
    yd0s = rng.uniform(-2, 2, (30, 2)) * amp / tau
    worst = 0.0
    for y0, yd0 in zip(y0s, yd0s):
        out = dmp.rollout(y0=y0, yd0=yd0, duration=6 * PERIOD)
        sel = out.t >= 5 * PERIOD
        worst = max(worst, orbital_distance(np.c_[out.y[sel], tau * out.yd[sel]], ref).max())
    assert worst < 1e-3 * amp  # spec 1.2 (e): 1e-3 amplitudes; the issue asks for 1 %


@pytest.mark.parametrize("method, bound", [("positions", 2e-3), ("forcing-ls", 2e-3),
                                           ("forcing-lwr", 5e-2)])
def test_reproduction(demo, method, bound):
    dmp = RhythmicDMP(n_basis=25, fit_method=method).fit(demo, period=PERIOD)
    out = dmp.rollout()
    err = np.sqrt(np.mean(np.sum((out.y - demo.y[:out.n_steps]) ** 2, axis=1)))
    assert err < bound * _amplitude(dmp.cycle())


def test_wider_kernels_reproduce_better(demo):
    errs = [np.sqrt(np.mean((RhythmicDMP(width_factor=w).fit(demo, PERIOD).rollout().y
                             - demo.y) ** 2)) for w in (2.5, 1.0)]
    assert errs[1] < 0.1 * errs[0]


def test_period_estimated_and_whole_periods_used():
    t = np.arange(0, 3.4 * PERIOD, DT)
    dmp = RhythmicDMP().fit(Trajectory(t, pattern(t)))
    assert dmp.period_ == pytest.approx(PERIOD, rel=1e-6)
    assert dmp.duration_ == pytest.approx(3 * dmp.period_, abs=DT)
    whole = t[t < 3 * PERIOD - 1e-9]
    np.testing.assert_allclose(dmp.goal_, pattern(whole).mean(axis=0), atol=1e-6)


def test_temporal_scaling(dmp):
    # y_slow(t) = y(t / 2); with dt doubled too, the discrete systems coincide (h / tau equal)
    base = dmp.rollout(dt=1e-3, duration=2 * PERIOD)
    slow = dmp.rollout(tau=2 * dmp.tau_, dt=2e-3, duration=4 * PERIOD)
    np.testing.assert_allclose(slow.y[: base.n_steps], base.y, atol=1e-12)
    np.testing.assert_allclose(2 * slow.yd[: base.n_steps], base.yd, atol=1e-10)
    fine = dmp.rollout(tau=2 * dmp.tau_, dt=1e-3, duration=4 * PERIOD)   # O(h^4) apart
    np.testing.assert_allclose(fine.y[::2][: base.n_steps], base.y, atol=1e-8)


def test_rollout_batch_equals_rollouts(dmp):
    goals = np.array([[0.0, 0.0], [1.0, -1.0], [0.3, 0.2]])
    amps = np.array([[1.0, 1.0], [2.0, 0.5], [-1.0, 1.0]])
    y0s = np.array([[0.0, 0.1], [1.0, 1.0], [-1.0, 0.0]])
    taus = np.array([dmp.tau_, 1.5 * dmp.tau_, 0.5 * dmp.tau_])
    batch = dmp.rollout_batch(goals=goals, amplitudes=amps, y0s=y0s, taus=taus)
    for b in range(3):
        out = dmp.rollout(goal=goals[b], amplitude=amps[b], y0=y0s[b], tau=taus[b],
                          dt=dmp.dt_ * taus[b] / dmp.tau_, duration=dmp.duration_ * taus[b] / dmp.tau_)
        np.testing.assert_allclose(batch[b], out.y[: batch.shape[1]], atol=1e-10)


def test_coupled_rollout_equals_runner(dmp):
    push = (None, np.array([30.0, -10.0]))
    out = dmp.rollout(duration=PERIOD, coupling=push)
    runner = dmp.runner()
    ys = [runner.y] + [runner.step(push)[0].copy() for _ in range(out.n_steps - 1)]
    np.testing.assert_allclose(out.y, np.array(ys), atol=1e-12)
    assert np.abs(out.y - dmp.rollout(duration=PERIOD).y).max() > 1e-3


# ----------------------------------------------------------- online modulation
def _run(runner, n):
    y, yd = [], []
    for _ in range(n):
        a, b = runner.step()
        y.append(a.copy())
        yd.append(b.copy())
    return np.array(y), np.array(yd)


def _switch(dmp, change, new, alpha_g=12.5, n_after=3000, dt=DT):
    prim = RhythmicDMP.from_dict({**dmp.to_dict(), "params": {**dmp.get_params(),
                                                              "alpha_g": alpha_g}})
    runner = prim.runner(dt=dt)
    n_before = int(round(600 * DT / dt))
    y1, yd1 = _run(runner, n_before)
    setattr(runner, change, new)
    y2, yd2 = _run(runner, n_after)
    return np.vstack([y1, y2]), np.vstack([yd1, yd2])


@pytest.mark.parametrize("change, new", [("goal", [0.8, -0.5]), ("amplitude", [1.8, 0.6])])
def test_online_goal_and_amplitude_changes_are_smooth(dmp, change, new):
    """The filter keeps the acceleration continuous: its change per step at the switch shrinks
    with the step (here halves with dt), while an unfiltered change is a jump that does not."""
    def acc_step(alpha_g, dt):
        y, _ = _switch(dmp, change, new, alpha_g=alpha_g, n_after=40, dt=dt)
        acc = np.diff(y, 2, axis=0) / dt**2
        k = int(round(600 * DT / dt))
        return np.abs(np.diff(acc[k - 4:k + 4], axis=0)).max()

    filtered = acc_step(12.5, DT / 2) / acc_step(12.5, DT)
    jump = acc_step(None, DT / 2) / acc_step(None, DT)
    assert filtered < 0.65 and jump > 0.85
    assert acc_step(2.0, DT) < 0.1 * acc_step(None, DT)


@pytest.mark.parametrize("change", ["goal", "amplitude", "tau"])
def test_online_changes_reach_the_new_cycle(dmp, change):
    new = {"goal": dmp.goal_ + [0.5, -0.3], "amplitude": np.array([1.8, 0.6]),
           "tau": 1.4 * dmp.tau_}[change]
    y, yd = _switch(dmp, change, new)
    cycle = dmp.cycle(**{change: new})
    tau = new if change == "tau" else dmp.tau_
    dist = orbital_distance(np.c_[y[-300:], tau * yd[-300:]], np.c_[cycle.y, tau * cycle.yd])
    assert dist.max() < 1e-3 * _amplitude(cycle)


def test_runner_tau_change_keeps_phase_continuous(dmp):
    runner = dmp.runner()
    _run(runner, 100)
    before, y, yd = runner.canonical_state[1], runner.y, runner.yd
    runner.tau = 2 * dmp.tau_
    assert runner.canonical_state[1] == pytest.approx(before)
    np.testing.assert_allclose(runner.y, y, atol=1e-15)     # position and velocity continuous
    np.testing.assert_allclose(runner.yd, yd, atol=1e-12)   # (z rescaled by tau'/tau)
    runner.step()
    assert runner.canonical_state[1] == pytest.approx(before + DT / (2 * dmp.tau_))


# ---------------------------------------------------------------- files
def test_save_load_round_trip(dmp, tmp_path):
    path = dmp.save(tmp_path / "rhythmic.json")
    back = load_primitive(path)
    assert isinstance(back, RhythmicDMP) and back.get_params() == dmp.get_params()
    np.testing.assert_allclose(back.rollout().y, dmp.rollout().y, rtol=0, atol=1e-13)
    data = json.loads(path.read_text())
    data["learned"]["weights"] = data["learned"]["weights"][:-1]
    path.write_text(json.dumps(data))
    with pytest.raises(SerializationError, match="weights"):
        RhythmicDMP.load(path)


# -------------------------------------------------------------- bad input
def test_bad_input_messages(demo):
    t = np.arange(0, 0.5, DT)
    short = Trajectory(t, pattern(t))
    with pytest.raises(TrajectoryError, match="shorter than one period"):
        RhythmicDMP().fit(short, period=PERIOD)
    with pytest.raises(TrajectoryError, match="too short"):
        RhythmicDMP().fit(short)
    noise = Trajectory(np.arange(0, 4, DT), np.random.default_rng(0).standard_normal((2000, 2)))
    with pytest.raises(TrajectoryError, match="no periodicity"):
        RhythmicDMP().fit(noise)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ParameterError, match="period must be positive"):
            RhythmicDMP().fit(demo, period=bad)
    y = pattern(demo.t)
    y[10, 1] = np.nan
    with pytest.raises(TrajectoryError, match=r"non-finite value .* index \(10, 1\)"):
        Trajectory(demo.t, y)
    with pytest.raises(NotFittedError):
        RhythmicDMP().rollout()
    with pytest.raises(ParameterError, match="n_basis"):
        RhythmicDMP(n_basis=1)
    with pytest.raises(ParameterError, match="fit_method"):
        RhythmicDMP(fit_method="euler")


# ------------------------------------------------ derivatives (issue 11 item 6)
HARMONICS = [(1.0, 0.0), (0.5, 0.7), (0.25, 1.9), (0.12, -0.4)]     # (amplitude, phase) of k w


def four_harmonics(t, order=0, period=PERIOD):
    """``sum_k a_k sin(k w t + p_k)`` and its analytic time derivatives (order 0, 1, 2)."""
    w = 2 * np.pi / period
    return np.c_[sum(a * (k * w) ** order * np.sin(k * w * t + p + order * np.pi / 2)
                     for k, (a, p) in enumerate(HARMONICS, 1))]


def _rel_rms(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


@pytest.mark.parametrize("width_factor, vel_bound, acc_bound",
                         [(None, 1e-2, 3e-2), (2.5, None, None)])
def test_default_fit_velocity_and_acceleration_match_analytic(width_factor, vel_bound, acc_bound):
    """Default width ``h = N``: the limit cycle's yd and ydd are within 1 % / 3 % (RMS) of the
    analytic derivatives of a 4-harmonic signal (measured 0.016 % / 0.16 %). ``h = 2.5 N``
    (the 0.1.0 default) leaves a ripple at N x the frequency: 2.6 % / 27 %."""
    t = np.arange(0, 3 * PERIOD + DT / 2, DT)
    demo = Trajectory(t, four_harmonics(t), four_harmonics(t, 1), four_harmonics(t, 2))
    kw = {} if width_factor is None else {"width_factor": width_factor}
    cyc = RhythmicDMP(**kw).fit(demo, period=PERIOD).cycle(n_samples=400)
    errors = [_rel_rms(v, four_harmonics(cyc.t, k)) for k, v in enumerate((cyc.y, cyc.yd, cyc.ydd))]
    if width_factor is None:
        assert errors[0] < 1e-3 and errors[1] < vel_bound and errors[2] < acc_bound
    else:
        assert errors[1] > 1e-2 and errors[2] > 0.1          # the ripple the default removes
