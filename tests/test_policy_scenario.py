"""The policy scenario on its small configuration: metrics, targets, figures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motorbase.scenarios import run_scenario


@pytest.fixture(scope="module")
def policy_small(tmp_path_factory):
    out = tmp_path_factory.mktemp("policy")
    return out, run_scenario("policy", out, small=True)


def test_policy_small_metrics_and_targets(policy_small):
    out, result = policy_small
    m = result.metrics
    assert {"viapoint", "obstacle", "synthesized"} <= set(m["tasks"])
    via = m["viapoint"]["pibb"]
    # the demo misses the via-point by 0.41 (> radius 0.1); PI-BB brings it inside for every seed
    assert via["measure_start"] > 0.4 and via["measure_final_max"] <= 0.1
    assert via["updates_to_radius_max"] <= 25 and via["cost_final_median"] < 0.5 * via["cost_start"]
    curve = np.array(via["curve_median"])
    assert curve.shape == (26,) and np.all(np.array(via["curve_q25"]) <= curve + 1e-15)
    assert m["obstacle"]["pibb"]["measure_start"] > 0.15
    assert m["obstacle"]["pibb"]["measure_final_max"] <= 0.01
    assert m["synthesized"]["pibb"]["measure_final_max"] <= 0.02
    if "ball_in_cup" in m["tasks"]:
        bic = m["ball_in_cup"]["pibb"]
        assert bic["measure_start"] == 1.0 and bic["success_rate"] == 1.0   # miss -> in the cup
    assert result.passed, [o.to_dict() for o in result.targets if not o.passed]
    saved = json.loads((out / "policy" / "metrics.json").read_text())
    assert {t["metric"] for t in saved["targets"]} >= {"viapoint.pibb.updates_to_radius_max"}
    for name in ("learning_curves", "before_after"):
        assert result.figures[name].exists() and result.figures[name].stat().st_size > 10_000
