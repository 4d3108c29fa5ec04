"""Read scenario results back from a run folder (``OUT/NAME/metrics.json`` and ``run.json``).

So a report can be written again, or in another form, without running the scenarios again.
"""

from __future__ import annotations

from pathlib import Path

from ..core.serialization import read_json
from ..errors import ParameterError
from ..scenarios._base import ScenarioResult, Target, TargetOutcome, scenario_names

__all__ = ["load_results"]


def _outcomes(entries: list[dict]) -> tuple[TargetOutcome, ...]:
    out = []
    for e in entries:
        target = Target(e["metric"], e["comparison"], float(e["threshold"]), e["source"],
                        e.get("description", ""))
        out.append(TargetOutcome(target, e.get("value"), bool(e["passed"])))
    return tuple(out)


def load_results(out_root: str | Path) -> list[ScenarioResult]:
    """The results of the scenario runs in ``out_root`` (every ``NAME/run.json`` there).

    Parameters
    ----------
    out_root : path
        A folder written by ``motorbase demo`` or ``motorbase run`` (``--out``).

    Returns
    -------
    list of ScenarioResult
        In registry order (then by name), with metrics, figures (absolute paths), targets, ``small``,
        ``config`` and wall time as written by :func:`~motorbase.scenarios.run_scenario`.

    Raises
    ------
    ParameterError
        When ``out_root`` holds no scenario run.
    """
    root = Path(out_root)
    results = []
    for run_file in sorted(root.glob("*/run.json")):
        folder = run_file.parent
        info = read_json(run_file)
        metrics = read_json(folder / "metrics.json")
        outcomes = _outcomes(metrics.pop("targets", []))
        figures = {k: folder / v for k, v in info.get("figures", {}).items()}
        series = read_json(folder / "series.json") if (folder / "series.json").is_file() else {}
        results.append(ScenarioResult(metrics, figures, name=info.get("scenario", folder.name),
                                      wall_time_s=info.get("wall_time_s"), targets=outcomes,
                                      small=bool(info.get("small", False)),
                                      config=info.get("config", {}), series=series))
    order = {name: i for i, name in enumerate(scenario_names())}
    results.sort(key=lambda r: (order.get(r.name, len(order)), r.name))
    if not results:
        raise ParameterError(f"{root}: no scenario runs here (no NAME/run.json); write them with "
                             f"'motorbase demo --out {root}' or 'motorbase run NAME --out {root}'")
    return results
