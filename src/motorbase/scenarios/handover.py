"""Handover: recognise a passer's partial motion online and answer with the receiver's motion.

Reproduces Yamane, Revfi & Asfour (2013) in simulation, on the SYNTHETIC
handover set of :mod:`motorbase.datasets.handover`: ``n_per_object`` paired
recordings per object. Leave-one-clip-out: for every recording the paired database (tree +
graphs on the passer's features, :func:`~motorbase.recognition.build_paired`) is built on all
the others, and the held-out passer is replayed frame by frame through a
:class:`~motorbase.recognition.Recognizer`; the retrieved receiver pose is streamed to a 4-DoF
robot arm (:class:`~motorbase.recognition.RetargetStream`). Metrics (definitions in
:mod:`motorbase.recognition.evaluation`):

* ``onset_error_s_median`` (target <= 0.1 s), ``final_hand_error_m_median`` (<= 0.05 m),
  ``robot_final_hand_error_m_median``, ``object_correct_pct_after_30pct`` and
  ``hand_config_correct_pct_after_30pct`` (>= 90 %), ``hand_config_within_tolerance_pct_...``;
* ``rest_max_hand_displacement_m`` (during the held-out passers' rest) and
  ``rest_stream_max_hand_displacement_m`` / ``rest_stream_started`` on passers that only
  rest (no spurious extension);
* ``classification_accuracy_at_50pct`` (target >= 95 %), per fraction seen, with the
  confusion matrix, on a set with actions handover / place / show (k-fold);
* ``latency_us_median`` / ``latency_us_p99`` of ``update`` (the benchmark does 10^5 frames).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import viz
from ..datasets.handover import make_handover_set, make_rest_clip
from ..recognition import Recognizer, build_paired
from ..recognition.classify import evaluate_classifier
from ..recognition.evaluation import ClipResult, leave_one_out, summarize
from ._base import ProgressCallback, ScenarioResult, Target, merge_config

__all__ = ["TARGETS", "ABOUT", "CAPTIONS", "DEFAULT_CONFIG", "HEADLINE", "SMALL_CONFIG", "TITLE", "run"]

TITLE = "Handover: online recognition of a passer and the robot's receiving motion (synthetic)"
HEADLINE = ["onset_error_s_median", "final_hand_error_m_median",
            "object_correct_pct_after_30pct", "classification_accuracy_at_50pct"]

TARGETS = [
    Target("onset_error_s_median", "<=", 0.1, "issue 5 (Yamane, Revfi & Asfour 2013)",
           "arm-extension onset, retrieved against true (median)"),
    Target("final_hand_error_m_median", "<=", 0.05, "issue 5 (Yamane, Revfi & Asfour 2013)",
           "final receiver hand position error (median)"),
    Target("object_correct_pct_after_30pct", ">=", 90.0, "issue 5",
           "frames with the right object once 30 % of the way is covered"),
    Target("hand_config_correct_pct_after_30pct", ">=", 90.0, "issue 5",
           "frames with the right hand configuration once 30 % of the way is covered",
           small=False),
    Target("rest_stream_max_hand_displacement_m", "<", 0.02, "issue 5",
           "no spurious extension while the passer only rests"),
    Target("classification_accuracy_at_50pct", ">=", 95.0, "issue 5",
           "action classification on held-out clips with half of each clip seen", small=False),
]
ABOUT = (
    "Reproduces the cooperative motion database of Yamane, Revfi & Asfour (2013) on a "
    "clearly labelled synthetic handover set (metres, seconds): passer and receiver motions are "
    "stored together; each held-out passer is replayed frame by frame, the recogniser finds "
    "the matching node and the receiver motion that went with it, and a 4-DoF arm executes it. "
    "per_clip lists every held-out recording. Figures: passer, true and retrieved receiver hand "
    "over time; retrieved against true onset; grasp aperture (m) and wrist roll (rad) by "
    "object; per-frame update latency; and the confusion matrix of action classification.")
CAPTIONS = {
    "motion": "One held-out recording per object: passer hand, true and retrieved receiver hand "
              "(x, y, z in m over time); vertical lines mark the true and retrieved onsets.",
    "onset_timing": "Retrieved against true arm-extension onset (s) and the histogram of their "
                    "difference.",
    "hand_configuration": "Grasp aperture (m) and wrist roll (rad) of the receiver, true and "
                          "retrieved, by object, over time from the true onset.",
    "latency": "Histogram of the per-frame update time (microseconds, log scale) with the "
               "median and 99th percentile.",
    "classification": "Action classification: confusion matrix with 50 % of each clip seen, and "
                      "accuracy and confidence (%) over the fraction seen.",
}

DEFAULT_CONFIG: dict[str, Any] = {
    "n_per_object": 20, "objects": ["cup", "box", "pen"], "dt": 0.01, "noise_m": 0.003,
    "seed": 0,
    "database": {"window": 5, "delta": 2, "n_components": 16, "velocity_weight": 5.0},
    "recognizer": {},                    # Recognizer options (beam, emission_floor, ...)
    "robot": {"rate_hz": 500.0, "tau": 0.05, "max_joint_speed": 3.0},
    "test_every": 1,                     # hold out every k-th recording (1 = all)
    "onset_threshold_m": 0.02, "progress_threshold": 0.3,
    "rest_stream_s": 4.0,
    "classification": {"n_per_object": 20, "actions": ["handover", "place", "show"],
                       "folds": 5, "fractions": [0.25, 0.5, 0.75, 1.0], "seed": 1},
}
SMALL_CONFIG: dict[str, Any] = {
    **DEFAULT_CONFIG, "n_per_object": 8, "test_every": 8, "rest_stream_s": 1.5,
    "classification": {**DEFAULT_CONFIG["classification"], "n_per_object": 4, "folds": 2,
                       "fractions": [0.5, 1.0]},
}


def _rest_streams(cfg: dict[str, Any], recognizer: Recognizer) -> dict[str, Any]:
    rng = np.random.default_rng(cfg["seed"] + 7)
    worst, started = 0.0, False
    hc = list(recognizer.db.hand_columns)
    for obj in cfg["objects"]:
        clip = make_rest_clip(obj, cfg["rest_stream_s"], rng=rng, dt=cfg["dt"],
                              noise_m=cfg["noise_m"])
        matches = recognizer.run(clip.passer.y)
        hand = np.array([m.partner_pose[hc] for m in matches])
        worst = max(worst, float(np.linalg.norm(hand - recognizer.rest_pose[hc], axis=1).max()))
        started = started or any(m.started for m in matches)
    return {"rest_stream_max_hand_displacement_m": worst, "rest_stream_started": started}


def _classification(cfg: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    c = cfg["classification"]
    recs = make_handover_set(c["n_per_object"], cfg["objects"], c["actions"], dt=cfg["dt"],
                             noise_m=cfg["noise_m"], seed=c["seed"])
    report = evaluate_classifier(recs, "action", fractions=c["fractions"], folds=c["folds"],
                                 build_options=cfg["database"], **cfg["recognizer"])
    acc50, conf50 = report.at(0.5)
    metrics = {"classification_accuracy_at_50pct": 100 * acc50,
               "classification_accuracy_pct_by_fraction": dict(zip(
                   [f"{f:g}" for f in report.fractions], (100 * report.accuracy).tolist())),
               "classification_confidence_by_fraction": dict(zip(
                   [f"{f:g}" for f in report.fractions], report.mean_confidence.tolist())),
               "classification_classes": list(report.classes),
               "classification_confusion_at_50pct": conf50.tolist(),
               "classification_clips": len(recs)}
    return metrics, report


# ------------------------------------------------------------------------ figures
def _plot_motion(results: list[ClipResult], out: Path) -> Path:
    picks = {}
    for r in results:
        picks.setdefault(r.object, r)
    rows = list(picks.values())
    fig, axes = viz.new_figure(len(rows), 3, size=(12.0, 2.8 * len(rows)), sharex="row",
                               title="Passer, true and retrieved receiver hand (held out)")
    for i, r in enumerate(rows):
        for j, axis in enumerate("xyz"):
            ax = axes[i, j]
            ax.plot(r.t, r.passer_hand[:, j], color=viz.PALETTE[2], lw=1.0, label="passer hand")
            ax.plot(r.t, r.true_pose[:, j], color=viz.PALETTE[0], lw=1.4, label="receiver, true")
            ax.plot(r.t, r.retrieved_pose[:, j], "--", color=viz.PALETTE[1], lw=1.4,
                    label="receiver, retrieved")
            for when, style in ((r.onset_true_s, ":"), (r.onset_retrieved_s, "-.")):
                if np.isfinite(when):
                    ax.axvline(when, color="0.4", ls=style, lw=0.8)
            ax.set_title(f"{r.name.split('/')[0]}: {axis}", fontsize="small")
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"{axis} [m]")
    axes[0, 0].legend(fontsize="x-small")
    return viz.save_figure(fig, out)


def _plot_onsets(results: list[ClipResult], out: Path) -> Path:
    fig, axes = viz.new_figure(1, 2, size=(10.0, 3.8), title="Arm-extension onset")
    objects = sorted({r.object for r in results})
    for c, obj in enumerate(objects):
        sel = [r for r in results if r.object == obj]
        axes[0, 0].plot([r.onset_true_s for r in sel], [r.onset_retrieved_s for r in sel], "o",
                        color=viz.PALETTE[c], mfc="none", label=obj)
    lo = min(r.onset_true_s for r in results) - 0.1
    hi = max(r.onset_true_s for r in results) + 0.1
    axes[0, 0].plot([lo, hi], [lo, hi], color="0.5", lw=0.8)
    axes[0, 0].set(xlabel="true onset [s]", ylabel="retrieved onset [s]")
    axes[0, 0].legend(fontsize="small")
    err = np.array([r.onset_retrieved_s - r.onset_true_s for r in results])
    axes[0, 1].hist(err[np.isfinite(err)], bins=15, color=viz.PALETTE[0])
    axes[0, 1].axvline(0.0, color="0.3", lw=0.8)
    axes[0, 1].set(xlabel="retrieved - true onset [s]", ylabel="clips")
    return viz.save_figure(fig, out)


_CONFIG_LABELS = {"aperture": "grasp aperture [m]", "wrist_roll": "wrist roll [rad]"}


def _plot_hand_config(results: list[ClipResult], columns: list[int], names: list[str],
                      out: Path) -> Path:
    fig, axes = viz.new_figure(1, len(columns), size=(5.0 * len(columns), 3.6),
                               title="Hand configuration by object (time from true onset)")
    objects = sorted({r.object for r in results})
    for j, (col, name) in enumerate(zip(columns, names)):
        ax = axes[0, j]
        for c, obj in enumerate(objects):
            for k, r in enumerate(r for r in results if r.object == obj):
                tau = r.t - r.onset_true_s
                ax.plot(tau, r.true_pose[:, col], color=viz.PALETTE[c], lw=0.6, alpha=0.5,
                        label=f"{obj} true" if k == 0 else None)
                ax.plot(tau, r.retrieved_pose[:, col], "--", color=viz.PALETTE[c], lw=0.9,
                        label=f"{obj} retrieved" if k == 0 else None)
        ax.set(xlabel="t - true onset [s]", ylabel=_CONFIG_LABELS.get(name, name))
    axes[0, 0].legend(fontsize="x-small", ncol=2)
    return viz.save_figure(fig, out)


def _plot_latency(results: list[ClipResult], out: Path) -> Path:
    lat = np.concatenate([r.latencies_us for r in results])
    fig, axes = viz.new_figure(1, 1, size=(6.5, 3.6), title="Per-frame update latency")
    ax = axes[0, 0]
    ax.hist(lat, bins=np.logspace(np.log10(max(lat.min(), 1.0)), np.log10(lat.max()), 40),
            color=viz.PALETTE[0])
    ax.set_xscale("log")
    for q, style in ((50, "-"), (99, "--")):
        ax.axvline(np.percentile(lat, q), color=viz.PALETTE[1], ls=style, label=f"p{q}")
    ax.set(xlabel="update time [us]", ylabel="frames")
    ax.legend(fontsize="small")
    return viz.save_figure(fig, out)


def _plot_confusion(report: Any, out: Path) -> Path:
    fig, axes = viz.new_figure(1, 2, size=(10.0, 3.8), title="Action classification (held out)")
    _acc, conf = report.at(0.5)
    ax = axes[0, 0]
    ax.imshow(conf, cmap="Blues")
    for (i, j), v in np.ndenumerate(conf):
        ax.text(j, i, str(v), ha="center", va="center")
    ax.set_xticks(range(len(report.classes)), report.classes)
    ax.set_yticks(range(len(report.classes)), report.classes)
    ax.set(xlabel="predicted", ylabel="true", title="50 % of each clip seen")
    ax = axes[0, 1]
    ax.plot(report.fractions, 100 * report.accuracy, "o-", color=viz.PALETTE[0], label="accuracy")
    ax.plot(report.fractions, 100 * report.mean_confidence, "s--", color=viz.PALETTE[1],
            label="mean confidence")
    ax.set(xlabel="fraction of the clip seen", ylabel="%", ylim=(0, 105))
    ax.legend(fontsize="small")
    return viz.save_figure(fig, out)


# --------------------------------------------------------------------------- run
def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the scenario (see the module docstring) and write its figures into ``out_dir``."""
    cfg = merge_config(DEFAULT_CONFIG, config, "handover")
    out_dir = Path(out_dir)
    recs = make_handover_set(cfg["n_per_object"], cfg["objects"], dt=cfg["dt"],
                             noise_m=cfg["noise_m"], seed=cfg["seed"])
    test = list(range(0, len(recs), max(1, int(cfg["test_every"]))))
    total = len(test) + 2
    step = (lambda done, what: progress(done, total, what)) if progress else None
    results = leave_one_out(
        recs, test=test, build_options=cfg["database"], recognizer_options=cfg["recognizer"],
        robot_options=cfg["robot"], onset_threshold=cfg["onset_threshold_m"],
        progress_threshold=cfg["progress_threshold"],
        progress=(lambda d, _t, what: step(d, what)) if step else None)
    metrics: dict[str, Any] = summarize(results)
    full = Recognizer(build_paired(recs, **cfg["database"]), **cfg["recognizer"])
    metrics.update(_rest_streams(cfg, full))
    metrics.update(database_frames=full.db.n_frames, working_level=full.level,
                   working_level_nodes=int(full.model.nodes.size),
                   tree_levels=full.db.tree.n_levels, recordings=len(recs))
    if step:
        step(len(test) + 1, "action classification")
    class_metrics, report = _classification(cfg)
    metrics.update(class_metrics)
    metrics["per_clip"] = [{"name": r.name, "object": r.object, "onset_error_s": r.onset_error_s,
                            "final_hand_error_m": r.final_error_m,
                            "object_correct": r.object_correct,
                            "hand_config_correct": r.hand_config_correct} for r in results]
    cc = list(full.db.config_columns)
    figures = {
        "motion": _plot_motion(results, out_dir / "motion.png"),
        "onset_timing": _plot_onsets(results, out_dir / "onset_timing.png"),
        "hand_configuration": _plot_hand_config(
            results, cc, [full.db.partner_columns[c] for c in cc], out_dir / "hand_config.png"),
        "latency": _plot_latency(results, out_dir / "latency.png"),
        "classification": _plot_confusion(report, out_dir / "classification.png"),
    }
    if step:
        step(total, "done")
    return ScenarioResult(metrics=metrics, figures=figures)
