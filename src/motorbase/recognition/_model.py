"""Per-node arrays of the working level that :class:`~motorbase.recognition.Recognizer` reads.

Everything a frame update needs is precomputed here, once, as a few dense arrays indexed by
the *local* node index ``k`` (position in ``tree.level_nodes(level)``), so that an update
costs one gather and one matrix-vector product per quantity:

* emission table ``E`` (K, 2 S + 1) with ``log N(z; mu_k, diag v_k) = E_k . [-z^2/2, z, 1]``,
  i.e. ``E_k = [1/v_k, mu_k / v_k, -(sum log(2 pi v_k) + sum mu_k^2 / v_k) / 2]``;
* response table ``R`` (K, D_r + Q D_r + 1 + sum C), Q the observed hand coordinates (3): the partner pose of node ``k`` is
  ``r_k(x) = c_k + A_k x`` (``c_k = rbar_k - A_k xbar_k``), then its mean progress and its
  label histograms; ``sum_k w_k R_k`` gives every posterior-weighted output at once.

The slopes ``A_k`` are ridge regressions (Hoerl & Kennard 1970) of the partner's position
columns on the observed hand position with the passer's progress as a second regressor (so
``A_k`` is the partial slope at a fixed phase), fitted on the deepest ancestor of ``k`` that
holds frames of at least ``min_clips`` recordings [DES]. The hand-configuration columns keep
slope 0: the grasp depends on the object, not on where it is handed over.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..database import MotionTree
from .paired import PairedDatabase

__all__ = ["NodeModel", "fit_node_model", "working_level"]

_LOG2PI = float(np.log(2 * np.pi))


def working_level(tree: MotionTree, min_mean_frames: float = 5.0) -> int:
    """Deepest level whose nodes hold at least ``min_mean_frames`` frames on average
    (spec §3.3 [DES]); level 0 if none does."""
    n = tree.n_frames_total
    for lv in range(tree.n_levels - 1, -1, -1):
        if n / tree.level_nodes(lv).size >= min_mean_frames:
            return lv
    return 0


@dataclass(frozen=True)
class NodeModel:
    """Dense per-node tables of one working level (see the module docstring).

    ``pose``, ``slope``, ``progress`` and ``labels`` are slices of the columns of ``response``;
    ``rep_row`` is the database row nearest each node mean (for the continuation).
    """

    level: int
    nodes: np.ndarray
    emission: np.ndarray
    response: np.ndarray
    pose: slice
    slope: slice
    progress: int
    labels: dict[str, tuple[slice, tuple[str, ...]]]
    rep_row: np.ndarray


def _segment_mean(values: np.ndarray, g: np.ndarray, k: int, n: np.ndarray) -> np.ndarray:
    """Per-group means (k, C) of ``values`` (N, C); C may be 0 (no partner columns)."""
    if values.shape[1] == 0:
        return np.zeros((k, 0))
    return np.stack([np.bincount(g, weights=c, minlength=k) for c in values.T], 1) / n[:, None]


def ridge_slopes(x: np.ndarray, y: np.ndarray, g: np.ndarray, k: int,
                 ridge: float) -> np.ndarray:
    """Per-group ridge slopes (k, D_y, D_x) of centred ``y`` on centred ``x``.

    ``A_g = Syx_g (Sxx_g + n_g ridge^2 I)^-1`` (Hoerl & Kennard 1970, eq. 2.3) with the
    within-group scatter matrices computed by segment sums (no loop over groups).
    """
    dx, dy = x.shape[1], y.shape[1]
    n = np.bincount(g, minlength=k).astype(float)
    xc, yc = x - _segment_mean(x, g, k, n)[g], y - _segment_mean(y, g, k, n)[g]
    seg = lambda w: np.bincount(g, weights=w, minlength=k)
    sxx = np.stack([seg(xc[:, i] * xc[:, j]) for i in range(dx) for j in range(dx)], 1)
    sxy = np.stack([seg(xc[:, i] * yc[:, j]) for i in range(dx) for j in range(dy)], 1)
    sxx = sxx.reshape(k, dx, dx) + (n * ridge**2 + 1e-12)[:, None, None] * np.eye(dx)
    return np.linalg.solve(sxx, sxy.reshape(k, dx, dy)).transpose(0, 2, 1)


def _slopes(db: PairedDatabase, nodes: np.ndarray, x: np.ndarray, ridge: float,
            min_clips: int) -> np.ndarray:
    """Slopes (K, D_r, Q) on the Q hand coordinates ``x`` (N, Q), each from the node's
    ancestor with ``>= min_clips`` clips, with progress as a nuisance regressor."""
    tree, y = db.tree, db.partner
    anc = nodes.copy()
    while True:
        up = (tree.n_clips[anc] < min_clips) & (tree.parent[anc] >= 0)
        if not up.any():
            break
        anc[up] = tree.parent[anc[up]]
    ids = np.unique(anc)
    q = x.shape[1]
    out = np.zeros((ids.size, y.shape[1], q))
    for depth in np.unique(tree.depth[ids]):
        at = ids[tree.depth[ids] == depth]
        fn = tree.frame_node[depth]
        pos = np.minimum(np.searchsorted(at, fn), at.size - 1)
        rows = np.flatnonzero(at[pos] == fn)
        xp = np.c_[x[rows], db.progress[rows]]
        out[np.searchsorted(ids, at)] = ridge_slopes(xp, y[rows], pos[rows], at.size,
                                                     ridge)[:, :, :q]
    return out[np.searchsorted(ids, anc)]


def fit_node_model(db: PairedDatabase, level: int, floor: float, min_clips: int,
                   ridge: float | None) -> NodeModel:
    """Build the tables of ``level``; ``floor`` is the emission floor in state units."""
    tree = db.tree
    nodes = tree.level_nodes(level)
    local = np.searchsorted(nodes, tree.frame_node[level])
    k = nodes.size
    cnt = np.bincount(local, minlength=k).astype(float)
    mu = tree.mean[nodes]
    var = np.diagonal(tree.cov[nodes], axis1=1, axis2=2) + floor**2
    const = -0.5 * (np.log(var).sum(1) + var.shape[1] * _LOG2PI + (mu * mu / var).sum(1))
    emission = np.hstack([1.0 / var, mu / var, const[:, None]])
    x = db.observed[:, db.observed_hand]                     # (N, Q), Q = 3 for a 3-D marker
    q = x.shape[1]
    rbar, xbar = _segment_mean(db.partner, local, k, cnt), _segment_mean(x, local, k, cnt)
    d_r = db.partner.shape[1]
    slope = np.zeros((k, d_r, q)) if ridge is None or d_r == 0 else \
        _slopes(db, nodes, x, ridge, min_clips)
    slope[:, list(db.config_columns), :] = 0.0  # hand configuration: node means only
    c = rbar - np.einsum("kdq,kq->kd", slope, xbar)
    blocks = [c, slope.reshape(k, q * d_r), _segment_mean(db.progress[:, None], local, k, cnt)]
    labels, col = {}, (q + 1) * d_r + 1
    for key, (codes, classes) in db.labels.items():
        nc = len(classes)
        hist = np.bincount(local * nc + codes, minlength=k * nc).reshape(k, nc) / cnt[:, None]
        blocks.append(hist)
        labels[key] = (slice(col, col + nc), classes)
        col += nc
    d2 = np.sum((db.states - mu[local]) ** 2, axis=1)
    order = np.lexsort((d2, local))
    first = np.r_[0, np.cumsum(cnt.astype(np.int64))[:-1]]
    return NodeModel(level, nodes, np.ascontiguousarray(emission),
                     np.ascontiguousarray(np.hstack(blocks)), slice(0, d_r),
                     slice(d_r, (q + 1) * d_r), (q + 1) * d_r, labels, order[first])


def rest_statistics(db: PairedDatabase, start_sigma: float) -> tuple[np.ndarray, float]:
    """Rest posture and "clearly started" activity threshold (spec §3.2 step 7, §3.3).

    Resting frames: the passer's progress is 0 over the whole feature window (fallback when
    fewer than 10: the first window of every clip). The rest posture is their mean partner
    pose; the threshold is ``mean + start_sigma * std`` of their window activity.
    """
    w = (db.features.window - 1) * db.features.delta
    rows = np.arange(db.n_frames)
    resting = (db.progress[np.maximum(rows - w, db.clip_start)] <= 0.0) & (db.progress <= 0.0)
    if resting.sum() < 10:
        resting = rows - db.clip_start <= w
    act = db.activity[resting]
    return db.partner[resting].mean(axis=0), float(act.mean() + start_sigma * act.std())
