"""Numeric kernels of :meth:`MotionTree.build`: level-wise vectorised divisive clustering.

Frames are held transposed, ``xt`` of shape (S, n), so every per-dimension operation runs
over one contiguous row, and in node order: the frames of each node of the newest level form
one contiguous segment (as in a k-d tree build). A split is a stable partition inside each
segment (side 0 first), so the data move locally and stay node-contiguous for the next level.
All nodes of a level are handled in one pass, every statistic a segment sum
(``np.add.reduceat``) or a ``np.bincount``; there is no Python loop over frames or nodes (only
over the S state dimensions).

The split of a node is the hyperplane ``(s - origin) . normal >= 0`` -> child 1. The signed
distance is always accumulated dimension by dimension in the same order
(:func:`side_of`), for one state or a million, so a descent reproduces the build exactly.

The optional mixed-node rule (:func:`clip_spread`) needs per (node, clip) means: one
``np.unique`` over ``node * n_clips + clip`` codes and one ``np.bincount`` per state
dimension, over the frames of the candidate nodes only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["clip_spread", "grow", "node_stats", "pca_axes", "side_of", "two_means"]


def side_of(xt: np.ndarray, origin_t: np.ndarray, normal_t: np.ndarray,
            node: np.ndarray) -> np.ndarray:
    """Child index (0/1) of each column of ``xt`` (S, n) in node ``node`` (n,).

    ``origin_t``, ``normal_t`` (S, k) hold the hyperplane of each node as columns.
    """
    acc = (xt[0] - origin_t[0][node]) * normal_t[0][node]
    for j in range(1, xt.shape[0]):
        acc += (xt[j] - origin_t[j][node]) * normal_t[j][node]
    return (acc >= 0.0).astype(np.int64)


def _starts(cnt: np.ndarray) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(cnt)[:-1]]).astype(np.int64)


def node_stats(ctx: tuple, xt: np.ndarray, pt: np.ndarray, rows: np.ndarray,
               cnt: np.ndarray) -> dict[str, np.ndarray]:
    """Statistics of ``k = cnt.size`` nodes whose frames are consecutive segments of ``xt``.

    ``xt`` (S, n) states, ``pt`` (P, n) positions and ``rows`` (n,) original frame ids, node
    ``i`` owning the next ``cnt[i] > 0`` columns. Count ``n``, mean ``mu = sum(s) / n``, spread
    ``mean ||s - mu||``, population covariance ``sum (s - mu)(s - mu)^T / n + reg I``,
    distinct clips, the row of the final frame when the node holds the final frame of exactly
    one clip (else -1), and the representative: mean position, or that final frame's
    position (Deniša & Ude 2015, spec §2.1).
    """
    _, codes, n_codes, last, pos_t, reg = ctx
    s, k = xt.shape[0], cnt.size
    starts = _starts(cnt)
    seg = np.repeat(np.arange(k), cnt)
    mean = (np.add.reduceat(xt, starts, axis=1) / cnt).T
    xc = xt - np.repeat(mean.T, cnt, axis=1)
    sq = xc[0] * xc[0]
    for j in range(1, s):
        sq += xc[j] * xc[j]
    spread = np.add.reduceat(np.sqrt(sq, out=sq), starts) / cnt
    del sq
    cov = np.empty((k, s, s))
    buf = np.empty_like(xc)
    for i in range(s):
        prod = np.multiply(xc[i:], xc[i], out=buf[: s - i])
        block = (np.add.reduceat(prod, starts, axis=1) / cnt).T
        cov[:, i, i:] = block
        cov[:, i:, i] = block
    del xc, buf
    cov[:, np.arange(s), np.arange(s)] += reg
    pairs = np.unique(seg * n_codes + codes[rows])
    n_clips = np.bincount(pairs // n_codes, minlength=k)
    is_end = last[rows]
    end_count = np.bincount(seg[is_end], minlength=k)
    end_sum = np.bincount(seg[is_end], weights=rows[is_end].astype(float), minlength=k)
    end_frame = np.where(end_count == 1, np.rint(end_sum), -1).astype(np.int64)
    rep = (np.add.reduceat(pt, starts, axis=1) / cnt).T
    has_end = end_frame >= 0
    rep[has_end] = pos_t[:, end_frame[has_end]].T
    return {"mean": mean, "cov": cov, "n_frames": cnt.astype(np.int64), "n_clips": n_clips,
            "spread": spread, "end_frame": end_frame, "representative": rep}


def clip_spread(ctx: tuple, xt: np.ndarray, rows: np.ndarray, cnt: np.ndarray,
                nodes: np.ndarray, mean: np.ndarray) -> np.ndarray:
    """Between-clip spread of some of the ``k = cnt.size`` node segments of ``xt`` (S, n).

    For node ``i`` of ``nodes`` (m,) with mean ``mu = mean[i]`` (m, S), frames ``n`` and
    ``n_c`` frames of clip ``c`` whose mean is ``mu_c``::

        b = sum_c n_c ||mu_c - mu|| / n                                     (m,)

    the frame-weighted mean distance of the clips' means to the node mean [DES]. ``b = 0``
    for a node of one clip and ``b <= spread`` (``||mu_c - mu|| <= mean_{j in c}
    ||s_j - mu||``); two clips of equal weight whose means are ``d`` apart give ``d / 2``.
    Cost O(n_m log n_m + n_m S) for the ``n_m`` frames of those nodes.
    """
    codes, n_codes = ctx[1], ctx[2]
    pick = np.zeros(cnt.size, bool)
    pick[nodes] = True
    keep = np.repeat(pick, cnt)
    sub, sub_cnt = np.compress(keep, xt, axis=1), cnt[nodes]
    g = np.repeat(np.arange(nodes.size), sub_cnt)
    pairs, inverse, pair_cnt = np.unique(g * n_codes + codes[rows[keep]], return_inverse=True,
                                         return_counts=True)
    owner = pairs // n_codes
    sq = np.zeros(pairs.size)
    for j in range(sub.shape[0]):
        diff = np.bincount(inverse, weights=sub[j], minlength=pairs.size) / pair_cnt
        diff -= mean[owner, j]
        sq += diff * diff
    weighted = np.sqrt(sq) * pair_cnt
    return np.bincount(owner, weights=weighted, minlength=nodes.size) / sub_cnt


def _splittable(ctx: tuple, level: dict, xt: np.ndarray, rows: np.ndarray, cnt: np.ndarray,
                epsilon: float, min_frames: int, mixed_spread: float | None) -> np.ndarray:
    """Which nodes of the newest level may split (the stopping rule of :func:`grow`)."""
    open_ = level["spread"] >= epsilon
    can = (level["n_frames"] >= min_frames) & open_
    if mixed_spread is None:
        return can
    small = np.flatnonzero(~can & open_ & (level["n_clips"] >= 2)
                           & (level["spread"] >= mixed_spread))   # b <= spread
    if small.size:
        can[small] = clip_spread(ctx, xt, rows, cnt, small, level["mean"][small]) >= mixed_spread
    return can


def _partition(g: np.ndarray, side: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Gather order of a stable partition by ``key = 2 g + side`` for ``g`` sorted; counts.

    O(n): a frame's new place is the start of its key's block plus the number of earlier
    frames of its segment on its side.
    """
    key = 2 * g + side
    cnt = np.bincount(key, minlength=2 * k)
    ones_before = np.cumsum(side) - side
    first = _starts(np.bincount(g, minlength=k))[g]
    ones_in_seg = ones_before - ones_before[first]
    rank = np.where(side == 1, ones_in_seg, np.arange(g.size) - first - ones_in_seg)
    dest = _starts(cnt)[key] + rank
    order = np.empty_like(dest)
    order[dest] = np.arange(g.size)
    return order, cnt


def pca_axes(cov: np.ndarray) -> np.ndarray:
    """First principal axis of each covariance (k, S, S) -> (k, S); largest entry positive."""
    _, vecs = np.linalg.eigh(cov)
    axes = vecs[:, :, -1]
    pick = np.argmax(np.abs(axes), axis=1)
    sign = np.sign(axes[np.arange(axes.shape[0]), pick])
    return axes * np.where(sign == 0, 1.0, sign)[:, None]


def two_means(xt: np.ndarray, g: np.ndarray, k: int, side: np.ndarray, origin: np.ndarray,
              normal: np.ndarray, n_iter: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lloyd's algorithm (Lloyd 1982) with two clusters, for ``k`` nodes at once.

    Starts from ``side`` (the PCA split). Each iteration: centroids ``c0, c1`` of the two
    sides, then each frame goes to the nearer one, i.e. ``(s - (c0 + c1)/2) . (c1 - c0) >= 0``.
    A node whose frames all keep their side has converged (its centroids would not move
    again) and leaves the iteration; so does a node with an empty side (boundary kept).
    Returns ``(origin, normal, side)``; every node's ``side`` comes from its returned boundary.
    """
    origin, normal, side = origin.copy(), normal.copy(), side.copy()
    rows = np.arange(g.size)
    for _ in range(n_iter):
        gs = g[rows]
        key = 2 * gs + side[rows]
        cnt = np.bincount(key, minlength=2 * k).reshape(k, 2)
        sub = np.take(xt, rows, axis=1)
        sums = np.stack([np.bincount(key, weights=r, minlength=2 * k) for r in sub])
        fine = np.flatnonzero((cnt > 0).all(axis=1))
        cen = sums.T.reshape(k, 2, -1)[fine] / cnt[fine][:, :, None]
        origin[fine] = 0.5 * (cen[:, 0] + cen[:, 1])
        normal[fine] = cen[:, 1] - cen[:, 0]
        new = side_of(sub, np.ascontiguousarray(origin.T), np.ascontiguousarray(normal.T), gs)
        changed = new != side[rows]
        side[rows] = new
        moving = np.bincount(gs[changed], minlength=k) > 0
        rows = rows[moving[gs]]
        if rows.size == 0:
            break
    return origin, normal, side


def grow(ctx: tuple, split: str, epsilon: float, min_frames: int, max_depth: int,
         kmeans_iter: int, mixed_spread: float | None = None) -> dict[str, np.ndarray]:
    """Split level after level until no node of the newest level can split.

    A node of the newest level is split if its spread is at least ``epsilon``, the depth is
    below ``max_depth``, both sides of its hyperplane get frames, and it holds at least
    ``min_frames`` frames -- or, with ``mixed_spread`` set, fewer frames of at least two
    clips whose :func:`clip_spread` is at least ``mixed_spread``. Every other node is
    carried down unchanged (it becomes a leaf). Returns the node and frame arrays of
    :class:`MotionTree`.
    """
    xt, pt = ctx[0], ctx[4]
    s, n = xt.shape
    rows, cnt = np.arange(n), np.array([n])  # frames of the newest level, node-contiguous
    node_of = np.zeros(n, np.int64)
    stats = [node_stats(ctx, xt, pt, rows, cnt)]
    parent, splits, frame_node = [np.array([-1])], [], [node_of.astype(np.int32)]
    next_id = 1  # the newest level's nodes are next_id - cnt.size .. next_id - 1
    for _ in range(max_depth):
        level = stats[-1]
        can = _splittable(ctx, level, xt, rows, cnt, epsilon, min_frames, mixed_spread)
        cand = np.flatnonzero(can)
        if cand.size == 0:
            break
        keep = np.repeat(can, cnt)
        xt, pt = np.compress(keep, xt, axis=1), np.compress(keep, pt, axis=1)
        rows, cnt = rows[keep], cnt[cand]
        g = np.repeat(np.arange(cand.size), cnt)
        origin, normal = level["mean"][cand], pca_axes(level["cov"][cand])
        side = side_of(xt, np.ascontiguousarray(origin.T), np.ascontiguousarray(normal.T), g)
        if split == "kmeans":
            origin, normal, side = two_means(xt, g, cand.size, side, origin, normal, kmeans_iter)
        ones = np.bincount(g, weights=side, minlength=cand.size)
        ok = (ones > 0) & (ones < cnt)
        if not ok.any():
            break
        if not ok.all():
            keep = ok[g]
            xt, pt = np.compress(keep, xt, axis=1), np.compress(keep, pt, axis=1)
            rows, side = rows[keep], side[keep]
            g = (np.cumsum(ok) - 1)[g[keep]]
        order, cnt = _partition(g, side, int(ok.sum()))
        xt, pt, rows = np.take(xt, order, axis=1), np.take(pt, order, axis=1), rows[order]
        parents = next_id - level["n_frames"].size + cand[ok]
        first_child = next_id + 2 * np.arange(parents.size)
        node_of[rows] = np.repeat(next_id + np.arange(cnt.size), cnt)
        stats.append(node_stats(ctx, xt, pt, rows, cnt))
        parent.append(np.repeat(parents, 2))
        splits.append((parents, first_child, origin[ok], normal[ok]))
        frame_node.append(node_of.astype(np.int32))
        next_id += cnt.size
    return _assemble(stats, parent, splits, frame_node, s)


def _assemble(stats: list, parent: list, splits: list, frame_node: list,
              s: int) -> dict[str, np.ndarray]:
    out = {key: np.concatenate([st[key] for st in stats]) for key in stats[0]}
    m = out["mean"].shape[0]
    out["parent"] = np.concatenate(parent).astype(np.int64)
    out["depth"] = np.concatenate([np.full(st["mean"].shape[0], d, np.int64)
                                   for d, st in enumerate(stats)])
    children = np.full((m, 2), -1, np.int64)
    origin, normal = np.zeros((m, s)), np.zeros((m, s))
    for parents, first_child, o, nv in splits:
        children[parents, 0], children[parents, 1] = first_child, first_child + 1
        origin[parents], normal[parents] = o, nv
    out.update(children=children, split_origin=origin, split_normal=normal,
               frame_node=np.stack(frame_node))
    return out
