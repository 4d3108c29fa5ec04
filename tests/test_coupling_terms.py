"""Coupling terms: base-DMP identity, steady offset, exact offset, superposition, scaling."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from motorbase import DMP, Trajectory
from motorbase.coupling.terms import (ConstantCoupling, PhaseCoupling, PhaseProfile,
                                      VirtualSpringCoupling, coupling_response)
from motorbase.core.phase import LinearPhase
from motorbase.errors import ParameterError, SerializationError


def _dmp(n_dims: int = 2, preset: str = "jsi") -> DMP:
    t = np.linspace(0.0, 1.0, 1001)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    y = np.c_[s, 0.3 * np.sin(2 * np.pi * t), 0.5 * s][:, :n_dims]
    return DMP.preset(preset, n_basis=30).fit(Trajectory(t, y))


@pytest.fixture(scope="module")
def dmp() -> DMP:
    return _dmp()


def _bump(t: np.ndarray, amp=(0.1, -0.05)) -> np.ndarray:
    """Smooth coupling that vanishes with its derivatives at t = 0 and 1."""
    w = np.sin(np.pi * t) ** 4
    return np.outer(w, amp)


def test_zero_coupling_is_the_base_dmp(dmp):
    zeros = np.zeros((1001, 2))
    term = PhaseCoupling.for_dmp(dmp, zeros, mode="velocity+acceleration")
    base = dmp.rollout()
    coupled = dmp.rollout(coupling=term)
    assert np.abs(coupled.y - base.y).max() < 1e-12
    c_v, c_a = term.evaluate(dmp.phase_system.value(base.t, dmp.tau_))
    dy, dyd = coupling_response(dmp.discretization(dmp.tau_, dmp.dt_), c_v, c_a, dmp.tau_)
    assert np.array_equal(base.y + dy, base.y) and np.array_equal(base.yd + dyd, base.yd)


@pytest.mark.parametrize("term_kind", ["constant", "table"])
def test_constant_coupling_gives_offset_c_over_beta(dmp, term_kind):
    c = np.array([0.3, -0.12])
    term = (ConstantCoupling(c_v=c) if term_kind == "constant"
            else PhaseCoupling.for_dmp(dmp, np.tile(c, (1001, 1)), mode="velocity"))
    base = dmp.rollout(duration=6.0)
    coupled = dmp.rollout(duration=6.0, coupling=term)
    assert np.abs(coupled.y[-1] - base.y[-1] - c / dmp.beta).max() < 1e-6


@pytest.mark.parametrize("mode", ["velocity", "velocity+acceleration", "exact-offset"])
def test_superposition_equals_runner(dmp, mode):
    t = dmp.dt_ * np.arange(1001)
    term = PhaseCoupling.for_dmp(dmp, _bump(t), mode=mode)
    coupled = dmp.rollout(coupling=term)
    base = dmp.rollout()
    c_v, c_a = term.evaluate(dmp.phase_system.value(t, dmp.tau_))
    dy, dyd = coupling_response(dmp.discretization(dmp.tau_, dmp.dt_), c_v, c_a, dmp.tau_)
    assert np.abs(base.y + dy - coupled.y).max() < 1e-11
    assert np.abs(base.yd + dyd - coupled.yd).max() < 1e-10


def _rk4_offset(dmp: DMP, term: PhaseCoupling, dt: float) -> np.ndarray:
    """Reference: RK4 on the continuous system of ``y - y_uncoupled`` (linear, no forcing)::

        tau dz/dt = alpha (-beta y - z) + c_a(x(t)),   tau dy/dt = z + c_v(x(t))
    """
    tau, alpha, beta = dmp.tau_, dmp.alpha_z, dmp.beta

    def rhs(t, state):
        c_v, c_a = term.evaluate(dmp.phase_system.value(t, tau))
        y, z = state
        return np.stack([(z + c_v[0]) / tau, (alpha * (-beta * y - z) + c_a[0]) / tau])

    state, ys = np.zeros((2, 2)), []
    for k in range(int(round(tau / dt)) + 1):
        ys.append(state[0].copy())
        t = k * dt
        k1 = rhs(t, state)
        k2 = rhs(t + dt / 2, state + dt / 2 * k1)
        k3 = rhs(t + dt / 2, state + dt / 2 * k2)
        k4 = rhs(t + dt, state + dt * k3)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(ys)


def test_exact_offset_continuous_and_discrete(dmp):
    """spec 5.6.3: y - y_uncoupled = C(x)/beta_z along the whole movement."""
    t = dmp.dt_ * np.arange(1001)
    c = _bump(t)
    term = PhaseCoupling.for_dmp(dmp, c, mode="exact-offset")
    offset = _rk4_offset(dmp, term, 1e-3)                       # RK4 at 1 kHz
    target = c / dmp.beta
    assert np.abs(offset - target).max() <= 1e-5 * np.abs(target).max()
    # the held (zero-order-hold) discrete coupling is first-order accurate
    errors = []
    for step in (2e-3, 1e-3, 5e-4):
        out = dmp.rollout(dt=step, coupling=term).y - dmp.rollout(dt=step).y
        x = dmp.phase_system.value(step * np.arange(out.shape[0]), dmp.tau_)
        errors.append(np.abs(out - term.table(x) / dmp.beta).max())
    assert errors[1] < 0.6 * errors[0] and errors[2] < 0.6 * errors[1]
    assert errors[1] <= 3e-3 * np.abs(target).max()
    # without the acceleration part the offset is filtered, far from C/beta
    vel = dmp.rollout(coupling=PhaseCoupling.for_dmp(dmp, c)).y - dmp.rollout().y
    assert np.abs(vel - target).max() > 0.1 * np.abs(target).max()


def test_table_stays_attached_to_the_phase_under_time_scaling(dmp):
    t = dmp.dt_ * np.arange(1001)
    term = PhaseCoupling.for_dmp(dmp, _bump(t), mode="velocity+acceleration")
    ref = dmp.rollout(coupling=term)
    slow = dmp.rollout(tau=1.5 * dmp.tau_, dt=1.5 * dmp.dt_, coupling=term)
    assert np.abs(slow.y - ref.y).max() < 1e-10                 # y'(t) = y(t / 1.5)


def test_virtual_spring_leader_unchanged():
    pair = _dmp(2)                      # two 1-D arms stacked in one DMP state [y1, y2]
    term = VirtualSpringCoupling(desired=[0.5], k=1.0, c1=100.0, c2=3.0, lf=(0.0, 1.0))
    base = pair.rollout()
    coupled = pair.rollout(coupling=term)
    assert np.abs(coupled.y[:, 0] - base.y[:, 0]).max() < 1e-12
    d0 = np.abs(base.y[:, 1] - base.y[:, 0] - 0.5).mean()
    assert np.abs(coupled.y[:, 1] - coupled.y[:, 0] - 0.5).mean() < 0.5 * d0
    c_v, c_a = term(0.0, 1.0, np.array([0.0, 0.2]), np.zeros(2))
    assert c_v[0] == 0.0 and np.isclose(c_a[1], 3.0 * c_v[1])


def test_linear_phase_and_profile_hold():
    grid = np.linspace(0.0, 1.0, 11)
    prof = PhaseProfile(grid, grid**2, "linear")
    assert np.allclose(prof([-1.0, 0.5, 2.0]), [0.0, 0.25, 1.0])
    assert np.allclose(prof([0.55], 1), [1.1])            # slope of the segment [0.5, 0.6]
    term = PhaseCoupling(grid, np.c_[grid], mode="velocity+acceleration", kappa=2.0,
                         phase_system=LinearPhase(), interpolation="linear")
    c_v, c_a = term.evaluate([0.5])
    assert np.allclose(c_v, 0.5) and np.allclose(c_a, 2.0)   # kappa C'(s) tau ds/dt = 2 * 1 * 1


def test_round_trip_json(dmp):
    term = PhaseCoupling.for_dmp(dmp, _bump(dmp.dt_ * np.arange(1001)), mode="exact-offset")
    back = PhaseCoupling.from_dict(json.loads(json.dumps(term.to_dict())))
    x = np.linspace(0.02, 1.0, 37)
    for a, b in zip(term.evaluate(x), back.evaluate(x)):
        assert np.array_equal(a, b)
    with pytest.raises(SerializationError):
        PhaseCoupling.from_dict({**term.to_dict(), "format": "other"})


def test_bad_inputs(dmp):
    grid = np.linspace(1.0, 0.1, 10)
    with pytest.raises(ParameterError, match="monotonic"):
        PhaseProfile(np.r_[grid[:5], grid[4:9]], np.zeros(10))
    with pytest.raises(ParameterError, match="match the phase grid"):
        PhaseProfile(grid, np.zeros(9))
    with pytest.raises(ParameterError, match="NaN"):
        PhaseCoupling(grid, np.full((10, 1), np.nan))
    with pytest.raises(ParameterError, match="alpha_z"):
        PhaseCoupling(grid, np.zeros((10, 1)), mode="exact-offset")
    with pytest.raises(ParameterError, match="cubic"):
        PhaseCoupling(grid, np.zeros((10, 1)), mode="exact-offset", alpha_z=48, beta_z=12,
                      interpolation="linear")
    with pytest.raises(ParameterError, match="mode"):
        PhaseCoupling(grid, np.zeros((10, 1)), mode="jerk")
    with pytest.raises(ParameterError, match="lf"):
        VirtualSpringCoupling([0.1], lf=(0, 0))


@settings(max_examples=25, deadline=None)
@given(c=st.lists(st.floats(-1, 1), min_size=2, max_size=2), kappa=st.floats(0, 5))
def test_constant_table_offset_independent_of_kappa(dmp, c, kappa):
    """A constant table has dC/dt = 0: every mode gives the same steady offset C/beta_z."""
    term = PhaseCoupling(dmp.phase_system.value(dmp.dt_ * np.arange(1001), dmp.tau_),
                         np.tile(c, (1001, 1)), mode="velocity+acceleration", kappa=kappa,
                         phase_system=dmp.phase_system)
    c_v, c_a = term.evaluate(np.linspace(0.05, 0.9, 7))
    assert np.allclose(c_v, c) and np.allclose(c_a, 0.0, atol=1e-12)
