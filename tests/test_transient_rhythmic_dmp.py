"""Limit-cycle canonical system and the transient-rhythmic DMP (Ernesti et al. 2012, reconstructed)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from motorbase import Trajectory, load_primitive
from motorbase.core.limit_cycle import LimitCycle
from motorbase.errors import ParameterError, TrajectoryError
from motorbase.primitives.rhythmic_dmp import RhythmicDMP, orbital_distance
from motorbase.primitives.transient_rhythmic_dmp import HopfTransientsWarning, TransientRhythmicDMP

PERIOD, DT, T_TR, CENTRE = 1.0, 2e-3, 2.0, np.array([0.3, -0.1])


def smoothstep(s):
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def wiping(t, rest=CENTRE, t_tr=T_TR, shift=0.0):
    """Start at rest at ``rest``, move to the centre while the figure-8 amplitude ramps up."""
    w, s = 2 * np.pi / PERIOD, smoothstep(t / t_tr)[:, None]
    shape = np.c_[np.sin(w * t + shift) + 0.2 * np.sin(2 * (w * t + shift)),
                  0.5 * np.sin(2 * (w * t + shift))]
    return rest + (CENTRE - rest) * s + s * shape


@pytest.fixture(scope="module")
def demo():
    t = np.arange(0, 6.0 + DT / 2, DT)
    return Trajectory(t, wiping(t))


@pytest.fixture(scope="module")
def model(demo):
    return TransientRhythmicDMP().fit(demo)


def _amp(model):
    return float(np.max(0.5 * np.ptp(model.cycle().y, axis=0)))


# ------------------------------------------------------------- canonical system
@pytest.mark.parametrize("radial", ["hopf", "linear"])
def test_limit_cycle_closed_form_matches_ode(radial):
    cs, tau = LimitCycle(gamma=0.7, radial=radial), 0.3
    for rho0 in (0.05, 0.6, 1.8):
        t = np.linspace(0, 3.0, 61)
        sol = solve_ivp(lambda _, x: cs.rhs_cartesian(x, tau), (0, 3.0), [rho0 * np.cos(0.4),
                        rho0 * np.sin(0.4)], t_eval=t, method="DOP853", rtol=1e-12, atol=1e-12)
        rho, phi = cs.state(t, tau, rho0, 0.4)
        np.testing.assert_allclose(sol.y.T, cs.cartesian(rho, phi), atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(rho0=st.floats(0.01, 2.0), gamma=st.floats(0.1, 10.0), tau=st.floats(0.05, 2.0),
       radial=st.sampled_from(["hopf", "linear"]))
def test_radius_settles_from_any_start_and_phase_advances_at_one_over_tau(rho0, gamma, tau, radial):
    cs = LimitCycle(gamma, radial)
    t = cs.nominal_settling_time(tau) * np.linspace(1.0, 3.0, 50)
    assert np.all(np.abs(cs.radius(t, tau, rho0) - 1.0) < 1e-3)
    assert cs.settling_time(tau) <= cs.nominal_settling_time(tau)
    np.testing.assert_allclose(np.diff(cs.phase(t, tau, 0.3)), np.diff(t) / tau, rtol=1e-12)


def test_settling_time_and_gamma_are_exact():
    cs = LimitCycle(2.0, "hopf")
    t_s = cs.settling_time(0.5, tol=1e-3)
    assert abs(cs.radius(t_s, 0.5, 0.01) - 1.0) == pytest.approx(1e-3, rel=1e-9)
    for radial in ("hopf", "linear"):
        gamma = LimitCycle.gamma_for(1.7, 0.2, 0.05, 0.99, radial)
        assert LimitCycle(gamma, radial).radius(1.7, 0.2, 0.05) == pytest.approx(0.99, rel=1e-12)
    with pytest.raises(ParameterError, match="unstable fixed point"):
        cs.radius(1.0, 0.5, 0.0)


# ----------------------------------------------------------------------- model
def test_reproduces_transient_and_cycle(model, demo):
    out = model.rollout()
    err = np.linalg.norm(out.y - demo.y, axis=1)
    amp = _amp(model)
    transient = out.t <= T_TR
    assert np.sqrt(np.mean(err[transient] ** 2)) < 0.05 * amp
    assert np.sqrt(np.mean(err[~transient] ** 2)) < 0.02 * amp
    assert model.period_ == pytest.approx(PERIOD, rel=1e-6)
    np.testing.assert_allclose(model.goal_, CENTRE, atol=1e-6)


def test_reproduction_with_other_layouts(demo):
    for params in ({"ring_spacing": "time"}, {"radial": "linear"}, {"fit_method": "forcing-ls"}):
        m = TransientRhythmicDMP(**params).fit(demo)
        err = np.linalg.norm(m.rollout().y - demo.y, axis=1)
        assert np.sqrt(np.mean(err**2)) < 0.02 * _amp(m), params


def test_on_the_cycle_equals_rhythmic_dmp(model):
    rhythmic = model.to_rhythmic()
    kw = {"y0": [1.0, -1.0], "yd0": [0.5, 2.0], "duration": 3.0}
    a = model.rollout(canonical_start=(1.0, 0.7), **kw)
    b = rhythmic.rollout(phase0=0.7, **kw)
    np.testing.assert_allclose(a.y, b.y, atol=1e-9, rtol=0)
    assert isinstance(rhythmic, RhythmicDMP)


def test_converges_to_learned_cycle_from_box_of_two_amplitudes(model):
    cycle, amp, tau = model.cycle(), _amp(model), model.tau_
    ref = np.c_[cycle.y[:-1], tau * cycle.yd[:-1]]
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(20):
        y0 = model.goal_ + rng.uniform(-2, 2, 2) * amp
        out = model.rollout(y0=y0, yd0=rng.uniform(-2, 2, 2) * amp / tau, duration=6 * PERIOD)
        late = out.t >= 5 * PERIOD
        worst = max(worst, orbital_distance(np.c_[out.y[late], tau * out.yd[late]], ref).max())
    assert worst < 1e-2 * amp


def test_reference_integrator_of_the_whole_system(model):
    """Canonical ODE (Cartesian) and transformation system together, by DOP853."""
    cs, tau, k = model.canonical_system, model.tau_, model.alpha_z * model.beta
    basis_a, basis_r = model.phase_basis, model.ring_basis
    w = model.weights_.reshape(basis_r.n_basis, basis_a.n_basis, -1)

    def rhs(_, s):
        xi, y, z = s[:2], s[2:4], s[4:]
        rho, phi = np.hypot(*xi), np.arctan2(xi[1], xi[0])
        f = np.einsum("b,a,bad->d", basis_r.normalized(rho), basis_a.normalized(phi), w)
        return np.concatenate([cs.rhs_cartesian(xi, tau), z / tau,
                               (k * (model.goal_ - y) - model.alpha_z * z + f) / tau])

    out = model.rollout(dt=1e-3, duration=2.5)
    rho0 = model.starts_[0, 0]
    s0 = np.concatenate([[rho0, 0.0], model.y0_, tau * model.yd0_])
    sol = solve_ivp(rhs, (0, 2.5), s0, t_eval=out.t, method="DOP853", rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(out.y, sol.y[2:4].T, atol=1e-7)


def test_push_recovery_without_rerunning_the_transient(model):
    amp = _amp(model)
    free = model.runner()
    pushed = model.runner()
    n = int(round(4 * PERIOD / DT))
    for j in range(n):
        free.step()
        push = (None, np.array([400.0, -300.0])) if 1500 <= j < 1510 else None
        y, _ = pushed.step(push)
        if j == 1510:
            assert np.linalg.norm(y - free.y) > 0.05 * amp         # really pushed
    assert pushed.canonical_state == pytest.approx(free.canonical_state)
    np.testing.assert_allclose(pushed.y, free.y, atol=1e-6 * amp)  # back on the same orbit


def test_tau_scales_period_and_transient_and_r_scales_about_g(model):
    base = model.rollout(dt=1e-3, duration=3.0)
    slow = model.rollout(tau=1.5 * model.tau_, dt=1.5e-3, duration=4.5)
    np.testing.assert_allclose(slow.y[: base.n_steps], base.y, atol=1e-10)
    big = model.cycle(amplitude=2.0)
    np.testing.assert_allclose(big.y - model.goal_, 2.0 * (model.cycle().y - model.goal_), atol=1e-12)


def test_step_loop_batch_and_files_agree(model, tmp_path):
    ref = model.rollout(duration=2.0)
    runner = model.runner()
    ys = [runner.y] + [runner.step()[0].copy() for _ in range(ref.n_steps - 1)]
    np.testing.assert_allclose(np.array(ys), ref.y, atol=1e-10)
    batch = model.rollout_batch(y0s=np.array([model.y0_, model.y0_ + 1.0]),
                                amplitudes=np.array([[1.0, 1.0], [0.5, 2.0]]), duration=2.0)
    np.testing.assert_allclose(batch[0], ref.y, atol=1e-10)
    np.testing.assert_allclose(batch[1], model.rollout(y0=model.y0_ + 1.0, amplitude=[0.5, 2.0],
                                                       duration=2.0).y, atol=1e-10)
    back = load_primitive(model.save(tmp_path / "transient.json"))
    np.testing.assert_allclose(back.rollout().y, model.rollout().y, atol=1e-13, rtol=0)


def test_several_transients_in_one_primitive():
    t = np.arange(0, 6.0 + DT / 2, DT)
    rest_b = CENTRE + [1.5, 1.0]
    demos = [Trajectory(t, wiping(t)), Trajectory(t, wiping(t, rest=rest_b, t_tr=1.5, shift=1.0))]
    m = TransientRhythmicDMP(radial="linear", n_rings=6).fit(demos)
    assert m.starts_[0, 0] < 1.0 < m.starts_[1, 0]
    assert m.starts_[1, 1] == pytest.approx(1.0, abs=1e-3)      # aligned steady cycles
    amp = _amp(m)
    for d, t_tr in zip(demos, (T_TR, 1.5)):
        out = m.rollout(y0=d.y[0] + 0.01)              # start chosen by the nearest posture
        err = np.linalg.norm(out.y - d.y, axis=1)
        assert np.sqrt(np.mean(err[out.t <= t_tr] ** 2)) < 0.05 * amp
        assert np.sqrt(np.mean(err[out.t > t_tr] ** 2)) < 0.02 * amp
    with pytest.raises(ParameterError, match="start_radii"):
        TransientRhythmicDMP(radial="linear").fit(demos + demos[:1])
    # the Hopf law cannot hold a second transient (2.2-2.7 % measured): the fit says so
    with pytest.warns(HopfTransientsWarning, match="radial='linear'"):
        hopf = TransientRhythmicDMP(n_rings=6).fit(demos)
    out = hopf.rollout(y0=demos[1].y[0] + 0.01)
    err = np.linalg.norm(out.y - demos[1].y, axis=1)
    assert np.sqrt(np.mean(err[out.t <= 1.5] ** 2)) > 0.01 * amp    # 10x the linear law's


def test_bad_input_messages(demo):
    t = np.arange(0, 6.0, DT)
    growing = Trajectory(t, (t / 6.0)[:, None] * np.sin(2 * np.pi * t)[:, None])
    with pytest.raises(TrajectoryError, match="does not settle"):
        TransientRhythmicDMP().fit(growing, period=1.0)
    with pytest.raises(TrajectoryError, match="shorter than one period"):
        TransientRhythmicDMP().fit(demo.slice(0, 0.5), period=1.0)
    with pytest.raises(ParameterError, match="period must be positive"):
        TransientRhythmicDMP().fit(demo, period=-1.0)
    with pytest.raises(ParameterError, match="unstable fixed point"):
        TransientRhythmicDMP(rho0=0.0)
    with pytest.raises(ParameterError, match="inside the unit cycle"):
        TransientRhythmicDMP(rho0=1.5)
    with pytest.raises(ParameterError, match="radial"):
        TransientRhythmicDMP(radial="vdp")


def test_periodic_scenario_small_config(tmp_path):
    pytest.importorskip("matplotlib")
    import json

    from motorbase.scenarios import periodic
    from motorbase.scenarios._base import to_jsonable

    result = periodic.run(periodic.SMALL_CONFIG, tmp_path)
    m = result.metrics
    json.dumps(to_jsonable(m))
    assert m["period_error_rel"] < 1e-4
    assert m["rmse_transient_rel"] < 0.05 and m["rmse_steady_rel"] < 0.02
    assert m["grid_orbital_distance_rel_max"] < 0.01
    assert m["push_canonical_state_unaffected"] and m["push_recovery_periods"] < 1.0
    assert m["change_period_measured_s"] == pytest.approx(m["change_period_commanded_s"], rel=1e-3)
    assert m["change_amplitude_ratio_measured"] == pytest.approx(1.5, rel=1e-2)
    assert m["startup_rmse_rhythmic_rel"] > 10 * m["startup_rmse_learned_rel"]
    assert set(result.figures) == {"reproduction", "canonical", "convergence", "push_and_change"}
    for path in result.figures.values():
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_steady_part_derivatives_match_analytic(demo, model):
    """Issue 11 item 6: after the transient (s = 1), yd and ydd of a default fit follow the
    analytic derivatives of the figure-8 within 1 % / 3 % RMS (0.1.0 default width: 2.6 % / 27 %)."""
    out = model.rollout(duration=demo.duration)
    sel = out.t > T_TR + 1.0
    t, w = out.t[sel], 2 * np.pi / PERIOD
    yd = np.c_[w * np.cos(w * t) + 0.4 * w * np.cos(2 * w * t), w * np.cos(2 * w * t)]
    ydd = np.c_[-w**2 * np.sin(w * t) - 0.8 * w**2 * np.sin(2 * w * t),
                -2 * w**2 * np.sin(2 * w * t)]
    for got, ref, bound in ((out.yd[sel], yd, 1e-2), (out.ydd[sel], ydd, 3e-2)):
        assert np.sqrt(np.mean((got - ref) ** 2)) < bound * np.sqrt(np.mean(ref**2))
