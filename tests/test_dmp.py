"""Discrete DMP: analytical oracles, reference integrators, scaling laws, files, bad input."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import DMP, Trajectory, load_primitive
from motorbase.errors import NotFittedError, ParameterError, SerializationError, TrajectoryError

from conftest import make_demo


def _zero_weight_dmp(demo, **kw):
    dmp = DMP(n_basis=20, **kw).fit(demo)
    dmp.weights_ = np.zeros_like(dmp.weights_)
    return dmp


@pytest.mark.parametrize("scaling", ["goal-start", "amplitude", "none"])
def test_zero_weights_equal_critically_damped_solution(demo3, scaling):
    dmp = _zero_weight_dmp(demo3, scaling=scaling)
    y0, yd0, g, tau = dmp.y0_, dmp.yd0_, np.array([0.3, -2.0, 1.0]), 0.8
    out = dmp.rollout(yd0=yd0, goal=g, tau=tau, duration=3 * tau)
    w = dmp.alpha_z / (2 * tau)  # double pole of tau^2 y'' + alpha tau y' + alpha beta (y - g)
    e0 = y0 - g
    t = out.t[:, None]
    exact = g + (e0 + (yd0 + w * e0) * t) * np.exp(-w * t)
    np.testing.assert_allclose(out.y, exact, atol=1e-9)
    exact_yd = (yd0 - w * (yd0 + w * e0) * t) * np.exp(-w * t)
    np.testing.assert_allclose(out.yd, exact_yd, atol=1e-8)


def test_zero_weights_no_overshoot(minjerk1):
    dmp = _zero_weight_dmp(minjerk1)
    dmp.yd0_ = np.zeros(1)
    y = dmp.rollout(duration=3.0).y[:, 0]
    assert np.all(np.diff(y) >= -1e-15) and y.max() <= 1.0 + 1e-12


def test_step_loop_equals_rollout(demo3):
    dmp = DMP(n_basis=25).fit(demo3)
    ref = dmp.rollout(duration=1.7)
    runner = dmp.runner()
    ys, yds = [runner.y], [runner.yd]
    for _ in range(ref.n_steps - 1):
        y, yd = runner.step()
        ys.append(y)
        yds.append(yd)
    np.testing.assert_allclose(np.array(ys), ref.y, atol=1e-10)
    np.testing.assert_allclose(np.array(yds), ref.yd, atol=1e-8)
    assert runner.t == pytest.approx(ref.t[-1])


def _rk4_reference(dmp, goal, tau, h, t_end):
    """Classic RK4 on the continuous DMP ODE (forcing evaluated at the stage times)."""

    def rhs(t, y, z):
        u, _, _ = dmp._compute_input_at(np.array([t]), tau, goal)
        return z / tau, (dmp.alpha_z * (-dmp.beta * y - z) + u[0]) / tau

    y, z = dmp.y0_.copy(), tau * dmp.yd0_
    n = int(round(t_end / h))
    for i in range(n):
        t = i * h
        k1 = rhs(t, y, z)
        k2 = rhs(t + h / 2, y + h / 2 * k1[0], z + h / 2 * k1[1])
        k3 = rhs(t + h / 2, y + h / 2 * k2[0], z + h / 2 * k2[1])
        k4 = rhs(t + h, y + h * k3[0], z + h * k3[1])
        y = y + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        z = z + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return y


def test_rk4_converges_to_exact_rollout(demo3):
    dmp = DMP(n_basis=15).fit(demo3)
    goal, tau = dmp.goal_ + 0.3, 1.0

    def input_at(t, tau_, goal_):
        return dmp._input(t, tau_, dmp.y0_, goal_, dmp.weights_)

    dmp._compute_input_at = input_at
    exact = dmp.rollout(goal=goal, tau=tau, dt=1e-3, duration=0.5).y[-1]
    errors = [np.abs(_rk4_reference(dmp, goal, tau, h, 0.5) - exact).max() for h in (0.01, 0.005, 0.0025)]
    assert errors[-1] < 1e-7
    assert errors[0] / errors[1] > 10 and errors[1] / errors[2] > 10  # ~16 for 4th order


def test_phase_reaches_documented_end():
    dmp = DMP(x_end=0.01)
    assert dmp.phase_system.value(2.5, tau=2.5) == pytest.approx(0.01, rel=1e-12)
    assert DMP.preset("jsi").phase_system.alpha_x == pytest.approx(2.0)


def test_temporal_scaling(demo3):
    dmp = DMP(n_basis=30).fit(demo3)
    base = dmp.rollout(dt=1e-3)
    slow = dmp.rollout(tau=2 * dmp.tau_, dt=1e-3)
    # y_slow(t) = y(t / 2): sample k of base is sample 2k of slow
    np.testing.assert_allclose(slow.y[::2][: base.n_steps], base.y, atol=1e-10)
    np.testing.assert_allclose(2 * slow.yd[::2][: base.n_steps], base.yd, atol=1e-8)


def test_spatial_scaling_goal_start_exact(minjerk1):
    dmp = DMP(n_basis=30, scaling="goal-start").fit(minjerk1)
    dmp.yd0_ = np.zeros(1)
    y0, g = dmp.y0_, dmp.goal_
    base = dmp.rollout().y
    for g_new in (2.5, -1.0, 0.1):
        ratio = (g_new - y0) / (g - y0)
        scaled = dmp.rollout(goal=[g_new]).y
        np.testing.assert_allclose(scaled - y0, ratio * (base - y0), atol=1e-12)


def test_pastor_well_behaved_when_goal_equals_start():
    t = np.linspace(0, 1, 1001)
    y = np.sin(2 * np.pi * t)[:, None] * 0.5  # returns to its start
    demo = Trajectory(t, y)
    with pytest.raises(ParameterError, match="goal equals the start"):
        DMP(scaling="goal-start").fit(demo)
    for scaling in ("pastor", "amplitude"):
        dmp = DMP(n_basis=40, scaling=scaling).fit(demo)
        rmse = np.sqrt(np.mean((dmp.rollout().y - y) ** 2))
        assert rmse < 1e-3
        moved = dmp.rollout(goal=[0.3], duration=3.0).y
        assert abs(moved[-1, 0] - 0.3) < 1e-3


@pytest.mark.parametrize("method, bound", [("forcing-lwr", 1e-2), ("forcing-ls", 2e-3), ("positions", 1e-4)])
def test_min_jerk_reproduction(minjerk1, method, bound):
    dmp = DMP(n_basis=30, fit_method=method).fit(minjerk1)
    rmse = np.sqrt(np.mean((dmp.rollout().y - minjerk1.y) ** 2))
    assert rmse < bound  # amplitude is 1


def test_position_fit_beats_forcing_fit(demo3):
    errs = {}
    for method in ("positions", "forcing-ls", "forcing-lwr"):
        out = DMP(n_basis=30, fit_method=method).fit(demo3).rollout()
        errs[method] = np.sqrt(np.mean((out.y - demo3.y) ** 2))
    assert errs["positions"] <= errs["forcing-ls"] <= errs["forcing-lwr"]


def test_start_velocity_taken_from_demo(demo3):
    dmp = DMP().fit(demo3)
    np.testing.assert_allclose(dmp.yd0_, demo3.yd[0])
    np.testing.assert_allclose(dmp.rollout().yd[0], demo3.yd[0])


def test_rollout_batch_equals_single_rollouts(demo3):
    dmp = DMP(n_basis=20, scaling="pastor").fit(demo3)
    rng = np.random.default_rng(3)
    goals = rng.normal(size=(5, 3))
    y0s = rng.normal(size=(5, 3))
    yd0s = rng.normal(size=(5, 3))
    taus = rng.uniform(0.5, 2.0, 5)
    batch = dmp.rollout_batch(goals=goals, y0s=y0s, yd0s=yd0s, taus=taus)
    for b in range(5):
        dt = dmp.dt_ * taus[b] / dmp.tau_
        single = dmp.rollout(y0=y0s[b], yd0=yd0s[b], goal=goals[b], tau=taus[b], dt=dt,
                             duration=taus[b])
        np.testing.assert_allclose(batch[b], single.y[: batch.shape[1]], atol=1e-9)


def test_runner_goal_and_tau_changes_are_smooth(demo3):
    dmp = DMP(n_basis=20).fit(demo3)
    runner = dmp.runner()
    ys, yds = [], []
    for k in range(1500):
        if k == 300:
            runner.goal = dmp.goal_ + 0.5
        if k == 600:
            runner.tau = 1.5 * dmp.tau_
        y, yd = runner.step()
        ys.append(y)
        yds.append(yd)
    yds = np.array(yds)
    inc = np.abs(np.diff(yds, axis=0)).max(axis=1)
    for k in (299, 599):  # increment across the change vs its neighbours: no velocity jump
        assert inc[k] <= 1.2 * max(inc[k - 1], inc[k + 1])
    assert runner.tau == pytest.approx(1.5 * dmp.tau_)
    np.testing.assert_allclose(ys[-1], dmp.goal_ + 0.5, atol=5e-2)


def test_coupling_constant_acceleration_offset(demo3):
    """A constant acceleration-level coupling c shifts the equilibrium by c / (alpha beta)."""
    dmp = DMP(n_basis=20).fit(demo3)
    c = np.array([1.0, -2.0, 0.5])
    out = dmp.rollout(duration=6 * dmp.tau_, coupling=(None, c))
    k = dmp.alpha_z * dmp.beta
    np.testing.assert_allclose(out.y[-1], dmp.goal_ + c / k, atol=1e-6)
    plain = dmp.rollout()
    coupled_zero = dmp.rollout(coupling=(None, np.zeros(3)))
    np.testing.assert_allclose(coupled_zero.y, plain.y, atol=1e-10)


def test_save_load_round_trip_exact(tmp_path, demo3):
    dmp = DMP(n_basis=12, scaling="pastor", fit_method="forcing-ls").fit(demo3)
    path = dmp.save(tmp_path / "p.json")
    back = DMP.load(path)
    assert back.get_params() == dmp.get_params()
    np.testing.assert_array_equal(back.weights_, dmp.weights_)
    np.testing.assert_array_equal(back.rollout().y, dmp.rollout().y)
    assert isinstance(load_primitive(path), DMP)


def test_unknown_version_and_corrupt_files(tmp_path, demo3):
    data = DMP(n_basis=12).fit(demo3).to_dict()
    data["version"] = 7
    path = tmp_path / "new.json"
    path.write_text(json.dumps(data))
    with pytest.raises(SerializationError, match="version 7"):
        DMP.load(path)
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(SerializationError, match="not valid JSON"):
        DMP.load(tmp_path / "junk.json")
    data["version"] = 1
    data["learned"]["weights"] = [[1.0]]
    with pytest.raises(SerializationError, match="weights"):
        DMP.from_dict(data)


def test_bad_input(demo3):
    with pytest.raises(NotFittedError):
        DMP().rollout()
    with pytest.raises(TrajectoryError, match="more samples than basis"):
        DMP(n_basis=50).fit(Trajectory(np.linspace(0, 1, 30), np.zeros((30, 1))))
    with pytest.raises(TrajectoryError, match="Trajectory"):
        DMP().fit(np.zeros((10, 2)))
    dmp = DMP().fit(demo3)
    for kw, match in ((dict(tau=0.0), "tau"), (dict(tau=-1.0), "tau"), (dict(goal=[1.0, 2.0]), "goal"),
                      (dict(goal=[np.nan, 0, 0]), "non-finite"), (dict(dt=np.inf), "dt"),
                      (dict(y0=np.zeros((2, 3))), "y0")):
        with pytest.raises(ParameterError, match=match):
            dmp.rollout(**kw)
    with pytest.raises(ParameterError, match="goals"):
        dmp.rollout_batch(goals=np.zeros((4, 2)))
    for kw in (dict(n_basis=1), dict(alpha_z=-1.0), dict(x_end=1.5), dict(scaling="weird"),
               dict(fit_method="magic")):
        with pytest.raises(ParameterError):
            DMP(**kw)
    runner = dmp.runner()
    with pytest.raises(ParameterError, match="tau"):
        runner.tau = 0.0
    with pytest.raises(ParameterError, match="coupling"):
        runner.step(coupling=(None, np.array([np.nan, 0, 0])))


@settings(max_examples=25, deadline=None)
@given(n_dims=st.integers(1, 4), duration=st.floats(0.2, 5.0), seed=st.integers(0, 10_000),
       goal_shift=st.floats(-3, 3))
def test_property_converges_and_reproduces(n_dims, duration, seed, goal_shift):
    demo = make_demo(n_dims=n_dims, n_steps=401, duration=duration, seed=seed)
    dmp = DMP(n_basis=20).fit(demo)
    rmse = np.sqrt(np.mean((dmp.rollout().y - demo.y) ** 2))
    assert rmse < 1e-2 * np.ptp(demo.y, axis=0).max()
    goal = dmp.goal_ + goal_shift
    out = dmp.rollout(goal=goal, duration=3 * dmp.tau_)
    # spec 1.1(e): after 3 tau the error is below 1e-3 of the movement's scale
    scale = max(np.abs(goal - dmp.y0_).max(), np.ptp(demo.y, axis=0).max())
    assert np.abs(out.y[-1] - goal).max() < 1e-3 * scale


def _reference_position_fit(dmp, demo):
    """Straightforward position fit: dense regressors, every basis response by the
    state-space loop of ``simulate``, ridge normal equations by ``numpy.linalg.solve``."""
    t = demo.t - demo.t[0]
    tau, dt, y = demo.duration, float(demo.dt), demo.y
    disc = dmp.discretization(tau, dt)
    x, xd, big_phi, big_phi_dt = dmp._compute_regressors(t, tau)
    design = disc.simulate(np.zeros((2, dmp.n_basis)), disc.input_terms(big_phi, big_phi_dt))[:, 0]
    k = dmp.alpha_z * dmp.beta
    y0, goal = y[0], y[-1]
    u0 = np.broadcast_to(k * goal, y.shape).copy()
    du0 = np.zeros_like(y)
    if dmp.scaling == "pastor":
        u0 -= k * (goal - y0) * x[:, None]
        du0 -= k * (goal - y0) * xd[:, None]
    free = disc.simulate(np.stack([y0, tau * demo.yd[0]]), disc.input_terms(u0, du0))[:, 0]
    gram = design.T @ design
    gram += dmp.ridge * np.trace(gram) / dmp.n_basis * np.eye(dmp.n_basis)
    return np.linalg.solve(gram, design.T @ (y - free)) / dmp._scale(y0, goal)


@pytest.mark.parametrize("kw", [dict(n_basis=50), dict(n_basis=50, scaling="pastor"),
                                dict(n_basis=100, width_rule="jsi", hold="linear"),
                                dict(n_basis=10), dict(n_basis=60, beta_z=3.0)])
def test_position_fit_equals_reference_implementation(demo3, kw):
    from motorbase.primitives.dmp import clear_caches

    clear_caches()
    dmp = DMP(**kw).fit(demo3)
    ref = DMP(**kw).fit(demo3)
    ref.weights_ = _reference_position_fit(ref, demo3)
    out, want = dmp.rollout().y, ref.rollout().y
    assert np.abs(out - want).max() < 1e-10 * np.abs(want).max()
    warm = DMP(**kw).fit(demo3)                       # design from the cache: same numbers
    np.testing.assert_array_equal(warm.weights_, dmp.weights_)


def test_fit_start_velocity_is_the_trajectory_derivative(demo3):
    dmp = DMP(n_basis=20).fit(demo3)
    np.testing.assert_array_equal(dmp.yd0_, demo3.yd[0])
    given = Trajectory(demo3.t, demo3.y, yd=np.full(demo3.y.shape, 0.25))
    np.testing.assert_array_equal(DMP(n_basis=20).fit(given).yd0_, np.full(3, 0.25))


def test_leading_zero_gram_equals_full_product():
    from motorbase.primitives._fitting import leading_zero_gram

    rng = np.random.default_rng(5)
    starts = np.sort(rng.integers(0, 900, 40))
    rows = rng.normal(size=(40, 1000))
    rows[np.arange(1000)[None, :] < starts[:, None]] = 0.0
    np.testing.assert_allclose(leading_zero_gram(rows, starts), rows @ rows.T,
                               rtol=1e-13, atol=1e-12)


def test_start_velocity_matches_gradient_on_uneven_grid():
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.9e-3, 1.1e-3, 60))
    y = rng.normal(size=(60, 2))
    # a fresh trajectory each time: start_velocity must not see a computed yd
    np.testing.assert_array_equal(Trajectory(t, y).start_velocity(), Trajectory(t, y).yd[0])
    uniform = np.arange(60) * 1e-3
    np.testing.assert_array_equal(Trajectory(uniform, y).start_velocity(),
                                  Trajectory(uniform, y).yd[0])
