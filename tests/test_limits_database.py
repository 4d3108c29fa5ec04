"""Limits of the search database: derived defaults, the issue-11 defects at their cause, LASA.

Data no one here made: the LASA handwriting set (30 shapes x 7 demos, positions only, as the
issue's report used it). The full 900 shape-to-shape queries run in the ``lasa`` scenario
(``lasa_cross`` metrics) and ``benchmarks/bench_database.py``; CI runs a seeded subset.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motorbase import Limits
from motorbase.core.limits import DEFAULT_FACTOR
from motorbase.database import MotionStore, SearchIndex, build_index, min_jerk_join
from motorbase.database.synthesize import synthesize
from motorbase.datasets import minimum_jerk
from motorbase.errors import InfeasibleMovementError, ParameterError


def _issue_database():
    d = [minimum_jerk(y0=[0, 0], g=[.6 + .02 * i, .3 + .02 * i], duration=1.6, dt=.01)
         for i in range(5)]
    d += [minimum_jerk(y0=[3, 0], g=[3.5, .5 + .03 * i], duration=1.6, dt=.01) for i in range(5)]
    return d


def _peak_speed(trajs):
    return max(float(np.linalg.norm(tr.yd, axis=1).max()) for tr in trajs)


def test_issue_repro_one_node_paths_are_timed_by_distance():
    """Issue 11, item 1: two one-node partial paths, 0.08 s and 84 m/s before the fix."""
    demos = _issue_database()
    index = SearchIndex.build(demos)
    for limits in ("index", None):          # the cause is fixed without the limit check too
        traj, _, rep = synthesize(index, [0, 0], [3.5, .56], limits=limits)
        assert [len(p) for p in rep.partial_paths] == [1, 1]
        assert _peak_speed([traj]) <= 1.0 * _peak_speed(demos)   # 0.86 vs 0.93 m/s
        assert traj.duration > 5.0                                 # 3.5 m at the demos' pace
        np.testing.assert_allclose(traj.y[-1], [3.5, .56], atol=1e-9)
    assert rep.limit_check is None and rep.time_scale == 1.0


def _gap_paths():
    """A path that ends accelerating and one that starts decelerating far away (slow paths
    make the gap 12.9 s): issue 11, item 2."""
    def mj(y0, g, n):
        t = np.linspace(0, 2.0, n)
        s = t / 2.0
        return t, np.asarray(y0) + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5,
                                            np.subtract(g, y0))
    ta, xa = mj([0.0, 0.0], [1.0, 0.5], 21)
    tb, xb = mj([3.0, 1.0], [4.0, 1.5], 21)
    return [(ta[:7], xa[:7]), (tb[14:], xb[14:])]


@pytest.mark.parametrize("lam", [0.1, 1e4])
def test_issue_repro_long_gap_bridge_stays_in_the_region(lam):
    paths = _gap_paths()
    points = np.vstack([x for _, x in paths])
    lo, hi = points.min(axis=0), points.max(axis=0)
    plain = min_jerk_join(paths, lam=lam, dt=0.01)
    assert max(plain.timeline.gaps) > 12.0
    outside = (np.maximum(lo - plain.trajectory.y, plain.trajectory.y - hi) / (hi - lo)).max()
    assert outside > 0.1                   # the defect: 11 % (lam 0.1), 22 % (1e4) of the box
    box = Limits(lower=lo - 0.05 * (hi - lo), upper=hi + 0.05 * (hi - lo))
    joined = min_jerk_join(paths, lam=lam, dt=0.01, limits=box)
    y = joined.trajectory.y
    assert np.all(y >= box.lower) and np.all(y <= box.upper)
    assert joined.qp.n_bridge > 0
    assert joined.fidelity_rmse <= 2 * plain.fidelity_rmse + 0.01 * (hi - lo).max()


def test_min_jerk_join_time_reparametrisation_and_refusal():
    paths = _gap_paths()
    plain = min_jerk_join(paths, dt=0.01)
    v = np.abs(plain.trajectory.yd).max(axis=0)
    lim = Limits(velocity=v / 2)
    out = min_jerk_join(paths, dt=0.01, limits=lim)
    assert lim.check(out.trajectory).ok
    assert out.trajectory.meta["time_scale"] >= 2.0
    assert out.trajectory.dt == pytest.approx(0.01)
    np.testing.assert_allclose(out.trajectory.y[[0, -1]], plain.trajectory.y[[0, -1]])
    with pytest.raises(InfeasibleMovementError) as err:
        min_jerk_join(paths, dt=0.01, limits=lim, policy="raise")
    assert err.value.limit == "velocity"
    with pytest.raises(InfeasibleMovementError) as err:    # the goal itself is outside
        min_jerk_join(paths, dt=0.01, goal=[9.0, 9.0], limits=Limits(upper=[5.0, 5.0]))
    assert err.value.limit == "workspace"


def test_index_limits_round_trip_and_synthesize_defaults(tmp_path):
    demos = _issue_database()
    with MotionStore(tmp_path / "m.db") as store:
        store.add_clips(demos)
        build_index(store, limit_factor=1.2, limit_margin=0.2)
        index = SearchIndex.from_store(store)
    derived = Limits.from_demonstrations(demos, factor=1.2, margin=0.2)
    assert index.limits == derived
    assert index.limits.speed == pytest.approx(1.2 * _peak_speed(demos))
    assert SearchIndex.build(demos).limits == Limits.from_demonstrations(demos)
    start, goal = [0, 0], [3.5, .56]
    traj, _, rep = synthesize(index, start, goal)
    assert rep.limit_check["ok"] and index.limits.check(traj).ok
    slow = Limits(speed=0.1)
    traj2, _, rep2 = synthesize(index, start, goal, limits=slow)
    assert slow.check(traj2).ok and rep2.time_scale > 1.0
    with pytest.raises(InfeasibleMovementError):
        synthesize(index, start, goal, limits=slow, policy="raise")
    with pytest.raises(InfeasibleMovementError) as err:      # goal beyond the demos' box
        synthesize(index, start, [3.5, 5.0])
    assert err.value.limit == "workspace"
    assert synthesize(index, start, [3.5, 5.0], limits=None)[0].y[-1, 1] == pytest.approx(5.0)
    fine = synthesize(index, start, goal, dt=0.002)[0]
    assert fine.dt == pytest.approx(0.002)
    with pytest.raises(ParameterError, match="limits"):
        synthesize(index, start, goal, limits="demos")


def _random_clip(rng, duration):
    y0 = rng.uniform(-1, 1, 2)
    g = y0 + rng.uniform(-1, 1, 2)
    return minimum_jerk(y0=y0, g=g, duration=duration, dt=0.02)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_clips=st.integers(3, 7), steps=st.integers(25, 100),
       query=st.lists(st.floats(-1.5, 1.5), min_size=4, max_size=4))
def test_property_synthesis_respects_the_derived_limits_or_refuses(seed, n_clips, steps, query):
    """Random minimum-jerk databases, random start/goal: within limits, or an explicit no."""
    rng = np.random.default_rng(seed)
    index = SearchIndex.build([_random_clip(rng, 0.02 * steps) for _ in range(n_clips)])
    try:
        traj, _, rep = synthesize(index, query[:2], query[2:])
    except InfeasibleMovementError as err:
        assert err.limit == "workspace"       # only a position cannot be time-scaled
        lo, hi = np.asarray(index.limits.lower), np.asarray(index.limits.upper)
        ends = np.asarray(query).reshape(2, 2)
        # an end outside the box, or the jerk-minimal join overshooting it even with its gaps
        # bridged inside (known: a random batch found seed=415, n_clips=4, steps=89 leaving the
        # box by 0.011 between inside ends) -- refused by name, never emitted
        assert (not np.all((ends >= lo) & (ends <= hi))) or "joined movement" in str(err)
        return
    assert index.limits.check(traj).ok
    assert rep.limit_check["ok"]
    np.testing.assert_allclose(traj.y[[0, -1]], np.reshape(query, (2, 2)), atol=1e-9)


@pytest.fixture(scope="module")
def lasa_index():
    lasa = pytest.importorskip("motorbase.datasets.lasa")
    try:
        shapes = lasa.load_all()
    except Exception as exc:       # pragma: no cover - data extra missing
        pytest.skip(f"LASA data unavailable: {exc}")
    from motorbase.scenarios._lasa_cross import build_lasa_index

    index, demo_speed = build_lasa_index(shapes)        # positions only, dt = 0.01 s
    return index, shapes, demo_speed


def test_lasa_issue_pairs(lasa_index):
    """Multi_Models_3 -> Multi_Models_2 ran at 75 mm/s in 0.07 s (the demos: 71 mm/s peak,
    Multi_Models far slower); RShape -> Saeghe raised 'use a smaller dt'."""
    index, shapes, _ = lasa_index
    for a, b in (("Multi_Models_3", "Multi_Models_2"), ("RShape", "Saeghe")):
        traj, _, rep = synthesize(index, shapes[a][1].y[0], shapes[b][1].y[0])
        assert index.limits.check(traj).ok and rep.limit_check["ok"]
        demo_speed = _peak_speed(shapes[a] + shapes[b])
        assert _peak_speed([traj]) <= DEFAULT_FACTOR * demo_speed


def test_lasa_cross_shape_subset(lasa_index):
    """A seeded subset of the 30 x 30 start -> start queries (demo 0 of A -> demo 1 of B)."""
    from motorbase.scenarios._lasa_cross import lasa_cross

    index, shapes, demo_speed = lasa_index
    res = lasa_cross(index, shapes, demo_speed, n_pairs=40, seed=11)
    assert res["n_queries"] == 40
    assert res["answered"] + res["refused_infeasible"] + res["refused_search"] == 40
    assert res["answered_beyond_limits"] == 0
    assert res["max_speed_ratio"] <= DEFAULT_FACTOR + 1e-6   # x the demos' peak speed
    assert res["answered"] >= 36


def test_cli_db_search_applies_the_index_limits(tmp_path):
    from typer.testing import CliRunner

    from motorbase import cli

    with MotionStore(tmp_path / "m.db") as store:
        store.add_clips(_issue_database())
        build_index(store)
    runner = CliRunner()

    def search(*extra):
        return runner.invoke(cli.app, ["db", "search", "--db", str(tmp_path / "m.db"),
                                       "--start", "0,0", "-o", str(tmp_path / "new.csv"),
                                       *extra])

    ok = search("--goal", "3.5,0.56")
    assert ok.exit_code == 0 and "limits: within" in ok.output
    out = search("--goal", "3.5,5")
    assert out.exit_code == 2 and "workspace" in out.output
    assert search("--goal", "3.5,5", "--no-limits").exit_code == 0
