"""Point-mass arms: exact discretisation, contact statics, box statics, batching, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from motorbase.errors import ParameterError
from motorbase.sim import BoxSpring, PointMassArms, Surface


def _reference(n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    t = dt * np.arange(n)
    ref = np.zeros((n, 1, 3))
    ref[:, 0, 0] = 0.2 * np.sin(2 * t)
    ref[:, 0, 2] = 0.01 - 0.03 * np.sin(np.pi * t / 2)
    vel = np.zeros_like(ref)
    vel[:, 0, 0] = 0.4 * np.cos(2 * t)
    vel[:, 0, 2] = -0.03 * np.pi / 2 * np.cos(np.pi * t / 2)
    return ref, vel


def _ode(env: PointMassArms, ref_fn):
    surf = env.surfaces[0]

    def rhs(t, x):
        p, v = x[:3], x[3:]
        r, rd = ref_fn(t)
        f = env.stiffness * (r - p) + env.damping * (rd - v)
        depth = surf.penetration(p)
        f = f + (surf.stiffness * max(depth, 0.0)) * surf.normal
        return np.r_[v, f / env.mass]
    return rhs


def test_free_space_is_exact_for_piecewise_linear_references():
    env = PointMassArms(1, 3, dt=0.01)
    ref = np.zeros((101, 1, 3))
    ref[50:, 0, 1] = 0.1 * np.linspace(0, 1, 51)          # ramp: piecewise linear
    vel = np.gradient(ref, 0.01, axis=0)
    rec = env.simulate(ref, np.zeros_like(vel))
    sol = solve_ivp(lambda t, x: np.r_[x[3:], (env.stiffness * (np.interp(t, rec.t, ref[:, 0, :].T[1]) * np.r_[0, 1, 0] - x[:3])
                                                - env.damping * x[3:]) / env.mass],
                    (0, 1.0), np.zeros(6), t_eval=rec.t, rtol=1e-11, atol=1e-13, max_step=0.01)
    assert np.abs(rec.position[0, :, 0] - sol.y[:3].T).max() < 1e-9


def test_contact_switching_against_reference_integrator():
    dt = 1e-3
    env = PointMassArms(1, 3, dt=dt, surfaces=[Surface([0, 0, 0], [0, 0, 1], 5000.0)])
    ref, vel = _reference(1201, dt)
    rec = env.simulate(ref, vel)
    t = rec.t
    ref_fn = lambda s: (np.array([np.interp(s, t, ref[:, 0, d]) for d in range(3)]),
                        np.array([np.interp(s, t, vel[:, 0, d]) for d in range(3)]))
    sol = solve_ivp(_ode(env, ref_fn), (0, t[-1]), np.r_[ref[0, 0], 0, 0, 0], t_eval=t,
                    rtol=1e-10, atol=1e-12, max_step=dt / 4)
    err = np.abs(rec.position[0, :, 0] - sol.y[:3].T).max()
    assert rec.contact_force[0, :, 0, 2].max() > 10.0         # it did touch
    assert err < 2e-6                                       # first order at switches only


def test_static_contact_force_is_series_stiffness():
    k, k_env = 2000.0, 5000.0
    env = PointMassArms(1, 3, stiffness=k, dt=0.005,
                        surfaces=[Surface([0, 0, 0], [0, 0, 1], k_env)])
    ref = np.zeros((801, 1, 3))
    ref[:, 0, 2] = -0.01                                    # 1 cm into the surface
    rec = env.simulate(ref, np.zeros_like(ref), p0=np.zeros((1, 3)))
    expected = k * k_env / (k + k_env) * 0.01
    assert abs(rec.contact_force[0, -1, 0, 2] - expected) < 1e-6 * expected
    assert np.all(rec.contact_force[0, :, 0, 2] >= 0)       # unilateral: never pulls


def test_box_statics_and_symmetry():
    k, kb = 2000.0, 3000.0
    rest = np.array([0.0, 0.3, 0.0])
    env = PointMassArms(2, 3, stiffness=k, dt=0.005, box=BoxSpring(rest, kb, damping=10.0))
    ref = np.zeros((1201, 2, 3))
    ref[:, 1] = rest + [0.0, 0.05, 0.0]                     # stretch the box by 5 cm
    rec = env.simulate(ref, np.zeros_like(ref), p0=np.stack([np.zeros(3), rest]))
    rel = rec.position[0, -1, 1] - rec.position[0, -1, 0] - rest
    assert np.isclose(rel[1], 0.05 * k / (k + 2 * kb), rtol=1e-6)
    assert np.allclose(rec.box_force[0, -1, 0], -rec.box_force[0, -1, 1])


def test_batch_equals_single_runs_and_correction_stop():
    env = PointMassArms(1, 3, dt=0.004, surfaces=[Surface([0, 0, 0], [0, 0, 1], 5000.0)])
    ref, vel = _reference(301, 0.004)
    batch = np.stack([ref, ref + [0.0, 0.0, 0.004], ref - [0.0, 0.0, 0.003]])
    rec = env.simulate(batch, np.broadcast_to(vel, batch.shape))
    for b in range(3):
        single = env.simulate(batch[b], vel)
        assert np.abs(single.position[0] - rec.position[b]).max() < 1e-13
    stop = env.simulate(ref, vel, correction=lambda k, *a: None if k == 100 else
                        (np.zeros((1, 1, 3)), np.zeros((1, 1, 3))))
    assert stop.stopped and stop.n_valid == 101 and np.isnan(stop.position[0, 101:]).all()


def test_bad_input():
    env = PointMassArms(1, 3)
    with pytest.raises(ParameterError, match="shape"):
        env.simulate(np.zeros((10, 2, 3)))
    with pytest.raises(ParameterError, match="NaN"):
        env.simulate(np.full((10, 1, 3), np.nan))
    with pytest.raises(ParameterError, match="normal"):
        Surface([0, 0, 0], [0, 0, 0])
    with pytest.raises(ParameterError, match="box"):
        PointMassArms(1, 3, box=BoxSpring([0, 0.3, 0]))
    with pytest.raises(ParameterError, match="positive"):
        PointMassArms(1, 3, mass=-1.0)
