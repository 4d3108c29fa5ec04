"""Exact discretisation of the spring-damper against analytical and reference solutions."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from scipy.linalg import expm

from motorbase.core.lti import SpringDamperDiscretization, discretize, expm_small
from motorbase.errors import ParameterError


def _reference(alpha, beta, tau, u, du_unused, t, x0):
    def rhs(tt, s):
        y, z = s
        return [z / tau, (alpha * (-beta * y - z) + u(tt)) / tau]

    sol = solve_ivp(rhs, (t[0], t[-1]), x0, t_eval=t, rtol=1e-12, atol=1e-13, method="DOP853")
    return sol.y.T


def test_cubic_hold_is_exact_for_cubic_input():
    disc = SpringDamperDiscretization(25.0, 6.25, 0.7, 0.01)
    t = np.arange(101) * 0.01
    coeffs = np.array([3.0, -2.0, 5.0, 1.5])
    u = np.polyval(coeffs, t)
    du = np.polyval(np.polyder(coeffs), t)
    x = disc.simulate(np.array([0.2, -0.1]), disc.input_terms(u, du))
    ref = _reference(25.0, 6.25, 0.7, lambda s: np.polyval(coeffs, s), None, t, [0.2, -0.1])
    np.testing.assert_allclose(x, ref, atol=1e-10)


def test_smooth_input_error_fourth_order():
    errs = []
    for dt in (0.02, 0.01, 0.005):
        disc = SpringDamperDiscretization(25.0, 6.25, 1.0, dt)
        t = np.arange(int(round(1 / dt)) + 1) * dt
        u, du = 100 * np.sin(7 * t), 700 * np.cos(7 * t)
        x = disc.simulate(np.zeros(2), disc.input_terms(u, du))
        ref = _reference(25.0, 6.25, 1.0, lambda s: 100 * np.sin(7 * s), None, t, [0.0, 0.0])
        errs.append(np.abs(x - ref).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.5), (errs, orders)


def test_lfilter_recurrence_equals_loop():
    disc = SpringDamperDiscretization(48.0, 12.0, 2.0, 0.001)
    rng = np.random.default_rng(1)
    v = rng.normal(size=(999, 2, 4))
    x0 = rng.normal(size=(2, 4))
    fast = disc.simulate(x0, v)
    loop = [x0]
    for k in range(999):
        loop.append(disc.Ad @ loop[-1] + v[k])
    np.testing.assert_allclose(fast, np.array(loop), atol=1e-10)


def test_critical_double_pole():
    tau, dt = 0.5, 0.01
    disc = SpringDamperDiscretization(25.0, 6.25, tau, dt)
    eig = np.linalg.eigvals(disc.Ad)
    np.testing.assert_allclose(eig, np.exp(-25.0 / (2 * tau) * dt), rtol=1e-6)


def test_memoised_and_validated():
    assert discretize(25.0, 6.25, 1.0, 0.001) is discretize(25.0, 6.25, 1.0, 0.001)
    for bad in (dict(tau=0.0), dict(dt=-1.0), dict(alpha=np.nan)):
        kw = dict(alpha=25.0, beta=6.25, tau=1.0, dt=0.01) | bad
        with pytest.raises(ParameterError):
            SpringDamperDiscretization(**kw)
    with pytest.raises(ParameterError, match="hold"):
        SpringDamperDiscretization(25.0, 6.25, 1.0, 0.01, hold="zoh")


def test_positions_equal_simulate_component():
    disc = SpringDamperDiscretization(25.0, 6.25, 1.3, 0.002)
    rng = np.random.default_rng(5)
    u, du, x0 = rng.normal(size=(400, 3)), rng.normal(size=(400, 3)), rng.normal(size=(2, 3))
    full = disc.simulate(x0, disc.input_terms(u, du))
    np.testing.assert_allclose(disc.positions(x0, u, du), full[:, 0], atol=1e-11)


@pytest.mark.parametrize("scale", [1e-4, 0.3, 1.0, 7.0, 60.0])
def test_expm_small_equals_scipy(scale):
    rng = np.random.default_rng(int(scale * 10))
    m = rng.normal(size=(6, 6)) * scale
    m[2:, :2] = 0.0
    ref = expm(m)
    np.testing.assert_allclose(expm_small(m), ref, rtol=1e-12, atol=1e-14 * np.abs(ref).max())


def _longdouble_positions(disc, u, du):
    """State-space loop x_{k+1} = Ad x_k + v_k in extended precision (reference)."""
    ld = np.longdouble
    ad, g0, g1, h0, h1 = (np.asarray(getattr(disc, k), dtype=ld)
                          for k in ("Ad", "g0", "g1", "h0", "h1"))
    u, du = u.astype(ld), du.astype(ld)
    state = np.zeros((2, u.shape[1]), dtype=ld)
    out = np.zeros(u.shape, dtype=ld)
    for k in range(u.shape[0] - 1):
        v = (g0[:, None] * u[k] + g1[:, None] * u[k + 1]
             + h0[:, None] * du[k] + h1[:, None] * du[k + 1])
        state = ad @ state + v
        out[k + 1] = state[0]
    return out


@pytest.mark.parametrize("hold, beta",
                         [("cubic", 6.25), ("linear", 6.25), ("cubic", 2.0), ("cubic", 20.0)])
def test_windowed_positions_equal_dense(hold, beta):
    rng = np.random.default_rng(3)
    n, n_in, width = 700, 12, 90
    disc = SpringDamperDiscretization(25.0, beta, 0.7, 1e-3, hold)
    starts = np.sort(rng.integers(0, n - width + 1, n_in))
    starts[:2] = (0, 1)                                    # windows at the first samples
    starts[-1] = n - width                                 # and flush with the end
    u, du = rng.normal(size=(2, n_in, width))
    dense_u, dense_du = np.zeros((2, n, n_in))
    for i, s in enumerate(starts):
        dense_u[s:s + width, i], dense_du[s:s + width, i] = u[i], du[i]
    out = disc.windowed_positions(starts, u, du, n)
    assert out.shape == (n_in, n)
    ref = _longdouble_positions(disc, dense_u, dense_du)
    scale = np.abs(ref).max(axis=0)
    assert np.max(np.abs(out.T - ref).max(axis=0) / scale) < 1e-12
    dense = disc.positions(np.zeros((2, n_in)), dense_u, dense_du)
    assert np.max(np.abs(out.T - dense).max(axis=0) / scale) < 1e-12


def test_unit_responses_equal_positions():
    disc = SpringDamperDiscretization(25.0, 6.25, 1.3, 2e-3)
    n = 400
    x0 = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    u = np.zeros((n, 3))
    u[:, 2] = 1.0
    np.testing.assert_array_equal(disc.unit_responses(n), disc.positions(x0, u, np.zeros((n, 3))))
    assert disc.unit_responses(1).shape == (1, 3) and disc.unit_responses(2).shape == (2, 3)


def test_van_loan_extra_zoh_column_equals_separate_chain():
    from motorbase.core.lti import van_loan_chain
    a_h = np.array([[0.0, 1.0], [-156.25, -25.0]]) * 0.01
    b, c = np.array([0.0, 0.01]), np.array([0.01, 0.0])
    joint = van_loan_chain(a_h, b, 3, (c,))
    for got, want in zip(joint[:5], van_loan_chain(a_h, b, 3)):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_allclose(joint[5], van_loan_chain(a_h, c, 0)[1], rtol=1e-14, atol=0)
