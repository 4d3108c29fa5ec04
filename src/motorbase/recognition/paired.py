"""Paired motion database: the observed agent's tree and graphs with per-frame partner links.

Yamane, Revfi & Asfour (2013), spec §3.1: the binary tree and node transition graphs of
§1.5 (Yamane, Yamaguchi & Nakamura 2011) are built on the *observed* agent's (passer's)
features only; every frame keeps a link to the synchronised data of its partner (receiver
pose, hand configuration included) and to the clip's labels (object, action).

:func:`build_paired` builds a :class:`PairedDatabase` from recordings in memory or from the
groups of a :class:`~motorbase.database.MotionStore` (two clips recorded together with roles
``"passer"`` and ``"receiver"``, labels ``{"object": .., "action": ..}`` on the clips);
:func:`save_paired` / :func:`load_paired` keep its tree and graphs in the store as a named
index (the feature map goes into the index parameters; the per-frame links are re-read from
the grouped clips, which the index protects from removal).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.trajectory import Trajectory
from ..database import MotionTree, TransitionGraphs
from ..datasets.handover import HandoverRecording, passer_progress
from ..errors import ParameterError, SerializationError, TrajectoryError
from .features import FeatureMap, window_activity

if TYPE_CHECKING:  # pragma: no cover
    from ..database import MotionStore

__all__ = ["PairedDatabase", "build_paired", "build_single", "load_paired", "paired_recordings",
           "save_paired", "store_recordings", "subset_paired"]

PAIRED_KIND = "motorbase.paired"


@dataclass(frozen=True)
class PairedDatabase:
    """A tree + graphs over passer features, with every frame linked to its partner's data.

    Rows (N) are the frames of all passer clips, clip after clip, in frame order; they are
    the rows of the tree (``tree.frame_clip``, ``tree.frame_index``).

    Attributes
    ----------
    tree : MotionTree
        Built on ``states``.
    graphs : TransitionGraphs
    features : FeatureMap
        Observation (M,) -> stacked window (W M,) -> state (S,).
    states : ndarray, shape (N, S)
    observed : ndarray, shape (N, M)
        The passer marker coordinates of each frame (m).
    partner : ndarray, shape (N, D_r)
        The partner's (receiver's) pose at the same instant.
    progress : ndarray, shape (N,)
        Fraction of the way the passer has covered (0 at rest, 1 at the hand-over point).
    activity : ndarray, shape (N,)
        :func:`~motorbase.recognition.features.window_activity` of each frame (m).
    labels : dict of str to (codes (N,), classes)
        Per-frame label codes into ``classes`` for each label key (``"object"``, ``"action"``).
    clip_start, clip_end : ndarray of int, shape (N,)
        First and last row of each frame's clip.
    partner_columns : tuple of str
    hand_columns, config_columns : tuple of int
        Partner columns of the hand position (3) and of the hand configuration.
    hand_marker : int
        Which observed marker (3 columns) is the passer's hand; :attr:`observed_hand` gives
        its columns (all columns for a stream narrower than that marker).
    dt : float
        Sampling step (s).
    clip_ids : tuple of int
        Passer clip id of each recording (store ids when built from a store).
    """

    tree: MotionTree
    graphs: TransitionGraphs
    features: FeatureMap
    states: np.ndarray
    observed: np.ndarray
    partner: np.ndarray
    progress: np.ndarray
    activity: np.ndarray
    labels: dict[str, tuple[np.ndarray, tuple[str, ...]]]
    clip_start: np.ndarray
    clip_end: np.ndarray
    partner_columns: tuple[str, ...]
    hand_columns: tuple[int, ...]
    config_columns: tuple[int, ...]
    hand_marker: int
    dt: float
    clip_ids: tuple[int, ...]

    @property
    def n_frames(self) -> int:
        """Number of frames N."""
        return int(self.states.shape[0])

    @property
    def n_observed(self) -> int:
        """Observed coordinates per frame M."""
        return int(self.observed.shape[1])

    @property
    def observed_hand(self) -> np.ndarray:
        """Observed columns the partner's pose is regressed on, shape (Q,), Q <= 3.

        Columns ``3 hand_marker .. 3 hand_marker + 2`` when the stream holds that 3-D marker;
        otherwise (a stream of 1, 2 or any other number of coordinates that are not 3-D
        markers) its first ``min(3, M)`` columns.
        """
        return observed_hand_columns(self.hand_marker, self.n_observed)


def observed_hand_columns(hand_marker: int, n_observed: int) -> np.ndarray:
    """Columns of the passer's hand in an ``n_observed``-wide stream (see ``observed_hand``)."""
    lo = 3 * int(hand_marker)
    if lo + 3 <= n_observed:
        return np.arange(lo, lo + 3)
    return np.arange(min(3, int(n_observed)))


def _partner_columns(meta: Mapping[str, Any], n_dims: int,
                     name: str) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """Hand-position and hand-configuration columns of the partner clip, checked."""
    hand = tuple(int(c) for c in meta.get("hand_position_columns", range(min(3, n_dims))))
    config = tuple(int(c) for c in meta.get("hand_config_columns", []))
    bad = [c for c in hand + config if not 0 <= c < n_dims]
    if bad:
        raise TrajectoryError(f"recording {name}: partner meta names columns {bad} but the "
                              f"partner clip has {n_dims}; fix meta['hand_position_columns'] / "
                              "meta['hand_config_columns']")
    return hand, config


def _check_pairs(passers: Sequence[Trajectory], partners: Sequence[Trajectory] | None,
                 names: Sequence[str]) -> float:
    if not passers:
        raise ParameterError("no paired recordings to build a paired database from; add "
                             "recordings with roles 'passer' and 'receiver' first")
    dt0 = passers[0].dt
    for i, (name, p) in enumerate(zip(names, passers)):
        if p.dt is None or dt0 is None or abs(p.dt - dt0) > 1e-6 * dt0:
            raise TrajectoryError(f"recording {name}: passer clips must share one uniform step "
                                  f"(first has {dt0}, this one {p.dt}); resample them")
        if partners is None:
            if p.n_dims != passers[0].n_dims:
                raise TrajectoryError(f"clip {name}: {p.n_dims} dimensions, the first clip has "
                                      f"{passers[0].n_dims}")
            continue
        r = partners[i]
        if p.n_steps != r.n_steps or not np.allclose(p.t, r.t, rtol=1e-9, atol=1e-12):
            raise TrajectoryError(f"recording {name}: passer and partner clips are not in sync "
                                  f"({p.n_steps} vs {r.n_steps} samples)")
        if p.n_dims != passers[0].n_dims or r.n_dims != partners[0].n_dims:
            raise TrajectoryError(
                f"recording {name}: dimensions ({p.n_dims}, {r.n_dims}) differ from the first "
                f"recording's ({passers[0].n_dims}, {partners[0].n_dims})")
    return float(dt0)


def _label_codes(labels: Sequence[Mapping[str, Any]],
                 lengths: Sequence[int]) -> dict[str, tuple[np.ndarray, tuple[str, ...]]]:
    keys = sorted({k for lab in labels for k, v in (lab or {}).items() if isinstance(v, str)})
    out = {}
    for key in keys:
        values = [str((lab or {}).get(key, "")) for lab in labels]
        classes = tuple(sorted(set(values)))
        codes = np.repeat([classes.index(v) for v in values], lengths).astype(np.int64)
        out[key] = (codes, classes)
    return out


def _assemble(passers: Sequence[Trajectory], partners: Sequence[Trajectory] | None,
              labels: Sequence[Mapping[str, Any]], clip_ids: Sequence[int],
              fmap: FeatureMap | None, feature_options: Mapping[str, Any],
              tree_options: Mapping[str, Any]) -> PairedDatabase:
    names = [p.meta.get("name", str(c)) for p, c in zip(passers, clip_ids)]
    dt = _check_pairs(passers, partners, names)
    lengths = [p.n_steps for p in passers]
    m = passers[0].n_dims
    if fmap is None:
        opts = {"window": 5, "delta": 2, "n_components": 16, "relative": None,
                "relative_weight": 1.0, "velocity_weight": None, **feature_options}
        if opts["relative"] is None:
            opts["relative"] = [tuple(r) for r in passers[0].meta.get("relative_markers", [])]
        if opts["n_components"] is not None:
            width = opts["window"] * (m + 3 * len(opts["relative"]))
            opts["n_components"] = min(int(opts["n_components"]), width)
        fmap = FeatureMap.fit([p.y for p in passers], **opts)
    stacked = np.vstack([fmap.stack(p.y) for p in passers])
    states = fmap.project(stacked)
    clip = np.repeat(np.asarray(clip_ids, np.int64), lengths)
    fidx = np.concatenate([np.arange(n, dtype=np.int64) for n in lengths])
    tree = MotionTree.build(states, clip_ids=clip, frame_index=fidx, **tree_options)
    graphs = TransitionGraphs.build(tree)
    ends = np.cumsum(lengths)
    starts = ends - np.asarray(lengths)
    if partners is None:                               # single-agent clips: no partner data
        meta, columns, hand_columns, config_columns = {}, (), (), ()
        partner = np.zeros((int(np.sum(lengths)), 0))
    else:
        meta = partners[0].meta
        columns = tuple(meta.get("columns", [f"r{i}" for i in range(partners[0].n_dims)]))
        hand_columns, config_columns = _partner_columns(meta, partners[0].n_dims, names[0])
        partner = np.vstack([r.y for r in partners])
    return PairedDatabase(
        tree=tree, graphs=graphs, features=fmap, states=states,
        observed=np.vstack([p.y for p in passers]), partner=partner,
        progress=np.concatenate([passer_progress(p) for p in passers]),
        activity=window_activity(stacked, m, fmap.frame_width), labels=_label_codes(labels, lengths),
        clip_start=np.repeat(starts, lengths), clip_end=np.repeat(ends - 1, lengths),
        partner_columns=columns,
        hand_columns=hand_columns, config_columns=config_columns,
        hand_marker=int(passers[0].meta.get("hand_marker", 0)), dt=dt,
        clip_ids=tuple(int(c) for c in clip_ids))


def build_paired(source: Sequence[HandoverRecording] | MotionStore, *,
                 passer_role: str = "passer", partner_role: str = "receiver",
                 features: FeatureMap | None = None, window: int = 5, delta: int = 2,
                 n_components: int | None = 16, relative: Sequence[tuple[int, int]] | None = None,
                 relative_weight: float = 1.0, velocity_weight: float | None = 5.0,
                 **tree_options: Any) -> PairedDatabase:
    """Build the paired database of recordings in memory or of a store's groups.

    Parameters
    ----------
    source : sequence of HandoverRecording, or MotionStore
        Recordings (clip ids 0 .. K-1), or a store whose groups with both roles are used
        (clip ids are the store's passer clip ids, so the result can be saved there).
    passer_role, partner_role : str
        Group roles of the observed agent and of the partner.
    features : FeatureMap, optional
        Use this feature map instead of fitting one.
    window, delta, n_components
        Passed to :class:`~motorbase.recognition.features.FeatureMap` (spec §3.1 defaults).
    relative, relative_weight
        Marker pairs ``(a, b)`` appended as ``weight (m_a - m_b)`` to each frame
        (:func:`~motorbase.recognition.features.augment`); default the passer clips'
        ``meta["relative_markers"]`` (the synthetic set: object relative to hand), else none.
    velocity_weight : float or None, default 5.0
        Weight ``g`` of the motion between stacked frames
        (:func:`~motorbase.recognition.features.difference_matrix`) [DES]; ``None`` keeps
        the plain stacked positions of spec §3.1. On the synthetic set ``g = 5`` lets the
        filter tell the last, slow part of a reach from the hold (leave-one-out final hand
        error 3.6 -> 1.0 cm) and an early hand-over from an early "show" (action accuracy at
        50 % seen: 90-93 -> 97-100 %); much larger weights start to confuse objects.
    **tree_options
        ``split``, ``epsilon``, ``min_frames``, ``max_depth``, ``regularization`` of
        :meth:`~motorbase.database.MotionTree.build`.

    Raises
    ------
    ParameterError
        No recordings / no group holding both roles.
    TrajectoryError
        Clips out of sync, of different steps or dimensions.
    """
    if hasattr(source, "groups") and hasattr(source, "get_clip"):
        passers, partners, labels, ids = paired_recordings(source, passer_role, partner_role)
    else:
        recs = list(source)
        if not all(isinstance(r, HandoverRecording) for r in recs):
            raise ParameterError("build_paired takes HandoverRecording objects or a MotionStore")
        passers, partners = [r.passer for r in recs], [r.receiver for r in recs]
        labels, ids = [r.labels for r in recs], list(range(len(recs)))
    return _assemble(passers, partners, labels, ids, features,
                     {"window": window, "delta": delta, "n_components": n_components,
                      "relative": relative, "relative_weight": relative_weight,
                      "velocity_weight": velocity_weight},
                     tree_options)


def build_single(clips: Sequence[Trajectory], labels: Sequence[str | Mapping[str, str]], *,
                 label: str = "action", features: FeatureMap | None = None, window: int = 5,
                 delta: int = 2, n_components: int | None = 16,
                 velocity_weight: float | None = 5.0, **tree_options: Any) -> PairedDatabase:
    """The database of labelled single-agent clips (no partner), for action classification.

    The tree, graphs and features are those of :func:`build_paired` on the clips alone; the
    partner block is empty (``partner`` has shape (N, 0)), so a :class:`Recognizer` on it
    reports progress, labels and evidence but no partner pose. Rest (for the start gate) is
    detected from the data (:func:`~motorbase.datasets.handover.passer_progress`).

    Parameters
    ----------
    clips : sequence of Trajectory
        Clips with one common uniform step and one number of columns M (any M >= 1, e.g. 2-D
        handwriting or 3-D marker sets); ``meta["hand_marker"]`` as in :func:`build_paired`.
    labels : sequence of str or of {key: str}
        One class per clip (a string is the value of ``label``).
    label : str, default ``"action"``
        Label key of string labels.
    features, window, delta, n_components, velocity_weight, **tree_options
        As :func:`build_paired`.

    Raises
    ------
    ParameterError
        No clips, or not one label per clip.
    TrajectoryError
        Clips of different steps or widths.
    """
    clips = list(clips)
    labels = list(labels)
    if not clips or len(labels) != len(clips):
        raise ParameterError(f"build_single needs one label per clip, got {len(clips)} clips "
                             f"and {len(labels)} labels")
    if not all(isinstance(c, Trajectory) for c in clips):
        raise ParameterError("build_single takes Trajectory clips")
    labs = [dict(lab) if isinstance(lab, Mapping) else {label: str(lab)} for lab in labels]
    return _assemble(clips, None, labs, list(range(len(clips))), features,
                     {"window": window, "delta": delta, "n_components": n_components,
                      "relative": [], "relative_weight": 1.0,
                      "velocity_weight": velocity_weight}, tree_options)


def subset_paired(db: PairedDatabase, clips: Sequence[int], **tree_options: Any) -> PairedDatabase:
    """The database of some of ``db``'s recordings (by position in ``db.clip_ids``).

    States, partner links and the feature map are shared; the tree and graphs are rebuilt
    on the selected frames with ``db.tree``'s build parameters (``tree_options`` override).
    """
    picked = sorted({int(c) for c in clips})
    if not picked or picked[0] < 0 or picked[-1] >= len(db.clip_ids):
        raise ParameterError(f"clips must be positions 0 .. {len(db.clip_ids) - 1} of "
                             f"db.clip_ids, got {list(clips)[:5]}")
    starts = np.flatnonzero(db.clip_start == np.arange(db.n_frames))
    ends = np.r_[starts[1:], db.n_frames]
    rows = np.concatenate([np.arange(starts[c], ends[c]) for c in picked])
    params = {k: db.tree.params[k] for k in ("split", "epsilon", "min_frames", "max_depth",
                                             "regularization", "kmeans_iter")}
    params["mixed_spread"] = db.tree.params.get("mixed_spread")
    params.update(tree_options)
    tree = MotionTree.build(db.states[rows], clip_ids=db.tree.frame_clip[rows],
                            frame_index=db.tree.frame_index[rows], **params)
    lengths = ends[picked] - starts[picked]
    new_start = np.repeat(np.cumsum(lengths) - lengths, lengths)
    return PairedDatabase(
        tree=tree, graphs=TransitionGraphs.build(tree), features=db.features,
        states=db.states[rows], observed=db.observed[rows], partner=db.partner[rows],
        progress=db.progress[rows], activity=db.activity[rows],
        labels={k: (codes[rows], classes) for k, (codes, classes) in db.labels.items()},
        clip_start=new_start, clip_end=new_start + np.repeat(lengths, lengths) - 1,
        partner_columns=db.partner_columns, hand_columns=db.hand_columns,
        config_columns=db.config_columns, hand_marker=db.hand_marker, dt=db.dt,
        clip_ids=tuple(db.clip_ids[c] for c in picked))


def _pair_map(store: MotionStore, passer_role: str,
              partner_role: str) -> tuple[dict[int, int], set[str]]:
    """``{passer clip id: partner clip id}`` over the store's groups, and every role seen."""
    found, pairs = set(), {}
    for g in store.groups():
        roles = {role: cid for cid, role in g.members}
        found.update(roles)
        if passer_role in roles and partner_role in roles:
            pairs[roles[passer_role]] = roles[partner_role]
    return pairs, found


def paired_recordings(store: MotionStore, passer_role: str = "passer",
                      partner_role: str = "receiver", clip_ids: Sequence[int] | None = None
                      ) -> tuple[list[Trajectory], list[Trajectory], list[Any], list[int]]:
    """``(passers, partners, labels, passer_ids)`` of every group holding both roles.

    With ``clip_ids`` only groups whose passer clip is listed, in that order. Labels are the
    passer clip's labels. ``ParameterError`` if there is none, naming the roles found.
    """
    pairs, found = _pair_map(store, passer_role, partner_role)
    order = sorted(pairs) if clip_ids is None else [int(c) for c in clip_ids]
    missing = [c for c in order if c not in pairs]
    if not order or missing:
        raise ParameterError(
            f"{store.path}: no paired clips with roles {passer_role!r} and {partner_role!r}"
            + (f" for passer clips {missing[:5]}" if missing else "")
            + f" (roles in the store: {sorted(found) or 'none'}); add recordings with "
            f"MotionStore.add_recording([passer, receiver], ['{passer_role}', '{partner_role}'])")
    passers = store.get_clips(order)
    partners = store.get_clips([pairs[c] for c in order])
    labels = [store.clip_info(c).labels for c in order]
    return passers, partners, labels, order


def store_recordings(store: MotionStore, recordings: Sequence[HandoverRecording], *,
                     roles: tuple[str, str] = ("passer", "receiver"),
                     kind: str = "handover") -> list[int]:
    """Put recordings into a store as groups (one transaction); return the group ids.

    Each recording becomes two clips ``f"{name}/{role}"`` carrying its labels, grouped with
    the two roles (:meth:`MotionStore.add_recording`).
    """
    with store.transaction():
        return [store.add_recording([r.passer, r.receiver], list(roles), kind=kind,
                                    labels=r.labels,
                                    name=str(r.passer.meta.get("name", f"rec{i}")).split("/")[0])[0]
                for i, r in enumerate(recordings)]


def save_paired(store: MotionStore, db: PairedDatabase, name: str = "handover", *,
                passer_role: str = "passer", partner_role: str = "receiver") -> None:
    """Save the tree and graphs of ``db`` (built from ``store``) as index ``name``.

    The index holds the passer clips (its tree's); the partner clips that
    :func:`load_paired` reads back are protected too, so neither can be removed from the
    store while the index exists (``MotionStore.remove(..., force=True)`` drops the index).
    """
    params = {"kind": PAIRED_KIND, "features": db.features.to_dict(), "dt": db.dt,
              "passer_role": passer_role, "partner_role": partner_role,
              "passer_clips": list(db.clip_ids)}
    pairs = _pair_map(store, passer_role, partner_role)[0]
    partners = [pairs[int(c)] for c in db.clip_ids if int(c) in pairs]
    store.save_index(name, db.tree, db.graphs, params, protect=partners)


def load_paired(store: MotionStore, name: str = "handover") -> PairedDatabase:
    """Read back a paired database saved by :func:`save_paired`.

    Raises
    ------
    SerializationError
        The index is not a paired index, or its clips no longer match it.
    """
    index = store.load_index(name)
    params = index.params
    if params.get("kind") != PAIRED_KIND:
        raise SerializationError(f"{store.path}: index {name!r} is not a paired (recognition) "
                                 "index; build one with build_paired + save_paired")
    fmap = FeatureMap.from_dict(params["features"])
    ids = [int(c) for c in params["passer_clips"]]
    passers, partners, labels, ids = paired_recordings(store, params["passer_role"],
                                                       params["partner_role"], ids)
    db = _assemble(passers, partners, labels, ids, fmap, {}, {"max_depth": 0})
    if db.n_frames != index.tree.n_frames_total or not (
            np.array_equal(db.tree.frame_clip, index.tree.frame_clip)
            and np.array_equal(db.tree.frame_index, index.tree.frame_index)):
        raise SerializationError(f"{store.path}: index {name!r} has {index.tree.n_frames_total} "
                                 f"frames that do not match its clips' {db.n_frames}; rebuild "
                                 "it with build_paired + save_paired")
    return PairedDatabase(**{**db.__dict__, "tree": index.tree, "graphs": index.graphs})
