"""Seed experiments: each scenario runs end to end and returns metrics and figures.

``SCENARIOS`` maps a scenario name to the module that implements it (imported only when the
scenario runs). Adding a scenario is one line here plus its module; the module contract is
in :mod:`motorbase.scenarios._base`. ``motorbase run NAME`` runs one, ``motorbase demo`` all.
"""

from ._base import (
                    ProgressCallback,
                    ScenarioResult,
                    Target,
                    TargetOutcome,
                    evaluate_targets,
                    get_scenario,
                    merge_config,
                    run_scenario,
                    scenario_names,
                    scenario_title,
                    to_jsonable,
)

SCENARIOS: dict[str, str] = {
    "lasa": "motorbase.scenarios.lasa",
    "periodic": "motorbase.scenarios.periodic",
    "coupled_agents": "motorbase.scenarios.coupled_agents",
    "ilc": "motorbase.scenarios.ilc",
    "discovery": "motorbase.scenarios.discovery",
    "handover": "motorbase.scenarios.handover",
    "gait": "motorbase.scenarios.gait",
    "promp": "motorbase.scenarios.promp",
    "policy": "motorbase.scenarios.policy",
    "runtime": "motorbase.scenarios.runtime",
}

__all__ = ["SCENARIOS", "ScenarioResult", "Target", "TargetOutcome", "evaluate_targets", "ProgressCallback", "run_scenario", "get_scenario",
           "scenario_names", "scenario_title", "merge_config", "to_jsonable"]
