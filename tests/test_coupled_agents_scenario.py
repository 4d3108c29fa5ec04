"""Scenario ``coupled_agents`` (D2.2.1 Fig. 2.3): contract, metrics against the targets, figures."""

import json

import numpy as np
import pytest

from motorbase.errors import ParameterError
from motorbase.scenarios._base import ScenarioResult, to_jsonable

pytest.importorskip("matplotlib")
ca = pytest.importorskip("motorbase.scenarios.coupled_agents")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("coupled_agents")
    calls = []
    result = ca.run(ca.SMALL_CONFIG, out, progress=lambda *a: calls.append(a))
    return out, result, calls


def test_contract_and_figures(small):
    out, result, calls = small
    assert isinstance(result, ScenarioResult)
    assert set(ca.SMALL_CONFIG) <= set(ca.DEFAULT_CONFIG)
    json.dumps(ca.DEFAULT_CONFIG)
    text = json.dumps(to_jsonable(result.metrics), allow_nan=False)
    assert "peak_spring_force_n" in text
    assert set(result.figures) == {"interaction_signals", "paths", "equilibrium", "variants"}
    for path in result.figures.values():
        assert path.parent == out and path.read_bytes()[:8] == PNG_MAGIC
    assert calls[0][0] == 0 and calls[-1][0] == calls[-1][1]


def test_dynamics_metrics(small):
    m = small[1].metrics
    assert m["k0_reproduction_error_m"] < 1e-10             # k = 0: two independent DMPs
    assert m["equilibrium_rel_error_max"] < 1e-6            # analytical shared fixed point
    assert m["stability_max_real_part_per_s"] < 0


def test_learning_metrics_meet_the_targets(small):
    m = small[1].metrics
    ratio = np.asarray(m["displacement_ratio"])
    assert ratio[0] == 1.0 and np.all(np.diff(m["peak_displacement_mm"]) <= 1e-9)
    assert m["trials_to_10pct"] is not None and m["trials_to_10pct"] <= 5
    assert ratio[m["trials_to_10pct"]] < 0.1
    frozen = m["rho_frozen_from_trial"]
    assert frozen is not None and frozen <= m["trials_to_10pct"]
    assert all(c == 0.0 for c in m["rho_change"][frozen:])
    assert m["force_reduction_pct"] >= 50.0
    assert m["peak_spring_force_n"][-1] <= 0.5 * m["peak_spring_force_n"][0]
    assert m["mu"] == 0.04


def test_comparisons_and_variants_run(tmp_path):
    cfg = {"dt": 4e-3, "n_trials": 3, "equilibrium_k": [100.0], "compare": ["all_dofs",
           "online_avoidance"], "variants": ["scalar-gain"]}
    m = ca.run(cfg, tmp_path).metrics
    for block in (m["all_dofs"], m["online_avoidance"], m["variants"]["scalar-gain"]):
        assert len(block["displacement_ratio"]) == 3
        assert block["displacement_ratio"][-1] < 0.5     # every rule at least halves D here
    assert m["online_avoidance"]["force_reduction_pct"] >= 50.0


@pytest.mark.parametrize("cfg", [{"no_such_key": 1}, {"n_trials": 1}, {"variants": ["magic"]},
                                 {"compare": ["nothing"]}])
def test_bad_config(cfg, tmp_path):
    with pytest.raises(ParameterError):
        ca.run(cfg, tmp_path)
