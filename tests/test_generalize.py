"""Tests of statistical generalisation (motorbase.generalize; Ude et al. 2010, spec 1.4(e))."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import DMP, Trajectory
from motorbase.errors import MissingExtraError, NotFittedError, ParameterError, TrajectoryError
from motorbase.generalize import (
    BANDWIDTH_FACTORS,
    Generalizer,
    LocallyWeightedRegression,
    default_bandwidth,
    lwr_output_scale,
    normalize_examples,
)

GRID = np.c_[np.meshgrid(np.linspace(0.2, 0.6, 5), np.linspace(-0.2, 0.2, 5))[0].ravel(),
             np.meshgrid(np.linspace(0.2, 0.6, 5), np.linspace(-0.2, 0.2, 5))[1].ravel()]


def min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def duration_of(goal: np.ndarray) -> float:
    """Reaching time grows with distance (nonlinear in the query)."""
    return 0.6 + 0.8 * float(np.linalg.norm(goal))


def reach(goal: np.ndarray, dt: float = 0.005) -> Trajectory:
    """Minimum-jerk reach from the origin to ``goal`` (2-D)."""
    goal = np.asarray(goal, dtype=float)
    total = duration_of(goal)
    t = np.linspace(0.0, total, round(total / dt) + 1)
    s = (t / total)[:, None]
    return Trajectory(t, goal * min_jerk(s), goal * (30 * s**2 - 60 * s**3 + 30 * s**4) / total)


def true_path(goal: np.ndarray, n: int) -> np.ndarray:
    return np.asarray(goal) * min_jerk(np.linspace(0, 1, n))[:, None]


@pytest.fixture(scope="module")
def grid_demos() -> list[Trajectory]:
    return [reach(q) for q in GRID]


@pytest.fixture(scope="module")
def gpr(grid_demos) -> Generalizer:
    return Generalizer("gpr").fit(GRID, grid_demos)


def affine_examples(queries: np.ndarray, seed: int = 0):
    """Examples whose positions and duration are exactly affine in the query."""
    rng = np.random.default_rng(seed)
    m, n, steps = queries.shape[1], 2, 40
    slope, offset = rng.normal(size=(steps * n, m)), rng.normal(size=steps * n)
    dur_slope, dur_offset = rng.uniform(0.1, 0.3, m), 1.0
    examples = []
    for q in queries:
        y = (slope @ q + offset).reshape(steps, n)
        examples.append(Trajectory(np.linspace(0, dur_offset + dur_slope @ q, steps), y))
    return examples, (slope, offset, dur_slope, dur_offset)


# ------------------------------------------------------------------- LWR properties
@pytest.mark.parametrize("factor", [0.5, 1.0, 5.0, 100.0, None])
def test_lwr_reproduces_affine_outputs_for_any_bandwidth(factor):
    # None: the bandwidth chosen by leave-one-out
    examples, (slope, offset, dur_slope, dur_offset) = affine_examples(GRID)
    bandwidth = None if factor is None else factor * 0.1
    gen = Generalizer("lwr", n_samples=40, bandwidth=bandwidth).fit(GRID, examples)
    for q in np.random.default_rng(1).uniform([0.2, -0.2], [0.6, 0.2], (10, 2)):
        z = gen.predict_outputs(q)[0]
        expected = np.r_[slope @ q + offset, dur_offset + dur_slope @ q]
        assert np.max(np.abs(z - expected)) < 1e-6 * np.abs(expected).max()


def test_lwr_without_ridge_is_exact_even_for_a_narrow_kernel():
    examples, (slope, offset, dur_slope, dur_offset) = affine_examples(GRID)
    gen = Generalizer("lwr", n_samples=40, bandwidth=0.025, ridge=0.0).fit(GRID, examples)
    q = np.array([0.33, 0.07])
    expected = np.r_[slope @ q + offset, dur_offset + dur_slope @ q]
    assert np.max(np.abs(gen.predict_outputs(q)[0] - expected)) < 1e-8 * np.abs(expected).max()


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(1.0, 50.0))
def test_lwr_affine_property(seed, factor):
    """Affine outputs are reproduced up to the ridge's bias, and that bias has a closed form.

    For outputs exactly affine in q the weighted normal equations are solved by the true local
    coefficients ``b_c = [z_c(q), h * grad z_c]`` (per output c): ``X^T A Z = G b``. The ridge
    ``lam = ridge * trace(G)`` turns the solution into ``(G + lam I)^-1 G b``, so the prediction
    error is ``-lam e_0^T (G + lam I)^-1 b_c`` and (Cauchy-Schwarz)

        |err_c| <= lam * ||(G + lam I)^-1 e_0|| * ||b_c||,

    which for a kernel about one neighbour distance wide and random (non-grid) queries is far
    above 1e-5 |z| (seed=1094, factor=1: 3.9e-5 against 1e-5 * 3.08; cond(G) ~ 1.3e3). Plus
    rounding: ~1e2 eps cond(G + lam I) ||b_c|| (:func:`local_fit_error_bound`).
    """
    rng = np.random.default_rng(seed)
    queries = rng.uniform(-1, 1, (8, 2))
    examples, (slope, offset, dur_slope, dur_offset) = affine_examples(queries, seed)
    dist = np.linalg.norm(queries[:, None] - queries[None], axis=2) + np.diag(np.full(8, np.inf))
    bandwidth = factor * dist.min(axis=1).mean()
    ridge = 1e-8
    gen = Generalizer("lwr", n_samples=40, bandwidth=bandwidth, ridge=ridge).fit(queries, examples)
    q = rng.dirichlet(np.ones(8)) @ queries
    expected = np.r_[slope @ q + offset, dur_offset + dur_slope @ q]
    err = np.abs(gen.predict_outputs(q)[0] - expected)
    h = default_bandwidth(queries)                       # the local coordinates' scale
    coefficients = np.c_[expected, np.r_[slope, dur_slope[None]] * h]
    assert np.all(err <= local_fit_error_bound(queries, q, np.full(2, bandwidth), ridge, 1,
                                               coefficients))


def local_fit_error_bound(queries, q, sigma, ridge, degree, coefficients):
    """Bound on |LWR(q) - z(q)| per output for z a polynomial of degree <= ``degree``.

    ``coefficients`` (p, P): z's exact local coefficients in ``u = (q_k - q) / h``. The ridge
    bias is ``-lam e_0^T (G + lam I)^-1 b`` (see test_lwr_affine_property), bounded by
    ``lam ||(G + lam I)^-1 e_0|| ||b||``; the solve adds rounding ~ ``eps cond(G + lam I) ||b||``
    (1e2 eps as the constant; a kernel that sees too few examples makes G near-singular).
    """
    h = default_bandwidth(queries)
    d2 = (((queries - q) / sigma) ** 2).sum(axis=1)
    a = np.exp(-(d2 - d2.min()))
    u = (queries - q) / h
    cols = [np.ones(len(queries)), *u.T]
    if degree == 2:
        i, j = np.triu_indices(u.shape[1])
        cols += list((u[:, i] * u[:, j]).T)
    x = np.column_stack(cols)
    gram = x.T @ (a[:, None] * x)
    lam = ridge * np.trace(gram)
    regular = gram + lam * np.eye(x.shape[1])
    v = np.linalg.solve(regular, np.eye(x.shape[1])[0])
    factor = 1.01 * lam * np.linalg.norm(v) + 1e2 * np.finfo(float).eps * np.linalg.cond(regular)
    return factor * np.linalg.norm(coefficients, axis=1)


def test_lwr_failing_examples_of_issue_12():
    """The examples that broke the old bounds satisfy the derived ones."""
    test_lwr_affine_property.hypothesis.inner_test(1094, 1.0)
    test_lwr_degree_2_reproduces_quadratic_outputs.hypothesis.inner_test(0, None)


def wiggly(q: float) -> Trajectory:
    """A family that is not affine in the query."""
    t = np.linspace(0, 1.0 + 0.5 * q**2, 200)
    s = t / t[-1]
    y = np.c_[q * min_jerk(s) + 0.2 * np.sin(3 * np.pi * q * s) * np.sin(np.pi * s), s * q**2]
    return Trajectory(t, y)


@pytest.mark.parametrize("method", ["lwr", "gpr"])
def test_training_query_reproduces_its_example(method):
    queries = np.linspace(0.0, 1.0, 6)
    examples = [wiggly(q) for q in queries]
    kwargs = {"bandwidth": 0.02} if method == "lwr" else {}
    gen = Generalizer(method, n_samples=100, **kwargs).fit(queries, examples)
    for k in (1, 3, 5):
        pred = gen.predict_trajectory([queries[k]])
        ref = normalize_examples([examples[k]], 100)[0][0, :-1].reshape(-1, 2)
        span = np.ptp(ref, axis=0).max()
        assert np.sqrt(np.mean(np.sum((pred.y - ref) ** 2, axis=1))) < 1e-3 * span
        assert pred.duration == pytest.approx(examples[k].duration, rel=1e-3)


def quadratic_outputs(queries: np.ndarray, seed: int, p: int = 7) -> tuple[np.ndarray, object]:
    """Outputs (K, p) that are full quadratics in the 2-D query, and the function itself."""
    rng = np.random.default_rng(seed)
    c0, c1, c2 = rng.normal(size=p), rng.normal(size=(p, 2)), rng.normal(size=(p, 2, 2))

    def f(q):
        q = np.atleast_2d(q)
        return c0 + q @ c1.T + np.einsum("qi,pij,qj->qp", q, c2, q)

    def local_coefficients(q, h):
        """z's exact coefficients in u = (q_k - q) / h: [z, h grad z, h_l h_j c_lj (l <= j)]."""
        grad = c1 + np.einsum("pij,j->pi", c2 + np.swapaxes(c2, 1, 2), q)
        sym = c2 + np.swapaxes(c2, 1, 2) - c2 * np.eye(2)      # c_ll, and c_lj + c_jl (l < j)
        i, j = np.triu_indices(2)
        return np.c_[f(q)[0], grad * h, sym[:, i, j] * h[i] * h[j]]
    f.local_coefficients = local_coefficients
    return f(queries), f


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([1.0, 2.0, 5.0, None]))
def test_lwr_degree_2_reproduces_quadratic_outputs(seed, factor):
    # local quadratic: quadratics are reproduced up to the ridge's bias and the rounding of
    # the solve (local_fit_error_bound), both of which grow with the condition number of
    # X^T A X: wide kernels (large u^4 terms) and kernels that see fewer than 3 values per
    # dimension (leave-one-out can choose one: seed=0, factor=None picks sigma = (0.8, 0.025)
    # on the 0.1 grid, error 9.9e-6 -- the old claim "< 1e-9 relative without a ridge" failed)
    outputs, f = quadratic_outputs(GRID, seed)
    bandwidth = None if factor is None else factor * 0.1
    q = np.random.default_rng(seed).uniform([0.25, -0.15], [0.55, 0.15], (5, 2))
    h = default_bandwidth(GRID)
    for ridge in (0.0, 1e-8):
        model = LocallyWeightedRegression(bandwidth, ridge=ridge, degree=2).fit(GRID, outputs)
        err = np.abs(model.predict(q) - f(q))
        for row, qi in zip(err, q):
            assert np.all(row <= local_fit_error_bound(GRID, qi, model.bandwidth_, ridge, 2,
                                                       f.local_coefficients(qi, h)))
        if bandwidth is not None and bandwidth >= 0.1:  # sees >= 3 values per dimension:
            assert np.max(err) < 1e-5 * np.abs(f(q)).max()  # well conditioned, near exact
    # ... and the local linear model is not (the test is not vacuous)
    linear = LocallyWeightedRegression(bandwidth, degree=1).fit(GRID, outputs)
    assert np.max(np.abs(linear.predict(q) - f(q))) > 1e-3 * np.abs(f(q)).max()


def smooth_1d(q: np.ndarray) -> np.ndarray:
    return np.c_[np.sin(3 * q[:, 0]), np.cos(2 * q[:, 0]) + q[:, 0] ** 2, np.exp(q[:, 0])]


@pytest.mark.parametrize("degree", [1, 2])
def test_loo_bandwidth_beats_bad_fixed_bandwidths(degree):
    queries = np.linspace(0.0, 1.0, 12)[:, None]
    dense = np.linspace(0.0, 1.0, 201)[:, None]

    def error(model):
        return np.sqrt(np.mean((model.predict(dense) - smooth_1d(dense)) ** 2))
    chosen = LocallyWeightedRegression(degree=degree).fit(queries, smooth_1d(queries))
    h = default_bandwidth(queries)
    fixed = {c: error(LocallyWeightedRegression(c * h, degree=degree)
                      .fit(queries, smooth_1d(queries))) for c in BANDWIDTH_FACTORS}
    assert chosen.bandwidth_ / h in np.asarray(BANDWIDTH_FACTORS)
    assert error(chosen) < 0.1 * fixed[8.0]                     # far too wide: a global fit
    # close to the best factor of the grid in hindsight (measured 1.0x and 1.38x)
    assert error(chosen) <= 1.5 * min(fixed.values())
    if degree == 2:
        assert error(chosen) < 0.1 * fixed[0.25]                # far too narrow


def routes_example(seed: int = 3):
    """Outputs smooth along q_0, changing abruptly from row to row of q_1 (like routes)."""
    x, y = np.meshgrid(np.linspace(0, 1, 6), np.linspace(0, 1, 5))
    queries = np.c_[x.ravel(), y.ravel()]
    offsets = np.random.default_rng(seed).normal(size=(5, 3))

    def f(q):
        row = np.round(q[:, 1] * 4).astype(int)
        return np.c_[np.sin(2 * q[:, 0]) + offsets[row, 0], q[:, 0] ** 2 * offsets[row, 1],
                     offsets[row, 2] + 0.3 * q[:, 0]]
    return queries, f


def test_loo_bandwidth_is_narrow_across_abrupt_changes_only():
    queries, f = routes_example()
    held = [8, 15, 21]                                          # interior grid points
    train = np.delete(np.arange(len(queries)), held)
    chosen = LocallyWeightedRegression().fit(queries[train], f(queries[train]))
    factors = chosen.bandwidth_ / chosen.spacing_
    assert factors[1] == min(BANDWIDTH_FACTORS) and factors[0] >= 1.0
    spacing = LocallyWeightedRegression(chosen.spacing_).fit(queries[train], f(queries[train]))
    err = [np.abs(m.predict(queries[held]) - f(queries[held])).max() for m in (chosen, spacing)]
    assert err[0] < 0.1 * err[1]


def test_chosen_bandwidth_is_deterministic():
    queries, f = routes_example(seed=5)
    outputs = f(queries)
    first = LocallyWeightedRegression().fit(queries, outputs)
    again = LocallyWeightedRegression().fit(queries.copy(), outputs.copy())
    order = np.random.default_rng(0).permutation(len(queries))
    permuted = LocallyWeightedRegression().fit(queries[order], outputs[order])
    np.testing.assert_array_equal(first.bandwidth_, again.bandwidth_)
    np.testing.assert_array_equal(first.predict(queries), again.predict(queries))
    np.testing.assert_array_equal(first.bandwidth_, permuted.bandwidth_)
    assert first.cv_score_ == pytest.approx(permuted.cv_score_, rel=1e-9)


def test_loo_score_is_the_leave_one_out_error():
    # CV(sigma) from the K x K algebra equals refitting K times without each example
    queries, f = routes_example(seed=1)
    outputs = f(queries)
    scale = np.array([0.5, 2.0, 1.0])
    model = LocallyWeightedRegression(output_scale=scale).fit(queries, outputs)
    factors = np.array([1.41, 0.7])
    brute = [np.sum(((LocallyWeightedRegression(factors * model.spacing_)
                      .fit(np.delete(queries, k, 0), np.delete(outputs, k, 0))
                      .predict(queries[k:k + 1])[0] - outputs[k]) / scale) ** 2)
             for k in range(len(queries))]
    # the left-out fits keep the full set's reference spacing, which deleting one grid
    # point does not change here
    assert model.loo_scores(factors)[0] == pytest.approx(np.mean(brute), rel=1e-6)


def test_lwr_does_not_depend_on_the_query_units():
    # queries in mm instead of m: same chosen factors, same predictions (the local
    # coordinates are scaled by the spacing, the ridge is relative)
    queries, f = routes_example(seed=2)
    outputs = f(queries)
    metres = LocallyWeightedRegression(degree=2).fit(queries, outputs)
    millimetres = LocallyWeightedRegression(degree=2).fit(1e3 * queries, outputs)
    np.testing.assert_allclose(millimetres.bandwidth_, 1e3 * metres.bandwidth_, rtol=1e-12)
    q = np.random.default_rng(0).uniform(0, 1, (6, 2))
    np.testing.assert_allclose(millimetres.predict(1e3 * q), metres.predict(q), rtol=1e-9,
                               atol=1e-12)


def test_coordinate_descent_for_many_query_dimensions():
    # 3-D queries: the product grid is too large, coordinate descent is used
    rng = np.random.default_rng(2)
    queries = rng.uniform(-1, 1, (40, 3))
    outputs = np.c_[np.sin(2 * queries[:, 0]) + queries[:, 1], queries[:, 2] ** 2]
    model = LocallyWeightedRegression().fit(queries, outputs)
    assert np.all(np.isin(model.bandwidth_ / model.spacing_, BANDWIDTH_FACTORS))
    full = np.array(np.meshgrid(*[BANDWIDTH_FACTORS] * 3)).reshape(3, -1).T
    assert model.cv_score_ <= 1.05 * model.loo_scores(full).min()   # near the grid optimum
    assert model.cv_score_ < model.loo_scores(np.ones(3))[0]       # beats the spacing


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_lwr_output_scale_makes_the_criterion_a_relative_error(seed):
    rng = np.random.default_rng(seed)
    n_samples, n_dims = 20, 2
    outputs = np.c_[rng.normal(size=(4, n_samples * n_dims)), rng.uniform(1, 3, 4)]
    scale = lwr_output_scale(outputs, n_dims)
    delta = rng.normal(size=outputs.shape[1])
    positions = outputs[:, :-1].reshape(-1, n_dims)
    span = np.ptp(positions, axis=0).max()
    rmse = np.sqrt(np.mean(np.sum(delta[:-1].reshape(-1, n_dims) ** 2, axis=1)))
    expected = (rmse / span) ** 2 + (delta[-1] / outputs[:, -1].mean()) ** 2
    assert np.sum((delta / scale) ** 2) == pytest.approx(expected, rel=1e-12)


def test_default_bandwidth_is_grid_spacing():
    np.testing.assert_allclose(default_bandwidth(GRID), [0.1, 0.1])
    np.testing.assert_allclose(default_bandwidth(np.array([[0.0, 1.0], [0.5, 1.0]])), [0.5, 1.0])


# ------------------------------------------------------------- 5 x 5 reaching grid
@pytest.mark.parametrize("method", ["lwr", "gpr"])
def test_reaching_grid_generalises_inside_the_hull(method, grid_demos, gpr):
    gen = gpr if method == "gpr" else Generalizer("lwr").fit(GRID, grid_demos)
    goals = np.random.default_rng(7).uniform([0.2, -0.2], [0.6, 0.2], (15, 2))
    for goal in goals:
        pred = gen.predict_trajectory(goal)
        truth = true_path(goal, pred.n_steps)
        span = np.ptp(truth, axis=0).max()
        assert np.linalg.norm(pred.y[-1] - goal) < 0.01 * span
        assert np.sqrt(np.mean(np.sum((pred.y - truth) ** 2, axis=1))) < 0.02 * span
        assert pred.duration == pytest.approx(duration_of(goal), rel=0.02)


@pytest.mark.parametrize("method", ["lwr", "gpr"])
def test_predict_returns_a_dmp_reaching_the_goal(method, grid_demos, gpr):
    gen = gpr if method == "gpr" else Generalizer("lwr").fit(GRID, grid_demos)
    goal = np.array([0.47, 0.11])
    dmp = gen.predict(goal)
    assert isinstance(dmp, DMP)
    assert dmp.tau_ == pytest.approx(duration_of(goal), rel=0.02)
    out = dmp.rollout()
    truth = true_path(goal, out.n_steps)
    span = np.ptp(truth, axis=0).max()
    assert np.linalg.norm(out.y[-1] - goal) < 0.01 * span
    assert np.sqrt(np.mean(np.sum((out.y - truth) ** 2, axis=1))) < 0.02 * span


def test_examples_may_be_primitives(grid_demos):
    dmps = [DMP(n_basis=20, scaling="amplitude").fit(d) for d in grid_demos]
    gen = Generalizer("lwr").fit(GRID, dmps)
    pred = gen.predict_trajectory([0.45, 0.05])
    assert np.linalg.norm(pred.y[-1] - [0.45, 0.05]) < 1e-3


# ---------------------------------------------------------------- GP uncertainty
def test_gp_uncertainty_small_at_data_large_far_away(gpr):
    _, std_train, dur_std_train = gpr.predict_trajectory(GRID[12], return_std=True)
    _, std_far, dur_std_far = gpr.predict_trajectory([1.6, 1.0], return_std=True)
    assert std_train.shape == (100, 2)
    assert std_far.max() > 10 * std_train.max()
    assert dur_std_far > dur_std_train
    assert np.all(std_train[0] < 1e-3)          # all examples start at the origin


def test_lwr_gives_no_uncertainty(grid_demos):
    gen = Generalizer("lwr").fit(GRID, grid_demos)
    with pytest.raises(ParameterError, match="gpr"):
        gen.predict_trajectory([0.4, 0.0], return_std=True)


def test_gpr_without_scikit_learn_names_the_extra(monkeypatch, grid_demos):
    for name in [m for m in sys.modules if m == "sklearn" or m.startswith("sklearn.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "sklearn", None)
    with pytest.raises(MissingExtraError, match=r"motorbase\[learn\]"):
        Generalizer("gpr").fit(GRID, grid_demos)
    gen = Generalizer("lwr").fit(GRID, grid_demos)        # LWR needs only numpy
    assert gen.predict_trajectory([0.4, 0.0]).n_steps == 100


# ------------------------------------------------------------------------ errors
def test_bad_input(grid_demos):
    with pytest.raises(ParameterError, match="method"):
        Generalizer("knn")
    with pytest.raises(ParameterError, match="one query per example"):
        Generalizer().fit(GRID[:3], grid_demos[:4])
    with pytest.raises(ParameterError, match="finite"):
        Generalizer().fit(np.full((2, 2), np.nan), grid_demos[:2])
    with pytest.raises(NotFittedError):
        Generalizer().predict([0.1, 0.2])
    gen = Generalizer().fit(GRID, grid_demos)
    with pytest.raises(ParameterError, match=r"\(Q, 2\)"):
        gen.predict_outputs([0.1, 0.2, 0.3])
    with pytest.raises(TrajectoryError, match="same dimension"):
        Generalizer().fit([0.0, 1.0], [Trajectory([0, 1], [[0.0], [1.0]]),
                                       Trajectory([0, 1], [[0.0, 0], [1.0, 1]])])
    with pytest.raises(TrajectoryError, match="Trajectory or a fitted primitive"):
        Generalizer().fit([0.0], ["not a movement"])


@pytest.mark.parametrize("bandwidth", [0.0, -0.1, np.nan, np.inf, [0.1, -1.0], [0.1, np.nan],
                                       "wide"])
def test_bad_bandwidth_raises(bandwidth, grid_demos):
    with pytest.raises(ParameterError, match="bandwidth"):
        Generalizer("lwr", bandwidth=bandwidth).fit(GRID, grid_demos)
    with pytest.raises(ParameterError, match="bandwidth"):
        LocallyWeightedRegression(bandwidth)


def test_bad_lwr_settings_raise():
    for degree in (0, 3, 1.5, True):
        with pytest.raises(ParameterError, match="degree"):
            Generalizer("lwr", degree=degree)
        with pytest.raises(ParameterError, match="degree"):
            LocallyWeightedRegression(degree=degree)
    with pytest.raises(ParameterError, match="ridge"):
        LocallyWeightedRegression(ridge=np.nan)
    outputs, _ = quadratic_outputs(GRID, 0, p=3)
    with pytest.raises(ParameterError, match="output_scale"):
        LocallyWeightedRegression(output_scale=[1.0, -1.0, 1.0]).fit(GRID, outputs)
    with pytest.raises(ParameterError, match="finite"):
        LocallyWeightedRegression().fit(GRID, np.where(outputs > 1, np.nan, outputs))
    single = LocallyWeightedRegression(ridge=0.0).fit(GRID[:1], outputs[:1])
    with pytest.raises(ParameterError, match="singular"):
        single.predict(GRID[1:2])
