"""Tests of the discovery scenario (spec 2.7.5 counting, 2.8 generator)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motorbase.errors import ParameterError
from motorbase.scenarios import discovery


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    return discovery.run(discovery.SMALL_CONFIG, tmp_path_factory.mktemp("discovery"))


def test_new_connections_match_the_analytic_count(small):
    cfg = discovery.SMALL_CONFIG
    n_goals = cfg["n_series"] * cfg["per_series"]
    expected = cfg["n_starts"] * n_goals - n_goals          # every goal demonstrated once
    m = small.metrics
    assert m["expected_new"] == expected == 30
    assert m["new_found"] == expected and m["new_not_found"] == 0


def test_new_movements_reach_their_goals_without_collisions(small):
    m = small.metrics
    assert m["goal_error_pct_max"] < 1.0                   # within 1 % of the workspace
    assert m["collisions"] == 0
    assert m["peak_jerk_ratio_max"] < 1.5                  # measured 1.0 on the defaults
    json.dumps(m)


def test_demonstrations_avoid_obstacles_and_pass_the_hub():
    demos, starts, _, pairs = discovery.make_demonstrations(discovery.DEFAULT_CONFIG)
    assert len(demos) == 30 and len(set(pairs)) == 30 and len(starts) == 7
    assert sorted(g for _, g in pairs) == list(range(30))
    for d in demos:
        assert not discovery.collides(d.y)
        hub = np.min(np.linalg.norm(d.y - discovery.HUB[0], axis=1))
        assert hub < 0.01


def test_bad_config():
    with pytest.raises(ParameterError, match="unknown config"):
        discovery.run({"n_start": 3}, None)
    with pytest.raises(ParameterError, match="at least"):
        discovery.run({"n_starts": 40, "figures": False}, None)
