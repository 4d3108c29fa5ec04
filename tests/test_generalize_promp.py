"""Generalizer(method="promp"): a contextual ProMP conditioned on the task query -- exact for
movements linear in the query, trained on the database's synthesized series."""

import numpy as np
import pytest

from motorbase import ProMP, Trajectory
from motorbase.database.join import min_jerk_join
from motorbase.database.search import SearchIndex
from motorbase.database.synthesize import synthesize
from motorbase.errors import ParameterError
from motorbase.generalize import Generalizer


def test_linear_in_the_query_is_predicted_exactly_with_uncertainty():
    m, n = 100, 12
    s = np.linspace(0, 1, m)
    phi = ProMP(n_basis=n).basis_functions(s)[0]
    rng = np.random.default_rng(0)
    a, b, c = (rng.normal(size=(n, 2)) for _ in range(3))

    def movement(q):                                      # in the basis span, linear in q
        y = phi @ (a + q[0] * b + q[1] * c)
        return Trajectory(s * (1.0 + 0.3 * q[0]), y)

    queries = rng.uniform(-1, 1, size=(9, 2))
    gen = Generalizer("promp", promp_basis=n).fit(queries, [movement(q) for q in queries])
    new = np.array([0.3, -0.7])
    pred, std, dur_std = gen.predict_trajectory(new, return_std=True)
    truth = movement(new)
    np.testing.assert_allclose(pred.y, truth.y, atol=1e-6)
    assert pred.duration == pytest.approx(truth.duration, rel=1e-9)
    assert std.max() < 1e-5 and dur_std < 1e-6        # the linear model explains everything


def _via_demo(points, duration=1.0, dt=0.01) -> Trajectory:
    pts = np.asarray(points, dtype=float)
    return min_jerk_join([(np.linspace(0, duration, len(pts)), pts)], dt=dt, lam=np.inf).trajectory


def test_trained_on_synthesized_series_predicts_a_new_synthesis():
    demos = [_via_demo([[0, y], [0.5, y + 0.5], [1, y]]) for y in np.linspace(-1, 1, 5)]
    index = SearchIndex.build(demos)
    queries = np.linspace(-0.9, 0.9, 7)
    series = [synthesize(index, [0, q], [1, q])[0] for q in queries]   # database output
    gen = Generalizer("promp").fit(queries, series)
    truth = synthesize(index, [0, 0.45], [1, 0.45])[0]
    pred, std, _ = gen.predict_trajectory([0.45], return_std=True)
    assert std.shape == pred.y.shape and np.all(std >= 0)
    s = np.linspace(0, 1, pred.n_steps)
    ref = np.column_stack([np.interp(s * truth.duration, truth.t - truth.t[0], truth.y[:, d])
                           for d in range(2)])
    rmse = np.sqrt(np.mean(np.sum((pred.y - ref) ** 2, axis=1)))
    assert rmse < 0.02 * np.ptp(truth.y, axis=0).max()
    lwr = Generalizer("lwr").fit(queries, series).predict_trajectory([0.45])
    assert rmse < 1.5 * np.sqrt(np.mean(np.sum((lwr.y - ref) ** 2, axis=1))) + 1e-3
    dmp = gen.predict([0.45])                               # a DMP encoding the prediction
    assert np.abs(dmp.rollout().y[-1] - pred.y[-1]).max() < 0.01


def test_promp_method_needs_two_varied_examples():
    t = np.linspace(0, 1, 50)
    demo = Trajectory(t, np.c_[t, t])
    with pytest.raises(ParameterError, match="at least 2"):
        Generalizer("promp").fit([[0.0]], [demo])
    with pytest.raises(ParameterError, match="span the query space"):
        Generalizer("promp").fit([[1.0], [1.0]], [demo, demo])
    with pytest.raises(ParameterError, match="promp_basis"):
        Generalizer("promp", promp_basis=1)
