"""LASA cross-shape search: new movements between the start points of different shapes.

All 30 LASA shapes x 7 demonstrations (Khansari-Zadeh & Billard 2011) go into one search
database as clips -- positions only, resampled to ``dt = 0.01`` s by
:func:`~motorbase.database.build_index` -- as in the report of issue 11. Query (A, B): from
the first sample of A's demonstration 0 to the first sample of B's demonstration 1 (so
A = B is a short move between two demonstrated start points). Every query must be answered
within the limits the index derived from its clips (box + 10 % margin, peak speed /
acceleration / jerk x 1.5, :meth:`motorbase.Limits.from_demonstrations`), or refused with
:class:`~motorbase.errors.InfeasibleMovementError` or a documented search error
(:class:`~motorbase.errors.ParameterError`); :func:`lasa_cross` counts each.
``max_speed_ratio`` is the new movements' peak speed over the database's (the bound's
reference, limit 1.5); ``max_speed_ratio_own_shapes`` over the faster of the two shapes' own
demonstrations (not bounded by the index: it is a statement about all its clips).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..core.trajectory import Trajectory
from ..database import MotionStore, SearchIndex, build_index
from ..database.synthesize import synthesize
from ..errors import InfeasibleMovementError, ParameterError

__all__ = ["build_lasa_index", "lasa_cross"]


def build_lasa_index(shapes: dict[str, list[Trajectory]], dt: float = 0.01
                     ) -> tuple[SearchIndex, float]:
    """In-memory index of every demonstration (positions only) and the demos' peak speed
    (mm/s, at ``dt``, the speed the derived limits multiply)."""
    clips = [Trajectory(d.t, d.y) for demos in shapes.values() for d in demos]
    store = MotionStore(":memory:")
    store.add_clips(clips)
    build_index(store, dt=dt)
    index = SearchIndex.from_store(store)
    store.close()
    peak = max(float(np.linalg.norm(c.resample(dt).yd, axis=1).max()) for c in clips)
    return index, peak


def lasa_cross(index: SearchIndex, shapes: dict[str, list[Trajectory]], demo_speed: float,
               n_pairs: int | None = None, seed: int = 0) -> dict[str, Any]:
    """Run the shape-to-shape queries (all ``len(shapes)^2``, or a seeded subset of
    ``n_pairs``) and count answered / refused; ratios are against ``demo_speed`` (mm/s)."""
    names = sorted(shapes)
    pairs = [(a, b) for a in names for b in names]
    if n_pairs is not None and n_pairs < len(pairs):
        pick = np.random.default_rng(seed).choice(len(pairs), size=n_pairs, replace=False)
        pairs = [pairs[i] for i in sorted(pick)]
    counts = {"answered": 0, "refused_infeasible": 0, "refused_search": 0,
              "answered_beyond_limits": 0, "time_scaled": 0}
    speed_ratio, own_ratio, stretch, refusals = [], [], [], []
    own = {name: max(float(np.linalg.norm(np.gradient(d.y, d.t, axis=0), axis=1).max())
                     for d in demos) for name, demos in shapes.items()}
    start_time = time.perf_counter()
    for a, b in pairs:
        start, goal = shapes[a][0].y[0], shapes[b][1].y[0]
        try:
            traj, _, rep = synthesize(index, start, goal)
        except InfeasibleMovementError as exc:
            counts["refused_infeasible"] += 1
            refusals.append(f"{a} -> {b}: {exc.limit}")
            continue
        except ParameterError as exc:
            counts["refused_search"] += 1
            refusals.append(f"{a} -> {b}: {str(exc)[:80]}")
            continue
        counts["answered"] += 1
        counts["answered_beyond_limits"] += int(not index.limits.check(traj).ok)
        counts["time_scaled"] += int(rep.time_scale > 1.0)
        peak = float(np.linalg.norm(traj.yd, axis=1).max())
        speed_ratio.append(peak / demo_speed)
        own_ratio.append(peak / max(own[a], own[b]))
        stretch.append(rep.time_scale)
    ratios = np.asarray(speed_ratio) if speed_ratio else np.zeros(1)
    return {"n_queries": len(pairs), **counts,
            "max_speed_ratio": float(ratios.max()),
            "median_speed_ratio": float(np.median(ratios)),
            "max_speed_ratio_own_shapes": float(max(own_ratio, default=0.0)),
            "max_time_scale": float(max(stretch, default=1.0)),
            "demo_peak_speed_mm_s": demo_speed,
            "wall_time_s": time.perf_counter() - start_time,
            "refusals": refusals[:20]}
