"""``Recognizer``: online recognition of a partner's partial motion and the matching response.

Yamane, Revfi & Asfour (2013), spec §3.2, on the tree and graphs of Yamane, Yamaguchi &
Nakamura (2011). Per observed frame (one call of :meth:`Recognizer.update`):

1. Feature window ``p(t)`` of the raw observations, state ``z = p B - c``
   (:meth:`~motorbase.recognition.features.FeatureMap.linear_map`).
2. **Descent**: from the root, at each split take the side of the stored hyperplane
   ``(z - o_k) . n_k >= 0`` (the PCA side, spec §1.5 single-frame lookup) down to the working
   level ``L`` -- O(depth).
3. **One step of online Viterbi restricted to candidates** [DES for the combination, spec §3.2
   step 2]: candidates are the descent node plus the ``max_successors`` most probable graph
   successors of each of the ``beam`` nodes kept from the previous frame. Each gets

       score_t(k) = log N(z; mu_k, Sigma_k) + max( max_j [score_{t-1}(j) + log p_jk],
                                                    max_j score_{t-1}(j) + log p_jump )

   with diagonal ``Sigma_k = diag(cov_k) + sigma_f^2 I`` (a floor; node covariances of a few
   frames are rank deficient) and ``p_jump`` the probability of re-entering anywhere. Scores
   are shifted to a maximum of 0; the ``beam`` best survive; ``w_k ∝ exp(score_t(k))``.
   Cost O(depth + beam x max_successors), independent of the number of nodes.
4. **Partner retrieval** (spec §3.2 step 3): ``r = sum_k w_k (rbar_k + A_k (x - xbar_k))``, the
   node mean of the partner poses refined by a ridge-regularised local linear map of the
   observed hand position ``x`` fitted on an ancestor holding many recordings [DES]
   (:mod:`~motorbase.recognition._model`); also the posterior-weighted progress and label
   frequencies of the nodes.
5. **Rest hold** (spec §3.2 step 7): until the partner has clearly started, the output is the
   rest posture (mean partner pose over the database frames where the passer rests). "Clearly
   started" = the window activity ``|m_n - m_{n-(W-1) delta}| / sqrt(M)`` exceeded
   ``mean + start_sigma * std`` of its value over the resting database frames (default 3
   sigma, spec §3.3) on ``start_frames`` consecutive frames; the hold is re-armed after the
   partner is back at rest (activity below threshold and matched progress < 0.05) for
   ``rearm_s``.

Everything is causal: the output at frame t uses observations up to t only.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ._model import fit_node_model, rest_statistics, working_level
from .features import FeatureStream
from .paired import PairedDatabase

__all__ = ["Match", "Recognizer", "working_level"]

@dataclass(frozen=True, slots=True)
class Match:
    """What :meth:`Recognizer.update` found for one observed frame.

    Attributes
    ----------
    frame : int
        Index of the update in the stream (0, 1, ...).
    node : int
        Matched node (global id in the tree) at the working level; -1 before any finite frame.
    log_likelihood : float
        ``log N(z; mu_k, Sigma_k)`` of the matched node (nats).
    transition_log_prob : float
        Temporal-consistency term of the matched node: ``log p(prev -> node)`` of the best
        predecessor in the beam, or ``log p_jump`` when it was entered by a jump; 0 at start.
    posterior : float
        Weight ``w_k`` of the matched node among the candidates (0 .. 1).
    progress : float
        Estimated fraction of the passer's way covered (0 .. 1).
    partner_pose : ndarray, shape (D_r,)
        The partner's (robot's) matching pose, hand configuration included.
    hand_position : ndarray, shape (3,)
        ``partner_pose[hand_columns]``.
    hand_config : ndarray, shape (C,)
        ``partner_pose[config_columns]`` (e.g. grasp aperture, wrist roll).
    labels : dict of str to str
        Most probable label per key (``"object"``, ``"action"``) of the matched nodes.
    label_confidence : dict of str to float
        Its posterior-weighted frequency in the matched nodes.
    label_distribution : dict of str to ndarray
        Posterior-weighted frequency of every class (in ``db.labels[key][1]`` order).
    continuation : ndarray, shape (H, D_r)
        Predicted partner poses at ``continuation_times`` s ahead: the current estimate
        plus the displacement the node's most central recording made over that time.
    continuation_times : ndarray, shape (H,)
        Horizons (s), whole frames.
    started : bool
        The partner has clearly started (the rest hold is released).
    holding : bool
        ``partner_pose`` is the rest posture.
    skipped : bool
        The observation was not used (non-finite); the previous estimate is repeated.
    reason : str
        Why it was skipped (empty otherwise).
    n_candidates : int
        Number of nodes scored for this frame.
    log_evidence : float
        ``max_k score_t(k)`` before the shift to 0: the increment of the best path's
        log-probability (Viterbi), ``sum`` of it over frames = the path log-likelihood.
    """

    frame: int
    node: int
    log_likelihood: float
    transition_log_prob: float
    posterior: float
    progress: float
    partner_pose: np.ndarray
    hand_position: np.ndarray
    hand_config: np.ndarray
    labels: dict[str, str]
    label_confidence: dict[str, float]
    label_distribution: dict[str, np.ndarray]
    continuation: np.ndarray
    continuation_times: np.ndarray
    started: bool
    holding: bool
    skipped: bool = False
    reason: str = ""
    n_candidates: int = 0
    log_evidence: float = 0.0


class Recognizer:
    """Online recognizer over a :class:`~motorbase.recognition.paired.PairedDatabase`.

    Parameters
    ----------
    db : PairedDatabase
        Tree + graphs of the observed agent with per-frame partner links.
    level : int, optional
        Working level (default :func:`working_level` with ``min_mean_frames``).
    min_mean_frames : float, default 5.0
    beam : int, default 8
        Candidates kept between frames.
    max_successors : int, default 6
        Out-edges followed from each beam node: its ``max_successors`` most probable
        successors in the graph [DES]. Bounds the cost per frame by ``beam x
        max_successors`` however many recordings pass through a node.
    jump_prob : float, default 1e-3
        ``p_jump``: probability of entering a node not connected to the beam.
    emission_floor : float, default 0.04
        ``sigma_f`` in the units of the observed markers (m), added to every node variance:
        the spread between recordings (hand-over points a few cm apart), which nodes of a
        few frames do not see.
    regression_min_clips : int, default 8
        The local linear map of a node is fitted on its deepest ancestor holding frames of
        at least this many clips (so it generalises across recordings).
    regression_ridge : float or None, default 0.005
        Ridge ``lambda = n sigma_r^2`` with ``sigma_r`` this many metres (shrinks the slopes
        of nodes whose hand positions spread no more than the sensor noise). ``None``
        disables the refinement (``r = sum w_k rbar_k``).
    start_sigma : float, default 3.0
        "Clearly started" threshold in standard deviations of the resting activity.
    start_frames : int, default 2
        Consecutive frames above the threshold to release the hold.
    rearm_s : float, default 1.0
        Seconds back at rest before the hold is re-armed (0: never).
    continuation_times : sequence of float, default (0.1, 0.2, 0.3, 0.4, 0.5)
        Horizons (s) of the predicted continuation.

    Attributes
    ----------
    level : int
    rest_pose : ndarray, shape (D_r,)
    start_threshold : float
        Activity (m) above which the partner counts as moving.

    Examples
    --------
    >>> from motorbase.datasets.handover import make_handover_set
    >>> from motorbase.recognition import build_paired, Recognizer
    >>> recs = make_handover_set(5)
    >>> rec = Recognizer(build_paired(recs[1:]))
    >>> matches = rec.run(recs[0].passer.y)     # doctest: +SKIP
    >>> matches[-1].labels["object"], matches[-1].hand_position   # doctest: +SKIP
    """

    def __init__(self, db: PairedDatabase, *, level: int | None = None,
                 min_mean_frames: float = 5.0, beam: int = 8, max_successors: int = 6,
                 jump_prob: float = 1e-3,
                 emission_floor: float = 0.04, regression_min_clips: int = 8,
                 regression_ridge: float | None = 0.005, start_sigma: float = 3.0,
                 start_frames: int = 2, rearm_s: float = 1.0,
                 continuation_times: ArrayLike = (0.1, 0.2, 0.3, 0.4, 0.5)) -> None:
        if not isinstance(db, PairedDatabase):
            raise ParameterError(f"Recognizer needs a PairedDatabase, got {type(db).__name__}")
        if int(beam) < 1 or int(max_successors) < 1 or not 0 < jump_prob < 1 \
                or not emission_floor >= 0:
            raise ParameterError(f"need beam >= 1, max_successors >= 1, 0 < jump_prob < 1, "
                                 f"emission_floor >= 0; got {beam}, {max_successors}, "
                                 f"{jump_prob}, {emission_floor}")
        if not start_sigma >= 0 or int(start_frames) < 1 or not rearm_s >= 0:
            raise ParameterError(f"need start_sigma >= 0, start_frames >= 1, rearm_s >= 0; got "
                                 f"{start_sigma}, {start_frames}, {rearm_s}")
        if regression_ridge is not None and not regression_ridge >= 0:
            raise ParameterError(f"regression_ridge must be >= 0 or None, got {regression_ridge}")
        self.db = db
        n_levels = db.tree.n_levels
        if level is None:
            self.level = working_level(db.tree, min_mean_frames)
        elif -n_levels <= int(level) < n_levels:
            self.level = int(level) % n_levels
        else:
            raise ParameterError(f"level {level} is outside the tree's levels 0 .. "
                                 f"{n_levels - 1} (negative counts from the deepest)")
        self.beam, self.log_jump = int(beam), float(np.log(jump_prob))
        self.max_successors = int(max_successors)
        self.start_frames, self.rearm_frames = int(start_frames), round(rearm_s / db.dt)
        self.model = fit_node_model(db, self.level, float(emission_floor) / db.features.scale,
                                    int(regression_min_clips), regression_ridge)
        self.rest_pose, self.start_threshold = rest_statistics(db, float(start_sigma))
        self._tables()
        steps = np.maximum(np.rint(np.atleast_1d(np.asarray(continuation_times, float))
                                   / db.dt).astype(np.int64), 0)
        self._cont_steps, self._cont_times = steps, steps * db.dt
        self._stream = FeatureStream(db.n_observed, db.features.window, db.features.delta,
                                     "Recognizer.update")
        self.reset()

    def _tables(self) -> None:
        db, tree, m = self.db, self.db.tree, self.model
        stop = tree.is_leaf | (tree.depth >= self.level)
        self._stop, self._kids = stop.tolist(), tree.children.tolist()
        self._normal = np.ascontiguousarray(tree.split_normal)
        self._thresh = np.einsum("ij,ij->i", tree.split_origin, tree.split_normal).tolist()
        local_of = np.full(tree.n_nodes, -1, np.int64)
        local_of[m.nodes] = np.arange(m.nodes.size)
        self._local_of = local_of.tolist()
        self._proj, self._offset = db.features.linear_map()
        p = db.graphs.matrix(self.level).tocsr()
        keep = p.indices != db.graphs.end_index(self.level)
        rows = np.repeat(np.arange(p.shape[0]), np.diff(p.indptr))[keep]
        self._indptr = np.r_[0, np.cumsum(np.bincount(rows, minlength=p.shape[0]))]
        self._indices, self._logp = p.indices[keep], np.log(p.data[keep])
        self._succ: dict[int, tuple[list[int], list[float]]] = {}
        self._hand = db.observed_hand
        self._act_last = db.features.n_markers_dims * (db.features.window - 1)
        self._hand_cols = np.asarray(db.hand_columns, np.int64)
        self._config_cols = np.asarray(db.config_columns, np.int64)
        self._d_r = db.partner.shape[1]

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Start a new stream (forget the history, beam and rest-hold state)."""
        self._stream.reset()
        self._frame = -1
        self._beam: list[int] = []
        self._scores: list[float] = []
        self._started = False
        self._above = 0
        self._quiet = 0
        self._last: Match | None = None

    @property
    def started(self) -> bool:
        """Whether the partner has clearly started (the rest hold is released)."""
        return self._started

    # ----------------------------------------------------------------- update
    def descend(self, z: np.ndarray) -> int:
        """Global id of the working-level node of state ``z`` (S,): hyperplane descent from
        the root, ``(z - o_k) . n_k >= 0`` -> child 1, O(depth)."""
        node, stop, kids, thresh, normal = 0, self._stop, self._kids, self._thresh, self._normal
        while not stop[node]:
            node = kids[node][1 if normal[node].dot(z) >= thresh[node] else 0]
        return node

    def state(self, window: ArrayLike) -> np.ndarray:
        """State ``z`` (S,) of a stacked raw observation window (W M,)."""
        return np.asarray(window, float) @ self._proj - self._offset

    def update(self, observation: ArrayLike) -> Match:
        """Process one observed frame (M,) and return its :class:`Match` (spec §3.2).

        A frame with a NaN/inf entry is skipped: the returned Match repeats the previous
        estimate with ``skipped=True`` and a ``reason``; the frame is held in the feature
        history by the last finite one. The wrong number of values raises ``ParameterError``.
        """
        self._frame += 1
        p = self._stream.push(observation)
        if p is None:
            return self._skip()
        z = p @ self._proj - self._offset
        self._gate(p)
        return self._output(p, *self._filter(z))

    def evidence(self, observation: ArrayLike) -> float | None:
        """Like :meth:`update` without the outputs: one filter step, returning only
        :attr:`Match.log_evidence` (``None`` for a skipped frame). For classification."""
        self._frame += 1
        p = self._stream.push(observation)
        if p is None:
            return None
        self._filter(p @ self._proj - self._offset)
        return self._evidence

    def _skip(self) -> Match:
        reason = "non-finite observation (NaN/inf): frame skipped, previous estimate held"
        last = self._last
        if last is None:
            r = self.rest_pose
            return Match(self._frame, -1, float("nan"), 0.0, 0.0, 0.0, r, r[self._hand_cols],
                         r[self._config_cols], {}, {}, {},
                         np.repeat(r[None], self._cont_steps.size, 0),
                         self._cont_times, False, True, True, reason, 0)
        return replace(last, frame=self._frame, skipped=True, reason=reason, n_candidates=0,
                       log_evidence=0.0)

    def _gate(self, p: np.ndarray) -> None:
        m = self.db.n_observed
        d = p[:m] - p[self._act_last:]
        active = float(np.sqrt(d.dot(d) / m)) > self.start_threshold
        if not self._started:
            self._above = self._above + 1 if active else 0
            if self._above >= self.start_frames:
                self._started, self._quiet = True, 0
        else:
            resting = not active and self._last is not None and self._last.progress < 0.05
            self._quiet = self._quiet + 1 if resting else 0
            if self.rearm_frames and self._quiet >= self.rearm_frames:
                self._started, self._above = False, 0

    def _filter(self, z: np.ndarray) -> tuple[list[int], np.ndarray, float, float, int]:
        """One Viterbi step over the candidates; returns beam, its weights, the best node's
        emission and transition terms, and the number of candidates."""
        d = self._local_of[self.descend(z)]
        best_pred: dict[int, float] = {d: self.log_jump if self._beam else 0.0}
        succ = self._succ
        for j, sj in zip(self._beam, self._scores):
            got = succ.get(j)
            if got is None:
                a, b = self._indptr[j], self._indptr[j + 1]
                top = np.argsort(-self._logp[a:b], kind="stable")[:self.max_successors]
                got = succ[j] = (self._indices[a:b][top].tolist(), self._logp[a:b][top].tolist())
            for k, lp in zip(*got):
                v = sj + lp
                if v > best_pred.get(k, -1e300):
                    best_pred[k] = v
        cands = list(best_pred)
        pred = np.fromiter(best_pred.values(), float, len(cands))
        if self._beam:
            np.maximum(pred, self.log_jump, out=pred)
        u = np.concatenate([-0.5 * z * z, z, [1.0]])
        emis = self.model.emission[cands] @ u
        score = emis + pred
        keep = np.argsort(-score)[:self.beam]
        top = score[keep]
        b, self._evidence = int(keep[0]), float(top[0])
        top -= top[0]
        first = not self._beam
        self._beam = [cands[i] for i in keep.tolist()]
        self._scores = top.tolist()
        w = np.exp(top)
        return self._beam, w / w.sum(), float(emis[b]), 0.0 if first else float(pred[b]), \
            len(cands)

    def _output(self, p: np.ndarray, beam: list[int], w: np.ndarray, emis: float, trans: float,
                n_cand: int) -> Match:
        m, db, d_r = self.model, self.db, self._d_r
        out = w @ m.response[beam]
        x = p[self._hand]
        labels, conf, dist = {}, {}, {}
        for key, (cols, classes) in m.labels.items():
            dist[key] = out[cols]
            h = dist[key].tolist()
            c = h.index(max(h))
            labels[key], conf[key] = classes[c], h[c]
        rep = int(m.rep_row[beam[0]])
        rows = np.minimum(rep + self._cont_steps, db.clip_end[rep])
        if self._started:
            pose = out[:d_r] + out[m.slope].reshape(d_r, self._hand.size) @ x
            cont = db.partner[rows] + (pose - db.partner[rep])
        else:
            pose = self.rest_pose
            cont = np.repeat(pose[None], rows.size, 0)
        match = Match(self._frame, int(m.nodes[beam[0]]), emis, trans, float(w[0]),
                      float(out[m.progress]), pose, pose[self._hand_cols], pose[self._config_cols],
                      labels, conf, dist, cont, self._cont_times, self._started, not self._started,
                      False, "", n_cand, self._evidence)
        self._last = match
        return match

    def run(self, observations: ArrayLike) -> list[Match]:
        """:meth:`update` on every row of ``observations`` (T, M), from a fresh stream."""
        obs = np.asarray(observations, dtype=float)
        if obs.ndim != 2:
            raise ParameterError(f"observations must have shape (T, M), got {obs.shape}")
        self.reset()
        return [self.update(row) for row in obs]
