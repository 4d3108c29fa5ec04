"""Fuzz suite over the public entry points (issue 12): bad input -> motorbase.errors only.

What is fuzzed and how: ``tests/fuzz_support.py`` (entry points from ``__all__``; automatic for
all-default signatures, ``RECIPES`` below for the others, ``EXCLUDED`` with a reason). Every
call must raise a ``motorbase.errors.MotorbaseError`` (message without ``np.float64(...)``) or
return something without NaN; file inputs must be unchanged afterwards (sha256); the CLI must
exit with code 2 and print one ``error:`` line (or succeed without NaN in its output).

Profiles: CI uses the fixed examples of the ``ci`` hypothesis profile (deterministic, well
under 90 s). A long run explores new random examples:

    MOTORBASE_FUZZ_EXAMPLES=2000 python -m pytest tests/test_fuzz.py \
        --hypothesis-profile=random --hypothesis-seed=$RANDOM
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import fuzz_support as fz
from conftest import make_demo
from motorbase import Trajectory
from motorbase.cli import app

N_EXAMPLES = int(os.environ.get("MOTORBASE_FUZZ_EXAMPLES", "25"))
FUZZ = settings(max_examples=N_EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

T = np.linspace(0.0, 1.0, 51)
DEMO = Trajectory(T, np.c_[T**2, np.sin(T)])
_TP = np.linspace(0, 8, 801)
PERIODIC = Trajectory(_TP, np.c_[np.sin(2 * np.pi * _TP), np.cos(2 * np.pi * _TP)])

# Valid keyword arguments of the entry points with required parameters; the fuzzer replaces
# one argument at a time by a bad value.
RECIPES = {
    "motorbase.core.trajectory.Trajectory": lambda: {"t": T, "y": DEMO.y},
    "motorbase.primitives._base.load_primitive": lambda: {"path": "missing.json"},
    "motorbase.core.basis.GaussianBasis": lambda: {"centers": np.linspace(1, 0.01, 5),
                                                   "widths": np.full(5, 10.0)},
    "motorbase.core.basis.widths_from_centers": lambda: {"centers": np.linspace(1, 0.01, 5)},
    "motorbase.core.lti.discretize": lambda: {"alpha": 25.0, "beta": 6.25, "tau": 1.0,
                                              "dt": 0.01},
    "motorbase.core.lti.SpringDamperDiscretization": lambda: {"alpha": 25.0, "beta": 6.25,
                                                              "tau": 1.0, "dt": 0.01},
    "motorbase.core.vonmises.VonMisesBasis": lambda: {"centers": np.linspace(0, 6, 5),
                                                      "widths": np.full(5, 2.0)},
    "motorbase.primitives.rhythmic_dmp.orbital_distance": lambda: {
        "points": PERIODIC.y[:10], "cycle": PERIODIC.y[:100]},
    "motorbase.primitives.frequency.estimate_period": lambda: {"traj_or_t": PERIODIC},
    "motorbase.primitives.frequency.fundamental_phase": lambda: {"values": np.sin(T)},
    "motorbase.primitives.frequency.lock_in_time": lambda: {"t": T, "estimate": T,
                                                            "reference": 1.0},
    "motorbase.datasets.synthetic.minimum_jerk": lambda: {"y0": [0.0, 0.0], "g": [1.0, 2.0],
                                                          "duration": 1.0, "dt": 0.01},
    "motorbase.datasets.synthetic.sinusoid": lambda: {"amplitude": [1.0], "frequency": [1.0],
                                                      "duration": 1.0, "dt": 0.01},
    "motorbase.datasets.synthetic.add_noise": lambda: {"traj": DEMO, "std": 0.1},
    "motorbase.datasets.importers.read_any": lambda: {"path": "missing.npz"},
    "motorbase.datasets.importers.read_npz": lambda: {"path": "missing.npz"},
    "motorbase.datasets.importers.read_csv": lambda: {"path": "missing.csv"},
    "motorbase.datasets.importers.read_c3d": lambda: {"path": "missing.c3d"},
    "motorbase.datasets.importers.read_bvh": lambda: {"path": "missing.bvh"},
    "motorbase.datasets.importers.read_rosbag": lambda: {"path": "missing.bag"},
    "motorbase.datasets.importers.rosbag_topics": lambda: {"path": "missing.bag"},
    "motorbase.generalize._lwr.default_bandwidth": lambda: {"queries": np.c_[T, T]},
    "motorbase.generalize._normalize.normalize_examples": lambda: {"examples": [DEMO, DEMO],
                                                                   "n_samples": 10},
    "motorbase.database.join.jerk_cost": lambda: {"traj": DEMO},
    "motorbase.database.synthesize.peak_jerk": lambda: {"traj": DEMO},
    "motorbase.coupling.terms.PhaseProfile": lambda: {"phase_grid": np.linspace(1, 0.01, 20),
                                                      "values": np.zeros((20, 2))},
    "motorbase.coupling.ilc.ILC": lambda: {"phase_grid": np.linspace(1, 0.01, 20)},
    "motorbase.coupling.plants.GoalChange": lambda: {"time": 0.5, "goal": [1.0, 2.0]},
    "motorbase.agents.potential_field.Sphere": lambda: {"center": [0.0, 0.0], "radius": 0.1},
    "motorbase.agents.potential_field.Box": lambda: {"center": [0.0, 0.0], "half": [0.1, 0.1]},
    "motorbase.recognition.features.stack_window": lambda: {"markers": np.zeros((20, 3)),
                                                            "window": 3},
    "motorbase.recognition.classify.confusion_matrix": lambda: {"true": ["a", "b"],
                                                                "predicted": ["a", "a"],
                                                                "classes": ["a", "b"]},
    "motorbase.sim.point_mass.Surface": lambda: {"point": [0.0, 0.0, 0.0],
                                                 "normal": [0.0, 0.0, 1.0]},
    "motorbase.sim.point_mass.BoxSpring": lambda: {"rest": [0.3, 0.0, 0.0]},
    "motorbase.scenarios._base.get_scenario": lambda: {"name": "lasa"},
    "motorbase.scenarios._base.scenario_title": lambda: {"name": "lasa"},
    "motorbase.scenarios._base.merge_config": lambda: {"default": {"a": 1}, "override": {"a": 2}},
}

_RESULT = "a result record the library builds and returns (a container, not called on data)"
_OBJECT = ("needs built objects (store, index, tree, plant, runner, primitive, recordings) as "
           "arguments; their own tests cover bad input")
EXCLUDED = {name: _RESULT for name in (
    "primitives.frequency.OscillatorTrace", "primitives.frequency.PeriodEstimate",
    "primitives.frequency.DrivenRollout", "database.store.ClipInfo", "database.store.GroupInfo",
    "database.states.FrameStates", "database._indexes.StoredIndex", "database._join_result.JoinQP",
    "database._join_result.JoinResult", "database._timeline.Timeline", "database.planning.Plan",
    "database.search.SearchResult", "database.synthesize.SynthesisReport",
    "coupling.lifted.ConvergenceReport", "coupling._history.ILCHistory", "coupling.lifted.LiftedSystem",
    "coupling.ilc.Repetition", "agents.equilibrium.PairEquilibrium",
    "agents.spring_pair.PairRollout", "agents.equilibrium.PairStability",
    "agents.interaction.TrialRecord", "recognition.classify.Classification",
    "recognition.classify.ClassificationReport", "recognition.features.FeatureMap",
    "recognition.recognizer.Match", "recognition.paired.PairedDatabase",
    "recognition.retarget.RobotCommand", "recognition.retarget.RobotTrajectory",
    "sim.point_mass.PointMassRecord", "scenarios._base.ScenarioResult",
    "scenarios._base.TargetOutcome", "database.tree.MotionTree", "database.graphs.TransitionGraphs",
    "database.states.StateScaler", "database.search.SearchIndex",
    "database.lerobot.LeRobotExport", "core.limits.LimitCheck")}
EXCLUDED.update({name: _OBJECT for name in (
    "primitives._joining.JoinedModifiedDMP", "primitives._runner.Runner",
    "primitives._dmp_runner.DMPRunner", "primitives._quaternion_runner.QuaternionDMPRunner",
    "primitives.cartesian_dmp.CartesianDMPRunner", "primitives._moving_target.ModifiedDMPRunner",
    "primitives._joining.fit_segments", "primitives._periodic_runner.PeriodicRunner",
    "primitives.periodic_cartesian.PeriodicCartesianRunner", "primitives.frequency.drive",
    "primitives.frequency.transient_end", "database.states.build_index",
    "database.states.frame_states", "database.join.linear_join", "database.join.min_jerk_join",
    "database.planning.SymbolicPlanner", "database.search.edge_costs",
    "database.search.find_partial_paths", "database.synthesize.as_search_index",
    "database.synthesize.clip_duration", "database.synthesize.join_nodes",
    "database.synthesize.node_durations", "database.synthesize.node_timeline",
    "database.synthesize.synthesize", "database.synthesize.transit_times",
    "database.synthesize.velocity_times", "generalize._gpr.GaussianProcessOutputs",
    "generalize._normalize.lwr_output_scale", "generalize._normalize.outputs_to_trajectory",
    "coupling.terms.PhaseCoupling", "coupling.terms.VirtualSpringCoupling",
    "coupling.terms.coupling_response", "coupling.lifted.lifted_matrix",
    "coupling.errors_sources.ContactForceError", "coupling.errors_sources.RelativePositionError",
    "coupling.errors_sources.SqueezeForceError", "coupling.errors_sources.OrientationError",
    "coupling.errors_sources.RelativeOrientationError", "coupling.plants.CoupledArmsPlant",
    "coupling.plants.KinematicPlant", "agents._plan.AgentPlan",
    "agents.interaction.InteractionLearner", "agents.potential_field.PotentialField",
    "agents.equilibrium.pair_equilibrium", "agents.equilibrium.pair_jacobian",
    "agents.equilibrium.pair_stability", "agents._plan.plan_gains",
    "recognition.classify.ActionClassifier", "recognition.features.FeatureStream",
    "recognition.recognizer.Recognizer", "recognition.features.augment",
    "recognition.paired.build_paired", "recognition.classify.evaluate_classifier",
    "recognition.paired.load_paired", "recognition.paired.paired_recordings",
    "recognition.paired.save_paired", "recognition.paired.store_recordings",
    "recognition.paired.subset_paired", "recognition.features.window_activity",
    "recognition._model.working_level", "scenarios._base.Target",
    "scenarios._base.evaluate_targets", "scenarios._base.run_scenario",
    "scenarios._base.to_jsonable", "database.batch_fit.fit_clips",
    "database.executors.map_ordered", "database.lerobot.export_lerobot",
    "database.lerobot.import_lerobot", "database.states.store_frame_states",
    "primitives._promp_blend.blend_promps", "recognition.paired.build_single")})
EXCLUDED.update({
    "database.executors.dask_client": "starts a Dask cluster (processes, sockets): not a call "
                                      "on data; its arguments are checked in test_fleet tests",
    "database.pgserver.LocalPostgres": "starts a PostgreSQL server process"})
EXCLUDED = {f"motorbase.{k}": v for k, v in EXCLUDED.items()}

ENTRY_POINTS = fz.entry_points()
AUTOMATIC = sorted(n for n, obj in ENTRY_POINTS.items()
                   if fz.all_defaults(obj) and n not in EXCLUDED)
FUZZED = sorted(set(AUTOMATIC) | set(RECIPES))


def test_every_entry_point_is_fuzzed_or_excluded():
    unclassified = sorted(set(ENTRY_POINTS) - set(FUZZED) - set(EXCLUDED))
    assert not unclassified, (f"public entry points neither fuzzed nor excluded: {unclassified}; "
                              "add a recipe (valid arguments) to RECIPES in tests/test_fuzz.py")
    stale = sorted((set(RECIPES) | set(EXCLUDED)) - set(ENTRY_POINTS))
    assert not stale, f"recipes/exclusions for names that are not public: {stale}"
    print(f"\nfuzz coverage: {len(ENTRY_POINTS)} entry points, {len(AUTOMATIC)} automatic, "
          f"{len(RECIPES)} by recipe, {len(EXCLUDED)} excluded")


def _bad_value():
    return st.one_of(fz.bad_scalars(), fz.bad_arrays())


@pytest.mark.parametrize("name", FUZZED)
def test_fixed_bad_values(name, tmp_path, monkeypatch):
    """Every fuzzed entry point, each parameter, every value of FIXED_BAD (deterministic)."""
    monkeypatch.chdir(tmp_path)
    obj = ENTRY_POINTS[name]
    base = RECIPES[name]() if name in RECIPES else {}
    fz.check_call(obj, **base)                           # the recipe itself is clean
    for param in fz.parameter_names(obj):
        for value in fz.FIXED_BAD:
            fz.check_call(obj, **{**base, param: value})


@FUZZ
@given(data=st.data())
def test_generated_bad_values(data, tmp_path_factory):
    name = data.draw(st.sampled_from(FUZZED), label="entry point")
    obj = ENTRY_POINTS[name]
    base = RECIPES[name]() if name in RECIPES else {}
    params = fz.parameter_names(obj)
    chosen = data.draw(st.lists(st.sampled_from(params), min_size=1, max_size=2, unique=True),
                       label="parameters") if params else []
    kwargs = {**base, **{p: data.draw(_bad_value(), label=p) for p in chosen}}
    with fz.working_directory(tmp_path_factory.mktemp("fuzz")):   # relative paths land here
        fz.check_call(obj, **kwargs)


# --------------------------------------------------------------- primitive methods
PRIMITIVES = {"DMP": DEMO, "ModifiedDMP": DEMO, "RhythmicDMP": PERIODIC,
              "TransientRhythmicDMP": PERIODIC}


@pytest.fixture(scope="module")
def fitted():
    from motorbase import primitives
    return {name: getattr(primitives, name)().fit(demo) for name, demo in PRIMITIVES.items()}


@FUZZ
@given(data=st.data())
def test_primitive_fit_and_rollout(data, fitted):
    from motorbase import primitives
    name = data.draw(st.sampled_from(sorted(PRIMITIVES)), label="primitive")
    demo = data.draw(st.one_of(fz.bad_trajectory_like(), _bad_value()), label="demo")
    fz.check_call(getattr(primitives, name)().fit, demo)
    key = data.draw(st.sampled_from(["y0", "yd0", "goal", "tau", "dt", "duration"]), label="arg")
    fz.check_call(fitted[name].rollout, **{key: data.draw(_bad_value(), label=key)})


@FUZZ
@given(data=st.data())
def test_trajectory_methods(data):
    traj = data.draw(fz.bad_trajectory_like(), label="trajectory")
    fz.check_call(traj.resample, data.draw(_bad_value(), label="dt"))
    fz.check_call(traj.slice, data.draw(_bad_value(), label="t0"), data.draw(_bad_value()))


# ------------------------------------------------------------ files and the CLI
LONG = pytest.mark.skipif(not os.environ.get("MOTORBASE_FUZZ_LONG"),
                          reason="file and CLI fuzzing took > 10 min on the shared machine; "
                                 "run with MOTORBASE_FUZZ_LONG=1 (open: make it fit in CI)")


@LONG
@pytest.mark.parametrize("payload", fz.PAYLOADS, ids=range(len(fz.PAYLOADS)))
def test_garbage_files_through_every_reader(payload, tmp_path):
    from motorbase.datasets import importers
    from motorbase.primitives import load_primitive
    from motorbase.recognition.cli_support import read_stream

    paths = fz.garbage_files(tmp_path / "in", payload)
    before = fz.tree_digest(tmp_path / "in")
    readers = (Trajectory.from_npz, Trajectory.from_csv, load_primitive, importers.read_any,
               importers.read_npz, importers.read_csv, importers.read_c3d, importers.read_bvh,
               importers.read_rosbag, read_stream)
    for path in paths:
        for reader in readers:
            fz.check_call(reader, path, nan_ok=reader is read_stream)   # NaN = missing value
    assert fz.tree_digest(tmp_path / "in") == before


def _cli_clean(res) -> None:
    if res.exit_code == 0:
        assert "nan" not in res.output.lower().replace("nan)", "")
        return
    assert res.exit_code == 2, (res.exit_code, res.output, res.exception)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), res.stderr
    assert "Traceback" not in res.output and "np.float64(" not in res.output


@pytest.fixture(scope="module")
def cli_inputs(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    make_demo(n_dims=2, n_steps=101).to_csv(root / "demo.csv")
    from motorbase import DMP
    DMP(n_basis=10).fit(Trajectory.from_csv(root / "demo.csv")).save(root / "prim.json")
    runner = CliRunner()
    assert runner.invoke(app, ["db", "import", str(root / "demo.csv"), "--db",
                               str(root / "s.db")]).exit_code == 0
    return root


CLI_COMMANDS = (
    lambda f, v, o: ["fit", f, "-o", o + ".json", "--n-basis", v],
    lambda f, v, o: ["fit", f, "-o", o + ".json", "--param", f"alpha_z={v}"],
    lambda f, v, o: ["rollout", f, "-o", o + ".csv", f"--goal={v},{v}"],
    lambda f, v, o: ["rollout", f, "-o", o + ".npz", "--tau", v, "--dt", v],
    lambda f, v, o: ["db", "import", f, "--db", o + ".db", "--query", v],
    lambda f, v, o: ["db", "build", "--db", f, "--epsilon", v, "--force"],
    lambda f, v, o: ["db", "info", "--db", f],
    lambda f, v, o: ["db", "search", "--db", f, "--start", "0,0", f"--goal={v},1", "-o",
                     o + ".csv"],
    lambda f, v, o: ["db", "generalize", "--db", f, "--query", v, "-o", o + ".csv",
                     "--method", "lwr"],
    lambda f, v, o: ["recognize", "--db", f, "--stream", f],
    lambda f, v, o: ["run", "no-such-scenario", "--out", o, "--config", f],   # config parsing
)
CLI_VALUES = ("nan", "inf", "-1", "0", "1e300", "1e-300", "x", "", "3")


@LONG
@FUZZ
@given(data=st.data())
def test_cli_commands(data, cli_inputs, tmp_path_factory):
    """Each command with a garbage or valid input file and a bad option value."""
    payload = data.draw(st.sampled_from(fz.PAYLOADS), label="payload")
    work = tmp_path_factory.mktemp("clifuzz")
    files = fz.garbage_files(work / "in", payload) + [cli_inputs / "demo.csv",
                                                      cli_inputs / "prim.json",
                                                      cli_inputs / "s.db"]
    path = data.draw(st.sampled_from(files), label="file")
    command = data.draw(st.sampled_from(CLI_COMMANDS), label="command")
    value = data.draw(st.sampled_from(CLI_VALUES), label="value")
    before = fz.tree_digest(work / "in")
    input_digest = fz.tree_digest(cli_inputs)
    args = [str(a) for a in command(str(path), value, str(work / "out"))]
    _cli_clean(CliRunner().invoke(app, args))
    assert fz.tree_digest(work / "in") == before
    if "import" not in args and "build" not in args:
        assert fz.tree_digest(cli_inputs) == input_digest


def test_fuzz_counts():
    """The numbers quoted in the issue's closing note (printed with -s)."""
    n_fixed = sum(len(fz.parameter_names(ENTRY_POINTS[n])) * len(fz.FIXED_BAD) + 1
                  for n in FUZZED)
    print(f"\nfuzz: {len(ENTRY_POINTS)} public entry points, {len(FUZZED)} fuzzed "
          f"({len(AUTOMATIC)} automatic, {len(RECIPES)} by recipe), {len(EXCLUDED)} excluded; "
          f"{n_fixed} fixed calls, {len(fz.PAYLOADS)} payloads x {len(fz.GARBAGE_SUFFIXES) + 4} "
          f"paths x 10 readers, {len(CLI_COMMANDS)} CLI commands; {N_EXAMPLES} generated "
          "examples per hypothesis test")
    assert n_fixed > 1000
