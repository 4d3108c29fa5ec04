"""Period estimation, transient detection, adaptive-frequency oscillator and phase-driven DMPs."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import Trajectory
from motorbase.errors import ParameterError, TrajectoryError
from motorbase.primitives.frequency import (
    AdaptiveFrequencyOscillator,
    drive,
    estimate_period,
    fundamental_phase,
    lock_in_time,
    transient_end,
)
from motorbase.primitives.rhythmic_dmp import RhythmicDMP


def wave(phase):
    return np.sin(phase) + 0.3 * np.sin(2 * phase + 0.5)


def stepped_phase(t, f1, f2, t_step):
    return np.where(t < t_step, 2 * np.pi * f1 * t, 2 * np.pi * (f1 * t_step + f2 * (t - t_step)))


# --------------------------------------------------------------- period estimation
@settings(max_examples=25, deadline=None)
@given(period=st.floats(0.2, 3.0), n_periods=st.floats(2.5, 6.0), offset=st.floats(-5, 5))
def test_period_of_clean_signal_is_exact(period, n_periods, offset):
    t = np.linspace(0, n_periods * period, 1500)
    y = np.c_[offset + wave(2 * np.pi * t / period), 0.4 * np.cos(2 * np.pi * t / period)]
    est = estimate_period(t, y)
    assert est.period == pytest.approx(period, rel=1e-6)
    assert est.quality > 0.999999


def test_period_with_noise_and_dominant_second_harmonic():
    rng = np.random.default_rng(0)
    t = np.arange(0, 4.0, 1e-3)
    noisy = wave(2 * np.pi * t / 0.9) + 0.1 * rng.standard_normal(t.size)
    assert estimate_period(t, noisy).period == pytest.approx(0.9, rel=1e-3)
    harmonic = 0.3 * np.sin(2 * np.pi * t) + np.sin(4 * np.pi * t + 0.3)   # strongest line at P/2
    est = estimate_period(t, harmonic)
    assert est.spectral_period == pytest.approx(0.5, rel=1e-2)
    assert est.period == pytest.approx(1.0, rel=1e-6)


def test_period_estimation_errors():
    t = np.arange(0, 3.0, 1e-2)
    with pytest.raises(TrajectoryError, match="no periodicity"):
        estimate_period(t, np.random.default_rng(1).standard_normal(t.size))
    with pytest.raises(TrajectoryError, match="constant"):
        estimate_period(t, np.full(t.size, 2.0))
    with pytest.raises(TrajectoryError, match="too short"):
        estimate_period(t, np.sin(2 * np.pi * t / 2.5))
    y = np.sin(t)
    y[7] = np.nan
    with pytest.raises(TrajectoryError, match="non-finite"):
        estimate_period(t, y)


def test_transient_end_of_a_ramp():
    t = np.arange(0, 8.0, 2e-3)
    s = np.clip(t / 3.0, 0, 1)
    ramp = 10 * s**3 - 15 * s**4 + 6 * s**5
    traj = Trajectory(t, (ramp * wave(2 * np.pi * t))[:, None])
    t_end = transient_end(traj, 1.0)
    assert 2.3 < t_end < 3.3          # the ramp ends at 3 s; 5 % tolerance
    with pytest.raises(TrajectoryError, match="does not settle"):
        transient_end(Trajectory(t, (t * wave(2 * np.pi * t))[:, None]), 1.0)


# ----------------------------------------------------------- adaptive oscillator
@pytest.mark.parametrize("f1, f2", [(1.0, 1.3), (1.0, 0.8), (0.5, 0.6)])
def test_oscillator_locks_within_five_periods_after_a_frequency_step(f1, f2):
    dt, t_step = 5e-3, 12.0 / f1
    t = np.arange(0, t_step + 10.0 / f2, dt)
    rng = np.random.default_rng(2)
    y = 0.4 + 2.0 * wave(stepped_phase(t, f1, f2, t_step)) + 0.02 * rng.standard_normal(t.size)
    trace = AdaptiveFrequencyOscillator(frequency0=0.8 * f1).track(t, y)
    ref = np.where(t < t_step, f1, f2)
    initial = lock_in_time(t[t < t_step], trace.frequency[t < t_step], f1, 0.01)
    after = lock_in_time(t, trace.frequency, ref, 0.01, t_start=t_step)
    assert initial * f1 < 8.0            # from a 20 % wrong start
    assert after * f2 < 5.0              # the target: within 5 periods to 1 %
    assert trace.frequency[-1] == pytest.approx(f2, rel=2e-3)


def test_oscillator_phase_is_anchored_to_the_fundamental():
    dt = 5e-3
    t = np.arange(0, 20.0, dt)
    true_phase = 2 * np.pi * 1.2 * t + 0.7
    trace = AdaptiveFrequencyOscillator(frequency0=1.0).track(t, 3.0 * np.cos(true_phase))
    err = np.angle(np.exp(1j * (trace.phase - true_phase)))[-400:]
    assert abs(err.mean()) < 0.05 and err.std() < 0.01       # zero-order hold: ~omega dt / 4 lag


def test_lock_in_time_and_fundamental_phase():
    t = np.linspace(0, 10, 11)
    est = np.array([2, 2, 1.5, 1.005, 1.2, 1.0, 1.001, 0.999, 1.0, 1.0, 1.0])
    assert lock_in_time(t, est, 1.0, 0.01) == 5.0
    assert lock_in_time(t, est, 1.0, 0.01, t_start=6.0) == 0.0
    assert math.isinf(lock_in_time(t, np.r_[est[:-1], 3.0], 1.0, 0.01))
    phi = 2 * np.pi * np.arange(64) / 64
    assert fundamental_phase(np.cos(phi - 1.1) + 0.5 * np.sin(3 * phi)) == pytest.approx(1.1)
    assert fundamental_phase(np.sin(phi)) == pytest.approx(np.pi / 2)


def test_oscillator_bad_parameters():
    with pytest.raises(ParameterError, match="frequency0"):
        AdaptiveFrequencyOscillator(frequency0=0.0)
    with pytest.raises(ParameterError, match="n_harmonics"):
        AdaptiveFrequencyOscillator(n_harmonics=0)
    with pytest.raises(TrajectoryError, match="non-finite"):
        AdaptiveFrequencyOscillator().update(float("nan"), 0.01)


# ------------------------------------------------------------ driving a rhythmic DMP
def test_drive_rhythmic_dmp_in_phase_with_external_signal():
    dt = 1e-2
    t_demo = np.arange(0, 3.0 + dt / 2, dt)
    dmp = RhythmicDMP().fit(Trajectory(t_demo, wave(2 * np.pi * t_demo)[:, None]))
    t_step = 10.0
    t = np.arange(0, 20.0, dt)
    phase = stepped_phase(t, 1.0, 1.25, t_step)
    signal = 0.5 + 2.0 * wave(phase)          # other offset and scale, same shape
    ref = np.where(t < t_step, 1.0, 1.25)
    res = drive(dmp, t, signal, AdaptiveFrequencyOscillator(frequency0=0.9),
                reference_frequency=ref)
    assert lock_in_time(t, res.frequency, ref, 0.01, t_start=t_step) * 1.25 < 5.0
    late = t > 16.0
    err = res.trajectory.y[late, 0] - wave(phase[late])
    assert np.sqrt(np.mean(err**2)) < 0.03 * np.ptp(wave(phase[late])) / 2
