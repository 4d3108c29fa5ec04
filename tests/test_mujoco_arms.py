"""MuJoCo two-arm scene (extra ``sim``): kinematics, contact, sliding, box, and ILC runs."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo tests need the 'sim' extra: "
                             "pip install 'motorbase[sim]'")

from motorbase.coupling.errors_sources import ContactForceError  # noqa: E402
from motorbase.coupling.ilc import ILC, ILCConvergenceWarning, lifted_matrix  # noqa: E402
from motorbase.coupling.plants import CoupledArmsPlant  # noqa: E402
from motorbase.errors import ParameterError  # noqa: E402
from motorbase.scenarios import ilc as scenario  # noqa: E402
from motorbase.sim.mujoco_arms import LWR4, MujocoArms, scene_xml  # noqa: E402


def _hold(n: int, z=(0.35, 0.35)) -> np.ndarray:
    ref = np.zeros((n, 2, 3))
    ref[:, 0] = [0.55, -0.15, z[0]]
    ref[:, 1] = [0.55, 0.15, z[1]]
    return ref


def test_arm_kinematics_reach():
    env = MujocoArms("free")
    assert env.model.nq == 14 and env.model.nsensor == 4
    reach = LWR4["shoulder"] + LWR4["upper_arm"] + LWR4["forearm"] + LWR4["flange"]
    assert np.isclose(reach, 1.178)
    q = env.inverse_kinematics(_hold(1)[0])
    env.kin.qpos[:14] = q
    env.mj.mj_kinematics(env.model, env.kin)
    for a in range(2):
        assert np.abs(env.kin.site_xpos[env.tip[a]] - _hold(1)[0, a]).max() < 1e-3


def test_tracking_and_table_contact():
    n = 301
    ref = _hold(n, z=(0.35, 0.35))
    ref[:, 0, 2] = 0.35 - 0.06 * np.clip(np.arange(n) / 150, 0, 1)   # press into the table
    env = MujocoArms("wipe", table_height=0.30)
    rec = env.simulate(ref)
    assert np.abs(rec.position[0, :, 1] - ref[:, 1]).max() < 5e-3
    force = rec.contact_force[0, -50:, 0, 2]
    assert force.mean() > 5.0 and np.all(rec.contact_force[0, :100, 0, 2] < 1.0)


def test_box_couples_the_hands():
    n = 201
    ref = _hold(n)
    ref[:, 1, 1] += 0.01 * np.clip(np.arange(n) / 100, 0, 1)       # pull the box 1 cm
    rec = MujocoArms("box").simulate(ref)
    rel = rec.position[0, -1, 1, 1] - rec.position[0, -1, 0, 1]
    assert abs(rel - 0.3) < 2e-3                                    # the stiff box resists
    assert rec.box_force[0, -1, 1, 1] < -1.0                        # pulls arm 2 back


def test_short_force_ilc_reduces_error():
    cfg = scenario.merge_config(scenario.SMALL_CONFIG, {"tau": 1.2})
    t, s = scenario._grid(cfg)
    wipe = scenario.wipe_stroke(t, s, 0.30, 0.007, x0=0.45, y0=-0.15, length=0.1)
    dmps = [scenario._fit(t, wipe, 30), scenario._fit(t, np.tile([0.5, 0.25, 0.45], (t.size, 1)), 30)]
    env = MujocoArms("wipe", table_height=0.304)
    source = ContactForceError(scenario.force_profile(10.0, dmps[0].phase_system.alpha_x),
                               agent=0, n_agents=2)
    plant = CoupledArmsPlant(dmps, env, source, mode="velocity+acceleration")
    lifted = lifted_matrix(plant, method="toeplitz", at=t.size // 2)
    ilc = ILC.for_plant(plant, gain=0.8 / float(lifted.dc_gain()[0, 0]), cutoff_hz=5.0)
    history = ilc.learn(plant, 4, lifted=lifted)
    assert history.report.converges and history.rms[-1] < 0.4 * history.rms[0]


def _slide(friction_cone: str) -> np.ndarray:
    """Normal force (N) while the pad, pressed into the table, slides 8 cm at 0.1 m/s."""
    n = 401
    ref = _hold(n, z=(0.35, 0.35))
    k = np.arange(n)
    ref[:, 0, 0] = 0.45 + 0.1 * 0.004 * np.clip(k - 150, 0, None)
    ref[:, 0, 2] = 0.35 - 0.06 * np.clip(k / 100, 0, 1)
    rec = MujocoArms("wipe", table_height=0.30, friction_cone=friction_cone).simulate(ref)
    assert rec.position[0, -1, 0, 0] - rec.position[0, 200, 0, 0] > 0.075   # it does slide
    return rec.contact_force[0, 200:, 0, 2]


def test_sliding_pad_keeps_a_smooth_contact():
    # elliptic friction cone: the 4 ms force samples change by < 0.1 N while sliding; the
    # pyramidal cone makes the pad lose contact for 1 ms every ~19 ms (dips of > 1 N)
    smooth, chatter = _slide("elliptic"), _slide("pyramidal")
    assert smooth.min() > 4.0 and np.abs(np.diff(smooth)).max() < 0.1
    assert np.abs(np.diff(chatter)).max() > 1.0


def test_scenario_wipe_force_error_reduced_90_percent_monotone():
    cfg = scenario.merge_config(scenario.DEFAULT_CONFIG, None)
    # issue 11 item 8: the scene switches contact, so its Toeplitz model (||T||_2 = 0.6,
    # "monotone") is a model only; learn compares the measured errors with its predictions
    # (25-35 % of the first error apart) and warns
    with pytest.warns(ILCConvergenceWarning, match="does not describe this plant"):
        res = scenario.mujoco_wipe_task(cfg)
    hist = res["history"]
    rms = hist.rms
    assert rms.size == cfg["mujoco"]["iterations"] <= 10
    assert 1.0 - rms[-1] / rms[0] >= 0.90
    assert np.all(np.diff(rms) <= 0.0)
    assert res["time_invariant"] is False and hist.report.method == "toeplitz"
    metrics = scenario._learning_metrics("w", hist, res["time_invariant"])
    assert metrics["w_check_monotone"] and metrics["w_model_mismatch_max"] > 0.1
    assert metrics["w_best_iteration"] == rms.size - 1 and metrics["w_final_over_best"] == 1.0


def test_bad_scene_input():
    with pytest.raises(ParameterError, match="scene"):
        scene_xml("kitchen")
    with pytest.raises(ParameterError, match="friction_cone"):
        scene_xml("wipe", friction_cone="round")
    with pytest.raises(ParameterError, match="multiple"):
        MujocoArms("free", dt=0.0025)
    with pytest.raises(ParameterError, match="shape"):
        MujocoArms("free").simulate(np.zeros((10, 3, 3)))
