"""Measure a recognizer on held-out paired recordings (spec §3.5): onset, final pose, object.

Definitions (all causal replays of the held-out passer clip through
:meth:`Recognizer.update`, one frame per call):

* **arm-extension onset**: the first time the receiver hand is more than
  ``onset_threshold`` (default 2 cm) from its rest position -- for the true receiver its
  mean position over the first 0.1 s, for the retrieved one the recognizer's rest posture.
  Same rule on both, so the threshold's own delay cancels. Error = |retrieved - true| (s).
* **final hand-position error**: ``|hand_retrieved(T) - hand_true(T)|`` at the last frame (m);
  with a robot stream, also the robot hand at the end.
* **object right**: fraction of frames where the passer has covered at least
  ``progress_threshold`` (30 %) of its way in which the matched nodes' majority object is
  the true one (spec §3.5 item 3).
* **hand configuration right** (same frames; the "or grasp aperture" of spec §3.5 item 3):
  the retrieved configuration (grasp aperture, wrist roll) identifies the true object.
  Each object's configuration *profile* is its training receivers' mean configuration as a
  function of the time since their own onset; at a frame ``tau`` s after the true onset the
  retrieved configuration must be nearest (in units of ``tolerance``) to the true object's
  profile -- or, where all profiles still agree within the tolerance (before the hand
  pre-shapes), within the tolerance of the true configuration. ``tolerance`` = half the
  smallest gap between two objects' final configurations, per column.
  **hand configuration within tolerance** is the stricter per-frame
  ``|retrieved - true| <= tolerance`` in every column, also reported: it also counts the
  receiver's unpredictable reaction delay (0.2-0.4 s) during the fast pre-shaping.
* **rest**: the largest distance of the retrieved hand from the rest posture while the
  passer has not started (progress 0).
* **latency**: wall time of each ``update`` call (``time.perf_counter``), microseconds.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..datasets.handover import HandoverRecording, passer_progress
from ..errors import ParameterError
from .paired import build_paired
from .recognizer import Recognizer
from .retarget import RetargetStream

__all__ = ["ClipResult", "ConfigProfiles", "config_tolerance", "evaluate_recording", "leave_one_out",
           "onset_time", "summarize"]


@dataclass(frozen=True)
class ClipResult:
    """The measurements of one held-out recording (see the module docstring)."""

    name: str
    object: str
    onset_true_s: float
    onset_retrieved_s: float
    onset_error_s: float
    final_error_m: float
    robot_final_error_m: float
    object_correct: float
    hand_config_correct: float
    hand_config_within_tolerance: float
    rest_max_displacement_m: float
    latencies_us: np.ndarray
    t: np.ndarray
    passer_hand: np.ndarray
    true_pose: np.ndarray
    retrieved_pose: np.ndarray
    progress: np.ndarray
    progress_estimate: np.ndarray
    objects: tuple[str, ...]
    skipped: int


def onset_time(hand: np.ndarray, t: np.ndarray, rest: np.ndarray, threshold: float) -> float:
    """First time ``|hand(t) - rest| > threshold`` (NaN if never), hand (T, 3)."""
    moved = np.flatnonzero(np.linalg.norm(hand - rest, axis=1) > threshold)
    return float(t[moved[0]]) if moved.size else float("nan")


def config_tolerance(recordings: Sequence[HandoverRecording],
                     columns: Sequence[int]) -> np.ndarray:
    """Half the smallest gap between two objects' median final configuration, per column."""
    by_object: dict[str, list[np.ndarray]] = {}
    for r in recordings:
        by_object.setdefault(r.labels.get("object", ""), []).append(r.receiver.y[-1, columns])
    finals = np.array([np.median(v, axis=0) for v in by_object.values()])
    if finals.shape[0] < 2:
        return np.full(len(columns), np.inf)
    gaps = np.abs(finals[:, None, :] - finals[None, :, :])
    gaps[np.arange(finals.shape[0]), np.arange(finals.shape[0])] = np.inf
    return 0.5 * gaps.min(axis=(0, 1))


@dataclass(frozen=True)
class ConfigProfiles:
    """Mean receiver configuration per object vs. time since the receiver's onset.

    ``values[o]`` (G, C) on the grid ``tau`` (G,) s, for ``objects[o]``.
    """

    objects: tuple[str, ...]
    tau: np.ndarray
    values: np.ndarray

    @classmethod
    def fit(cls, recordings: Sequence[HandoverRecording], columns: Sequence[int],
            span: tuple[float, float] = (-1.0, 2.0), step: float = 0.01) -> ConfigProfiles:
        """Average every recording with a receiver onset (``meta["onset_s"]``) per object."""
        tau = np.arange(span[0], span[1] + step / 2, step)
        acc: dict[str, list[np.ndarray]] = {}
        for r in recordings:
            onset = r.receiver.meta.get("onset_s")
            if onset is None:
                continue
            t = r.receiver.t
            cfg = np.stack([np.interp(onset + tau, t, r.receiver.y[:, c]) for c in columns], 1)
            acc.setdefault(r.labels.get("object", ""), []).append(cfg)
        objects = tuple(sorted(acc))
        return cls(objects, tau, np.array([np.mean(acc[o], axis=0) for o in objects]))

    def at(self, tau: np.ndarray) -> np.ndarray:
        """Profiles at times ``tau`` (T,) since onset, shape (O, T, C) (ends held)."""
        idx = np.clip(np.rint((tau - self.tau[0]) / (self.tau[1] - self.tau[0])).astype(int),
                      0, self.tau.size - 1)
        return self.values[:, idx, :]


def _config_right(pose: np.ndarray, true: np.ndarray, t: np.ndarray, onset: float,
                  truth: str, tol: np.ndarray, profiles: ConfigProfiles | None) -> np.ndarray:
    """Per frame: does the retrieved configuration identify the true object (see above)?"""
    strict = np.all(np.abs(pose - true) <= tol, axis=1)
    if profiles is None or truth not in profiles.objects or not np.isfinite(onset):
        return strict
    prof = profiles.at(t - onset)  # (O, T, C)
    d = np.sqrt(np.sum(((prof - pose[None]) / tol) ** 2, axis=2))  # (O, T)
    agree = np.all(np.abs(prof - prof[:1]) <= tol, axis=(0, 2))
    nearest = np.array(profiles.objects)[np.argmin(d, axis=0)] == truth
    return np.where(agree, strict, nearest)


def evaluate_recording(recognizer: Recognizer, recording: HandoverRecording, *,
                       onset_threshold: float = 0.02, progress_threshold: float = 0.3,
                       tolerance: np.ndarray | None = None,
                       profiles: ConfigProfiles | None = None,
                       robot: RetargetStream | None = None) -> ClipResult:
    """Replay ``recording``'s passer through ``recognizer`` and measure it."""
    passer, receiver = recording.passer, recording.receiver
    lat = np.empty(passer.n_steps)
    matches = []
    recognizer.reset()
    for i, row in enumerate(passer.y):
        start = time.perf_counter()
        matches.append(recognizer.update(row))
        lat[i] = time.perf_counter() - start
    db = recognizer.db
    hc, cc = list(db.hand_columns), list(db.config_columns)
    pose = np.array([m.partner_pose for m in matches])
    t, true = passer.t, receiver.y
    rest_true = true[t <= t[0] + 0.1][:, hc].mean(axis=0)
    on_true = onset_time(true[:, hc], t, rest_true, onset_threshold)
    on_ret = onset_time(pose[:, hc], t, recognizer.rest_pose[hc], onset_threshold)
    prog = passer_progress(passer)
    late = prog >= progress_threshold
    truth = recording.labels.get("object", "")
    obj = np.array([m.labels.get("object", "") for m in matches])
    tol = np.full(len(cc), np.inf) if tolerance is None else np.asarray(tolerance)
    cfg_strict = np.all(np.abs(pose[:, cc] - true[:, cc]) <= tol, axis=1)
    onset_meta = receiver.meta.get("onset_s")
    cfg_ok = _config_right(pose[:, cc], true[:, cc], t,
                           float("nan") if onset_meta is None else float(onset_meta), truth, tol,
                           profiles)
    resting = prog <= 0.0
    rest_disp = np.linalg.norm(pose[:, hc] - recognizer.rest_pose[hc], axis=1)
    robot_err = float("nan")
    if robot is not None:
        run = robot.run(pose, db.dt)
        robot_err = float(np.linalg.norm(run.hand[-1] - (robot.arm.base + robot.scale
                                                         * true[-1, hc])))
    both = np.isfinite(on_true) and np.isfinite(on_ret)
    return ClipResult(
        name=str(passer.meta.get("name", "")), object=truth, onset_true_s=on_true,
        onset_retrieved_s=on_ret, onset_error_s=abs(on_ret - on_true) if both else float("nan"),
        final_error_m=float(np.linalg.norm(pose[-1, hc] - true[-1, hc])),
        robot_final_error_m=robot_err,
        object_correct=float(np.mean(obj[late] == truth)) if late.any() else float("nan"),
        hand_config_correct=float(np.mean(cfg_ok[late])) if late.any() else float("nan"),
        hand_config_within_tolerance=float(np.mean(cfg_strict[late])) if late.any()
        else float("nan"),
        rest_max_displacement_m=float(rest_disp[resting].max()) if resting.any() else 0.0,
        latencies_us=lat * 1e6, t=t, passer_hand=passer.y[:, db.observed_hand],
        true_pose=true, retrieved_pose=pose, progress=prog,
        progress_estimate=np.array([m.progress for m in matches]), objects=tuple(obj),
        skipped=sum(m.skipped for m in matches))


def leave_one_out(recordings: Sequence[HandoverRecording], *,
                  test: Sequence[int] | None = None,
                  build_options: Mapping[str, Any] | None = None,
                  recognizer_options: Mapping[str, Any] | None = None,
                  robot_options: Mapping[str, Any] | None = None, progress: Any = None,
                  **measure: Any) -> list[ClipResult]:
    """Leave-one-clip-out: for each index in ``test`` (default all), build the database on
    every other recording, then :func:`evaluate_recording` the held-out one."""
    recs = list(recordings)
    picks = list(range(len(recs))) if test is None else [int(i) for i in test]
    if len(recs) < 2 or any(not 0 <= i < len(recs) for i in picks):
        raise ParameterError(f"need >= 2 recordings and test indices in 0 .. {len(recs) - 1}")
    results = []
    for n, i in enumerate(picks):
        train = recs[:i] + recs[i + 1:]
        db = build_paired(train, **dict(build_options or {}))
        rec = Recognizer(db, **dict(recognizer_options or {}))
        tol = config_tolerance(train, list(db.config_columns))
        profiles = ConfigProfiles.fit(train, list(db.config_columns), step=db.dt)
        robot = None if robot_options is None else RetargetStream(
            hand_columns=db.hand_columns, config_columns=db.config_columns, **robot_options)
        results.append(evaluate_recording(rec, recs[i], tolerance=tol, profiles=profiles,
                                          robot=robot, **measure))
        if progress is not None:
            progress(n + 1, len(picks), f"held out {results[-1].name}")
    return results


def summarize(results: Sequence[ClipResult]) -> dict[str, float]:
    """Medians / means of a list of :class:`ClipResult` (units in the key names)."""
    get = lambda k: np.array([getattr(r, k) for r in results], dtype=float)
    lat = np.concatenate([r.latencies_us for r in results])
    onset = get("onset_error_s")
    return {
        "clips": len(results),
        "onset_error_s_median": float(np.nanmedian(onset)),
        "onset_error_s_p90": float(np.nanpercentile(onset, 90)),
        "onset_missing": int(np.isnan(onset).sum()),
        "final_hand_error_m_median": float(np.median(get("final_error_m"))),
        "final_hand_error_m_p90": float(np.percentile(get("final_error_m"), 90)),
        "robot_final_hand_error_m_median": float(np.nanmedian(get("robot_final_error_m")))
        if np.isfinite(get("robot_final_error_m")).any() else float("nan"),
        "object_correct_pct_after_30pct": float(100 * np.nanmean(get("object_correct"))),
        "hand_config_correct_pct_after_30pct": float(100 * np.nanmean(get("hand_config_correct"))),
        "hand_config_within_tolerance_pct_after_30pct":
            float(100 * np.nanmean(get("hand_config_within_tolerance"))),
        "rest_max_hand_displacement_m": float(np.max(get("rest_max_displacement_m"))),
        "progress_abs_error_mean": float(np.mean(np.concatenate(
            [np.abs(r.progress_estimate - r.progress) for r in results]))),
        "latency_us_median": float(np.median(lat)),
        "latency_us_p99": float(np.percentile(lat, 99)),
    }
