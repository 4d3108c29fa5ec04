"""Gaussian kernels: windowed (band-limited) evaluation against the dense evaluation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase.core.basis import GaussianBasis, WIDTH_RULES


def _dense_from_windows(win, n):
    phi = np.zeros((win.phi.shape[0], n))
    slope = np.zeros_like(phi)
    np.put_along_axis(phi, win.index, win.phi, axis=1)
    np.put_along_axis(slope, win.index, win.slope, axis=1)
    return phi.T, slope.T


def _exp_phase_basis(n_basis, rule, n_steps, x_end=0.01):
    alpha = -np.log(x_end)
    basis = GaussianBasis.from_centers(np.exp(-alpha * np.linspace(0, 1, n_basis)), rule)
    return basis, np.exp(-alpha * np.linspace(0.0, 1.0, n_steps))


@pytest.mark.parametrize("rule", WIDTH_RULES)
@pytest.mark.parametrize("n_basis, n_steps", [(50, 1000), (120, 2500), (300, 4000)])
def test_windowed_equals_dense(rule, n_basis, n_steps):
    basis, x = _exp_phase_basis(n_basis, rule, n_steps)
    win = basis.windowed_normalized_with_slope(x)
    assert win is not None and win.phi.shape[1] < n_steps / 2
    phi, slope = _dense_from_windows(win, n_steps)
    ref_phi, ref_slope = basis.normalized_with_slope(x)
    assert np.abs(phi - ref_phi).max() < 1e-14                     # rows of phi sum to 1
    assert np.abs(slope - ref_slope).max() < 1e-14 * np.abs(ref_slope).max()
    assert np.array_equal(win.x, x[win.index])


def test_windowed_increasing_grid_mirrors_decreasing():
    basis, x = _exp_phase_basis(60, "reference", 1500)
    down = basis.windowed_normalized_with_slope(x)
    up = basis.windowed_normalized_with_slope(x[::-1])
    phi_down, _ = _dense_from_windows(down, x.size)
    phi_up, _ = _dense_from_windows(up, x.size)
    np.testing.assert_allclose(phi_up[::-1], phi_down, rtol=0, atol=1e-15)


def test_windowed_declines_when_it_does_not_pay():
    basis, x = _exp_phase_basis(10, "reference", 300)            # kernels span the grid
    assert basis.windowed_normalized_with_slope(x) is None
    far = GaussianBasis(np.array([0.0, 1.0]), np.array([1e4, 1e4]))
    assert far.windowed_normalized_with_slope(np.linspace(0.3, 0.7, 2000)) is None  # sums ~ 0


@settings(max_examples=25, deadline=None)
@given(n_basis=st.integers(20, 150), n_steps=st.integers(200, 3000),
       rule=st.sampled_from(WIDTH_RULES), x_end=st.floats(0.005, 0.3))
def test_property_windowed_matches_dense(n_basis, n_steps, rule, x_end):
    basis, x = _exp_phase_basis(n_basis, rule, n_steps, x_end)
    win = basis.windowed_normalized_with_slope(x)
    if win is None:
        return
    phi, slope = _dense_from_windows(win, n_steps)
    ref_phi, ref_slope = basis.normalized_with_slope(x)
    assert np.abs(phi - ref_phi).max() < 1e-13
    assert np.abs(slope - ref_slope).max() < 1e-13 * np.abs(ref_slope).max()
