"""Quaternion maps and the orientation DMP: oracles, reference ODE, double cover, files, bad input."""

import numpy as np
import pytest
from conftest import min_jerk
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from motorbase import DMP, Trajectory
from motorbase.core.quaternion import (
    angular_velocity,
    as_unit_quaternions,
    canonicalize,
    from_rotation,
    make_continuous,
    quat_conjugate,
    quat_error,
    quat_exp,
    quat_from_rotvec,
    quat_log,
    quat_multiply,
    right_jacobian_inv,
    rotation_angle,
    rotvec_from_quat,
    sampled_angular_velocity,
    slerp,
    to_rotation,
)
from motorbase.errors import NotFittedError, ParameterError, SerializationError, TrajectoryError
from motorbase.primitives.quaternion_dmp import QuaternionDMP

RNG = np.random.default_rng(7)
T = np.linspace(0.0, 1.0, 1001)


def _unit(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def general_demo(t=T):
    """A curved orientation path ending at rest: rotation vector with changing axis."""
    s = min_jerk(t / t[-1])
    rv = np.c_[np.sin(2 * s), 0.5 * s**2 + 0.3 * np.sin(np.pi * t / t[-1]), -s]
    return Trajectory(t, quat_multiply(quat_from_rotvec(rv), quat_exp([0.1, 0.2, 0.3])))


def fixed_axis_demo(axis, t=T[::2]):
    s = min_jerk(t)
    theta = 0.3 + 1.2 * s + 0.4 * np.sin(np.pi * t) ** 2   # about a fixed axis n
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    return theta, n, Trajectory(t, quat_exp(0.5 * theta[:, None] * n))


@pytest.fixture(scope="module")
def fitted():
    return QuaternionDMP().fit(general_demo())


# --------------------------------------------------------------------------- maps
def test_product_matches_scipy_composition():
    p, q = _unit(RNG, 50), _unit(RNG, 50)
    ours = quat_multiply(p, q)
    theirs = from_rotation(to_rotation(p) * to_rotation(q))
    np.testing.assert_allclose(canonicalize(ours), canonicalize(theirs), atol=1e-14)
    np.testing.assert_allclose(quat_multiply(q, quat_conjugate(q)), np.tile([1, 0, 0, 0], (50, 1)),
                               atol=1e-15)


def test_exp_log_inverse_and_rotvec_matches_scipy():
    r = RNG.normal(size=(200, 3))
    r *= RNG.uniform(0, np.pi, (200, 1)) / np.linalg.norm(r, axis=1, keepdims=True)
    np.testing.assert_allclose(rotvec_from_quat(quat_from_rotvec(r)), r, atol=1e-13)
    q = _unit(RNG, 200)
    np.testing.assert_allclose(rotvec_from_quat(q), to_rotation(q).as_rotvec(), atol=1e-13)
    np.testing.assert_allclose(quat_exp(quat_log(canonicalize(q))), canonicalize(q), atol=1e-15)
    tiny = np.array([1e-200, 3e-17, 0.0])  # exp/log stay exact near the identity
    np.testing.assert_allclose(quat_log(quat_exp(tiny)), tiny, rtol=1e-15, atol=0)
    assert np.array_equal(quat_log([1.0, 0, 0, 0]), np.zeros(3))


def test_error_is_shortest_and_sign_invariant():
    g, q = _unit(RNG, 100), _unit(RNG, 100)
    e = quat_error(g, q)
    assert np.all(np.linalg.norm(e, axis=1) <= np.pi + 1e-12)
    for gs, qs in ((-g, q), (g, -q), (-g, -q)):
        np.testing.assert_allclose(quat_error(gs, qs), e, atol=1e-15)
    # applying the error rotates q onto g
    np.testing.assert_allclose(rotation_angle(quat_multiply(quat_from_rotvec(e), q), g), 0,
                               atol=1e-7)
    np.testing.assert_allclose(rotation_angle(g, q), np.linalg.norm(e, axis=1), atol=1e-12)


def test_right_jacobian_inverse_is_derivative_of_log():
    r = RNG.normal(size=(30, 3))
    r *= RNG.uniform(1e-4, 3.0, (30, 1)) / np.linalg.norm(r, axis=1, keepdims=True)
    d = 1e-6 * RNG.normal(size=(30, 3))
    fd = rotvec_from_quat(quat_multiply(quat_from_rotvec(r), quat_from_rotvec(d))) - r
    np.testing.assert_allclose(right_jacobian_inv(r, d), fd, atol=1e-11)
    np.testing.assert_allclose(right_jacobian_inv(r, d, minus_identity=True), fd - d, atol=1e-11)


def test_make_continuous_and_slerp():
    q = make_continuous(general_demo().y)
    flipped = q * RNG.choice([-1.0, 1.0], (q.shape[0], 1))
    flipped[0] = q[0]
    np.testing.assert_array_equal(make_continuous(flipped), q)
    a, b = _unit(RNG, 1)[0], _unit(RNG, 1)[0]
    s = np.linspace(0, 1, 11)
    path = slerp(a, b, s)
    np.testing.assert_allclose(path[0], a, atol=1e-15)
    np.testing.assert_allclose(rotation_angle(path[-1], b), 0, atol=1e-7)
    np.testing.assert_allclose(rotation_angle(path, a), s * rotation_angle(a, b), atol=1e-12)
    ref = Rotation.from_quat(np.r_[a[1:], a[0]]).inv() * Rotation.from_quat(np.r_[b[1:], b[0]])
    assert rotation_angle(a, b) == pytest.approx(ref.magnitude(), abs=1e-12)


def test_sampled_angular_velocity():
    omega = np.array([0.7, -1.2, 2.0])                      # constant rate: exact
    t = np.sort(RNG.uniform(0, 2, 50))
    q = quat_multiply(quat_from_rotvec(t[:, None] * omega), _unit(RNG, 1))
    np.testing.assert_allclose(sampled_angular_velocity(t, q), np.tile(omega, (50, 1)),
                               atol=1e-12)
    errors = []                                             # varying axis: second order
    fine = np.linspace(0, 1, 1601)
    exact = sampled_angular_velocity(fine, general_demo(fine).y)
    for k in (16, 8, 4):
        omega_k = sampled_angular_velocity(fine[::k], general_demo(fine[::k]).y)
        errors.append(np.abs(omega_k - exact[::k]).max())
    assert np.all(np.log2(np.array(errors[:-1]) / np.array(errors[1:])) > 1.8), errors


def test_as_unit_quaternions():
    q = _unit(RNG, 5)
    np.testing.assert_allclose(np.linalg.norm(as_unit_quaternions(q * (1 + 1e-5)), axis=1), 1,
                               atol=1e-15)
    with pytest.raises(ParameterError, match=r"\[3\] has norm 1.1"):
        as_unit_quaternions(np.vstack([q[:3], 1.1 * q[3]]))
    with pytest.raises(ParameterError, match=r"shape \(\.\.\., 4\)"):
        as_unit_quaternions(q[:, :3])


# ------------------------------------------------------------------------ the DMP
def test_unit_norm_and_goal_convergence(fitted):
    g = quat_multiply(quat_from_rotvec([0.5, -1.0, 0.7]), fitted.goal_)
    out = fitted.rollout(goal=g, duration=3 * fitted.tau_)
    assert np.abs(np.linalg.norm(out.y, axis=1) - 1).max() < 1e-12
    assert rotation_angle(out.y[-1], g) < 1e-3
    assert rotation_angle(fitted.rollout(duration=3 * fitted.tau_).y[-1], fitted.goal_) < 1e-3


@pytest.mark.parametrize("scaling", ["goal-start", "none"])
@pytest.mark.parametrize("fit_method", ["forcing-ls", "forcing-lwr", "positions"])
def test_fixed_axis_reduces_to_scalar_dmp(scaling, fit_method):
    theta, n, demo = fixed_axis_demo([1.0, 2.0, 3.0] if scaling == "goal-start" else [0, 0, 1])
    prim = QuaternionDMP(scaling=scaling, fit_method=fit_method).fit(demo)
    scalar = DMP(scaling=scaling, fit_method=fit_method).fit(Trajectory(demo.t, theta))
    timing = {"tau": 0.7, "dt": 0.002, "duration": 2.0}
    for kw, scalar_kw in (({}, {}), ({"goal": quat_exp(0.5 * 1.9 * n), **timing},
                                     {"goal": [1.9], **timing})):
        ref = quat_exp(0.5 * scalar.rollout(**scalar_kw).y[:, :1] * n)
        assert np.abs(prim.rollout(**kw).y - ref).max() < 1e-9


def test_fixed_axis_jsi_preset():
    theta, n, demo = fixed_axis_demo([-2.0, 0.5, 1.0])
    prim = QuaternionDMP.preset("jsi").fit(demo)
    scalar = DMP.preset("jsi", scaling="goal-start", fit_method="forcing-ls").fit(
        Trajectory(demo.t, theta))
    ref = quat_exp(0.5 * scalar.rollout().y[:, :1] * n)
    assert np.abs(prim.rollout().y - ref).max() < 1e-9


def test_double_cover():
    demo = general_demo()
    a = QuaternionDMP().fit(demo)
    b = QuaternionDMP().fit(Trajectory(T, -demo.y))
    mixed = demo.y * RNG.choice([-1.0, 1.0], (T.size, 1))
    c = QuaternionDMP().fit(Trajectory(T, mixed))
    ya, yb, yc = a.rollout().y, b.rollout().y, c.rollout().y
    np.testing.assert_array_equal(yb, -ya)
    assert rotation_angle(yc, ya).max() < 1e-12
    g = _unit(RNG, 1)[0]
    assert rotation_angle(a.rollout(goal=g).y, b.rollout(goal=-g).y).max() < 1e-12


def test_reproduces_general_demo():
    demo = general_demo(np.linspace(0.0, 1.0, 501))
    for method, tol in (("forcing-ls", 1e-4), ("positions", 1e-4)):
        prim = QuaternionDMP(fit_method=method).fit(demo)
        assert rotation_angle(prim.rollout().y, demo.y).max() < tol


def test_step_loop_equals_rollout_and_batch(fitted):
    goals = quat_multiply(quat_from_rotvec(0.6 * RNG.normal(size=(4, 3))), fitted.goal_)
    ref = fitted.rollout(goal=goals[0], duration=1.5)
    runner = fitted.runner(goal=goals[0])
    qs, ws = [runner.y], [runner.yd]
    for _ in range(ref.n_steps - 1):
        q, w = runner.step()
        qs.append(q)
        ws.append(w)
    np.testing.assert_allclose(np.array(qs), ref.y, atol=1e-10)
    np.testing.assert_allclose(np.array(ws), angular_velocity(ref.y, ref.yd), atol=1e-10)
    batch = fitted.rollout_batch(goals=goals, duration=1.5)      # numpy kernel
    singles = np.stack([fitted.rollout(goal=g, duration=1.5).y for g in goals])
    np.testing.assert_allclose(batch, singles, atol=1e-12)


def test_rollout_derivatives_are_consistent(fitted):
    out = fitted.rollout(dt=1e-3)
    fd = np.gradient(out.yd, out.t, axis=0)
    np.testing.assert_allclose(out.ydd[2:-2], fd[2:-2], atol=2e-3 * np.abs(out.ydd).max())
    np.testing.assert_allclose(angular_velocity(out.y, out.yd)[0], fitted.omega0_, atol=1e-12)


def _reference(prim, goal, q0, omega0, tau, t_eval):
    """solve_ivp (DOP853, rtol 1e-11) on the continuous (q, eta) ODE; q renormalised only here."""
    chart = prim.chart_dmp
    scale = chart._scale(-quat_error(goal, q0), np.zeros(3))
    alpha_x, beta = prim.phase_system.alpha_x, chart.beta

    def rhs(t, y):
        q, eta = y[:4], y[4:]
        x = np.exp(-alpha_x * t / tau)
        f = scale * (x * prim.basis.normalized(x) @ prim.weights_)
        e = quat_error(goal, q / np.linalg.norm(q))
        dq = 0.5 * quat_multiply(np.r_[0.0, eta], q) / tau
        return np.r_[dq, (prim.alpha_z * (beta * e - eta) + f) / tau]

    sol = solve_ivp(rhs, (0.0, t_eval[-1]), np.r_[q0, tau * omega0], method="DOP853",
                    rtol=1e-11, atol=1e-13, t_eval=t_eval)
    return sol.y[:4].T / np.linalg.norm(sol.y[:4], axis=0)[:, None]


def test_converges_to_reference_at_second_order(fitted):
    goal = quat_multiply(quat_from_rotvec([0.4, -0.8, 0.3]), fitted.goal_)
    omega0, tau, fine = np.array([0.5, -1.0, 2.0]), 0.9, 0.0025
    t_ref = fine * np.arange(round(1.5 / fine) + 1)
    q_ref = _reference(fitted, goal, fitted.q0_, omega0, tau, t_ref)
    errors = []
    for k in (8, 4, 2, 1):
        out = fitted.rollout(yd0=omega0, goal=goal, tau=tau, dt=k * fine, duration=1.5)
        errors.append(rotation_angle(out.y, q_ref[::k]).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # measured: 7.3e-4, 1.7e-4, 4.1e-5, 1.0e-5 rad; orders 2.10, 2.05, 2.02 (without the BCH
    # ramp of the integrator: orders 1.03, 1.01, 1.01)
    assert np.all(orders > 1.9), (errors, orders)
    assert errors[-1] < 3e-5


def test_temporal_scaling_is_exact(fitted):
    a = fitted.rollout(duration=1.0)
    b = fitted.rollout(tau=2 * fitted.tau_, dt=2 * fitted.dt_, duration=2.0)
    np.testing.assert_allclose(b.y, a.y, atol=1e-13)


def test_runner_goal_change_and_coupling(fitted):
    runner = fitted.runner()
    new_goal = quat_multiply(quat_from_rotvec([0.0, 0.9, 0.0]), fitted.goal_)
    for k in range(3000):
        if k == 300:
            runner.goal = new_goal
        q, _ = runner.step()
    assert rotation_angle(q, new_goal) < 1e-3
    assert runner.tau == fitted.tau_
    # a zero coupling term changes nothing; a constant acceleration-level one is a rotation bias
    zero = fitted.rollout(coupling=lambda t, x, q, w: (np.zeros(3), None))
    np.testing.assert_allclose(zero.y, fitted.rollout().y, atol=1e-15)
    pushed = fitted.rollout(coupling=(None, [0.0, 0.0, 5.0]), duration=4.0)
    bias = 5.0 / (fitted.alpha_z * fitted.chart_dmp.beta)          # steady state e = c_a / K
    np.testing.assert_allclose(-quat_error(fitted.goal_, pushed.y[-1]), [0, 0, bias], atol=1e-6)


def test_save_load_exact(fitted, tmp_path):
    path = fitted.save(tmp_path / "q.json")
    loaded = QuaternionDMP.load(path)
    assert loaded.to_dict() == fitted.to_dict()
    for name in ("weights_", "q0_", "omega0_", "goal_"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(fitted, name))
    np.testing.assert_array_equal(loaded.rollout().y, fitted.rollout().y)
    path.write_text(path.read_text().replace('"q0"', '"qq"'))
    with pytest.raises(SerializationError):
        QuaternionDMP.load(path)


def test_non_uniform_demo():
    t = np.sort(np.r_[0.0, RNG.uniform(0, 1, 600), 1.0])
    demo = general_demo(t)
    prim = QuaternionDMP().fit(demo)
    dense = general_demo(prim.dt_ * np.arange(prim.rollout().n_steps))
    assert rotation_angle(prim.rollout().y, dense.y).max() < 1e-3


def test_bad_input():
    demo = general_demo()
    prim = QuaternionDMP()
    with pytest.raises(NotFittedError):
        prim.rollout()
    with pytest.raises(TrajectoryError, match=r"y\[10\] has norm 1.05"):
        y = demo.y.copy()
        y[10] *= 1.05
        prim.fit(Trajectory(T, y))
    slightly = QuaternionDMP().fit(Trajectory(T, demo.y * (1 + 1e-6)))
    np.testing.assert_allclose(slightly.rollout().y, QuaternionDMP().fit(demo).rollout().y,
                               atol=1e-12)
    with pytest.raises(TrajectoryError, match="non-finite"):
        y = demo.y.copy()
        y[5, 2] = np.nan
        prim.fit(Trajectory(T, y))
    with pytest.raises(TrajectoryError, match=r"shape \(T, 4\)"):
        prim.fit(Trajectory(T, demo.y[:, :3]))
    with pytest.raises(TrajectoryError):
        prim.fit(demo.y)
    _, _, z_demo = fixed_axis_demo([0, 0, 1])
    with pytest.raises(ParameterError, match="scaling='none'"):
        QuaternionDMP().fit(z_demo)
    prim.fit(demo)
    for kwargs in ({"tau": 0.0}, {"tau": -1.0}, {"dt": np.nan}, {"goal": [1, 0, 0]},
                   {"goal": [2.0, 0, 0, 0]}, {"y0": [np.nan, 0, 0, 1]}, {"yd0": [1.0, 2.0]}):
        with pytest.raises(ParameterError):
            prim.rollout(**kwargs)
    with pytest.raises(ParameterError):
        prim.rollout_batch(goals=np.ones((3, 4)) * 0.9)
    with pytest.raises(ParameterError):
        prim.rollout_batch(taus=[1.0, 0.0])
    with pytest.raises(ParameterError):
        QuaternionDMP(scaling="amplitude")


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=8, max_size=8),
       st.floats(0.3, 2.0))
def test_property_random_start_and_goal(components, tau):
    prim = _property_prim()
    raw = np.array(components).reshape(2, 4)
    if np.any(np.linalg.norm(raw, axis=1) < 1e-2):
        return
    q0, goal = raw / np.linalg.norm(raw, axis=1, keepdims=True)
    out = prim.rollout(y0=q0, goal=goal, yd0=np.zeros(3), tau=tau, dt=0.01 * tau,
                       duration=3 * tau)
    assert np.abs(np.linalg.norm(out.y, axis=1) - 1).max() < 1e-12
    assert rotation_angle(out.y[-1], goal) < 1e-3


_PROPERTY_PRIM = []


def _property_prim():
    if not _PROPERTY_PRIM:
        _PROPERTY_PRIM.append(QuaternionDMP().fit(general_demo(np.linspace(0, 1, 301))))
    return _PROPERTY_PRIM[0]
