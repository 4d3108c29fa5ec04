"""Discovery: new reaching movements found by search in a database of 30 demonstrations.

Deniša & Ude 2015, with a generator of known combinatorics. A planar
workspace (m) has two obstacles with a gap (the *hub*) between them. ``n_starts`` start
regions lie on the left and ``n_series x per_series`` object positions (goals) on the right.
Demonstration ``(s, j)`` -- series s, object j -- is a rest-to-rest minimum-jerk movement
from start region ``(per_series s + j) mod n_starts`` through the hub to goal ``(s, j)``, with
small random perturbations (seeded). Every goal is demonstrated once, so the hub merges all
demonstrations in the graph and the expected number of new start -> goal connections is
``n_starts * n_goals - n_demos`` (7 x 30 - 30 = 180 for the defaults). Grouped by the goal
series they form ``n_series`` new series of ``(n_starts - 1) * per_series`` movements.

For every undemonstrated pair, :func:`~motorbase.database.synthesize.synthesize` searches the
index, joins the partial paths and encodes the result as a primitive (config ``primitive``:
``"modified"``, default, a :class:`~motorbase.ModifiedDMP`, Kulvicius et al. 2012, or
``"dmp"``, the standard DMP). A movement counts as *found* when the primitive's rollout ends
within ``goal_tolerance`` of the workspace size of its goal and neither the joined trajectory
nor the rollout enters an obstacle. The standard DMP's spring pulls with ``alpha_z beta_z
(g - y0) / tau^2`` at t = 0, which the fitted forcing term cancels only roughly: its rollouts
reached 1.89x the demonstrations' peak jerk (level 6), the ModifiedDMP's 0.65x.

Generalisation: per start region, the movements to all goals (synthesised) form a series;
LWR (and GPR when scikit-learn is present) is fitted with the held-out object positions
left out and predicts them; the error is the RMSE on normalised time against the
synthesised movement, relative to its range.

Metrics: counts (``expected_new``, ``new_found``, ``new_not_found``), ``goal_error_pct_max``,
``peak_jerk_ratio_*`` (new movement over the demonstrations' largest peak jerk: the joined
trajectory; ``dmp_peak_jerk_ratio_*``: the primitive's rollout), ``collisions``,
``reproduction_rmse_pct_max`` (demonstrated pairs synthesised again at the same level;
``..._deepest``: at the deepest level),
``generalisation_rmse_pct_*``, timings.

LASA part (config ``lasa``, extra ``data``; skipped with ``lasa_status`` saying why when the
data set is not installed): the 7 demonstrations of every configured LASA shape
(Khansari-Zadeh & Billard 2011; positions in mm, each with its own step) go into one store
and one index, resampled to the common step ``lasa.dt`` by ``build_index``. Every shape ends
at the origin, so the shapes share the goal region. Queries: each shape's mean start ->
the shared goal (``to_goal``), and each ordered pair of shapes whose mean starts are at
least ``min_distance`` of the workspace apart, start of a -> start of b (``between``: no
demonstration goes there, so the search climbs and joins partial paths of several shapes).
A result is *found* when its primitive's rollout (``lasa.primitive``) ends within
``goal_tolerance`` of the workspace size of its goal and *new* when it is also farther than
``new_threshold`` (RMS on normalised time) from every demonstration. Metrics ``lasa_*``:
counts per family, goal errors (mm), peak jerk over the largest peak jerk of the
demonstrations of the shapes involved, partial paths, timings; figure
``lasa_movements.png``: demonstrations beside the new movements.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..core.trajectory import Trajectory
from ..database.join import min_jerk_join
from ..database.search import SearchIndex
from ..database.synthesize import peak_jerk, synthesize
from ..errors import MissingExtraError, ParameterError
from ..generalize import Generalizer
from ._base import ProgressCallback, ScenarioResult, Target, merge_config
from ._series import database_series

__all__ = ["TARGETS", "ABOUT", "CAPTIONS", 
    "DEFAULT_CONFIG",
    "HEADLINE",
    "SMALL_CONFIG",
    "TITLE",
    "collides",
    "make_demonstrations",
    "run",
]

TITLE = "Discovery: new reaching movements found by searching a database of demonstrations"
HEADLINE = ["new_found", "expected_new", "goal_error_pct_max", "peak_jerk_ratio_max",
            "generalisation_rmse_pct_max", "lasa_new_movements"]

TARGETS = [
    Target("new_not_found", "==", 0, "issue 4 (Deniša & Ude 2015)",
           "every undemonstrated start -> goal pair was connected"),
    Target("new_found", ">=", 180, "issue 4 (Deniša & Ude 2015: 180 new movements from 30 "
           "demonstrations)", "new movements found", small=False),
    Target("goal_error_pct_max", "<=", 1.0, "issue 4 (Deniša & Ude 2015)",
           "end of each new movement to its goal, % of the workspace size"),
    Target("peak_jerk_ratio_max", "<=", 1.0, "issue 4 (Deniša & Ude 2015)",
           "peak jerk of the new movements over the demonstrations' peak"),
    Target("collisions", "==", 0, "issue 4", "new movements entering an obstacle"),
    Target("generalisation_rmse_pct_max", "<", 2.0, "issue 4 (Deniša & Ude 2015)",
           "held-out object positions, RMSE in % of the movement range", small=False),
]
ABOUT = (
    "Reproduces the discovery experiment of Deniša & Ude (2015): 30 demonstrated reaching "
    "movements go into a motion database (binary tree of clusters and transition graphs per "
    "level); searching the graph finds start -> goal movements nobody demonstrated (7 x 30 - "
    "30 = 180 at full size), joined with minimal jerk and encoded as primitives; statistical "
    "generalisation then predicts held-out object positions. Percentages (suffix _pct) are of "
    "the workspace size or the movement range. The LASA part (lasa_*) does the same on the real "
    "handwriting data. Figures: demonstrations and new movements in the workspace, the tree and "
    "graph per level, and movements found between LASA shapes.")
CAPTIONS = {
    "movements": "Demonstrated (grey) and newly found movements (colour) in the planar "
                 "workspace (m) with the two obstacles.",
    "tree_graph": "The database's cluster tree and transition graph at selected levels.",
    "lasa_movements": "New movements found between LASA shapes (mm).",
}

DEFAULT_CONFIG: dict[str, Any] = {
    "n_starts": 7, "n_series": 6, "per_series": 5,
    "duration_s": 2.0, "dt": 0.01, "seed": 0,
    "start_noise_m": 0.003, "hub_noise_m": 0.002,
    "level": -1,                # target level (negative: from the deepest)
    "graph_level": 6,           # level of the transition-graph figure (readable size)
    "lam": 0.1,                 # joining fidelity (see synthesize)
    "primitive": "modified",    # encoding of the new movements: "modified" or "dmp"
    "goal_tolerance": 0.01,     # fraction of the workspace size
    "heldout": [[1, 1], [2, 3], [3, 2], [4, 1]],   # (series, object) left out per start
    "gpr": True,
    "figures": True,
    "lasa": {                   # second part: the real LASA demonstrations (extra "data")
        "enabled": True,
        "shapes": "all",        # "all" or a list of shape names (>= 2)
        "dt": 0.01,             # common step (s) every demonstration is resampled to
        "level": 11,            # target level (negative: from the deepest)
        "lam": 0.1,
        "primitive": "modified",   # encoding: "modified" (ModifiedDMP) or "dmp"
        "max_between": None,    # cap on the ordered shape pairs start_a -> start_b
        "min_distance": 0.1,    # ... whose starts are this far apart (of the workspace size)
        "goal_tolerance": 0.01,   # fraction of the workspace size
        "new_threshold": 0.05,    # RMS distance to every demonstration / workspace size
        "max_plotted": 60,
    },
}
SMALL_CONFIG: dict[str, Any] = {
    **DEFAULT_CONFIG, "n_starts": 4, "n_series": 2, "heldout": [[0, 2], [1, 2]], "gpr": False,
    "figures": False,
    "lasa": {**DEFAULT_CONFIG["lasa"], "shapes": ["Angle", "Sine", "Worm", "Snake"]}}

HUB = np.array([[0.45, 0.0], [0.60, 0.0]])
OBSTACLES = ((0.45, 0.60, 0.06, 0.5), (0.45, 0.60, -0.5, -0.06))   # x0, x1, y0, y1 (m)
_VIA_TIMES = (0.0, 0.4, 0.6, 1.0)                                  # fractions of duration


def _layout(cfg: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int]]]:
    """Start regions (S, 2), goals (G, 2) and the demonstrated (start, goal) pairs."""
    n_s, n_series, per = cfg["n_starts"], cfg["n_series"], cfg["per_series"]
    if min(n_s, n_series, per) < 1 or n_series * per < n_s:
        raise ParameterError(f"discovery: need n_starts, n_series, per_series >= 1 and at least "
                             f"as many goals as starts, got {n_s}, {n_series}, {per}")
    starts = np.c_[np.zeros(n_s), np.linspace(-0.3, 0.3, n_s)]
    rows = np.linspace(-0.25, 0.25, n_series) if n_series > 1 else np.zeros(1)
    goals = np.array([[0.85 + 0.05 * j, rows[s]] for s in range(n_series) for j in range(per)])
    pairs = [((per * s + j) % n_s, per * s + j) for s in range(n_series) for j in range(per)]
    return starts, goals, pairs


def make_demonstrations(cfg: dict[str, Any]) -> tuple[list[Trajectory], np.ndarray, np.ndarray,
                                                       list[tuple[int, int]]]:
    """The demonstrations, start regions, goals and demonstrated pairs of a configuration."""
    starts, goals, pairs = _layout(cfg)
    rng = np.random.default_rng(cfg["seed"])
    times = np.asarray(_VIA_TIMES) * cfg["duration_s"]
    demos = []
    for k, (r, g) in enumerate(pairs):
        points = np.vstack([starts[r] + rng.normal(0, cfg["start_noise_m"], 2),
                            HUB + rng.normal(0, cfg["hub_noise_m"], HUB.shape), goals[g]])
        traj = min_jerk_join([(times, points)], dt=cfg["dt"], lam=np.inf).trajectory
        demos.append(traj.with_meta(name=f"demo{k}", start_region=r, goal=g, units="m"))
    return demos, starts, goals, pairs


def collides(y: np.ndarray) -> bool:
    """Whether any sample of the path (T, 2) lies inside an obstacle."""
    return any(bool(np.any((y[:, 0] > x0) & (y[:, 0] < x1) & (y[:, 1] > y0) & (y[:, 1] < y1)))
               for x0, x1, y0, y1 in OBSTACLES)


def _normalised_rmse(a: Trajectory, b: Trajectory) -> float:
    s = np.linspace(0.0, 1.0, 200)
    ya = np.column_stack([np.interp(s * a.duration, a.t - a.t[0], a.y[:, d]) for d in range(2)])
    yb = np.column_stack([np.interp(s * b.duration, b.t - b.t[0], b.y[:, d]) for d in range(2)])
    return float(np.sqrt(np.mean(np.sum((ya - yb) ** 2, axis=1))) / np.ptp(b.y, axis=0).max())


def _discover(index, cfg, starts, goals, pairs, peak_demo, size, progress) -> dict[str, Any]:
    demonstrated = set(pairs)
    todo = [(r, g) for r in range(len(starts)) for g in range(len(goals))
            if (r, g) not in demonstrated]
    found: dict[tuple[int, int], Trajectory] = {}
    rows, times = [], []
    for i, (r, g) in enumerate(todo):
        t0 = time.perf_counter()
        traj, dmp, rep = synthesize(index, starts[r], goals[g], level=cfg["level"], lam=cfg["lam"],
                                    primitive=cfg["primitive"])
        times.append(time.perf_counter() - t0)
        rollout = dmp.rollout()
        hit = bool(collides(traj.y) or collides(rollout.y))
        ok = rep.dmp_goal_error <= cfg["goal_tolerance"] * size and not hit
        rows.append((rep.dmp_goal_error / size, rep.peak_jerk / peak_demo,
                     rep.dmp_peak_jerk / peak_demo, hit, ok, rep.n_partial_paths))
        if ok:
            found[(r, g)] = traj
        if progress is not None:
            progress(i + 1, len(todo), f"start {r} -> goal {g}")
    arr = np.array(rows, dtype=float)
    return {"found": found, "todo": todo, "rows": arr, "times": np.array(times)}


def _generalise(index, cfg, starts, goals, found, demos, pairs) -> dict[str, Any]:
    per = cfg["per_series"]
    held = {per * s + j for s, j in cfg["heldout"]}
    methods = ["lwr"] + (["gpr"] if cfg["gpr"] and _has_sklearn() else [])
    by_pair = dict(found)
    for demo, pair in zip(demos, pairs):
        by_pair[pair] = synthesize(index, starts[pair[0]], goals[pair[1]], level=cfg["level"],
                                   lam=cfg["lam"])[0]
    errors: dict[str, list[float]] = {m: [] for m in methods}
    for r in range(len(starts)):
        train = [g for g in range(len(goals)) if g not in held and (r, g) in by_pair]
        test = [g for g in held if (r, g) in by_pair]
        if len(train) < 3 or not test:
            continue
        for m in methods:
            gen = Generalizer(m).fit(goals[train], [by_pair[(r, g)] for g in train])
            errors[m] += [_normalised_rmse(gen.predict_trajectory(goals[g]), by_pair[(r, g)])
                          for g in test]
    return {m: np.array(e) for m, e in errors.items()}


def _has_sklearn() -> bool:
    try:
        import sklearn  # noqa: F401
    except ImportError:
        return False
    return True


def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the discovery scenario (module docstring); figures go to ``out_dir``."""
    cfg = merge_config(DEFAULT_CONFIG, config, where="discovery")
    demos, starts, goals, pairs = make_demonstrations(cfg)
    t0 = time.perf_counter()
    index = SearchIndex.build(demos)
    build_s = time.perf_counter() - t0
    peak_demo = max(peak_jerk(d) for d in demos)
    size = float(np.linalg.norm(np.ptp(np.vstack([d.y for d in demos]), axis=0)))
    disc = _discover(index, cfg, starts, goals, pairs, peak_demo, size, progress)
    rows = disc["rows"]
    repro = [_normalised_rmse(synthesize(index, d.y[0], d.y[-1], level=cfg["level"],
                                         lam=cfg["lam"])[0], d) for d in demos]
    deepest = index.tree._level(cfg["level"]) == index.tree.n_levels - 1
    repro_deep = repro if deepest else [
        _normalised_rmse(synthesize(index, d.y[0], d.y[-1], level=-1, lam=cfg["lam"])[0], d)
        for d in demos]
    gen = _generalise(index, cfg, starts, goals, disc["found"], demos, pairs)
    metrics: dict[str, Any] = {
        "n_demonstrations": len(demos), "n_starts": len(starts), "n_goals": len(goals),
        "expected_new": len(disc["todo"]), "new_found": len(disc["found"]),
        "new_not_found": len(disc["todo"]) - len(disc["found"]),
        "new_series": int(cfg["n_series"]),
        "level": index.tree._level(cfg["level"]), "n_levels": index.tree.n_levels,
        "n_nodes": index.tree.n_nodes, "workspace_size_m": size,
        "goal_error_pct_max": 100 * float(rows[:, 0].max()),
        "goal_error_pct_median": 100 * float(np.median(rows[:, 0])),
        "peak_jerk_demo_m_s3": peak_demo,
        "peak_jerk_ratio_median": float(np.median(rows[:, 1])),
        "peak_jerk_ratio_max": float(rows[:, 1].max()),
        "dmp_peak_jerk_ratio_median": float(np.median(rows[:, 2])),
        "dmp_peak_jerk_ratio_max": float(rows[:, 2].max()),
        "collisions": int(rows[:, 3].sum()),
        "partial_paths_max": int(rows[:, 5].max()),
        "reproduction_rmse_pct_max": 100 * float(np.max(repro)),
        "reproduction_rmse_pct_max_deepest": 100 * float(np.max(repro_deep)),
        "build_time_ms": 1e3 * build_s,
        "synthesize_time_ms_median": 1e3 * float(np.median(disc["times"])),
    }
    for m, e in gen.items():
        if e.size:
            metrics[f"generalisation_rmse_pct_{m}_median"] = 100 * float(np.median(e))
            metrics[f"generalisation_rmse_pct_{m}_max"] = 100 * float(e.max())
    metrics["generalisation_rmse_pct_max"] = max(
        (metrics[k] for k in metrics if k.startswith("generalisation_rmse_pct_")
         and k.endswith("_max")), default=float("nan"))
    figures = _figures(out_dir, demos, disc["found"], index, cfg) if cfg["figures"] else {}
    lc = cfg["lasa"]
    if lc["enabled"]:
        try:
            part = _lasa_part(lc, progress)
        except MissingExtraError as exc:
            metrics["lasa_status"] = f"skipped: {exc}"
        else:
            metrics["lasa_status"] = "ok"
            metrics.update(_lasa_metrics(part, lc))
            if cfg["figures"]:
                figures["lasa_movements"] = _lasa_figure(out_dir, part, lc["max_plotted"])
    series = database_series(index, demos, list(disc["found"].values()), units="m")
    return ScenarioResult(metrics, figures, series=series)


# ------------------------------------------------------------------- LASA part
def _lasa_queries(names: list[str], starts: np.ndarray, max_between: int | None,
                  min_distance: float):
    """``(family, shape a, shape b or None, start, goal)``: every shape's mean start to the
    shared goal (the origin), and ordered pairs of shapes' mean starts at least
    ``min_distance`` (mm) apart (shapes that start in one region are not "between")."""
    queries = [("to_goal", a, None, starts[i], np.zeros(2)) for i, a in enumerate(names)]
    between = [(i, j) for i in range(len(names)) for j in range(len(names))
               if np.linalg.norm(starts[i] - starts[j]) >= min_distance]
    if max_between is not None and len(between) > max_between:
        keep = np.linspace(0, len(between) - 1, int(max_between)).round().astype(int)
        between = [between[k] for k in keep]
    queries += [("between", names[i], names[j], starts[i], starts[j]) for i, j in between]
    return queries


def _time_normalised(y: np.ndarray, t: np.ndarray, n: int = 100) -> np.ndarray:
    s = np.linspace(t[0], t[-1], n)
    return np.column_stack([np.interp(s, t, y[:, d]) for d in range(y.shape[1])])


def _lasa_part(lc: dict[str, Any], progress: ProgressCallback | None) -> dict[str, Any]:
    """All LASA shapes in one database; new movements to the shared goal and between shapes.

    Demonstrations keep their own steps in the store; ``build_index(dt=...)`` resamples them
    onto one step. A result is *found* when its primitive's rollout ends within
    ``goal_tolerance`` of the workspace size of the goal, and *new* when it is also farther
    than ``new_threshold`` (RMS on normalised time, fraction of the workspace size) from
    every demonstration.
    """
    from ..database import MotionStore, SearchIndex, build_index
    from ..datasets import lasa

    shapes = lc["shapes"]
    if shapes != "all" and (isinstance(shapes, str) or not isinstance(shapes, (list, tuple))
                            or len(shapes) < 2):
        raise ParameterError(f"discovery: lasa.shapes must be \"all\" or a list of at least 2 "
                             f"shape names, got {shapes!r}")
    names = lasa.shape_names() if shapes == "all" else list(shapes)
    raw = {name: lasa.load_shape(name) for name in names}
    t0 = time.perf_counter()
    with MotionStore(":memory:") as store:
        store.add_clips([d for name in names for d in raw[name]])
        index = SearchIndex.from_stored(build_index(store, dt=lc["dt"]))
    build_s = time.perf_counter() - t0
    demos = {name: [d.resample(lc["dt"]) for d in raw[name]] for name in names}
    peak = {name: max(peak_jerk(d) for d in demos[name]) for name in names}
    every = [d for name in names for d in demos[name]]
    size = float(np.linalg.norm(np.ptp(np.vstack([d.y for d in every]), axis=0)))
    reference = np.stack([_time_normalised(d.y, d.t) for d in every])       # (K, 100, 2)
    starts = np.array([np.mean([d.y[0] for d in demos[name]], axis=0) for name in names])
    queries = _lasa_queries(names, starts, lc["max_between"], lc["min_distance"] * size)
    rows, new, times = [], [], []
    for k, (family, a, b, start, goal) in enumerate(queries):
        t1 = time.perf_counter()
        traj, _, rep = synthesize(index, start, goal, level=lc["level"], lam=lc["lam"],
                                  primitive=lc["primitive"])
        times.append(time.perf_counter() - t1)
        ref = max(peak[a], peak[b]) if b is not None else peak[a]
        nearest = np.sqrt(np.mean(np.sum((reference - _time_normalised(traj.y, traj.t)) ** 2,
                                         axis=2), axis=1)).min() / size
        ok = rep.dmp_goal_error <= lc["goal_tolerance"] * size
        rows.append((family == "to_goal", ok, ok and nearest > lc["new_threshold"],
                     rep.dmp_goal_error, rep.peak_jerk / ref, rep.dmp_peak_jerk / ref,
                     rep.n_partial_paths, nearest))
        if rows[-1][2]:
            new.append((family, traj))
        if progress is not None:
            progress(k + 1, len(queries), f"LASA {a} -> {b or 'goal'}")
    return {"rows": np.array(rows, dtype=float), "new": new, "demos": demos,
            "index": index, "build_s": build_s, "size": size, "times": np.array(times),
            "names": names}


def _lasa_metrics(part: dict[str, Any], lc: dict[str, Any]) -> dict[str, Any]:
    rows, index = part["rows"], part["index"]
    to_goal, between = rows[rows[:, 0] == 1], rows[rows[:, 0] == 0]
    out: dict[str, Any] = {
        "lasa_n_shapes": len(part["names"]),
        "lasa_n_demonstrations": sum(len(v) for v in part["demos"].values()),
        "lasa_n_frames": index.tree.n_frames_total, "lasa_dt_s": float(lc["dt"]),
        "lasa_level": index.tree._level(lc["level"]), "lasa_n_levels": index.tree.n_levels,
        "lasa_workspace_size_mm": part["size"], "lasa_build_time_ms": 1e3 * part["build_s"]}
    for name, sub in (("to_goal", to_goal), ("between", between)):
        out[f"lasa_{name}_queries"] = int(sub.shape[0])
        out[f"lasa_{name}_found"] = int(sub[:, 1].sum())
        out[f"lasa_{name}_new"] = int(sub[:, 2].sum())
    out["lasa_new_movements"] = int(rows[:, 2].sum())
    out.update({
        "lasa_goal_error_mm_max": float(rows[:, 3].max()),
        "lasa_goal_error_mm_median": float(np.median(rows[:, 3])),
        "lasa_peak_jerk_ratio_median": float(np.median(rows[:, 4])),
        "lasa_peak_jerk_ratio_max": float(rows[:, 4].max()),
        "lasa_peak_jerk_below_demos": int((rows[:, 4] <= 1.0).sum()),
        "lasa_dmp_peak_jerk_ratio_median": float(np.median(rows[:, 5])),
        "lasa_dmp_peak_jerk_ratio_max": float(rows[:, 5].max()),
        "lasa_partial_paths_median": float(np.median(rows[:, 6])),
        "lasa_partial_paths_max": int(rows[:, 6].max()),
        "lasa_nearest_demo_rmse_pct_median": 100 * float(np.median(rows[:, 7])),
        "lasa_synthesize_time_ms_median": 1e3 * float(np.median(part["times"]))})
    return out


def _lasa_figure(out_dir: Path, part: dict[str, Any], max_plotted: int) -> Path:
    from .. import viz

    fig, axes = viz.new_figure(1, 3, size=(15, 5), title="LASA: all shapes in one database")
    n_demos = sum(len(v) for v in part["demos"].values())
    titles = (f"{n_demos} demonstrations ({len(part['names'])} shapes)",
              "new movements to the shared goal", "new movements between shapes' starts (a subset)")
    for ax, title in zip(axes[0], titles):
        ax.set_title(title, fontsize="medium")
    for k, name in enumerate(part["names"]):
        for d in part["demos"][name]:
            viz.plot_path_2d(axes[0, 0], d, units="mm", color=viz.PALETTE[k % len(viz.PALETTE)],
                             lw=0.5, alpha=0.6, start_marker=False)
    for col, family in ((1, "to_goal"), (2, "between")):
        for d in (d for name in part["names"] for d in part["demos"][name]):
            viz.plot_path_2d(axes[0, col], d, units="mm", color="0.85", lw=0.4,
                             start_marker=False)
        trajs = [tr for fam, tr in part["new"] if fam == family]
        if not trajs:
            axes[0, col].text(0.5, 0.5, "none new", transform=axes[0, col].transAxes,
                              ha="center")
        trajs = [trajs[k] for k in np.unique(np.linspace(0, len(trajs) - 1, max_plotted)
                                               .round().astype(int))] if trajs else []
        for k, tr in enumerate(trajs):
            viz.plot_path_2d(axes[0, col], tr, units="mm", lw=0.7, alpha=0.7,
                             color=viz.PALETTE[k % len(viz.PALETTE)])
            viz.mark_point(axes[0, col], tr.y[-1], color="k", ms=4, mew=1)
    return viz.save_figure(fig, out_dir / "lasa_movements.png")


def _figures(out_dir: Path, demos, found, index, cfg) -> dict[str, Path]:
    from matplotlib.patches import Rectangle

    from .. import viz

    def obstacles(ax):
        for x0, x1, y0, y1 in OBSTACLES:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.6", alpha=0.5))

    out: dict[str, Path] = {}
    fig, axes = viz.new_figure(1, 2, size=(11, 4.5), title="Demonstrations and new movements")
    for ax, title in zip(axes[0], (f"{len(demos)} demonstrations", f"{len(found)} new movements")):
        obstacles(ax)
        ax.set_title(title)
    for d in demos:
        viz.plot_path_2d(axes[0, 0], d, units="m", color=viz.PALETTE[0], lw=0.8, alpha=0.7)
    for (r, _), traj in found.items():
        viz.plot_path_2d(axes[0, 1], traj, units="m", color=viz.PALETTE[r % 7], lw=0.6,
                         alpha=0.5, start_marker=False)
    out["movements"] = viz.save_figure(fig, out_dir / "movements.png")
    tree = index.tree
    fig, axes = viz.new_figure(1, 2, size=(11, 4.5), title="Tree levels and a transition graph")
    ax = axes[0, 0]
    for lv in range(1, min(tree.n_levels, 7)):
        nodes = tree.level_nodes(lv)
        rep = tree.representative[nodes]
        ax.scatter(rep[:, 0], rep[:, 1], s=4 + 60 * tree.n_frames[nodes] / tree.n_frames.max(),
                   alpha=0.6, label=f"level {lv} ({nodes.size} nodes)")
    ax.legend(fontsize="x-small")
    ax.set_title("node representatives per level")
    ax.set(xlabel="x (m)", ylabel="y (m)")
    lv = tree._level(cfg["graph_level"])
    nodes = tree.level_nodes(lv)
    pmat = index.graphs.matrix(lv).tocoo()
    ax = axes[0, 1]
    obstacles(ax)
    rep = tree.representative
    for i, j, p in zip(pmat.row, pmat.col, pmat.data):
        if i != j and i < nodes.size and j < nodes.size:
            a, b = rep[nodes[i]], rep[nodes[j]]
            ax.plot([a[0], b[0]], [a[1], b[1]], color="0.3", lw=0.3 + 1.5 * p, alpha=0.7)
    ax.scatter(rep[nodes, 0], rep[nodes, 1], s=8, color=viz.PALETTE[1], zorder=3)
    ax.set_title(f"transition graph, level {lv}")
    ax.set(xlabel="x (m)", ylabel="y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    out["tree_graph"] = viz.save_figure(fig, out_dir / "tree_graph.png")
    return out
