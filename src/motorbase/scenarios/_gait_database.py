"""Part 3 of the gait scenario (:mod:`motorbase.scenarios.gait`): new transitions between clips.

The humanoid clips, as lower-body joint vectors, go into a motion store. Two query families
are synthesized within the limits the index derived from the clips, and each query is
answered or refused (the error type is counted):

* ``transitions``: ordered pairs (a, b) of clips, from a's last frame to b's first frame;
* ``random``: ``random_queries`` seeded draws (clip a, any frame) -> (clip b, any frame).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..database import MotionStore, SearchIndex, as_search_index, build_index, synthesize
from ..datasets import deepmimic
from ..errors import InfeasibleMovementError, MotorbaseError, ParameterError

__all__ = ["query_metrics", "run_transitions", "transition_metrics", "transition_pairs"]


def transition_pairs(names: list[str], spec: Any) -> list[tuple[str, str]]:
    """``"all"`` ordered pairs of distinct clips, or the given ``[from, to]`` pairs (checked)."""
    if spec == "all":
        return [(a, b) for a in names for b in names if a != b]
    pairs = [tuple(p) for p in spec]
    unknown = sorted({n for p in pairs for n in p} - set(names))
    if unknown or any(len(p) != 2 for p in pairs):
        raise ParameterError(f"gait: database.transitions must be \"all\" or [from, to] pairs of "
                             f"{names}; unknown {unknown}")
    return pairs  # type: ignore[return-value]


def _query(index: SearchIndex, start: np.ndarray, goal: np.ndarray, pair_peak: np.ndarray,
           vmax: np.ndarray, columns: list[str]) -> dict[str, Any]:
    """Synthesize ``start -> goal`` within the index's derived limits; measure it.

    :func:`synthesize` applies the limits the index derived from its clips (time
    re-parametrisation of the join; a bridge leaving the box is refused with
    :class:`~motorbase.errors.InfeasibleMovementError`); the primitive's rollout is
    stretched by a longer ``tau`` (``rollout(limits=...)``) to meet them too. Both are checked
    again with :meth:`Limits.check`, and their peak speeds compared with the demonstrations'
    (``vmax``, per dimension) and with the two clips queried (``pair_peak``), independently of
    the limit code.
    """
    traj, prim, rep = synthesize(index, start, goal)
    rollout = prim.rollout(limits=index.limits)
    peaks = [np.max(np.abs(x.yd), axis=0) for x in (traj, rollout)]
    ratios = [p / vmax for p in peaks]
    checks = [index.limits.check(x) for x in (traj, rollout)]
    return {"answered": True,
            "peak_speed_ratio": float(max(r.max() for r in ratios)),
            "rollout_peak_speed_ratio": float(ratios[1].max()),
            "peak_speed_ratio_vs_pair": float(max(np.max(p / pair_peak) for p in peaks)),
            "worst_dim": columns[int(np.argmax(np.maximum(*ratios)))],
            "time_scale": float(rep.time_scale),
            "rollout_time_scale": float(rollout.meta.get("time_scale", 1.0)),
            "limit_ratios": {kind: max(c.ratios.get(kind, 0.0) for c in checks)
                             for kind in checks[0].ratios},
            "within_limits": all(c.ok for c in checks),
            "duration_s": float(traj.duration), "found_level": rep.found_level,
            "n_partial_paths": rep.n_partial_paths, "traj": traj}


def _answer(row: dict[str, Any], ask: Any) -> dict[str, Any]:
    """``row`` updated with ``ask()``'s result, or with the refusal (or crash) it raised."""
    t0 = time.perf_counter()
    try:
        row.update(ask())
    except InfeasibleMovementError as exc:                 # refused by the limits
        row.update(answered=False, error=type(exc).__name__, limit=exc.limit,
                   message=str(exc)[:200])
    except MotorbaseError as exc:                          # refused by search / join
        row.update(answered=False, error=type(exc).__name__, message=str(exc)[:200])
    except Exception as exc:  # noqa: BLE001 - counted: a crash is a finding, not a refusal
        row.update(answered=False, error=type(exc).__name__, message=str(exc)[:200],
                   unexplained=True)
    row["time_s"] = time.perf_counter() - t0
    return row


def run_transitions(cfg: dict[str, Any], work: Path, report: Any) -> dict[str, Any]:
    """Build the 15-clip database in ``work`` and run both query families (module docstring)."""
    names = [n for n in deepmimic.clip_names("humanoid3d") if n.startswith("humanoid3d_")]
    clips = {n: deepmimic.joint_vector(deepmimic.load_clip(n), cfg["joints"]).resample(cfg["dt"])
             for n in names}
    peak = {n: np.max(np.abs(c.yd), axis=0) for n, c in clips.items()}
    vmax = np.max(list(peak.values()), axis=0)
    columns = clips[names[0]].meta["columns"]
    store = MotionStore(work / "gait.db")
    start = time.perf_counter()
    store.add_clips(list(clips.values()), names=names)
    build_index(store, dt=cfg["dt"], limit_factor=cfg["speed_factor"],
                limit_margin=cfg["margin"])
    index = as_search_index(store)
    build_s = time.perf_counter() - start
    store.close()

    def ask(a: str, i: int, b: str, j: int) -> Any:
        return lambda: _query(index, clips[a].y[i], clips[b].y[j],
                              np.maximum(peak[a], peak[b]), vmax, columns)

    pairs = transition_pairs(names, cfg["transitions"])
    rng = np.random.default_rng(cfg["seed"])
    draws = []
    for _ in range(cfg["random_queries"]):
        a, b = (names[k] for k in rng.integers(0, len(names), 2))
        draws.append((a, int(rng.integers(clips[a].n_steps)), b,
                      int(rng.integers(clips[b].n_steps))))
    total = len(pairs) + len(draws)
    rows, random_rows = [], []
    for k, (a, b) in enumerate(pairs):
        report(k, total, f"transition {a} -> {b}")
        rows.append(_answer({"from": a, "to": b}, ask(a, -1, b, 0)))
    for k, (a, i, b, j) in enumerate(draws):
        report(len(pairs) + k, total, f"random query {a}[{i}] -> {b}[{j}]")
        random_rows.append(_answer({"from": a, "frame_from": i, "to": b, "frame_to": j},
                                   ask(a, i, b, j)))
    return {"rows": rows, "random_rows": random_rows, "vmax": vmax, "build_s": build_s,
            "clips": clips, "limits": index.limits, "columns": columns}


def query_metrics(rows: list[dict[str, Any]], prefix: str) -> dict[str, Any]:
    """Counts (answered, refused by error, unexplained, outside limits) and ratios of ``rows``."""
    answered = [r for r in rows if r["answered"]]

    def stat(key: str, fn: Any) -> float | None:
        values = [r[key] for r in answered]
        return float(fn(values)) if values else None

    refused: dict[str, int] = {}
    for r in rows:
        if not r["answered"] and not r.get("unexplained"):
            key = f"{r['error']}:{r['limit']}" if "limit" in r else r["error"]
            refused[key] = refused.get(key, 0) + 1
    return {f"{prefix}_total": len(rows), f"{prefix}_answered": len(answered),
            f"{prefix}_refused": sum(refused.values()),
            f"{prefix}_refused_infeasible": sum(v for k, v in refused.items()
                                                if k.startswith("InfeasibleMovementError")),
            f"{prefix}_refused_by_error": refused,
            f"{prefix}_unexplained": sum(1 for r in rows if r.get("unexplained")),
            f"{prefix}_outside_limits": sum(1 for r in answered if not r["within_limits"]),
            f"{prefix}_time_scaled": sum(1 for r in answered if r["time_scale"] > 1.0
                                         or r["rollout_time_scale"] > 1.0),
            f"{prefix}_time_scale_max": stat("time_scale", max),
            f"{prefix}_peak_speed_ratio_max": stat("peak_speed_ratio", max),
            f"{prefix}_peak_speed_ratio_median": stat("peak_speed_ratio", np.median),
            f"{prefix}_rollout_peak_speed_ratio_max": stat("rollout_peak_speed_ratio", max),
            f"{prefix}_peak_speed_ratio_vs_pair_max": stat("peak_speed_ratio_vs_pair", max),
            f"{prefix}_peak_speed_ratio_vs_pair_median": stat("peak_speed_ratio_vs_pair",
                                                              np.median),
            f"{prefix}_time_ms_median": (float(np.median([r["time_s"] for r in rows]) * 1e3)
                                         if rows else None)}


def transition_metrics(db: dict[str, Any], cfg: dict[str, Any]) -> dict[str, Any]:
    """Scenario metrics of :func:`run_transitions` (``transitions_*``, ``random_*``)."""
    rows = db["rows"]
    table = {f"{r['from'].replace('humanoid3d_', '')}->{r['to'].replace('humanoid3d_', '')}":
             {k: v for k, v in r.items() if k not in ("traj", "from", "to")} for r in rows}
    transitions = query_metrics(rows, "transitions")
    everything = query_metrics(rows + db["random_rows"], "all")
    return {"database_clips": len(db["clips"]), "database_dt_s": cfg["dt"],
            "database_columns": db["columns"],
            "demo_peak_speed": dict(zip(db["columns"], db["vmax"].tolist())),
            "derived_limits": db["limits"].to_dict(),
            "database_build_time_s": db["build_s"],
            **transitions, **query_metrics(db["random_rows"], "random"),
            "peak_speed_ratio_max": everything["all_peak_speed_ratio_max"],
            "peak_speed_ratio_median": transitions["transitions_peak_speed_ratio_median"],
            "queries_unexplained": everything["all_unexplained"],
            "queries_outside_limits": everything["all_outside_limits"],
            "peak_speed_factor": cfg["speed_factor"], "workspace_margin": cfg["margin"],
            "random_seed": cfg["seed"], "transitions": table}
