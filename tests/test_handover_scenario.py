"""The ``handover`` scenario: small configuration end to end, metrics and figures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motorbase.errors import ParameterError
from motorbase.scenarios import handover
from motorbase.scenarios._base import to_jsonable

pytest.importorskip("matplotlib")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("handover")
    calls = []
    result = handover.run(handover.SMALL_CONFIG, out, progress=lambda *a: calls.append(a))
    return out, result, calls


def test_contract_and_configs():
    assert set(handover.SMALL_CONFIG) <= set(handover.DEFAULT_CONFIG)
    json.dumps(handover.DEFAULT_CONFIG)
    assert handover.DEFAULT_CONFIG["n_per_object"] >= 20  # the set size
    with pytest.raises(ParameterError, match="unknown config key"):
        handover.run({"objects_typo": []}, "unused")


def test_small_run_metrics(small):
    _out, result, calls = small
    m = result.metrics
    assert m["clips"] == 3 and m["recordings"] == 24 and m["onset_missing"] == 0
    assert 0 <= m["onset_error_s_median"] <= 0.1
    assert 0 <= m["final_hand_error_m_median"] <= 0.05
    assert m["robot_final_hand_error_m_median"] <= 0.05
    assert m["object_correct_pct_after_30pct"] >= 90.0
    assert m["rest_max_hand_displacement_m"] < 0.02
    assert m["rest_stream_started"] is False and m["rest_stream_max_hand_displacement_m"] < 0.02
    assert 0 < m["latency_us_median"] <= m["latency_us_p99"]
    conf = np.array(m["classification_confusion_at_50pct"])
    assert conf.shape == (3, 3) and conf.sum() == m["classification_clips"] == 36
    assert m["classification_accuracy_pct_by_fraction"]["1"] >= 90.0
    assert len(m["per_clip"]) == 3
    json.dumps(to_jsonable(m))  # metrics.json-ready
    assert calls[-1][0] == calls[-1][1] and all(a[0] <= a[1] for a in calls)


def test_figures_are_png(small):
    out, result, _calls = small
    assert set(result.figures) == {"motion", "onset_timing", "hand_configuration", "latency",
                                   "classification"}
    for path in result.figures.values():
        assert path.parent == out and path.read_bytes()[:8] == PNG_MAGIC
