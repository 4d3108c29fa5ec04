"""Scenario targets: declared per scenario, evaluated against the metrics, written to JSON."""

import math

import pytest

from motorbase.errors import ParameterError
from motorbase.scenarios import Target, evaluate_targets


def test_comparisons_and_missing_values():
    targets = [Target("a", "<=", 1.0, "issue 16"), Target("b.c", ">", 2.0, "issue 16"),
               Target("missing", "<", 5.0, "issue 16"), Target("nan", "<", 5.0, "issue 16"),
               Target("text", "<", 5.0, "issue 16")]
    metrics = {"a": 1.0, "b": {"c": 2.0}, "nan": math.nan, "text": "x"}
    out = evaluate_targets(targets, metrics)
    assert [o.passed for o in out] == [True, False, False, False, False]
    assert [o.value for o in out] == [1.0, 2.0, None, None, None]
    assert out[0].to_dict()["source"] == "issue 16"


def test_small_runs_leave_out_full_size_targets():
    targets = [Target("n", ">=", 30, "issue 16", small=False), Target("n", ">=", 3, "issue 16")]
    assert len(evaluate_targets(targets, {"n": 3}, small=True)) == 1
    assert [o.passed for o in evaluate_targets(targets, {"n": 3})] == [False, True]


def test_unknown_comparison_is_refused():
    with pytest.raises(ParameterError, match="comparison"):
        Target("a", "=<", 1.0, "issue 16")
