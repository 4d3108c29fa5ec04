"""Synthetic generators: closed forms, boundary conditions, exact derivatives, seeds, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import DMP, Trajectory
from motorbase.datasets import add_noise, minimum_jerk, sinusoid, workload_a_demo
from motorbase.datasets.synthetic import uniform_grid
from motorbase.errors import ParameterError


def _fd(traj: Trajectory, values: np.ndarray) -> np.ndarray:
    return np.gradient(values, traj.t, axis=0, edge_order=2)


def test_minimum_jerk_boundary_conditions_and_midpoint():
    y0, g, T = np.array([0.0, 1.0, -2.0]), np.array([2.0, -1.0, -2.5]), 1.5
    mj = minimum_jerk(y0, g, T, 0.001)
    assert mj.n_steps == 1501 and mj.t[-1] == T and mj.dt == pytest.approx(0.001)
    np.testing.assert_allclose(mj.y[0], y0, atol=1e-15)
    np.testing.assert_allclose(mj.y[-1], g, atol=1e-14)
    for end in (0, -1):
        np.testing.assert_allclose(mj.yd[end], 0.0, atol=1e-12)
        np.testing.assert_allclose(mj.ydd[end], 0.0, atol=1e-10)
    mid = mj.n_steps // 2
    np.testing.assert_allclose(mj.y[mid], (y0 + g) / 2, atol=1e-14)
    # peak speed of the quintic: 15/8 |g - y0| / T at the midpoint (Flash & Hogan 1985)
    np.testing.assert_allclose(np.abs(mj.yd).max(axis=0), 1.875 * np.abs(g - y0) / T, rtol=1e-9)


def test_minimum_jerk_derivatives_are_exact():
    mj = minimum_jerk(0.0, 1.0, 1.0, 1e-4)
    # finite differences converge to the analytic derivatives at O(h^2)
    assert np.max(np.abs(_fd(mj, mj.y) - mj.yd)) < 1e-6
    assert np.max(np.abs(_fd(mj, mj.yd) - mj.ydd)) < 1e-5
    # jerk of the quintic is 60 (g - y0) / T^3 (1 - 6 s + 6 s^2); check at s = 0
    jerk0 = (mj.ydd[1, 0] - mj.ydd[0, 0]) / 1e-4
    assert jerk0 == pytest.approx(60.0, rel=1e-3)


@settings(max_examples=25, deadline=None)
@given(y0=st.floats(-5, 5), delta=st.floats(0.01, 5) | st.floats(-5, -0.01),
       steps=st.integers(20, 400), dt=st.sampled_from([1e-3, 2e-3, 0.01]))
def test_minimum_jerk_is_monotone_and_ends_at_goal(y0, delta, steps, dt):
    mj = minimum_jerk(y0, y0 + delta, steps * dt, dt)
    assert mj.n_steps == steps + 1
    assert abs(mj.y[-1, 0] - (y0 + delta)) <= 1e-12 * (1 + abs(y0) + abs(delta))
    moves = np.diff(mj.y[:, 0]) * np.sign(delta)
    assert np.all(moves >= -1e-14)          # never moves backwards
    assert np.all(np.sign(mj.yd[1:-1, 0]) == np.sign(delta))


def test_minimum_jerk_broadcasts_scalar_and_rejects_bad_grid():
    mj = minimum_jerk(0.0, [1.0, 2.0], 1.0, 0.01)
    assert mj.n_dims == 2
    with pytest.raises(ParameterError, match="whole number of steps"):
        minimum_jerk(0.0, 1.0, 1.0, 0.003)
    with pytest.raises(ParameterError, match="dt"):
        minimum_jerk(0.0, 1.0, 1.0, -0.01)
    with pytest.raises(ParameterError, match="y0"):
        minimum_jerk([np.nan], 1.0, 1.0, 0.01)
    with pytest.raises(ParameterError, match="shapes do not match"):
        minimum_jerk([0.0, 1.0], [1.0, 2.0, 3.0], 1.0, 0.01)


def test_uniform_grid_ends_exactly_at_duration():
    t = uniform_grid(0.3, 0.1)
    assert t.shape == (4,) and t[-1] == 0.3
    np.testing.assert_allclose(np.diff(t), 0.1, rtol=1e-12)


def test_sinusoid_closed_form():
    s = sinusoid([1.0, 0.5], 2.0, 1.0, 1e-3, offset=[0.0, 3.0], phase=[0.0, np.pi / 2])
    np.testing.assert_allclose(s.y[0], [0.0, 3.5], atol=1e-12)
    np.testing.assert_allclose(s.y[-1], s.y[0], atol=1e-12)       # two whole periods
    np.testing.assert_allclose(s.ydd, -(4 * np.pi) ** 2 * (s.y - [0.0, 3.0]), atol=1e-9)
    assert np.max(np.abs(_fd(s, s.y) - s.yd)) < 1e-3


def test_workload_a_matches_its_formula_and_benchmark_draws():
    demo = workload_a_demo()
    assert (demo.n_steps, demo.n_dims) == (1000, 7)
    assert demo.dt == pytest.approx(1e-3)
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
    c, f = rng.uniform(0.05, 0.3, 7), rng.uniform(1, 4, 7)
    t = np.arange(1000) * 1e-3
    s = t / t[-1]
    y = (a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
         + c * (0.5 * (1 - np.cos(2 * np.pi * s)))[:, None] * np.sin(2 * np.pi * f * t[:, None]))
    np.testing.assert_array_equal(demo.y, y)
    np.testing.assert_allclose(demo.y[0], a, atol=1e-15)           # Hann window is 0 at the ends
    np.testing.assert_allclose(demo.y[-1], b, atol=1e-14)
    np.testing.assert_allclose(demo.meta["frequency_hz"], f)


def test_workload_a_derivatives_and_seed():
    demo = workload_a_demo()
    # analytic derivatives against central differences (O(h^2), h = 1 ms)
    assert np.max(np.abs(_fd(demo, demo.y) - demo.yd)) < 2e-3 * np.abs(demo.yd).max()
    assert np.max(np.abs(_fd(demo, demo.yd)[2:-2] - demo.ydd[2:-2])) < 2e-3 * np.abs(demo.ydd).max()
    assert workload_a_demo(seed=0) == demo
    assert not np.allclose(workload_a_demo(seed=1).y, demo.y)
    with pytest.raises(ParameterError, match="n_dims"):
        workload_a_demo(n_dims=0)


def test_workload_a_is_reproduced_by_a_dmp():
    demo = workload_a_demo()
    out = DMP(n_basis=50).fit(demo).rollout()
    rmse = np.sqrt(np.mean(np.sum((out.y - demo.y) ** 2, axis=1)))
    assert rmse < 1e-3 * np.ptp(demo.y)


def test_add_noise_statistics_and_seed():
    clean = minimum_jerk(0.0, 1.0, 2.0, 1e-3)
    noisy = add_noise(clean, 0.01, seed=3)
    resid = noisy.y - clean.y
    assert resid.std() == pytest.approx(0.01, rel=0.1)
    assert abs(resid.mean()) < 3 * 0.01 / np.sqrt(resid.size)
    assert add_noise(clean, 0.01, seed=3) == noisy
    assert noisy.meta["noise_std"] == 0.01
    with pytest.raises(ParameterError):
        add_noise(clean, -1.0)
