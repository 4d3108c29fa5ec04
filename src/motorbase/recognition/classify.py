"""Action classification with the recognizer's structure: label of a partial clip, confusion matrix.

The same tree, graphs and online filter as :class:`~motorbase.recognition.Recognizer`
classify the observed motion (seed §2.2: "the same representation is used for the
classification of human actions and for the generation of robot movements"; spec §1.5:
recognition is the most likely node sequence by Viterbi with Gaussian emissions and the
graph's transitions, Yamane, Yamaguchi & Nakamura 2011). One database per class (the
recordings of that class, in the shared feature space: :func:`subset_paired`) runs its own
filter; each frame adds the increment of its best path's log-probability
(:attr:`Match.log_evidence`), and the class posterior is [DES]

    log P(c | o_1..t) = log P(c) + beta sum_n log_evidence_c(n) + const,

with ``beta = 1 / ((W - 1) delta + 1)`` by default (frames whose windows overlap share their
information). Only frames after the partner has clearly started moving (the recognizer's
rest gate, one threshold for all classes) count: resting frames say nothing about the
action, and the nodes of resting frames group recordings by where the passer stood. So the
confidence starts at the prior and grows as the motion unfolds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.trajectory import Trajectory
from ..datasets.handover import HandoverRecording
from ..errors import ParameterError
from ._model import rest_statistics
from .features import FeatureStream
from .paired import PairedDatabase, build_paired, build_single, subset_paired
from .recognizer import Recognizer

__all__ = ["ActionClassifier", "Classification", "ClassificationReport", "confusion_matrix",
           "evaluate_classifier"]


@dataclass(frozen=True)
class Classification:
    """Label of the frames seen so far: ``label``, its ``confidence`` (posterior, 0..1), the
    posterior of every class (``probabilities`` in ``classes`` order) and ``n_seen`` frames
    that carried evidence."""

    label: str
    confidence: float
    probabilities: np.ndarray
    classes: tuple[str, ...]
    n_seen: int


class ActionClassifier:
    """Online classifier of one label key over a :class:`PairedDatabase`.

    Parameters
    ----------
    db : PairedDatabase
        All classes; it is split into one database per class of ``label``.
    label : str, default ``"action"``
        The label key (``db.labels``) to classify.
    tempering : float, optional
        ``beta`` (default ``1 / ((W - 1) delta + 1)``).
    start_sigma : float, default 3.0
    start_frames : int, default 2
        The rest gate (as in :class:`Recognizer`), with the threshold of all of ``db``.
    **recognizer_options
        Passed to each class's :class:`Recognizer`.
    """

    def __init__(self, db: PairedDatabase, label: str = "action", *,
                 tempering: float | None = None, start_sigma: float = 3.0,
                 start_frames: int = 2, **recognizer_options: Any) -> None:
        if label not in db.labels:
            raise ParameterError(f"the database has no label {label!r}; its labels are "
                                 f"{sorted(db.labels)}")
        codes, self.classes = db.labels[label]
        if len(self.classes) < 2:
            raise ParameterError(f"label {label!r} has a single class {self.classes}; "
                                 "nothing to classify")
        window = (db.features.window - 1) * db.features.delta + 1
        self.beta = 1.0 / window if tempering is None else float(tempering)
        if not self.beta > 0 or int(start_frames) < 1:
            raise ParameterError(f"need tempering > 0 and start_frames >= 1, got {self.beta}, "
                                 f"{start_frames}")
        self.label = label
        first_codes = codes[db.clip_start == np.arange(db.n_frames)]
        counts = np.bincount(first_codes, minlength=len(self.classes)).astype(float)
        self.log_prior = np.log((counts + 1.0) / (counts.sum() + len(self.classes)))
        options = {**recognizer_options, "rearm_s": 0.0}
        self.recognizers = [Recognizer(subset_paired(db, np.flatnonzero(first_codes == c)),
                                       **options) for c in range(len(self.classes))]
        _, self.start_threshold = rest_statistics(db, float(start_sigma))
        self.start_frames = int(start_frames)
        self._stream = FeatureStream(db.n_observed, db.features.window, db.features.delta,
                                     "ActionClassifier.update")
        self._last = db.features.n_markers_dims * (db.features.window - 1)
        self.reset()

    @classmethod
    def from_clips(cls, clips: Sequence[Trajectory], labels: Sequence[str], *,
                   build_options: dict[str, Any] | None = None,
                   **classifier_options: Any) -> ActionClassifier:
        """A classifier of labelled single-agent clips (no partner): :func:`build_single`.

        Parameters
        ----------
        clips : sequence of Trajectory
            Clips sharing one uniform step and width M (any M >= 1).
        labels : sequence of str
            The class of each clip.
        build_options : dict, optional
            Passed to :func:`build_single` (``window``, ``delta``, ``n_components``, tree
            options).
        **classifier_options
            As the constructor (``tempering``, ``start_sigma`` ...).
        """
        db = build_single(clips, labels, label="action", **(build_options or {}))
        return cls(db, "action", **classifier_options)

    def reset(self) -> None:
        """Start a new clip."""
        for rec in self.recognizers:
            rec.reset()
        self._stream.reset()
        self._evidence = np.zeros(len(self.classes))
        self._seen, self._above, self.started = 0, 0, False

    def update(self, observation: ArrayLike) -> Classification:
        """Add one observed frame (M,); non-finite frames and resting frames add nothing."""
        evidence = [rec.evidence(observation) for rec in self.recognizers]
        p = self._stream.push(observation)
        if p is None:
            return self.current()
        m = self._stream.n_markers_dims
        d = p[:m] - p[self._last:]
        self._above = self._above + 1 if np.sqrt(d.dot(d) / m) > self.start_threshold else 0
        self.started = self.started or self._above >= self.start_frames
        if self.started:
            self._evidence += self.beta * np.array(evidence)
            self._seen += 1
        return self.current()

    def current(self) -> Classification:
        """The classification of the frames seen so far."""
        logp = self.log_prior + self._evidence
        p = np.exp(logp - logp.max())
        p /= p.sum()
        best = int(np.argmax(p))
        return Classification(self.classes[best], float(p[best]), p, self.classes, self._seen)

    def classify(self, observations: ArrayLike, fraction: float = 1.0) -> Classification:
        """Classify the first ``fraction`` of a clip's frames (T, M), from a fresh start."""
        return self.classify_prefixes(observations, [fraction])[0]

    def classify_prefixes(self, observations: ArrayLike,
                          fractions: Sequence[float]) -> list[Classification]:
        """Classifications after each fraction of the clip (one pass, fresh start).

        Fraction ``f`` means the first ``ceil(f T)`` frames (at least one).
        """
        obs = np.asarray(observations, dtype=float)
        if obs.ndim != 2 or obs.shape[0] < 1:
            raise ParameterError(f"observations must have shape (T >= 1, M), got {obs.shape}")
        fr = np.asarray(fractions, dtype=float)
        if fr.ndim != 1 or fr.size == 0 or not np.all((fr > 0) & (fr <= 1)):
            raise ParameterError(f"fractions must lie in (0, 1], got {list(fractions)}")
        cut = np.maximum(np.ceil(fr * obs.shape[0]).astype(np.int64), 1)
        self.reset()
        at: dict[int, Classification] = {}
        for n, row in enumerate(obs[:cut.max()], start=1):
            self.update(row)
            if n in cut:
                at[n] = self.current()
        return [at[int(c)] for c in cut]


def confusion_matrix(true: Sequence[str], predicted: Sequence[str],
                     classes: Sequence[str]) -> np.ndarray:
    """Counts ``C[i, j]`` of clips of class ``classes[i]`` predicted as ``classes[j]``."""
    for name, labels in (("true", true), ("predicted", predicted), ("classes", classes)):
        if isinstance(labels, (str, bytes)) or not np.iterable(labels) or not all(
                isinstance(c, str) for c in labels):
            raise ParameterError(f"{name} must be a sequence of class labels (str), got "
                                 f"{labels!r:.60}")
    if len(true) != len(predicted):
        raise ParameterError(f"true and predicted differ in length: {len(true)} vs "
                             f"{len(predicted)}")
    index = {c: i for i, c in enumerate(classes)}
    out = np.zeros((len(classes), len(classes)), np.int64)
    for t, p in zip(true, predicted):
        if t not in index or p not in index:
            raise ParameterError(f"label {t if t not in index else p!r} is not one of "
                                 f"{list(classes)}")
        out[index[t], index[p]] += 1
    return out


@dataclass(frozen=True)
class ClassificationReport:
    """Held-out results: per fraction seen, accuracy, confusion matrix and mean confidence."""

    classes: tuple[str, ...]
    fractions: tuple[float, ...]
    accuracy: np.ndarray
    confusion: np.ndarray
    mean_confidence: np.ndarray
    true: tuple[str, ...]
    predicted: np.ndarray

    def at(self, fraction: float) -> tuple[float, np.ndarray]:
        """``(accuracy, confusion)`` at one of the evaluated fractions."""
        i = int(np.argmin(np.abs(np.asarray(self.fractions) - fraction)))
        return float(self.accuracy[i]), self.confusion[i]


def evaluate_classifier(recordings: Sequence[HandoverRecording], label: str = "action", *,
                        fractions: Sequence[float] = (0.25, 0.5, 0.75, 1.0), folds: int = 5,
                        seed: int = 0, build_options: dict[str, Any] | None = None,
                        **classifier_options: Any) -> ClassificationReport:
    """K-fold held-out evaluation: build on the other folds, classify each held-out clip.

    Recordings are shuffled with ``seed`` and dealt into ``folds`` folds (``folds =
    len(recordings)`` is leave-one-clip-out). Each held-out clip is classified after each
    fraction of its frames; ``confusion[f]`` (C, C) counts true vs predicted classes.
    """
    recs = list(recordings)
    if not 2 <= int(folds) <= len(recs):
        raise ParameterError(f"folds must be in 2 .. {len(recs)} (the number of recordings), "
                             f"got {folds}")
    order = np.random.default_rng(seed).permutation(len(recs))
    fold_of = np.empty(len(recs), np.int64)
    fold_of[order] = np.arange(len(recs)) % int(folds)
    classes = tuple(sorted({r.labels[label] for r in recs}))
    pred = np.empty((len(fractions), len(recs)), dtype=object)
    conf = np.zeros((len(fractions), len(recs)))
    for f in range(int(folds)):
        train = [r for r, g in zip(recs, fold_of) if g != f]
        db: PairedDatabase = build_paired(train, **(build_options or {}))
        clf = ActionClassifier(db, label, **classifier_options)
        for i in np.flatnonzero(fold_of == f):
            for j, out in enumerate(clf.classify_prefixes(recs[i].passer.y, fractions)):
                pred[j, i], conf[j, i] = out.label, out.confidence
    true = tuple(r.labels[label] for r in recs)
    confusion = np.stack([confusion_matrix(true, list(p), classes) for p in pred])
    accuracy = np.trace(confusion, axis1=1, axis2=2) / len(recs)
    return ClassificationReport(classes, tuple(float(f) for f in fractions), accuracy, confusion,
                                conf.mean(axis=1), true, pred)
