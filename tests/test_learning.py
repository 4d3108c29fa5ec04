"""Policy improvement: batched weight rollouts, the parameter view, updaters, improve()."""

from __future__ import annotations

import json
import warnings
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from conftest import make_demo, min_jerk
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import DMP, CartesianDMP, ModifiedDMP, QuaternionDMP, RhythmicDMP, Trajectory
from motorbase.errors import NotFittedError, ParameterError, SerializationError
from motorbase.learning import (
    CostFailureWarning,
    History,
    PolicyParameters,
    ViaPointTask,
    evaluate_costs,
    improve,
    map_ordered,
    pibb_weights,
    rollout_samples,
)
from motorbase.learning.updaters import PIBB, CrossEntropy, bound_covariance, make_updater


def viapoint_dmp(n_basis: int = 10) -> DMP:
    """dmpbbo's 2-D demo start: min-jerk from (1.8, 2.0) to (4.0, 3.0) in 0.5 s."""
    t = np.linspace(0.0, 0.5, 101)
    y = np.array([1.8, 2.0]) + np.array([2.2, 1.0]) * min_jerk(t / 0.5)[:, None]
    return DMP(n_basis=n_basis, scaling="none").fit(Trajectory(t, y))


VIA = ViaPointTask([3.0, 3.0], time=None, radius=0.1)


# ------------------------------------------------------------- rollout_batch(weights=)
@pytest.mark.parametrize("scaling", ["goal-start", "none", "pastor", "amplitude"])
def test_weight_batch_equals_single_rollouts(scaling):
    dmp = DMP(n_basis=12, scaling=scaling).fit(make_demo(n_dims=2, n_steps=301))
    rng = np.random.default_rng(1)
    w = dmp.weights_.T[None] + rng.normal(scale=5.0, size=(6, 2, 12))
    goals = dmp.goal_ + rng.normal(scale=0.3, size=(6, 2))
    ys = dmp.rollout_batch(weights=w, goals=goals)
    for k in range(6):
        single = DMP(n_basis=12, scaling=scaling).fit(make_demo(n_dims=2, n_steps=301))
        single.weights_ = np.ascontiguousarray(w[k].T)
        ref = single.rollout(goal=goals[k]).y
        assert np.max(np.abs(ys[k] - ref)) < 1e-10 * max(1.0, np.max(np.abs(ref)))


@settings(max_examples=15, deadline=None)
@given(k=st.integers(1, 5), scale=st.floats(0.0, 100.0), duration=st.sampled_from([None, 1.5]))
def test_weight_batch_property(k, scale, duration):
    dmp = viapoint_dmp()
    w = np.random.default_rng(k).normal(scale=scale + 1e-3, size=(k, 2, 10))
    ys = dmp.rollout_batch(weights=w, duration=None if duration is None else duration * 0.5)
    for j in range(k):
        view = PolicyParameters(viapoint_dmp())
        ref = view.set_params(w[j].ravel()).rollout(
            duration=None if duration is None else duration * 0.5).y
        np.testing.assert_allclose(ys[j], ref, rtol=0, atol=1e-10 * max(1.0, np.abs(ref).max()))


def test_weight_batch_rejects_bad_shapes():
    dmp = viapoint_dmp()
    with pytest.raises(ParameterError, match=r"weights must have shape \(B, 2, 10\)"):
        dmp.rollout_batch(weights=np.zeros((3, 10, 2)))
    with pytest.raises(ParameterError, match="non-finite"):
        dmp.rollout_batch(weights=np.full((1, 2, 10), np.nan))
    with pytest.raises(ParameterError, match=r"goals must have shape \(3, 2\)"):
        dmp.rollout_batch(weights=np.zeros((3, 2, 10)), goals=np.zeros((2, 2)))


# ------------------------------------------------------------------ parameter view
def _primitives():
    demo = make_demo(n_dims=2, n_steps=201)
    t = np.linspace(0, 1, 201)
    q = np.c_[np.cos(0.5 * t), np.sin(0.5 * t), np.zeros_like(t), np.zeros_like(t)]
    pose = Trajectory(t, np.c_[np.c_[t, t ** 2, 0 * t], q])
    tc = np.linspace(0, 2, 401)
    cyc = Trajectory(tc, np.c_[np.sin(2 * np.pi * 2 * tc), np.cos(2 * np.pi * 2 * tc)])
    return [DMP(n_basis=8).fit(demo), ModifiedDMP(n_basis=8).fit(demo),
            QuaternionDMP(n_basis=8, scaling="none").fit(Trajectory(t, q)),
            CartesianDMP(n_basis=8, position_scaling="none", orientation_scaling="none").fit(pose),
            RhythmicDMP(n_basis=8).fit(cyc)]


@pytest.mark.parametrize("index", range(5))
def test_parameter_view_round_trip_and_layout(index):
    prim = _primitives()[index]
    view = PolicyParameters(prim)
    theta = view.get_params()
    assert theta.shape == (view.size,) == (view.layout[-1].stop,)
    blocks = view.layout
    assert blocks[0].start == 0 and all(a.stop == b.start for a, b in zip(blocks, blocks[1:]))
    d, n = blocks[0].shape
    holder = prim.position if isinstance(prim, CartesianDMP) else prim
    np.testing.assert_array_equal(theta[:d * n].reshape(d, n), holder.weights_.T)  # dim-major
    before = prim.rollout().y
    new = theta + 0.01 * np.arange(theta.size)
    copy = view.with_params(new)
    np.testing.assert_array_equal(PolicyParameters(copy).get_params(), new)
    np.testing.assert_array_equal(view.get_params(), theta)         # original untouched
    np.testing.assert_array_equal(prim.rollout().y, before)
    assert not np.allclose(copy.rollout().y, before)                 # the weights act
    fresh = type(prim).from_dict(prim.to_dict())                     # no caches carried over
    PolicyParameters(fresh).set_params(new)
    np.testing.assert_allclose(copy.rollout().y, fresh.rollout().y, rtol=0, atol=1e-12)


def test_parameter_view_goal_tau_bounds_and_errors():
    dmp = viapoint_dmp()
    view = PolicyParameters(dmp, goal=True, tau=True, upper=100.0)
    assert [b.name for b in view.layout] == ["weights", "goal", "tau"] and view.size == 23
    theta = view.get_params()
    np.testing.assert_array_equal(theta[20:22], dmp.goal_)
    assert theta[22] == dmp.tau_ and view.lower[22] == 1e-3
    theta[22] = -5.0
    assert view.set_params(theta).tau_ == 1e-3                       # clipped into the bounds
    with pytest.raises(ParameterError, match=r"theta must have shape \(23,\)"):
        view.set_params(np.zeros(20))
    with pytest.raises(ParameterError, match="no vector goal"):
        PolicyParameters(_primitives()[2], goal=True)
    with pytest.raises(ParameterError, match=r"lower must be a scalar or have shape \(20,\)"):
        PolicyParameters(dmp, lower=np.zeros(3))
    with pytest.raises(NotFittedError):
        PolicyParameters(DMP())
    with pytest.raises(ParameterError, match="no policy-parameter view"):
        PolicyParameters(object())


# ---------------------------------------------------------------------- updaters
def test_pibb_weights_closed_form():
    costs = np.array([3.0, 1.0, 2.0, 5.0])
    w = pibb_weights(costs, h=10.0)
    raw = np.exp(-10.0 * (costs - 1.0) / 4.0)
    np.testing.assert_allclose(w, raw / raw.sum(), rtol=1e-15)
    assert np.isclose(w[3] / w[1], np.exp(-10.0))                    # worst / best = e^-h
    np.testing.assert_array_equal(pibb_weights(np.full(5, 2.0)), np.full(5, 0.2))


def test_pibb_mean_and_covariance_updates_match_their_equations():
    rng = np.random.default_rng(0)
    samples, costs = rng.normal(size=(8, 3)), rng.uniform(size=8)
    up = PIBB(covariance="adapt", learning_rate=0.5, min_std=1e-6, max_std=1e6)
    up.start(np.zeros(3), np.ones(3), 0)
    w = up.tell(samples, costs)
    np.testing.assert_allclose(up.mean, w @ samples)
    expected = 0.5 * np.eye(3) + 0.5 * (samples * w[:, None]).T @ samples
    np.testing.assert_allclose(up.cov, expected, atol=1e-12)
    decay = PIBB(covariance="decay", decay=0.8)
    decay.start(np.zeros(3), 2 * np.ones(3), 0)
    decay.tell(samples, costs)
    np.testing.assert_allclose(decay.cov, 0.64 * 4 * np.eye(3))
    # CEM: equal weights on the elite
    cem = CrossEntropy(n_elite=3)
    cem.start(np.zeros(3), np.ones(3), 0)
    w = cem.tell(samples, costs)
    elite = np.argsort(costs)[:3]
    np.testing.assert_allclose(cem.mean, samples[elite].mean(axis=0))
    assert set(np.flatnonzero(w)) == set(elite)


def test_covariance_bounds_keep_eigenvalues_in_range():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(4, 4))
    std0 = np.array([1.0, 2.0, 0.5, 3.0])
    bounded = bound_covariance(a @ a.T * 100, std0, 0.1, 2.0)
    scaled = bounded / np.outer(std0, std0)
    vals = np.linalg.eigvalsh(scaled)
    assert vals.min() >= 0.01 - 1e-12 and vals.max() <= 4.0 + 1e-12
    np.testing.assert_allclose(bounded, bounded.T)


def test_updater_argument_errors():
    with pytest.raises(ParameterError, match="method must be one of"):
        make_updater("pi2")
    with pytest.raises(ParameterError, match="covariance must be"):
        PIBB(covariance="full")
    with pytest.raises(ParameterError, match="invalid options for method 'pibb'"):
        make_updater("pibb", eliteness=3)
    with pytest.raises(ParameterError, match="min_std"):
        PIBB(min_std=2.0, max_std=1.0)


# ----------------------------------------------------------------------- improve
def test_pibb_reaches_the_viapoint_and_is_reproducible():
    dmp = viapoint_dmp()
    before = VIA.distances(*rollout_samples(PolicyParameters(dmp), dmp.weights_.T.ravel()[None]))
    best, hist = improve(dmp, VIA, n_updates=25, n_samples=10, sigma=200.0, seed=3)
    t, ys = rollout_samples(PolicyParameters(best), PolicyParameters(best).get_params()[None])
    after = VIA.distances(t, ys)[0]
    assert before[0] > 0.4 and after <= VIA.radius                   # 0.41 -> inside 0.1
    assert hist.costs.shape == (25, 10) and hist.means.shape == (26, 20)
    assert hist.covariances.shape == (26, 20, 20) and hist.mean_costs[-1] < 0.5 * hist.mean_costs[0]
    np.testing.assert_array_equal(hist.means[-1], PolicyParameters(best).get_params())
    assert np.all(np.linalg.eigvalsh(hist.covariances[-1]) > 0)
    _, again = improve(dmp, VIA, n_updates=25, n_samples=10, sigma=200.0, seed=3)
    np.testing.assert_array_equal(again.costs, hist.costs)
    _, other = improve(dmp, VIA, n_updates=2, n_samples=10, sigma=200.0, seed=4)
    assert not np.array_equal(other.costs, hist.costs[:2])
    np.testing.assert_array_equal(dmp.weights_, viapoint_dmp().weights_)   # input untouched


@pytest.mark.parametrize("method", ["cem", "cmaes"])
def test_other_updaters_lower_the_viapoint_cost(method):
    if method == "cmaes":
        pytest.importorskip("cma")
    _, hist = improve(viapoint_dmp(), VIA, method=method, n_updates=30, n_samples=10,
                      sigma=200.0, seed=0)
    assert hist.method == method and hist.mean_costs[-1] < 0.5 * hist.mean_costs[0]


def test_results_do_not_depend_on_the_executor():
    dmp = viapoint_dmp()
    _, serial = improve(dmp, VIA, n_updates=4, n_samples=9, sigma=100.0, seed=1)
    with ProcessPoolExecutor(2) as pool:
        _, pooled = improve(dmp, VIA, n_updates=4, n_samples=9, sigma=100.0, seed=1,
                            executor=pool)
    with ThreadPoolExecutor(2) as pool:
        _, threaded = improve(dmp, VIA, n_updates=4, n_samples=9, sigma=100.0, seed=1,
                              executor=pool)
    for other in (pooled, threaded):
        np.testing.assert_array_equal(other.costs, serial.costs)
        np.testing.assert_array_equal(other.means, serial.means)


class _FakeDaskClient:
    """The two calls of the dask.distributed Client interface that map_ordered uses."""

    def map(self, fn, items, pure=True):
        assert pure is False
        return [("future", fn(x)) for x in reversed(items)][::-1]

    def gather(self, futures):
        return [f[1] for f in futures]


def test_map_ordered_on_every_executor_kind():
    items = list(range(7))
    expected = [x * x for x in items]
    assert map_ordered(None, np.square, items) == expected
    assert map_ordered(_FakeDaskClient(), np.square, items) == expected
    with ThreadPoolExecutor(2) as pool:
        assert map_ordered(pool, np.square, items) == expected
    with pytest.raises(ParameterError, match="executor must be None"):
        improve(viapoint_dmp(), VIA, executor="pool")


class _FlakyCost:
    """Via-point cost that returns NaN / raises for some rollouts (picklable)."""

    def __call__(self, t, y):
        if y[40, 0] > 2.85:
            return float("nan")
        if y[40, 1] > 2.5:
            raise RuntimeError("simulator diverged")
        return VIA(t, y)


def test_failed_costs_are_recorded_worst_and_never_nan():
    with pytest.warns(CostFailureWarning, match="counts as the worst of its batch"):
        _, hist = improve(viapoint_dmp(), _FlakyCost(), n_updates=6, n_samples=10,
                             sigma=300.0, seed=0)
    assert hist.failures and {"update", "sample", "error"} <= set(hist.failures[0])
    errors = {f["error"] for f in hist.failures}
    assert any("nan" in e for e in errors) and any("simulator diverged" in e for e in errors)
    for f in hist.failures:
        if f["sample"] >= 0:
            assert np.isnan(hist.costs[f["update"], f["sample"]])
            # a failed sample got the smallest weight of its batch
            w = hist.weights[f["update"]]
            assert w[f["sample"]] == w.min()
    assert np.all(np.isfinite(hist.means)) and np.all(np.isfinite(hist.covariances))
    doc = json.loads(json.dumps(hist.to_dict(), allow_nan=False))     # strict JSON
    back = History.from_dict(doc)
    np.testing.assert_array_equal(back.costs, hist.costs)            # NaN <-> null
    np.testing.assert_array_equal(back.means, hist.means)


def test_a_cost_failing_everywhere_is_an_error():
    def broken(t, y):
        raise KeyError("no such sensor")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CostFailureWarning)
        with pytest.raises(ParameterError, match="failed on every rollout.*no such sensor"):
            improve(viapoint_dmp(), broken, n_updates=3, sigma=1.0, seed=0)


@pytest.mark.parametrize("kwargs, match", [
    ({"sigma": 0.0}, "sigma must be positive"),
    ({"sigma": -1.0}, "sigma must be positive"),
    ({"sigma": np.ones(3)}, r"sigma must be a scalar or have shape \(20,\)"),
    ({"n_samples": 1}, "n_samples must be an integer >= 2"),
    ({"n_updates": -1}, "n_updates must be an integer >= 0"),
    ({"seed": 1.5}, "seed must be an integer"),
    ({"method": "pi2"}, "method must be one of"),
])
def test_improve_argument_errors(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        improve(viapoint_dmp(), VIA, **kwargs)
    with pytest.raises(ParameterError, match="cost must be callable"):
        improve(viapoint_dmp(), 3.0)


def test_history_save_load(tmp_path):
    _, hist = improve(viapoint_dmp(), VIA, n_updates=2, n_samples=4, sigma=10.0, seed=0)
    path = hist.save(tmp_path / "h.json")
    back = History.load(path)
    assert back.method == "pibb" and back.settings["seed"] == 0
    np.testing.assert_array_equal(back.covariances, hist.covariances)
    with pytest.raises(SerializationError):
        History.from_dict({"format": "other"})


def test_learning_tau_and_a_modified_dmp_through_single_rollouts():
    # a cost on the duration only: learned tau converges to 0.8 s
    def duration_cost(t, y):
        return (t[-1] - 0.8) ** 2
    best, hist = improve(viapoint_dmp(), duration_cost, tau=True, n_updates=30, n_samples=8,
                         sigma=np.r_[np.full(20, 1e-6), 0.2], seed=0)
    assert abs(best.tau_ - 0.8) < 0.02 and hist.layout[-1]["name"] == "tau"
    # a ModifiedDMP goes through one rollout per sample; same values as set_params + rollout
    mod = ModifiedDMP(n_basis=10).fit(viapoint_dmp().rollout())
    view = PolicyParameters(mod)
    thetas = view.get_params() + np.random.default_rng(0).normal(scale=0.5, size=(3, view.size))
    t, ys = rollout_samples(view, thetas)
    np.testing.assert_array_equal(ys[1], view.with_params(thetas[1]).rollout().y)
    fresh = ModifiedDMP.from_dict(mod.to_dict())          # no caches carried over
    fresh.weights_ = np.ascontiguousarray(thetas[1].reshape(2, 10).T)
    np.testing.assert_allclose(ys[1], fresh.rollout().y, rtol=0, atol=1e-12)
    assert not np.allclose(ys[1], mod.rollout().y)
    values, errors = evaluate_costs(VIA, t, ys)
    assert errors == [None] * 3 and values.shape == (3,)


@settings(max_examples=40, deadline=None)
@given(costs=st.lists(st.floats(-1e6, 1e6), min_size=2, max_size=30),
       h=st.floats(0.1, 50.0))
def test_pibb_weights_property(costs, h):
    costs = np.array(costs)
    w = pibb_weights(costs, h)
    assert np.all(w > 0) and abs(w.sum() - 1.0) < 1e-12
    order = np.argsort(costs, kind="stable")
    assert np.all(np.diff(w[order]) <= 1e-15)                 # lower cost, larger weight
    if np.ptp(costs) > 0:
        assert w[np.argmin(costs)] / w[np.argmax(costs)] == pytest.approx(np.exp(h), rel=1e-9)


def test_limits_keep_the_learned_movement_feasible():
    from motorbase import Limits
    from motorbase.learning import InfeasibleMeanWarning, limit_violations
    # peak accelerations by finite differences of the rollouts (as Limits.check_batch and
    # rollout_batch(limits=) estimate them): demo 82, free PI-BB optimum 121
    lim = Limits(acceleration=110.0)
    dmp = viapoint_dmp()
    free, _ = improve(dmp, VIA, n_updates=40, n_samples=10, sigma=50.0, seed=0)
    best, hist = improve(dmp, VIA, n_updates=40, n_samples=10, sigma=50.0, seed=0, limits=lim)
    view = PolicyParameters(dmp)
    thetas = np.vstack([view.get_params(), PolicyParameters(free).get_params(),
                        PolicyParameters(best).get_params()])
    t, ys = rollout_samples(view, thetas)
    v_demo, v_free, v_best = limit_violations(lim, t, ys)
    factors, _ = lim.check_batch(ys, np.full(3, t[1] - t[0]))
    assert v_demo == 0 and v_free > 0 and factors[1] > 1.02            # the free optimum breaks it
    assert v_best == 0 and factors[2] <= 1 + 1e-6 and hist.mean_violations[-1] == 0
    d_demo, d_free, d_best = VIA.distances(t, ys)
    assert d_free <= VIA.radius and d_best < 0.8 * d_demo              # slower, but improving
    assert (hist.violations > 0).any() and hist.settings["limits"]["acceleration"] == 110.0
    back = History.from_dict(json.loads(json.dumps(hist.to_dict(), allow_nan=False)))
    np.testing.assert_array_equal(back.violations, hist.violations)
    with pytest.warns(InfeasibleMeanWarning, match="breaks the limits"):
        improve(dmp, VIA, n_updates=1, n_samples=4, sigma=1.0, seed=0,
                limits=Limits(velocity=1.0))                          # the demo needs 8.3/s
    with pytest.raises(ParameterError):
        improve(dmp, VIA, n_updates=1, limits="fast")
