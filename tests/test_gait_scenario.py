"""Scenario ``gait`` on its SMALL_CONFIG: DeepMimic walk / run, start-up, database transitions."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motorbase.core.quaternion import quat_from_rotvec, rotation_angle
from motorbase.core.trajectory import Trajectory
from motorbase.errors import ParameterError
from motorbase.scenarios import SCENARIOS, run_scenario, to_jsonable
from motorbase.scenarios.gait import SMALL_CONFIG, joint_angle_errors, start_up_demo

pytest.importorskip("pybullet_data", reason="pybullet (extra motorbase[data]) ships the "
                                            "DeepMimic clips the gait scenario runs on")
pytest.importorskip("matplotlib")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def gait_small(tmp_path_factory):
    out = tmp_path_factory.mktemp("gait")
    calls = []
    result = run_scenario("gait", out, small=True, progress=lambda *a: calls.append(a))
    return out, result, calls


def test_gait_is_registered():
    assert SCENARIOS["gait"] == "motorbase.scenarios.gait"


def test_periodic_dmps_reproduce_walk_and_run(gait_small):
    _, result, _ = gait_small
    m = result.metrics
    assert set(m["periodic"]) == {"walk", "run"}
    walk, run = m["periodic"]["walk"], m["periodic"]["run"]
    # facts of the clips: one cycle each, walk ~1 m/s, run ~3.6 m/s
    assert walk["frames_per_cycle"] == 38 and run["frames_per_cycle"] == 24
    assert walk["period_s"] == pytest.approx(38 * 0.033332)
    assert 0.9 < walk["forward_speed_m_per_s"] < 1.1 and 3.4 < run["forward_speed_m_per_s"] < 3.7
    # a compressing fit (20 kernels < frames per cycle): errors small, but not zero
    for clip in (walk, run):
        assert set(clip["rms_deg"]) == set(SMALL_CONFIG["periodic"]["joints"])
        for joint, rms in clip["rms_deg"].items():
            assert 0.05 < rms < 3.0, joint
            assert clip["off_seam_rms_deg"][joint] <= rms + 1e-12
        assert all(0.01 < v < 3.0 for v in clip["hinge_rms_deg"].values())
        assert 1e-5 < clip["root_rms_m"] < 0.005
    assert m["periodic_rms_deg_max"] == max(
        v for c in (walk, run) for v in (*c["rms_deg"].values(), *c["hinge_rms_deg"].values()))
    # executed with limits=: within the recording's derived limits, stretched where needed
    assert m["periodic_outside_limits"] == 0
    for clip in (walk, run):
        for key, k in clip["time_scale"].items():
            assert k >= 1.0 and (k == 1.0) == (clip["worst_limit"][key] is None), key
    # the recorded cycles do not close: the seam is where the periodic model must average
    assert run["loop_closure_deg"]["right_hip"] > 10.0
    assert m["periodic_max_deg"] > m["periodic_rms_deg_max"]


def test_transient_dmp_starts_from_rest_and_settles(gait_small):
    m = gait_small[1].metrics
    assert m["transient_constructed"] is True
    assert m["transient_rest_clip"] == "humanoid3d_getup_facedown"
    assert m["transient_ramp_rms_deg"] < 2.0 and m["transient_steady_rms_deg"] < 2.0
    assert m["transient_height_rms_m"] < 0.005
    assert m["transient_within_limits"] is True and m["transient_time_scale"] >= 1.0
    # the rollout starts as the demonstration does, near rest (rad/s)
    assert m["transient_start_speed_rad_per_s"] < 0.05
    # why the start-up is constructed: every shipped humanoid clip is already moving at its
    # first frame step (joints; the slowest is punch at 55 deg/s)
    speeds = m["clip_start_speeds"]
    assert len(speeds) == 20
    assert min(v["joints_deg_per_s"] for v in speeds.values()) > 20.0


def test_transitions_answered_or_refused_within_limits(gait_small):
    m = gait_small[1].metrics
    assert m["database_clips"] == 15 and len(m["database_columns"]) == 15
    assert m["transitions_total"] == len(SMALL_CONFIG["database"]["transitions"]) == 5
    assert m["random_total"] == SMALL_CONFIG["database"]["random_queries"] == 10
    for family in ("transitions", "random"):
        assert m[f"{family}_answered"] + m[f"{family}_refused"] == m[f"{family}_total"]
        assert m[f"{family}_unexplained"] == 0 and m[f"{family}_outside_limits"] == 0
    assert m["queries_unexplained"] == 0 and m["queries_outside_limits"] == 0
    assert m["transitions_answered"] >= 4 and m["random_answered"] >= 8
    limits = m["derived_limits"]
    vmax = np.array(list(m["demo_peak_speed"].values()))
    np.testing.assert_allclose(limits["velocity"], m["peak_speed_factor"] * vmax, rtol=1e-12)
    assert m["peak_speed_ratio_max"] <= m["peak_speed_factor"] + 1e-9
    for name, row in m["transitions"].items():
        if row["answered"]:
            assert row["within_limits"] is True
            assert row["peak_speed_ratio"] <= m["peak_speed_factor"] + 1e-9, name
            assert row["limit_ratios"]["velocity"] <= 1.0 + 1e-6
            assert row["duration_s"] > 0
        else:
            assert row["error"] in ("InfeasibleMovementError", "ParameterError")
    assert "walk->run" in m["transitions"] and m["transitions"]["walk->run"]["answered"]


def test_targets_and_files(gait_small):
    out, result, calls = gait_small
    folder = out / "gait"
    written = json.loads((folder / "metrics.json").read_text())
    assert written.pop("targets") == [o.to_dict() for o in result.targets]
    assert written == to_jsonable(result.metrics)
    assert {o.target.metric for o in result.targets} >= {"peak_speed_ratio_max",
                                                         "queries_outside_limits"}
    assert result.passed, [o.to_dict() for o in result.targets if not o.passed]
    assert set(result.figures) == {"periodic", "transient", "transitions"}
    for path in result.figures.values():
        assert path.parent == folder and path.read_bytes()[:8] == PNG_MAGIC
        assert path.stat().st_size > 20_000
    assert calls[-1][0] == calls[-1][1]


def test_start_up_demo_starts_at_rest_and_joins_the_cycle():
    t = np.linspace(0.0, 3.0, 301)
    cycle = Trajectory(t, np.column_stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)]))
    rest = np.array([0.3, -0.2])
    demo = start_up_demo(rest, cycle, ramp_s=1.0)
    np.testing.assert_allclose(demo.y[0], rest)
    np.testing.assert_allclose(demo.y[t >= 1.0], cycle.y[t >= 1.0], rtol=0, atol=1e-14)
    # s(u) = 10u^3 - 15u^4 + 6u^5: velocity at 0 is zero; numerically ~ dt^2 small
    assert np.max(np.abs(demo.y[1] - demo.y[0])) < 1e-4


def test_joint_angle_errors_are_rotation_angles():
    a = np.array([[0.8, 0.1, 0.0, 0.0, 0.5]])
    b = np.array([[0.8, 0.1, 0.2, 0.0, 0.4]])
    joints = {"root_height": [0, 1, "position"], "hip": [1, 4, "rotvec"],
              "knee": [4, 5, "hinge"]}
    err = joint_angle_errors(a, b, joints)
    expect = np.degrees(rotation_angle(quat_from_rotvec(a[:, 1:4]), quat_from_rotvec(b[:, 1:4])))
    np.testing.assert_allclose(err["hip"], expect)
    np.testing.assert_allclose(err["knee"], np.degrees(0.1))
    assert err["root_height"][0] == 0.0


def test_bad_transition_config(tmp_path):
    with pytest.raises(ParameterError, match="database.transitions"):
        run_scenario("gait", tmp_path, config={"database": {"transitions": [["humanoid3d_walk",
                                                                            "moonwalk"]]}},
                     small=True)


def test_laikago_walk_periodic_fit_and_limits():
    from motorbase.scenarios import gait

    cfg = gait.merge_config(gait.DEFAULT_CONFIG, None)["periodic"]
    fit = gait._periodic_clip("laikago_walk", cfg)
    assert fit["n_basis"] == 16 == fit["frames_per_cycle"] - 4          # still a compression
    assert list(fit["joints"]) == ["root"] and len(fit["hinge_names"]) == 12
    m = gait._periodic_metrics([fit], cfg)["periodic"]["laikago_walk"]
    assert 0.01 < m["rms_deg"]["root"] < 1.0 and m["root_rms_m"] < 0.005
    assert all(0.01 < v < 2.0 for v in m["hinge_rms_deg"].values())
    for item in (fit["joints"]["root"], fit["hinge_exec"]):
        # executed within the limits, or refused with the limit named (never silently outside)
        assert (item["within_limits"] is True) or (item["refused"] in ("workspace",))
