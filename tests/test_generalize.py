"""Tests of statistical generalisation (motorbase.generalize; Ude et al. 2010, spec 1.4(e))."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase import DMP, Trajectory
from motorbase.errors import MissingExtraError, NotFittedError, ParameterError, TrajectoryError
from motorbase.generalize import Generalizer, default_bandwidth, normalize_examples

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
@pytest.mark.parametrize("factor", [0.5, 1.0, 5.0, 100.0])
def test_lwr_reproduces_affine_outputs_for_any_bandwidth(factor):
    examples, (slope, offset, dur_slope, dur_offset) = affine_examples(GRID)
    gen = Generalizer("lwr", n_samples=40, bandwidth=factor * 0.1).fit(GRID, examples)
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
    # exact whenever m + 1 examples weigh much more than the ridge: kernels at least as
    # wide as the (full-space) nearest-neighbour distance, queries inside the examples' hull
    rng = np.random.default_rng(seed)
    queries = rng.uniform(-1, 1, (8, 2))
    examples, (slope, offset, dur_slope, dur_offset) = affine_examples(queries, seed)
    dist = np.linalg.norm(queries[:, None] - queries[None], axis=2) + np.diag(np.full(8, np.inf))
    bandwidth = factor * dist.min(axis=1).mean()
    gen = Generalizer("lwr", n_samples=40, bandwidth=bandwidth).fit(queries, examples)
    q = rng.dirichlet(np.ones(8)) @ queries
    expected = np.r_[slope @ q + offset, dur_offset + dur_slope @ q]
    assert np.max(np.abs(gen.predict_outputs(q)[0] - expected)) < 1e-5 * np.abs(expected).max()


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
