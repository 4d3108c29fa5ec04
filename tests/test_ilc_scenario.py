"""Scenario ilc (point-mass version): every number of the issue, and its bad input."""

from __future__ import annotations

import builtins

import numpy as np
import pytest

from motorbase.coupling.errors_sources import RelativePositionError
from motorbase.coupling.plants import CoupledArmsPlant
from motorbase.errors import MissingExtraError
from motorbase.scenarios import ilc
from motorbase.sim import BoxSpring, PointMassArms


@pytest.fixture(scope="module")
def cfg():
    return ilc.merge_config(ilc.SMALL_CONFIG, None)


@pytest.fixture(scope="module")
def wipe(cfg):
    return ilc.wipe_task(cfg)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    return ilc.run(ilc.SMALL_CONFIG, tmp_path_factory.mktemp("ilc"))


def test_force_error_reduced_90_percent_monotone(wipe):
    h = wipe["history"]
    assert h.rms.size <= 10 and h.reduction >= 0.90
    assert np.all(np.diff(h.rms[1:]) <= 0)                    # non-increasing after the first
    assert h.report.converges


def test_replay_without_sensor_within_twice_residual(wipe):
    residual = wipe["residual"]
    no_sensor = np.sqrt(np.mean(wipe["no_sensor"].error ** 2))
    assert no_sensor <= 2.0 * residual


def test_temporal_scaling_within_twice_residual(wipe):
    for k, (with_sensor, without) in wipe["scaled"].items():
        for rep in (with_sensor, without):
            assert np.sqrt(np.mean(rep.error ** 2)) <= 2.0 * wipe["residual"], k


def test_unstable_gain_detected_before_the_run(wipe):
    assert wipe["bad_detected"] and wipe["bad_report"].spectral_radius > 1


def test_bimanual_relative_error_below_1mm(cfg):
    res = ilc.bimanual_task(cfg)
    assert res["history"].rms[-1] < 1e-3
    leader = res["last"].data["record"].reference[0, :, 0]
    assert np.array_equal(leader, res["first"].data["record"].reference[0, :, 0])


def test_leader_is_exactly_its_uncoupled_dmp(cfg):
    res = ilc.bimanual_task(cfg)
    dmps = res["dmps"]
    env = PointMassArms(2, 3, dt=cfg["dt"], box=BoxSpring([0.0, 0.3, 0.0]))
    plant = CoupledArmsPlant(dmps, env, RelativePositionError([0.0, 0.3, 0.0], lf=(0, 1)))
    rep = plant.run(res["coupling"])
    base = dmps[0].rollout(tau=plant.tau, dt=plant.dt)
    assert np.array_equal(rep.data["record"].reference[0, :, 0], base.y)
    assert np.array_equal(rep.data["record"].reference_velocity[0, :, 0], base.yd)


def test_symmetric_split(cfg):
    res = ilc.bimanual_task(cfg, lf=(1.0, 1.0))
    first, second = res["tables"]
    assert np.array_equal(first.values, -second.values)      # each arm moves half
    assert res["history"].rms[-1] < 1e-3


def test_obstacle_follower_error_decreases(cfg):
    res = ilc.obstacle_task(cfg)
    rms = res["history"].rms
    assert np.all(np.diff(rms) < 0) and rms[-1] < 0.1 * rms[0]
    assert res["clearance"] > 0


def test_each_point_mass_part_reports_its_wall_time(result):
    """Wall times are reported as metrics (the < 1 s target is read from them, not asserted:
    timing belongs in benchmarks, and a loaded CI machine would make this flaky)."""
    m = result.metrics
    for key in ("time_s_wipe_learning", "time_s_wipe_replays", "time_s_bimanual",
                "time_s_obstacle"):
        assert np.isfinite(m[key]) and m[key] > 0, (key, m[key])


def test_scenario_metrics_and_figures(result):
    m = result.metrics
    assert m["wipe_force_reduction_pct"] >= 90 and m["wipe_monotone_after_first"]
    assert m["replay_no_sensor_ratio"] <= 2 and m["tau_scale_rms_ratio"]["1.5"] <= 2
    assert m["bimanual_rel_rms_mm_final"] < 1.0 and m["unstable_gain_detected_before_run"]
    assert m["bimanual_leader_reference_change_m"] == 0.0
    for name in ("learning", "wipe", "pairs"):
        assert result.figures[name].exists()


def test_missing_sim_extra_is_named(monkeypatch, cfg, tmp_path):
    real_import = builtins.__import__

    def no_mujoco(name, *args, **kwargs):
        if name == "mujoco":
            raise ImportError("No module named 'mujoco'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_mujoco)
    with pytest.raises(MissingExtraError, match=r"motorbase\[sim\]"):
        ilc.mujoco_tasks(cfg, tmp_path)
