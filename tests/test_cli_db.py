"""The ``motorbase db`` commands: import -> build -> info -> search / generalize, and bad input."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

pytest.importorskip("typer")
from typer.testing import CliRunner

from motorbase import Trajectory, cli, load_primitive
from motorbase.database import MotionStore, SearchIndex
from motorbase.database.synthesize import synthesize
from motorbase.datasets import minimum_jerk
from motorbase.generalize import Generalizer
from motorbase.scenarios import discovery

runner = CliRunner()


def invoke(*args):
    return runner.invoke(cli.app, [str(a) for a in args])


def assert_error(res, expected: str) -> None:
    """Exit code 2, one red ``error:`` line on stderr naming the problem, no traceback."""
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), res.stderr
    assert expected in lines[0], lines[0]
    assert "Traceback" not in res.output


@pytest.fixture(scope="module")
def reaching(tmp_path_factory):
    """The small discovery set (10 planar reaches through a hub, m) as CSV and NPZ files."""
    folder = tmp_path_factory.mktemp("reaching")
    demos = discovery.make_demonstrations(discovery.SMALL_CONFIG)[0]
    files = []
    for k, demo in enumerate(demos):
        path = folder / (f"demo{k}.csv" if k % 2 else f"demo{k}.npz")
        if k % 2:
            demo.to_csv(path)
        else:
            demo.to_npz(path)
        files.append(path)
    return files, demos


@pytest.fixture(scope="module")
def built(reaching, tmp_path_factory):
    files, demos = reaching
    db = tmp_path_factory.mktemp("store") / "reach.db"
    res = invoke("db", "import", *files, "--db", db)
    assert res.exit_code == 0, res.output
    assert f"imported {len(files)} clip(s)" in res.stdout
    res = invoke("db", "build", "--db", db, "--epsilon", 0.01)
    assert res.exit_code == 0, res.output
    return db, demos


def test_import_keeps_every_clip_bit_exact(built):
    db, demos = built
    with MotionStore(db, readonly=True) as store:
        assert store.count_clips() == len(demos)
        infos = store.clips()
        for info, demo in zip(infos, demos):
            clip = store.get_clip(info.id)
            np.testing.assert_allclose(clip.y, demo.y, rtol=1e-12, atol=1e-12)  # CSV: 17 digits
            assert info.kind == "demonstration" and info.query is None
        assert store.indexes() == ["default"]


def test_info_lists_clips_and_index_parameters(built):
    db, demos = built
    res = invoke("db", "info", "--db", db)
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert "clips" in out and str(len(demos)) in out and f"{sum(d.n_steps for d in demos):,}" in out
    assert "default" in out and "split=pca" in out and "epsilon=0.01" in out and "dt=0.01" in out


def test_build_mixed_spread_default_value_and_spec_rule(built, tmp_path):
    # default: the mixed-node rule at SUGGESTED_MIXED_SPREAD; --spec-rule: the spec's only,
    # which gives a tree with fewer nodes on the same clips (the rule only adds splits)
    from motorbase.database import SUGGESTED_MIXED_SPREAD

    db = tmp_path / "copy.db"
    shutil.copyfile(built[0], db)     # the module's store keeps its single index
    res = invoke("db", "build", "--db", db, "--name", "spec", "--spec-rule")
    assert res.exit_code == 0, res.output
    res = invoke("db", "build", "--db", db, "--name", "wide", "--mixed-spread", 0.5)
    assert res.exit_code == 0, res.output
    with MotionStore(db, readonly=True) as store:
        default, spec = store.load_index("default"), store.load_index("spec")
        wide = store.load_index("wide")
    assert default.tree.params["mixed_spread"] == SUGGESTED_MIXED_SPREAD
    assert spec.tree.params["mixed_spread"] is None
    assert wide.tree.params["mixed_spread"] == 0.5
    assert spec.tree.n_nodes <= wide.tree.n_nodes <= default.tree.n_nodes
    assert spec.tree.n_nodes < default.tree.n_nodes
    out = invoke("db", "info", "--db", db).stdout
    assert f"mixed_spread={SUGGESTED_MIXED_SPREAD:g}" in out and "mixed_spread=0.5" in out


def test_search_between_demonstrated_points_matches_the_api(built, tmp_path):
    db, demos = built
    demo = demos[3]
    start, goal = demo.y[0], demo.y[-1]
    vec = lambda v: ",".join(repr(float(x)) for x in v)
    res = invoke("db", "search", "--db", db, f"--start={vec(start)}", f"--goal={vec(goal)}",
                 "-o", tmp_path / "new.csv", "--dmp", tmp_path / "new.json",
                 "--report", tmp_path / "report.json")
    assert res.exit_code == 0, res.output
    for words in ("levels: target", "partial path", "jerk: peak", "goal error"):
        assert words in res.stdout
    out = Trajectory.from_csv(tmp_path / "new.csv")
    with MotionStore(db, readonly=True) as store:
        expected, _, report = synthesize(SearchIndex.from_store(store), start, goal)
    np.testing.assert_allclose(out.y, expected.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out.y[0], start, atol=1e-12)
    np.testing.assert_allclose(out.y[-1], goal, atol=1e-12)
    # the only way between the obstacles is the hub every demonstration passes through
    assert not discovery.collides(out.y)
    assert np.min(np.linalg.norm(out.y - discovery.HUB.mean(axis=0), axis=1)) < 0.08
    dmp = load_primitive(tmp_path / "new.json")
    np.testing.assert_allclose(dmp.rollout().y[-1], goal, atol=1e-3)
    saved = json.loads((tmp_path / "report.json").read_text())
    assert saved["n_partial_paths"] == report.n_partial_paths
    assert saved["levels_searched"] == report.levels_searched


def test_search_finds_a_new_movement_between_two_demonstrations(built, tmp_path):
    db, demos = built
    start, goal = demos[0].y[0], demos[1].y[-1]          # demo 0's start, demo 1's goal
    res = invoke("db", "search", "--db", db, "--start", ",".join(map(str, start)),
                 f"--goal={goal[0]},{goal[1]}", "--level", 6, "-o", tmp_path / "new.npz")
    assert res.exit_code == 0, res.output
    out = Trajectory.from_npz(tmp_path / "new.npz")
    np.testing.assert_allclose(out.y[[0, -1]], [start, goal], atol=1e-9)
    np.testing.assert_allclose(out.yd[[0, -1]], 0.0, atol=1e-9)
    assert not discovery.collides(out.y)


@pytest.fixture(scope="module")
def goal_series(tmp_path_factory):
    """Minimum-jerk reaches from the origin to a 4 x 4 grid of goals; query = goal (m)."""
    folder = tmp_path_factory.mktemp("series")
    db = folder / "series.db"
    goals = np.array([[x, y] for x in np.linspace(0.2, 0.5, 4) for y in np.linspace(-0.2, 0.1, 4)])
    for k, g in enumerate(goals):
        path = folder / f"reach{k}.csv"
        minimum_jerk([0.0, 0.0], g, 1.0, 0.01).to_csv(path)
        res = invoke("db", "import", path, "--db", db, f"--query={g[0]},{g[1]}",
                     "--label", "series=1", "--kind", "reach")
        assert res.exit_code == 0, res.output
    return db, goals


def test_import_stores_query_labels_and_kind(goal_series):
    db, goals = goal_series
    with MotionStore(db, readonly=True) as store:
        infos = store.clips()
    assert [i.kind for i in infos] == ["reach"] * len(goals)
    np.testing.assert_allclose([i.query for i in infos], goals)
    assert all(i.labels == {"series": 1} for i in infos)


@pytest.mark.filterwarnings("ignore::UserWarning")      # sklearn's optimiser notes
@pytest.mark.parametrize("method", ["lwr", "gpr"])
def test_generalize_predicts_a_held_in_query(goal_series, tmp_path, method):
    if method == "gpr":
        pytest.importorskip("sklearn")
    db, goals = goal_series
    query = np.array([0.33, -0.07])                      # inside the grid, not on it
    res = invoke("db", "generalize", "--db", db, f"--query={query[0]},{query[1]}",
                 "--method", method, "-o", tmp_path / "g.csv", "--dmp", tmp_path / "g.json")
    assert res.exit_code == 0, res.output
    assert f"over {len(goals)} examples" in res.stdout and "warning" not in res.stderr
    out = Trajectory.from_csv(tmp_path / "g.csv")
    truth = minimum_jerk([0.0, 0.0], query, 1.0, 0.01)
    np.testing.assert_allclose(out.y[-1], query, atol=2e-3 * np.ptp(goals))
    s = np.linspace(0, 1, 100)
    ours = np.column_stack([np.interp(s * out.duration, out.t, out.y[:, d]) for d in range(2)])
    rmse = np.sqrt(np.mean(np.sum((ours - truth.y[:: (truth.n_steps - 1) // 99][:100]) ** 2,
                                  axis=1)))
    assert rmse < 0.02 * np.ptp(truth.y, axis=0).max()
    with MotionStore(db, readonly=True) as store:
        trajs = store.get_clips([c.id for c in store.clips()])
    api = Generalizer(method).fit(goals, trajs).predict_trajectory(query)
    np.testing.assert_allclose(out.y, api.y, rtol=0, atol=1e-12)
    assert load_primitive(tmp_path / "g.json").n_dims_ == 2


def test_generalize_warns_outside_the_demonstrated_range(goal_series, tmp_path):
    db, _ = goal_series
    res = invoke("db", "generalize", "--db", db, "--query", "0.9,0.0", "--method", "lwr",
                 "-o", tmp_path / "far.csv")
    assert res.exit_code == 0 and "outside the demonstrated range" in res.stderr


# ------------------------------------------------------------------ bad input
def test_missing_store_is_an_error_and_not_created(tmp_path):
    db = tmp_path / "nope.db"
    for args in (("build",), ("info",), ("search", "--start", "0,0", "--goal", "1,1", "-o",
                                          tmp_path / "x.csv"),
                 ("generalize", "--query", "1,2", "-o", tmp_path / "x.csv")):
        res = invoke("db", *args, "--db", db)
        assert_error(res, "no motion store")
        assert not db.exists()


def test_unknown_index_and_bad_queries(built, tmp_path):
    db, _ = built
    out = tmp_path / "x.csv"
    assert_error(invoke("db", "search", "--db", db, "--index", "nope", "--start", "0,0",
                        "--goal", "1,1", "-o", out), "no index named 'nope'")
    assert_error(invoke("db", "search", "--db", db, "--start", "0,0,0", "--goal", "1,1",
                        "-o", out), "position (2,)")
    assert_error(invoke("db", "search", "--db", db, "--start", "0,a", "--goal", "1,1",
                        "-o", out), "comma-separated numbers")
    assert_error(invoke("db", "search", "--db", db, "--start", "0,0", "--goal", "1,1",
                        "-o", tmp_path / "x.txt"), ".csv or .npz")
    assert_error(invoke("db", "generalize", "--db", db, "--query", "1,2", "-o", out),
                 "carry a task query")
    assert_error(invoke("db", "build", "--db", db, "--split", "nope", "--force"),
                 "split must be one of")
    assert not out.exists()


def test_query_of_the_wrong_size(goal_series, tmp_path):
    db, _ = goal_series
    assert_error(invoke("db", "generalize", "--db", db, "--query", "0.3", "-o",
                        tmp_path / "g.csv"), "--query has 1 values")


def _snapshot(db):
    with MotionStore(db, readonly=True) as store:
        return [(c.id, c.name, c.n_steps) for c in store.clips()], store.count_frames()


def test_nan_file_leaves_the_store_unchanged(built, reaching, tmp_path):
    db, _ = built
    files, _ = reaching
    bad = tmp_path / "bad.csv"
    t = np.arange(10) * 0.1
    rows = [f"{a},{a},{'nan' if k == 4 else a}" for k, a in enumerate(t.tolist())]
    bad.write_text("t,x,y\n" + "\n".join(rows) + "\n")
    before = _snapshot(db)
    assert_error(invoke("db", "import", files[0], bad, "--db", db), "line 6, column 'y'")
    assert _snapshot(db) == before
    assert_error(invoke("db", "import", files[0], tmp_path / "missing.npz", "--db", db),
                 "missing.npz")
    assert_error(invoke("db", "import", tmp_path / "notes.txt", "--db", db), "unknown file type")
    assert _snapshot(db) == before
    fresh = tmp_path / "fresh.db"                      # a failed first import creates nothing
    assert_error(invoke("db", "import", files[0], bad, "--db", fresh), "not finite")
    assert not fresh.exists()


def test_write_failing_half_way_rolls_the_import_back(built, reaching, monkeypatch):
    """A crash after some clips were written (here: after 2 of 4) leaves no partial import."""
    from motorbase.database._backends import SQLiteBackend
    from motorbase.errors import SerializationError

    db, _ = built
    files, _ = reaching
    original, calls = SQLiteBackend.insert_clips, []

    def failing(self, clips, frames):
        calls.append(original(self, clips[:2], frames[:2]))   # two clips are written ...
        raise SerializationError("disk full (simulated)")     # ... then the disk is full

    before = _snapshot(db)
    monkeypatch.setattr(SQLiteBackend, "insert_clips", failing)
    assert_error(invoke("db", "import", *files[:4], "--db", db, "--force"), "disk full")
    assert len(calls) == 1 and len(calls[0]) == 2
    monkeypatch.undo()
    assert _snapshot(db) == before


def test_not_a_store(reaching, tmp_path):
    files, _ = reaching
    assert_error(invoke("db", "info", "--db", files[0]), "not a motorbase store")


def test_reader_options(reaching, tmp_path):
    files, _ = reaching
    db = tmp_path / "opt.db"
    res = invoke("db", "import", files[1], "--db", db, "--option", "units=mm")   # a CSV
    assert res.exit_code == 0, res.output
    with MotionStore(db, readonly=True) as store:
        assert [c.units for c in store.clips()] == ["mm"]
    assert_error(invoke("db", "import", files[0], "--db", db, "--option", "units=mm"),
                 "does not take the option")                                      # an NPZ
    assert_error(invoke("db", "import", files[1], "--db", db, "--label", "nokey"),
                 "KEY=VALUE")
