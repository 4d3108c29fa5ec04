"""Potential-field obstacle avoidance: gradients, distances, coupling into primitives, bad input."""

import numpy as np
import pytest
from conftest import make_demo
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import DMP
from motorbase.agents import AgentPlan, Box, PotentialField, Sphere, SpringPair, plan_gains
from motorbase.core.coupling import CouplingTerm
from motorbase.errors import ParameterError

FIELDS = {
    "gauss-sphere": PotentialField([Sphere([0.2, -0.1, 0.3], 0.15)], strength=2.0, width=0.2),
    "gauss-box": PotentialField([Box([0.0, 0.0, 0.0], [0.3, 0.1, 0.2])], strength=1.5, width=0.15),
    "firas-sphere": PotentialField([Sphere([0.2, -0.1, 0.3], 0.15)], "firas", 0.01, 0.4),
    "firas-mixed": PotentialField([Sphere([1.0, 0.0, 0.0], 0.1), Box([-1.0, 0.0, 0.0],
                                                                      [0.2, 0.2, 0.2])],
                                  "firas", 0.02, 0.5),
}


@settings(max_examples=25, deadline=None)
@given(name=st.sampled_from(sorted(FIELDS)),
       point=st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3))
def test_force_is_negative_gradient_of_potential(name, point):
    field = FIELDS[name]
    y = np.array(point)
    s = field.distance(y)
    if s < 0.02 or np.any(np.abs(np.abs(y - np.array([0.0, 0.0, 0.0])) - [0.3, 0.1, 0.2]) < 1e-3):
        return  # on/inside a surface or on a box edge plane, where U has kinks
    eps = 1e-6
    grad = np.array([(field.potential_value(y + eps * e) - field.potential_value(y - eps * e))
                     / (2 * eps) for e in np.eye(3)])
    np.testing.assert_allclose(field.force(y), -grad, rtol=1e-5, atol=1e-7 * (1 + np.abs(grad).max()))


def test_point_obstacle_is_the_spec_gaussian():
    o, a, sigma = np.array([0.5, -0.2]), 3.0, 0.1
    field = PotentialField([Sphere(o, 0.0)], strength=a, width=sigma)
    y = np.random.default_rng(0).normal(0.5, 0.2, (50, 2))
    rel = y - o
    spec = a / sigma**2 * np.exp(-np.sum(rel**2, 1) / (2 * sigma**2))[:, None] * rel
    np.testing.assert_allclose(field.force(y), spec, rtol=1e-12)


def test_firas_is_zero_beyond_influence_and_matches_khatib():
    eta, rho0 = 0.05, 0.3
    field = PotentialField([Sphere([0.0, 0.0], 0.1)], "firas", eta, rho0)
    far = np.array([[0.0, 0.1 + rho0 + 1e-9], [0.5, 0.5]])
    assert np.all(field.force(far) == 0) and np.all(field.potential_value(far) == 0)
    s = 0.07
    f = field.force(np.array([0.1 + s, 0.0]))
    np.testing.assert_allclose(f, [eta * (1 / s - 1 / rho0) / s**2, 0.0], rtol=1e-12)
    # continuous (zero) at the influence boundary
    assert field.potential_value(np.array([0.1 + rho0 - 1e-9, 0.0])) < 1e-15


def test_box_distance_and_normals():
    box = Box([0.0, 0.0], [1.0, 0.5])
    pts = np.array([[2.0, 0.0], [2.0, 1.5], [0.5, 0.2], [0.0, -0.4], [-3.0, 0.2]])
    s, n = box.distance(pts)
    np.testing.assert_allclose(s, [1.0, np.sqrt(2.0), -0.3, -0.1, 2.0])
    np.testing.assert_allclose(n, [[1, 0], [np.sqrt(0.5), np.sqrt(0.5)], [0, 1], [0, -1], [-1, 0]])


def test_force_is_vectorised_over_leading_axes():
    field = FIELDS["gauss-box"]
    y = np.random.default_rng(2).uniform(-1, 1, (4, 5, 2, 3))
    loop = np.array([field.force(p) for p in y.reshape(-1, 3)]).reshape(y.shape)
    np.testing.assert_allclose(field.force(y), loop, rtol=1e-14)


def test_coupling_term_protocol_with_dmp_rollout_and_runner():
    dmp = DMP(n_basis=20).fit(make_demo(2, seed=3))
    free = dmp.rollout()
    k = free.n_steps // 2
    normal = np.array([-free.yd[k, 1], free.yd[k, 0]]) / np.linalg.norm(free.yd[k])
    field = PotentialField([Sphere(free.y[k] + 0.06 * normal, 0.03)], strength=0.5,
                           width=0.05, tau=dmp.tau_)
    assert isinstance(field, CouplingTerm)
    out = dmp.rollout(coupling=field)
    runner = dmp.runner()
    ys = [runner.y] + [runner.step(coupling=field)[0] for _ in range(out.n_steps - 1)]
    np.testing.assert_allclose(np.array(ys), out.y, atol=1e-12)
    assert field.distance(out.y).min() > field.distance(free.y).min() + 1e-3
    # c_a = tau^2 u^A: the DMP feels the physical acceleration u^A, as does an agent of a
    # pair with k = 0 (ETDRK4 there, zero-order hold of the coupling in the DMP runner)
    alpha, beta = plan_gains(dmp)
    n = out.n_steps
    plan = AgentPlan.from_dmp(dmp, n)
    other = AgentPlan.constant(dmp.y0_ + [0.0, 5.0], n, dmp.dt_)
    pair = SpringPair(k=0.0, d=1.0, alpha=alpha, beta=beta, dt=dmp.dt_).simulate(
        (plan, other), y0=np.stack([dmp.y0_, dmp.y0_ + [0.0, 5.0]]),
        yd0=np.stack([dmp.yd0_, np.zeros(2)]), avoidance=(field, None))
    deviation = np.abs(out.y - free.y).max()
    assert np.abs(pair.y[:, 0] - out.y).max() < 0.02 * deviation


def test_check_clear_and_bad_input():
    field = PotentialField([Sphere([0.0, 0.0], 0.2), Box([1.0, 1.0], [0.1, 0.1])])
    field.check_clear(np.array([[0.5, 0.5], [0.0, 0.3]]))
    with pytest.raises(ParameterError, match="inside an obstacle"):
        field.check_clear(np.array([[0.5, 0.5], [1.05, 0.95]]))
    with pytest.raises(ParameterError):
        PotentialField([])
    with pytest.raises(ParameterError, match="dimensions"):
        PotentialField([Sphere([0, 0], 1), Sphere([0, 0, 0], 1)])
    with pytest.raises(ParameterError):
        PotentialField([Sphere([0, 0], 1)], potential="coulomb")
    with pytest.raises(ParameterError):
        PotentialField([Sphere([0, 0], 1)], strength=-1.0)
    with pytest.raises(ParameterError):
        Sphere([0, 0], -0.1)
    with pytest.raises(ParameterError):
        Box([0, 0], [0.1, 0.0])
    with pytest.raises(ParameterError, match="shape"):
        field.force(np.zeros(3))


def test_gaussian_inside_is_flat_and_firas_inside_pushes_out():
    gauss = PotentialField([Sphere([0.0, 0.0], 0.5)], strength=1.0, width=0.1)
    assert np.all(gauss.force(np.array([[0.1, 0.0], [0.0, 0.0]])) == 0)
    firas = PotentialField([Box([0.0, 0.0], [0.5, 0.5])], "firas", 0.01, 0.2)
    f = firas.force(np.array([0.4, 0.1]))
    assert f[0] > 1e3 and f[1] == 0      # nearest face x = +0.5, clamped distance
