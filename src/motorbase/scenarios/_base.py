"""What every scenario shares: its result type, config merging, JSON output and the runner.

A scenario is a module with

* ``DEFAULT_CONFIG: dict`` -- the embedded defaults ``motorbase demo`` runs,
* ``SMALL_CONFIG: dict`` -- a configuration that runs in a few seconds (tests, ``--small``),
* ``run(config: dict | None, out_dir: Path) -> ScenarioResult`` -- it may also accept a
  keyword ``progress`` (a :data:`ProgressCallback`), which the CLI then drives a progress
  bar with,
* optionally ``TITLE: str`` (one line for listings and the report),
* optionally ``TARGETS: list[Target]`` -- what the scenario must reach (metric, comparison,
  threshold, source). :func:`run_scenario` evaluates them against the metrics and writes them
  into ``metrics.json`` under ``"targets"`` with the measured value and ``passed``.

:func:`run_scenario` resolves a name in :data:`motorbase.scenarios.SCENARIOS`, runs it in
``OUT/NAME`` and writes ``OUT/NAME/metrics.json`` (the metrics) and ``OUT/NAME/run.json``
(the configuration used, wall time and versions) beside the scenario's PNG figures.
"""

from __future__ import annotations

import importlib
import inspect
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from ..core.serialization import write_json_atomic
from ..errors import ParameterError

__all__ = ["ScenarioResult", "ProgressCallback", "Target", "TargetOutcome", "evaluate_targets",
           "merge_config", "to_jsonable", "get_scenario", "scenario_names", "scenario_title",
           "run_scenario"]

ProgressCallback = Callable[[int, int, str], None]
"""``progress(done, total, what)``: ``done`` of ``total`` steps finished, now doing ``what``."""


_COMPARISONS: dict[str, Callable[[float, float], bool]] = {
    "<=": lambda v, t: v <= t,
    "<": lambda v, t: v < t,
    ">=": lambda v, t: v >= t,
    ">": lambda v, t: v > t,
    "==": lambda v, t: v == t,
}


@dataclass(frozen=True)
class Target:
    """One thing a scenario must reach: ``metrics[metric] <comparison> threshold``.

    Parameters
    ----------
    metric : str
        Key of the scenario's metrics (a dotted path ``"a.b"`` reads nested dicts).
    comparison : {"<=", "<", ">=", ">", "=="}
        How the measured value is compared with ``threshold``.
    threshold : float
        The bound, in the metric's unit (the unit is in the metric's name).
    source : str
        Where the bound comes from: a paper by author, year and figure or table
        ("Ijspeert et al. 2013, Fig. 4"), or the issue that set it ("issue 11").
    description : str, optional
        One line a reader of the report understands without the source.
    small : bool, default True
        Whether the target also applies to a ``--small`` run (set False for targets that
        only hold at full size, e.g. a count of 30 shapes).
    """

    metric: str
    comparison: str
    threshold: float
    source: str
    description: str = ""
    small: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.comparison, str) or self.comparison not in _COMPARISONS:
            raise ParameterError(f"target {self.metric!r}: comparison must be one of "
                                 f"{sorted(_COMPARISONS)}, got {self.comparison!r}")


@dataclass(frozen=True)
class TargetOutcome:
    """A :class:`Target` with its measured ``value`` (``None`` when missing / not finite)."""

    target: Target
    value: float | None
    passed: bool

    def to_dict(self) -> dict[str, Any]:
        return {"metric": self.target.metric, "comparison": self.target.comparison,
                "threshold": self.target.threshold, "source": self.target.source,
                "description": self.target.description, "value": self.value,
                "passed": self.passed}


def _lookup(metrics: Mapping[str, Any], key: str) -> Any:
    if key in metrics:
        return metrics[key]
    node: Any = metrics
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node


def evaluate_targets(targets: list[Target] | tuple[Target, ...], metrics: Mapping[str, Any],
                     small: bool = False) -> list[TargetOutcome]:
    """Compare each target with the measured metrics.

    A metric that is missing, not a number, or not finite fails its target (value ``None``).
    With ``small=True`` targets marked ``small=False`` are left out.
    """
    outcomes = []
    for target in targets:
        if small and not target.small:
            continue
        raw = _lookup(metrics, target.metric)
        value: float | None
        try:
            value = float(raw)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            value = None
        if value is not None and not math.isfinite(value):
            value = None
        passed = value is not None and bool(_COMPARISONS[target.comparison](value,
                                                                          target.threshold))
        outcomes.append(TargetOutcome(target, value, passed))
    return outcomes


@dataclass(frozen=True)
class ScenarioResult:
    """What a scenario returns.

    Attributes
    ----------
    metrics : dict
        JSON-serialisable numbers; every key names its unit (``rmse_mm_mean``,
        ``fit_time_ms_mean``), or the value is a count / a name.
    figures : dict of str to Path
        Figure name -> PNG file written by the scenario (inside its ``out_dir``).
    name : str
        Scenario name (filled in by :func:`run_scenario`).
    wall_time_s : float, optional
        Wall-clock time of ``run`` (filled in by :func:`run_scenario`).
    targets : tuple of TargetOutcome
        The scenario's targets evaluated on ``metrics`` (filled in by :func:`run_scenario`).
    small : bool
        Whether the run started from ``SMALL_CONFIG`` (filled in by :func:`run_scenario`).
    config : dict
        The resolved configuration the scenario ran with (filled in by :func:`run_scenario`).
    series : dict of str to dict, optional
        Data of the interactive report's figures (trajectories, the database per level), in
        the format of :mod:`motorbase.report.interactive`; written to ``series.json``.
    """

    metrics: dict[str, Any]
    figures: dict[str, Path] = field(default_factory=dict)
    name: str = ""
    wall_time_s: float | None = None
    targets: tuple[TargetOutcome, ...] = ()
    small: bool = False
    config: dict[str, Any] = field(default_factory=dict)
    series: dict[str, Any] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """True when every evaluated target passed (and vacuously when there are none)."""
        return all(o.passed for o in self.targets)


def merge_config(default: Mapping[str, Any], override: Mapping[str, Any] | None,
                 where: str = "scenario") -> dict[str, Any]:
    """``default`` updated by ``override``; nested dicts merge key by key.

    Raises
    ------
    ParameterError
        If ``override`` is not a mapping or holds keys that ``default`` does not know.
    """
    if not isinstance(default, Mapping):
        raise ParameterError(f"{where}: the default config must be a dict, got "
                             f"{type(default).__name__}")
    merged = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in default.items()}
    if override is None:
        return merged
    if not isinstance(override, Mapping):
        raise ParameterError(f"{where}: the config must be a JSON object / dict, "
                             f"got {type(override).__name__}")
    unknown = sorted(set(override) - set(default))
    if unknown:
        raise ParameterError(f"{where}: unknown config key(s) {unknown}; "
                             f"valid keys are {sorted(default)}")
    for key, value in override.items():
        base = default[key]
        if isinstance(base, Mapping) and base and isinstance(value, Mapping):
            merged[key] = merge_config(base, value, f"{where}.{key}")
        else:
            merged[key] = value
    return merged


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays, paths and tuples to JSON types; NaN/inf become ``None``."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, str):
        return value
    raise ParameterError(f"metric value {value!r} of type {type(value).__name__} "
                         "is not JSON-serialisable")


def _registry() -> dict[str, str]:
    from . import SCENARIOS

    return SCENARIOS


def scenario_names() -> list[str]:
    """Registered scenario names, in registry order."""
    return list(_registry())


def get_scenario(name: str) -> ModuleType:
    """Import the module of a registered scenario.

    Raises
    ------
    ParameterError
        For an unknown name (the message lists the registered ones).
    """
    registry = _registry()
    if not isinstance(name, str) or name not in registry:
        raise ParameterError(f"unknown scenario {name!r}; registered scenarios are "
                             f"{', '.join(registry) or '(none)'}")
    module = importlib.import_module(registry[name])
    for attr in ("run", "DEFAULT_CONFIG", "SMALL_CONFIG"):
        if not hasattr(module, attr):
            raise ParameterError(f"scenario module {module.__name__} has no {attr}; "
                                 "see motorbase.scenarios._base for the contract")
    return module


def scenario_title(name: str) -> str:
    """The scenario's ``TITLE``, else the first line of its module docstring."""
    module = get_scenario(name)
    title = getattr(module, "TITLE", None)
    if title:
        return str(title)
    doc = (module.__doc__ or "").strip().splitlines()
    return doc[0] if doc else name


def run_scenario(name: str, out_root: str | Path, config: Mapping[str, Any] | None = None,
                 small: bool = False,
                 progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run scenario ``name`` in ``out_root/name`` and write its ``metrics.json`` and ``run.json``.

    Parameters
    ----------
    name : str
        A key of :data:`motorbase.scenarios.SCENARIOS`.
    out_root : path
        Output folder; the scenario writes into ``out_root/name`` (created).
    config : dict, optional
        Overrides of the scenario's ``SMALL_CONFIG`` (``small=True``) or ``DEFAULT_CONFIG``.
    small : bool
        Start from ``SMALL_CONFIG``.
    progress : ProgressCallback, optional
        Passed on when the scenario's ``run`` accepts it.

    Returns
    -------
    ScenarioResult
        With ``name`` and ``wall_time_s`` set.
    """
    from .. import __version__

    module = get_scenario(name)
    base = module.SMALL_CONFIG if small else module.DEFAULT_CONFIG
    resolved = merge_config(base, config, where=name)
    out_dir = Path(out_root) / name
    out_dir.mkdir(parents=True, exist_ok=True)
    kwargs = {}
    if progress is not None and "progress" in inspect.signature(module.run).parameters:
        kwargs["progress"] = progress
    start = time.perf_counter()
    result = module.run(resolved, out_dir, **kwargs)
    wall = time.perf_counter() - start
    if not isinstance(result, ScenarioResult):
        raise ParameterError(f"scenario {name!r} returned {type(result).__name__}, "
                             "not a ScenarioResult")
    outcomes = tuple(evaluate_targets(list(getattr(module, "TARGETS", ())), result.metrics,
                                      small=small))
    result = replace(result, name=name, wall_time_s=wall, targets=outcomes, small=small,
                     config=resolved)
    metrics_out = dict(result.metrics)
    metrics_out["targets"] = [o.to_dict() for o in outcomes]
    write_json_atomic(out_dir / "metrics.json", to_jsonable(metrics_out))
    if result.series:
        write_json_atomic(out_dir / "series.json", to_jsonable(result.series))
    write_json_atomic(out_dir / "run.json", to_jsonable({
        "scenario": name, "small": small, "config": resolved, "wall_time_s": wall,
        "motorbase_version": __version__,
        "figures": {k: Path(v).name for k, v in result.figures.items()},
    }))
    return result
