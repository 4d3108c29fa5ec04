"""Part 3 of the gait scenario (:mod:`motorbase.scenarios.gait`): new transitions between clips.

The humanoid clips as lower-body joint vectors go into a motion store; every queried ordered
pair (a, b) is synthesized from a's last frame to b's first frame within the limits the index
derived from the clips, and answered or refused (the error type counted).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..core.trajectory import Trajectory
from ..database import MotionStore, SearchIndex, as_search_index, build_index, synthesize
from ..datasets import deepmimic
from ..errors import InfeasibleMovementError, MotorbaseError, ParameterError

__all__ = ["run_transitions", "transition_metrics", "transition_pairs"]


def transition_pairs(names: list[str], spec: Any) -> list[tuple[str, str]]:
    if spec == "all":
        return [(a, b) for a in names for b in names if a != b]
    pairs = [tuple(p) for p in spec]
    unknown = sorted({n for p in pairs for n in p} - set(names))
    if unknown or any(len(p) != 2 for p in pairs):
        raise ParameterError(f"gait: database.transitions must be \"all\" or [from, to] pairs of "
                             f"{names}; unknown {unknown}")
    return pairs  # type: ignore[return-value]


def _transition(index: SearchIndex, a: Trajectory, b: Trajectory, vmax: np.ndarray
                ) -> dict[str, Any]:
    """Synthesize a's last frame -> b's first frame within the index's derived limits.

    :func:`synthesize` applies the limits the index derived from its clips (time
    re-parametrisation of the join; a bridge leaving the box is refused with
    :class:`~motorbase.errors.InfeasibleMovementError`); the primitive's rollout is
    stretched by a longer ``tau`` (``rollout(limits=...)``) to meet them too.
    Both are checked again here with :meth:`Limits.check`, and their peak speeds compared with
    the demonstrations' (``vmax``, per dimension) independently of the limit code.
    """
    traj, prim, rep = synthesize(index, a.y[-1], b.y[0])
    rollout = prim.rollout(limits=index.limits)
    k_rollout = rollout.meta.get("time_scale", 1.0)
    peaks = [np.max(np.abs(x.yd), axis=0) for x in (traj, rollout)]
    ratios = [p / vmax for p in peaks]
    worst = int(np.argmax(np.maximum(*ratios)))
    pair = np.maximum(np.max(np.abs(a.yd), axis=0), np.max(np.abs(b.yd), axis=0))
    checks = [index.limits.check(x) for x in (traj, rollout)]
    return {"answered": True,
            "peak_speed_ratio": float(max(r.max() for r in ratios)),
            "rollout_peak_speed_ratio": float(ratios[1].max()),
            "peak_speed_ratio_vs_pair": float(max(np.max(p / pair) for p in peaks)),
            "worst_dim": a.meta["columns"][worst],
            "time_scale": float(rep.time_scale), "rollout_time_scale": float(k_rollout),
            "limit_ratios": {kind: max(c.ratios.get(kind, 0.0) for c in checks)
                             for kind in checks[0].ratios},
            "within_limits": all(c.ok for c in checks),
            "duration_s": float(traj.duration), "found_level": rep.found_level,
            "n_partial_paths": rep.n_partial_paths, "traj": traj}


def run_transitions(cfg: dict[str, Any], work: Path, report: Any) -> dict[str, Any]:
    names = [n for n in deepmimic.clip_names("humanoid3d") if n.startswith("humanoid3d_")]
    clips = {n: deepmimic.joint_vector(deepmimic.load_clip(n), cfg["joints"]).resample(cfg["dt"])
             for n in names}
    vmax = np.max([np.max(np.abs(c.yd), axis=0) for c in clips.values()], axis=0)
    store = MotionStore(work / "gait.db")
    start = time.perf_counter()
    store.add_clips(list(clips.values()), names=names)
    build_index(store, dt=cfg["dt"], limit_factor=cfg["speed_factor"],
                limit_margin=cfg["margin"])
    index = as_search_index(store)
    build_s = time.perf_counter() - start
    store.close()
    rows = []
    pairs = transition_pairs(names, cfg["transitions"])
    for k, (a, b) in enumerate(pairs):
        report(k, len(pairs), f"transition {a} -> {b}")
        row: dict[str, Any] = {"from": a, "to": b}
        t0 = time.perf_counter()
        try:
            row.update(_transition(index, clips[a], clips[b], vmax))
        except InfeasibleMovementError as exc:             # refused by the limits
            row.update(answered=False, error=type(exc).__name__, limit=exc.limit,
                       message=str(exc)[:200])
        except MotorbaseError as exc:                      # refused by search / join
            row.update(answered=False, error=type(exc).__name__, message=str(exc)[:200])
        except Exception as exc:  # noqa: BLE001 - counted: a crash is a finding, not a refusal
            row.update(answered=False, error=type(exc).__name__, message=str(exc)[:200],
                       unexplained=True)
        row["time_s"] = time.perf_counter() - t0
        rows.append(row)
    return {"rows": rows, "vmax": vmax, "build_s": build_s, "clips": clips,
            "limits": index.limits, "columns": clips[names[0]].meta["columns"]}


def transition_metrics(db: dict[str, Any], cfg: dict[str, Any]) -> dict[str, Any]:
    rows = db["rows"]
    answered = [r for r in rows if r["answered"]]

    def stat(key: str, fn: Any) -> float | None:
        values = [r[key] for r in answered]
        return float(fn(values)) if values else None

    refused: dict[str, int] = {}
    for r in rows:
        if not r["answered"] and not r.get("unexplained"):
            key = f"{r['error']}:{r['limit']}" if "limit" in r else r["error"]
            refused[key] = refused.get(key, 0) + 1
    table = {f"{r['from'].replace('humanoid3d_', '')}->{r['to'].replace('humanoid3d_', '')}":
             {k: v for k, v in r.items() if k not in ("traj", "from", "to")} for r in rows}
    return {"database_clips": len(db["clips"]), "database_dt_s": cfg["dt"],
            "database_columns": db["columns"],
            "demo_peak_speed": dict(zip(db["columns"], db["vmax"].tolist())),
            "derived_limits": db["limits"].to_dict(),
            "database_build_time_s": db["build_s"],
            "transitions_total": len(rows), "transitions_answered": len(answered),
            "transitions_refused": sum(refused.values()),
            "transitions_refused_infeasible": sum(v for k, v in refused.items()
                                                  if k.startswith("InfeasibleMovementError")),
            "transitions_refused_by_error": refused,
            "transitions_unexplained": sum(1 for r in rows if r.get("unexplained")),
            "transitions_outside_limits": sum(1 for r in answered if not r["within_limits"]),
            "transitions_time_scaled": sum(1 for r in answered if r["time_scale"] > 1.0
                                           or r["rollout_time_scale"] > 1.0),
            "time_scale_max": stat("time_scale", max),
            "peak_speed_ratio_max": stat("peak_speed_ratio", max),
            "peak_speed_ratio_median": stat("peak_speed_ratio", np.median),
            "rollout_peak_speed_ratio_max": stat("rollout_peak_speed_ratio", max),
            "peak_speed_ratio_vs_pair_max": stat("peak_speed_ratio_vs_pair", max),
            "peak_speed_ratio_vs_pair_median": stat("peak_speed_ratio_vs_pair", np.median),
            "peak_speed_factor": cfg["speed_factor"], "workspace_margin": cfg["margin"],
            "synthesize_time_ms_median": float(np.median([r["time_s"] for r in rows]) * 1e3),
            "transitions": table}
