"""Spring-coupled agent pair: exact DMP limit, reference integrator, equilibrium, stability, bad input."""

import itertools

import numpy as np
import pytest
from conftest import make_demo
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from motorbase import DMP
from motorbase.agents import (
    AgentPlan,
    PotentialField,
    Sphere,
    SpringPair,
    pair_equilibrium,
    pair_jacobian,
    pair_stability,
    plan_gains,
)
from motorbase.errors import ParameterError, TrajectoryError

ALPHA, BETA, K, D, M = 25.0, 6.25, 100.0, 0.4, 1.3


def _analytic_plan(t):
    """Moving targets (T, 2, 2) and forcing (T, 2, 2) given in closed form, with derivatives."""
    s = np.clip(t / 1.0, 0.0, 1.0)
    mj, dmj = 10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) * (t < 1.0)
    r = np.stack([np.stack([mj, 0.2 * np.sin(3 * t)], -1),
                  np.stack([mj + 0.1, 0.5 + 0.3 * mj], -1)], -2)
    dr = np.stack([np.stack([dmj, 0.6 * np.cos(3 * t)], -1),
                   np.stack([dmj, 0.3 * dmj], -1)], -2)
    f = np.stack([np.stack([2 * np.cos(5 * t), 0 * t], -1), np.stack([0 * t, np.sin(4 * t)], -1)], -2)
    df = np.stack([np.stack([-10 * np.sin(5 * t), 0 * t], -1),
                   np.stack([0 * t, 4 * np.cos(4 * t)], -1)], -2)
    return r, dr, f, df


def _reference(t, y0, k=K, d=D, m=M, field=None):
    """solve_ivp (DOP853, rtol 1e-12) on seed eqs. 2.1-2.5 with the closed-form plan."""

    def rhs(tt, state):
        y, z = state[:4].reshape(2, 2), state[4:].reshape(2, 2)
        r, _, f, _ = (a[0] for a in _analytic_plan(np.array([tt])))
        delta = y[0] - y[1]
        f1 = -k * (y[0] - (y[1] + d * delta / np.linalg.norm(delta)))      # eq. 2.2, literally
        acc = ALPHA * (BETA * (r - y) - z) + f + np.stack([f1, -f1]) / m
        if field is not None:
            acc[1] += field.force(y[1])
        return np.concatenate([z.ravel(), acc.ravel()])

    sol = solve_ivp(rhs, (t[0], t[-1]), np.concatenate([y0.ravel(), np.zeros(4)]), t_eval=t,
                    rtol=1e-12, atol=1e-13, method="DOP853")
    return sol.y[:4].T.reshape(-1, 2, 2)


def _plans(h, t_end=1.2, exact_rates=True):
    t = np.arange(int(round(t_end / h)) + 1) * h
    r, dr, f, df = _analytic_plan(t)
    rates = (dr, df) if exact_rates else (None, None)
    return t, [AgentPlan(r[:, a], f[:, a], h, *(x[:, a] if x is not None else None for x in rates))
               for a in range(2)]


def test_matches_solve_ivp_at_1khz():
    t, plans = _plans(1e-3)
    y0 = plans[0].r[0][None].repeat(2, 0)
    y0[1] = plans[1].r[0]
    out = SpringPair(k=K, d=D, m=M, alpha=ALPHA, beta=BETA, dt=1e-3).simulate(plans, y0=y0)
    err = np.abs(out.y - _reference(t, y0)).max()
    assert err < 1e-10, err
    # with finite-difference rates of the plan (numpy.gradient) the error stays tiny too
    _, plans_fd = _plans(1e-3, exact_rates=False)
    out_fd = SpringPair(k=K, d=D, m=M, alpha=ALPHA, beta=BETA, dt=1e-3).simulate(plans_fd, y0=y0)
    assert np.abs(out_fd.y - _reference(t, y0)).max() < 1e-9


def test_fourth_order_convergence():
    errs = []
    for h in (0.02, 0.01, 0.005):
        t, plans = _plans(h)
        y0 = np.stack([plans[0].r[0], plans[1].r[0]])
        out = SpringPair(k=K, d=D, m=M, alpha=ALPHA, beta=BETA, dt=h).simulate(plans, y0=y0)
        errs.append(np.abs(out.y - _reference(t, y0)).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.7), (errs, orders)


def test_avoidance_term_matches_reference():
    t, plans = _plans(1e-3)
    y0 = np.stack([plans[0].r[0], plans[1].r[0]])
    field = PotentialField([Sphere([0.6, 0.72], 0.05)], strength=1.0, width=0.1)
    out = SpringPair(k=K, d=D, m=M, alpha=ALPHA, beta=BETA, dt=1e-3).simulate(
        plans, y0=y0, avoidance=(None, field))
    assert np.abs(out.y - _reference(t, y0, field=field)).max() < 1e-9
    assert np.all(out.avoidance[:, 0] == 0) and np.abs(out.avoidance[:, 1]).max() > 0.1


def test_k_zero_reproduces_two_independent_dmps_exactly():
    d1, d2 = DMP(n_basis=20).fit(make_demo(2, seed=1)), DMP(n_basis=20).fit(make_demo(2, seed=2))
    n = d1.rollout().n_steps + 300
    plans = (AgentPlan.from_dmp(d1, n), AgentPlan.from_dmp(d2, n))
    alpha, beta = plan_gains(d1)
    out = SpringPair(k=0.0, d=0.3, alpha=alpha, beta=beta, dt=d1.dt_).simulate(
        plans, y0=np.stack([d1.y0_, d2.y0_]), yd0=np.stack([d1.yd0_, d2.yd0_]))
    for a, dmp in enumerate((d1, d2)):
        ref = dmp.rollout(duration=(n - 1) * dmp.dt_)
        np.testing.assert_allclose(out.y[:, a], ref.y, rtol=0, atol=1e-11)
        np.testing.assert_allclose(out.yd[:, a], ref.yd, rtol=0, atol=1e-10)
    assert np.all(out.spring == 0)


def test_k_zero_reproduces_modified_dmps_exactly():
    mdmp = pytest.importorskip("motorbase.primitives.modified_dmp")
    m1 = mdmp.ModifiedDMP(alpha_z=50.0).fit(make_demo(2, seed=3, duration=2.0, n_steps=2001))
    m2 = mdmp.ModifiedDMP(alpha_z=50.0, target_shape="sigmoid").fit(
        make_demo(2, seed=4, duration=2.0, n_steps=2001))
    n = 2501
    plans = (AgentPlan.from_modified_dmp(m1, n), AgentPlan.from_modified_dmp(m2, n))
    alpha, beta = plan_gains(m1)
    out = SpringPair(k=0.0, d=0.3, alpha=alpha, beta=beta, dt=m1.dt_).simulate(
        plans, y0=np.stack([m1.y0_, m2.y0_]), yd0=np.stack([m1.yd0_, m2.yd0_]))
    for a, dmp in enumerate((m1, m2)):
        np.testing.assert_allclose(out.y[:, a], dmp.rollout(duration=2.5).y, rtol=0, atol=1e-11)


def test_batch_equals_members_and_converges_to_analytical_equilibrium():
    rng = np.random.default_rng(7)
    bsz = 24
    g1 = rng.uniform(-1, 1, (bsz, 2))
    direction = rng.normal(size=(bsz, 2))
    sep = rng.uniform(0.3, 1.0, (bsz, 1))
    g2 = g1 + sep * direction / np.linalg.norm(direction, axis=1, keepdims=True)
    k = np.concatenate([[0.0], rng.uniform(0, 500, bsz - 1)])
    d = rng.uniform(0.0, 1.0, bsz)
    y0 = np.stack([g1, g2], axis=1) + rng.uniform(-0.1, 0.1, (bsz, 2, 2))
    n, h = 1601, 0.01
    plans = (AgentPlan.constant(g1, n, h), AgentPlan.constant(g2, n, h))
    out = SpringPair(k=k, d=d, dt=h).simulate(plans, y0=y0)
    assert out.y.shape == (bsz, n, 2, 2)
    for b in range(bsz):
        eq = pair_equilibrium(g1[b], g2[b], k[b], d[b])
        scale = np.abs(np.stack([g1[b], g2[b]])).max() + eq.separation
        np.testing.assert_allclose(out.y[b, -1], np.stack([eq.y1, eq.y2]), rtol=0,
                                   atol=1e-6 * scale)
        np.testing.assert_allclose(out.y[b, -1].mean(axis=0), eq.midpoint, atol=1e-6 * scale)
    single = SpringPair(k=k[5], d=d[5], dt=h).simulate(
        (AgentPlan.constant(g1[5], n, h), AgentPlan.constant(g2[5], n, h)), y0=y0[5])
    np.testing.assert_allclose(out.y[5], single.y, rtol=0, atol=1e-13)


@settings(max_examples=25, deadline=None)
@given(k=st.floats(0.0, 1e4), d=st.floats(0.0, 3.0), g=st.floats(0.05, 3.0),
       m=st.floats(0.1, 10.0), alpha=st.floats(1.0, 60.0), n=st.sampled_from([2, 3]),
       seed=st.integers(0, 2**16))
def test_equilibrium_is_stable_for_every_k(k, d, g, m, alpha, n, seed):
    rng = np.random.default_rng(seed)
    g1 = rng.normal(size=n)
    e = rng.normal(size=n)
    g2 = g1 + g * e / np.linalg.norm(e)
    rep = pair_stability(g1, g2, k, d, m=m, alpha=alpha)
    assert rep.stable and rep.max_real_part < 0
    lam = np.sort_complex(rep.eigenvalues)
    # analytic modal roots match the numerical eigenvalues (defective double poles: sqrt(eps))
    for root in rep.analytic_eigenvalues:
        assert np.min(np.abs(lam - root)) < 1e-6 * (alpha + np.sqrt(k / m) + 1)
    # the Jacobian agrees with central differences of the vector field
    eq = pair_equilibrium(g1, g2, k, d, m=m, alpha=alpha)
    assert np.linalg.norm(eq.y1 - eq.y2) == pytest.approx(eq.separation)
    # central-difference step well below the separation (the unit vector bends on that scale)
    eps = 1e-6 * min(1.0, float(eq.separation))
    num = _numerical_jacobian(eq.y1, eq.y2, g1, g2, k, d, m, alpha, alpha / 4, eps=eps)
    # central differences lose ~ eps_mach |F| / eps to rounding: with a tiny separation the
    # step is tiny (k = 7684, m = 0.11, d = 0: 8 of 70254 off at rtol 1e-4, random profile)
    y_scale = 1.0 + float(np.abs(np.concatenate([eq.y1, eq.y2, g1, g2])).max())
    rounding = 4e-16 * (k / m + alpha**2) * y_scale / eps
    np.testing.assert_allclose(pair_jacobian(eq.y1, eq.y2, k, d, m, alpha), num, rtol=1e-4,
                               atol=1e-5 * (1 + k / m + alpha**2) + rounding)


def _numerical_jacobian(y1, y2, g1, g2, k, d, m, alpha, beta, eps=1e-6):
    n = y1.size

    def field(x):
        y, z = x[: 2 * n].reshape(2, n), x[2 * n:].reshape(2, n)
        delta = y[0] - y[1]
        dist = np.linalg.norm(delta)
        f1 = -k * (dist - d) * delta / dist if dist > 0 else -k * delta
        acc = alpha * (beta * (np.stack([g1, g2]) - y) - z) + np.stack([f1, -f1]) / m
        return np.concatenate([z.ravel(), acc.ravel()])

    x0 = np.concatenate([y1, y2, np.zeros(2 * n)])
    cols = [(field(x0 + eps * e) - field(x0 - eps * e)) / (2 * eps) for e in np.eye(4 * n)]
    return np.array(cols).T


def test_equilibrium_limits():
    g1, g2 = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    assert pair_equilibrium(g1, g2, 0.0, 0.3).separation == pytest.approx(1.0)    # own goals
    assert pair_equilibrium(g1, g2, 1e12, 0.3).separation == pytest.approx(0.3)   # rigid object
    eq = pair_equilibrium(g1, g2, 100.0, 0.4, m=1.0, alpha=25.0, beta=6.25)
    assert eq.separation == pytest.approx((156.25 + 80.0) / (156.25 + 200.0))
    assert eq.goal_miss == pytest.approx((1.0 - eq.separation) / 2)


def test_spring_force_is_eq_2_2():
    rng = np.random.default_rng(1)
    y = rng.normal(size=(10, 2, 3))
    pair = SpringPair(k=37.0, d=0.8)
    delta = y[:, 0] - y[:, 1]
    literal = -37.0 * (y[:, 0] - (y[:, 1] + 0.8 * delta / np.linalg.norm(delta, axis=1)[:, None]))
    np.testing.assert_allclose(pair.spring_force(y), literal, rtol=1e-13)


def test_fixed_interaction_terms_are_recorded():
    t, plans = _plans(1e-3, t_end=0.5)
    y0 = np.stack([plans[0].r[0], plans[1].r[0]])
    rho = np.zeros((t.size, 2, 2))
    rho[:, 0, 1] = 2.0
    ff = np.zeros((t.size, 2, 2))
    ff[:, 1, 0] = np.sin(t)
    out = SpringPair(k=K, d=D, dt=1e-3).simulate(plans, y0=y0, rho=rho, feedforward=ff)
    expected = np.zeros_like(out.interaction)
    expected[:, 0, 1] = 2.0 * out.spring[:, 1]
    expected[:, 1, 0] = np.sin(t)
    np.testing.assert_allclose(out.interaction, expected, atol=1e-12)


@pytest.mark.parametrize("kwargs", [{"k": -1.0}, {"m": 0.0}, {"m": -2.0}, {"d": -0.1},
                                    {"alpha": 0.0}, {"k": np.array([1.0, -2.0])}, {"dt": 0.0}])
def test_bad_parameters_raise(kwargs):
    with pytest.raises(ParameterError):
        SpringPair(**kwargs)


def test_coincident_agents_and_other_bad_input():
    _, plans = _plans(1e-3, t_end=0.3)
    pair = SpringPair(k=K, d=D, dt=1e-3)
    with pytest.raises(ParameterError, match="same position"):
        pair.simulate(plans, y0=np.zeros((2, 2)))
    # d = 0: eq. 2.2 is the linear spring -k (y1 - y2), well defined at zero distance
    SpringPair(k=K, d=0.0, dt=1e-3).simulate(plans, y0=np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="dt"):
        SpringPair(k=K, d=D, dt=2e-3).simulate(plans)
    with pytest.raises(ParameterError, match="shape"):
        pair.simulate(plans, y0=np.zeros(3))
    with pytest.raises(ParameterError, match="inside an obstacle"):
        field = PotentialField([Sphere(plans[1].r[0], 0.1)])
        pair.simulate(plans, avoidance=(None, field))
    with pytest.raises(ParameterError):
        pair.simulate(plans, rho=np.ones((5, 2, 2)))


def test_agents_passing_through_each_other_raise():
    n, h = 2001, 1e-3
    plans = (AgentPlan.constant([1.0, 0.0], n, h), AgentPlan.constant([-1.0, 0.0], n, h))
    with pytest.raises(TrajectoryError, match="passed through"):
        SpringPair(k=1.0, d=0.1, dt=h).simulate(plans, y0=np.array([[-1.0, 0.0], [1.0, 0.0]]))


def test_modified_dmp_plans_past_tau_keep_fourth_order():
    """Issue 11 item 7: plans of modified DMPs that run past tau (and a linear target whose ramp
    ends at 0.3 tau) have inputs whose slope jumps; 0.1.0 integrated across the jumps with one
    cubic hold and fell to O(h^2) (1.6e-5 m before / 3.5e-7 m after tau at h = 5 ms). The
    plans now carry the kinks and the ETDRK4 steps across them are split (1.5e-8 / 1.3e-10 m)."""
    mdmp = pytest.importorskip("motorbase.primitives.modified_dmp")
    m1 = mdmp.ModifiedDMP(alpha_z=50.0).fit(make_demo(2, seed=3, duration=2.0, n_steps=2001))
    m2 = mdmp.ModifiedDMP(alpha_z=50.0, target_shape="linear").fit(
        make_demo(2, seed=4, duration=2.0, n_steps=2001))
    tau, t_end = m1.tau_, 2.6
    alpha, beta = plan_gains(m1)
    y0, yd0 = np.stack([m1.y0_, m2.y0_]), np.stack([m1.yd0_, m2.yd0_])
    scales = [m.forcing_scale(m.y0_, m.goal_) for m in (m1, m2)]

    def rhs(t, x):                       # u_phys = u_dmp / tau^2 (AgentPlan.from_modified_dmp)
        y, z = x[:4].reshape(2, 2), x[4:].reshape(2, 2)
        u = np.stack([m.inputs(np.array([t]), tau, m.y0_, m.goal_, s)[0][0]
                      for m, s in zip((m1, m2), scales)]) / tau**2
        delta = y[0] - y[1]
        f1 = -K * (y[0] - (y[1] + D * delta / np.linalg.norm(delta)))
        return np.r_[z.ravel(), (u - alpha * beta * y - alpha * z
                                 + np.stack([f1, -f1]) / M).ravel()]

    cuts = sorted({0.0, t_end, *m1.kinks(tau), *m2.kinks(tau)})
    x, pieces = np.r_[y0.ravel(), yd0.ravel()], []
    for a, b in itertools.pairwise(cuts):
        sol = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=1e-12, atol=1e-13,
                        dense_output=True)
        pieces.append((a, b, sol.sol))
        x = sol.y[:, -1]
    errors = []
    for h in (0.02 * 1.0137, 0.01 * 1.0137, 0.005 * 1.0137):         # tau off the grid
        n = int(np.floor(t_end / h + 1e-9)) + 1
        plans = [AgentPlan.from_modified_dmp(m, n, dt=h) for m in (m1, m2)]
        assert [len(p.kinks) for p in plans] == [1, 2]
        out = SpringPair(k=K, d=D, m=M, alpha=alpha, beta=beta, dt=h).simulate(
            plans, y0=y0, yd0=yd0)
        ref = np.array([next(s(t)[:4] for a, b, s in pieces if a <= t <= b) for t in out.t])
        err = np.abs(out.y - ref.reshape(-1, 2, 2))
        after = out.t > tau
        errors.append((err[~after].max(), err[after].max()))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.6), (errors, orders)
    assert errors[-1][1] < 1e-9
