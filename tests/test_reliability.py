"""Issue 12: every "Found" item of the reliability issue, one test each (all failed on 0.1.0).

No lost files, no raw tracebacks, no silent wrong results: bad input gives one
``motorbase.errors`` exception (CLI: exit code 2 and one ``error:`` line) naming the argument,
the file and the fix. The broad generated-input checks are in ``tests/test_fuzz.py``.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from motorbase import DMP, Trajectory, load_primitive
from motorbase.cli import app
from motorbase.errors import (DatasetError, MotorbaseError, ParameterError, SerializationError,
                              TrajectoryError)

from conftest import make_demo

SRC = Path(__file__).resolve().parent.parent / "src"


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def one_line_error(res, expected: str = "") -> str:
    """Exit code 2, exactly one ``error:`` line on stderr (no traceback) containing ``expected``."""
    assert res.exit_code == 2, (res.exit_code, res.output)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), res.stderr
    assert "Traceback" not in res.output
    assert expected in lines[0], lines[0]
    return lines[0]


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def demo_csv(tmp_path) -> Path:
    path = tmp_path / "demo.csv"
    make_demo(n_dims=2, n_steps=201).to_csv(path)
    return path


@pytest.fixture
def prim_json(tmp_path, demo_csv) -> Path:
    path = tmp_path / "prim.json"
    DMP(n_basis=15).fit(Trajectory.from_csv(demo_csv)).save(path)
    return path


# ------------------------------------------------------ data loss, silent wrong results
def test_fit_refuses_to_overwrite_its_input(demo_csv):
    before = digest(demo_csv)
    one_line_error(invoke("fit", demo_csv, "-o", demo_csv), "")
    assert digest(demo_csv) == before                     # the recording is untouched


def test_fit_refuses_json_under_an_npz_name(tmp_path, demo_csv):
    make_demo(n_dims=2, n_steps=201).to_npz(tmp_path / "ok.npz")
    one_line_error(invoke("fit", tmp_path / "ok.npz", "-o", tmp_path / "copy.npz"), ".json")
    assert not (tmp_path / "copy.npz").exists()


def test_rollout_goal_with_an_empty_entry_is_an_error(tmp_path, prim_json):
    one_line_error(invoke("rollout", prim_json, "--goal=1,,2", "-o", tmp_path / "o.csv"),
                   "empty entry")
    assert not (tmp_path / "o.csv").exists()


def test_one_csv_rule_for_trajectories_importers_and_streams(tmp_path):
    """Headerless t + 3 values: time is the first column for all three readers."""
    from motorbase.datasets.importers import read_csv
    from motorbase.recognition.cli_support import read_stream

    t = 0.01 * np.arange(20)
    values = np.c_[np.sin(t), np.cos(t), t**2]
    path = tmp_path / "s.csv"
    path.write_text("\n".join(",".join(repr(float(v)) for v in row)
                              for row in np.c_[t, values]) + "\n")
    stream_t, stream_y = read_stream(path)
    for traj in (Trajectory.from_csv(path), read_csv(path)):
        np.testing.assert_array_equal(traj.t, t)
        np.testing.assert_array_equal(traj.y, values)
    np.testing.assert_array_equal(stream_t, t)
    np.testing.assert_array_equal(stream_y, values)
    # a header naming time in another column: the same column for all three
    path.write_text("a,time,b\n" + "\n".join(f"{v[0]!r},{ti!r},{v[1]!r}"
                                            for ti, v in zip(t.tolist(), values.tolist())))
    for got in (Trajectory.from_csv(path).t, read_csv(path).t, read_stream(path)[0]):
        np.testing.assert_array_equal(got, t)


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_json_files_respect_the_umask(tmp_path, umask, mode):
    from motorbase.core.serialization import write_json_atomic

    old = os.umask(umask)
    try:
        prim = DMP(n_basis=10).fit(make_demo(n_dims=1, n_steps=101))
        prim.save(tmp_path / "p.json")
        write_json_atomic(tmp_path / "metrics.json", {"a": 1})
    finally:
        os.umask(old)
    for name in ("p.json", "metrics.json"):
        assert (tmp_path / name).stat().st_mode & 0o777 == mode
    os.chmod(tmp_path / "p.json", 0o640)                  # a replaced file keeps its mode
    prim.save(tmp_path / "p.json")
    assert (tmp_path / "p.json").stat().st_mode & 0o777 == 0o640


def test_fit_huge_values_gives_a_finite_rmse_or_one_error_line(tmp_path):
    t = np.linspace(0.0, 1.0, 101)
    path = tmp_path / "huge.csv"
    Trajectory(t, 1e300 * np.c_[t**2, t]).to_csv(path)
    res = invoke("fit", path, "-o", tmp_path / "p.json")
    assert "Warning" not in res.output and "inf" not in res.output and "nan" not in res.output
    if res.exit_code == 0:
        assert "RMSE" in res.stdout
    else:
        one_line_error(res, "huge.csv")


def _tiny_store(path: Path, tmp_path: Path) -> list[Path]:
    files = []
    for k in range(3):
        f = tmp_path / f"demo{k}.npz"
        make_demo(n_dims=2, n_steps=101, seed=k).to_npz(f)
        files.append(f)
    res = invoke("db", "import", *files, "--db", path)
    assert res.exit_code == 0, res.output
    return files


def test_recognize_unknown_index_is_an_error(tmp_path):
    from motorbase.recognition.cli_support import recognize_command

    db = tmp_path / "s.db"
    _tiny_store(db, tmp_path)
    stream = tmp_path / "stream.npz"
    np.savez(stream, y=np.zeros((5, 3)))
    with pytest.raises(ParameterError, match="no index 'nosuch'.*--build"):
        recognize_command(db, stream, index="nosuch")
    one_line_error(invoke("recognize", "--db", db, "--stream", stream, "--index", "nosuch"),
                   "nosuch")


def test_db_import_twice_and_build_over_an_index_need_force(tmp_path):
    from motorbase.database import MotionStore

    db = tmp_path / "s.db"
    files = _tiny_store(db, tmp_path)
    one_line_error(invoke("db", "import", files[1], "--db", db), "--force")
    with MotionStore(db, readonly=True) as store:
        assert store.count_clips() == 3                  # nothing was added
    assert invoke("db", "import", files[1], "--db", db, "--force").exit_code == 0
    assert invoke("db", "build", "--db", db).exit_code == 0
    with MotionStore(db, readonly=True) as store:
        created = store.load_index("default").created
    one_line_error(invoke("db", "build", "--db", db, "--epsilon", 0.5), "--force")
    with MotionStore(db, readonly=True) as store:
        assert store.load_index("default").created == created   # the index was kept
    assert invoke("db", "build", "--db", db, "--force").exit_code == 0


# ------------------------------------------------------------ foreign exceptions
def test_garbage_npz_and_binary_json_are_motorbase_errors(tmp_path):
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(bytes(range(256)) * 4)
    binary = tmp_path / "garbage.json"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(SerializationError, match="not an NPZ file"):
        Trajectory.from_npz(garbage)
    with pytest.raises(SerializationError, match="garbage.json"):
        load_primitive(binary)
    one_line_error(invoke("fit", garbage, "-o", tmp_path / "p.json"), "garbage.npz")
    one_line_error(invoke("rollout", binary, "-o", tmp_path / "o.csv"), "garbage.json")


def test_sample_count_is_refused_before_allocating(tmp_path, prim_json, monkeypatch):
    from motorbase.core.validation import MAX_SAMPLES_ENV

    one_line_error(invoke("rollout", prim_json, "--tau", 1e9, "-o", tmp_path / "o.csv"),
                   MAX_SAMPLES_ENV)
    one_line_error(invoke("rollout", prim_json, "--dt", 1e-12, "-o", tmp_path / "o.csv"),
                   "maximum")
    traj = make_demo(n_dims=1, n_steps=101)
    with pytest.raises(TrajectoryError, match="maximum"):
        traj.resample(1e-9)
    prim = load_primitive(prim_json)
    monkeypatch.setenv(MAX_SAMPLES_ENV, "50")             # the limit is overridable
    with pytest.raises(ParameterError, match="maximum 50"):
        prim.rollout()
    monkeypatch.setenv(MAX_SAMPLES_ENV, "nope")
    with pytest.raises(ParameterError, match=MAX_SAMPLES_ENV):
        prim.rollout()


def test_db_search_far_goal_is_refused_before_allocating(tmp_path):
    db = tmp_path / "s.db"
    _tiny_store(db, tmp_path)
    assert invoke("db", "build", "--db", db).exit_code == 0
    res = invoke("db", "search", "--db", db, "--start", "0,0", "--goal=1e9,1e9", "-o",
                 tmp_path / "o.csv")
    one_line_error(res, "samples")


def test_bench_without_the_extra_is_one_line(monkeypatch):
    from motorbase import cli

    monkeypatch.setattr(cli, "BENCH_MODULES", ("motorbase_no_such_module",))
    one_line_error(invoke("bench", "--quick"), "pip install 'motorbase[bench]'")


def test_version_flag():
    from motorbase import __version__

    res = invoke("--version")
    assert res.exit_code == 0 and res.stdout.strip() == f"motorbase {__version__}"


def test_help_without_typer_is_one_line():
    """Simulates a core-only install: importing typer (and rich) fails."""
    code = ("import sys; sys.modules['typer'] = None; sys.modules['rich'] = None; "
            "sys.argv = ['motorbase', '--help']; from motorbase.__main__ import main; main()")
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'motorbase[cli]'" in lines[0], proc.stderr
    assert proc.stdout == ""


def test_adaptive_oscillator_refuses_bad_time_steps():
    from motorbase.primitives import AdaptiveFrequencyOscillator

    osc = AdaptiveFrequencyOscillator()
    for dt in (float("nan"), -0.01, 0.0, float("inf")):
        with pytest.raises(ParameterError, match="dt"):
            osc.update(1.0, dt)
    assert np.isfinite(osc.phase) and osc.phase == 0.0    # state untouched
    t = np.linspace(0.0, 5.0, 500)
    with pytest.raises(TrajectoryError, match="increasing"):
        AdaptiveFrequencyOscillator().track(t[::-1], np.sin(2 * np.pi * t))


def test_drive_and_estimate_period_validate_their_arguments():
    from motorbase.primitives import RhythmicDMP, drive, estimate_period

    t = np.linspace(0.0, 5.0, 500)
    y = np.sin(2 * np.pi * t)
    prim = RhythmicDMP(n_basis=10).fit(Trajectory(t, np.c_[y, y, y]))
    with pytest.raises(ParameterError, match="dim must be an integer in 0..2"):
        drive(prim, t, y, dim=5)
    for kwargs, what in (({"min_periods": 0}, "min_periods"), ({"min_periods": -1}, "min_periods"),
                         ({"n_harmonics": 0}, "n_harmonics"), ({"min_quality": 2}, "min_quality")):
        with pytest.raises(ParameterError, match=what):
            estimate_period(t, y, **kwargs)
    assert estimate_period(t, y).period == pytest.approx(1.0, rel=1e-6)


class _LinearPlant:
    """Error e = target - C: the lifted matrix is the identity (exactly, for any delta != 0)."""

    time_invariant = True
    n_channels = 1

    def __init__(self, n: int = 20) -> None:
        self.phase_grid = np.linspace(1.0, 0.01, n)
        self.target = np.ones((n, 1))

    def run(self, coupling):
        from motorbase.coupling.ilc import Repetition

        return Repetition(self.target - np.asarray(coupling, dtype=float))


def test_ilc_plant_and_lifted_matrix_validate_their_arguments():
    from motorbase.coupling.ilc import ILC, lifted_matrix
    from motorbase.coupling.plants import _feedback_matrix

    grid = np.linspace(1.0, 0.01, 50)
    with pytest.raises(ParameterError, match="lead"):
        ILC(grid, 1, gain=0.01, lead=float("nan"))
    with pytest.raises(ParameterError, match="gain must be finite"):
        ILC(grid, 1, gain=float("nan"))
    with pytest.raises(ParameterError, match="feedback_gain must be finite"):
        _feedback_matrix(float("nan"), 1)
    with pytest.raises(ParameterError, match=r"feedback_gain must be a scalar, \(1,\)"):
        _feedback_matrix([1.0, 2.0, 3.0], 1)
    plant = _LinearPlant()
    for delta in (0.0, float("nan")):
        with pytest.raises(ParameterError, match="delta"):
            lifted_matrix(plant, delta=delta)
    np.testing.assert_allclose(lifted_matrix(plant, delta=1e-3).P, np.eye(20), atol=1e-9)


def test_coupled_arms_plant_refuses_bad_feedback_gain():
    from motorbase.coupling.errors_sources import RelativePositionError
    from motorbase.coupling.plants import CoupledArmsPlant
    from motorbase.sim import PointMassArms

    demo = make_demo(n_dims=3, n_steps=101)
    dmps = [DMP(n_basis=10).fit(demo), DMP(n_basis=10).fit(demo)]
    env = PointMassArms(n_arms=2, n_dims=3, dt=0.01)
    source = RelativePositionError([0.0, 0.3, 0.0], lf=(0, 1))
    for gain, what in ((float("nan"), "finite"), ([1.0, 2.0, 3.0, 4.0], "shape")):
        with pytest.raises(ParameterError, match=f"feedback_gain.*{what}"):
            CoupledArmsPlant(dmps, env, source, feedback_gain=gain)


def test_interaction_learner_refuses_plans_of_another_dimension():
    from motorbase.agents import AgentPlan, InteractionLearner, SpringPair

    pair = SpringPair(k=100.0, d=0.4, alpha=25.0, beta=6.25, dt=2e-3)
    plan = AgentPlan.constant(np.zeros(2), 50, 2e-3)
    learner = InteractionLearner(pair, 50, 3)
    with pytest.raises(ParameterError, match=r"InteractionLearner\(pair, 50, 2\)"):
        learner.run_trials((plan, plan), 2)
    with pytest.raises(ParameterError, match="n_dims"):
        InteractionLearner(pair, 50, 0)


def test_read_c3d_with_empty_units_means_millimetres(tmp_path):
    ezc3d = pytest.importorskip("ezc3d")
    from motorbase.datasets.importers import read_c3d

    c3d = ezc3d.c3d()                                       # ezc3d leaves POINT:UNITS empty
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = ("hand",)
    data = np.ones((4, 1, 10))
    data[0, 0] = np.arange(10) / 8.0
    c3d["data"]["points"] = data
    c3d.write(str(tmp_path / "u.c3d"))
    traj = read_c3d(tmp_path / "u.c3d")
    assert traj.meta["units"] == "mm" and "default" in traj.meta["units_note"]
    np.testing.assert_array_equal(traj.y[:, 0], np.arange(10) / 8.0)


# ------------------------------------------------------------------ misleading messages
def test_rollout_sample_messages_name_dt_and_tau_or_duration():
    prim = DMP(n_basis=10).fit(make_demo(n_dims=1, n_steps=101))
    for kwargs, names in (({"dt": 10.0}, ("tau", "dt = 10")), ({"tau": 1e-12}, ("tau = 1e-12",)),
                          ({"duration": 1e-6}, ("duration = 1e-06",))):
        with pytest.raises(ParameterError) as info:
            prim.rollout(**kwargs)
        assert all(n in str(info.value) for n in names), str(info.value)
        assert "at least 2" in str(info.value)


def test_tiny_x_end_blames_x_end_not_the_data():
    with pytest.raises(ParameterError, match="x_end"):
        DMP(x_end=1e-300).fit(make_demo(n_dims=1, n_steps=101))


def test_save_to_a_folder_or_a_missing_folder(tmp_path):
    prim = DMP(n_basis=10).fit(make_demo(n_dims=1, n_steps=101))
    (tmp_path / "adir.json").mkdir()
    with pytest.raises(SerializationError) as info:
        prim.save(tmp_path / "adir.json")
    assert "adir.json: is a folder" in str(info.value) and ".tmp" not in str(info.value)
    saved = prim.save(tmp_path / "no" / "dir" / "p.json")   # like the CLI: folders created
    assert load_primitive(saved).to_dict() == prim.to_dict()
    assert sorted(p.name for p in (tmp_path / "no" / "dir").iterdir()) == ["p.json"]


def test_cli_messages_name_the_right_option(tmp_path):
    db = tmp_path / "s.db"
    files = _tiny_store(db, tmp_path)
    line = one_line_error(invoke("db", "import", files[0], "--db", db, "--label", "noequals"),
                          "--label expects KEY=VALUE")
    assert "--param" not in line
    assert invoke("db", "build", "--db", db).exit_code == 0
    res = invoke("db", "search", "--db", db, "--start", "0,0", "--goal", "0,0",
                 "-o", tmp_path / "o.csv")
    if res.exit_code:                 # main pads a short join to 8 samples (min_samples)
        assert "smaller dt" not in one_line_error(res)
    one_line_error(invoke("run", "lasa", "--out", tmp_path, "--config", "[]"),
                   "must be a JSON object")


def test_closed_store_says_closed_not_corrupted(tmp_path):
    from motorbase.database import MotionStore

    with MotionStore(tmp_path / "m.db") as store:
        pass
    with pytest.raises(SerializationError, match="closed") as info:
        store.count_clips()
    assert "corrupted" not in str(info.value)


def test_messages_print_nan_not_numpy_reprs(tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(TrajectoryError) as info:
        Trajectory(t, np.r_[np.nan, t[1:]])
    assert "np.float64" not in str(info.value) and "(nan)" in str(info.value)
    path = tmp_path / "nan.csv"
    path.write_text("t,y\n0,1\n0.1,nan\n0.2,3\n")
    line = one_line_error(invoke("fit", path, "-o", tmp_path / "p.json"), "nan.csv")
    assert "line 3" in line and "'y'" in line


def test_every_error_is_a_motorbase_error_subclass():
    for exc in (DatasetError, ParameterError, SerializationError, TrajectoryError):
        assert issubclass(exc, MotorbaseError)
