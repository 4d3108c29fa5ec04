"""The tree build split into a top and independent subtrees, for an executor (Dask).

:func:`._treebuild.grow` splits level after level; the frames of every node stay one
contiguous, ascending run of rows, and every statistic of a node (segment sums, bincounts,
its covariance's eigenvectors, its 2-means iterations) depends on that node's frames only.
So the nodes created at depth ``top`` can each be grown on their own -- one task per node,
on its frames -- and the pieces renumbered into the breadth-first numbering of the serial
build. :func:`grow_split` does that: the top ``top`` levels in this process (the splits over
all frames), the subtrees through :func:`~motorbase.database.executors.map_ordered`, then
:func:`_merge`. The result equals ``grow(...)`` bit for bit (the tests compare every array):

* level ``top + l`` of the serial build holds, in order, the depth-``l`` nodes of subtree 1,
  then of subtree 2, ... (children are numbered in the order of their parents, and a
  subtree's depth-``l`` nodes are the children of its depth-``l - 1`` nodes);
* a frame outside every subtree (its node stopped splitting above ``top``) keeps its node.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._treebuild import grow

__all__ = ["grow_split"]

_STAT_KEYS = ("mean", "cov", "n_frames", "n_clips", "spread", "end_frame", "representative")


def _grow_subtree(job: tuple) -> dict[str, np.ndarray]:
    """Task: grow one subtree from its root's frames (``ctx`` columns of those frames)."""
    ctx, args = job
    return grow(ctx, *args)


def grow_split(ctx: tuple, split: str, epsilon: float, min_frames: int, max_depth: int,
               kmeans_iter: int, mixed_spread: float | None, executor: Any,
               top: int = 3) -> dict[str, np.ndarray]:
    """:func:`grow` with the levels below ``top`` grown as independent subtrees on
    ``executor`` (``None``, a Dask client, an Executor); same arrays, bit for bit."""
    top = max(0, min(int(top), int(max_depth)))
    head = grow(ctx, split, epsilon, min_frames, top if top else max_depth, kmeans_iter,
                mixed_spread)
    roots = np.flatnonzero(head["depth"] == top) if 0 < top < max_depth else np.array([], int)
    if roots.size == 0:       # no split below the top (or nothing to distribute): complete
        return head
    from .executors import map_ordered

    xt, codes, n_codes, last, pos_t, reg = ctx
    node_at_top = head["frame_node"][-1]
    rows = [np.flatnonzero(node_at_top == r) for r in roots]      # ascending, as in grow
    args = (split, epsilon, min_frames, max_depth - top, kmeans_iter, mixed_spread)
    jobs = [((np.ascontiguousarray(xt[:, r]), codes[r], n_codes, last[r],
              np.ascontiguousarray(pos_t[:, r]), reg), args) for r in rows]
    subs = map_ordered(executor, _grow_subtree, jobs)
    return _merge(head, roots, rows, subs, top)


def _merge(head: dict, roots: np.ndarray, rows: list[np.ndarray], subs: list[dict],
           top: int) -> dict[str, np.ndarray]:
    """Renumber the subtrees into the breadth-first numbering of the whole tree."""
    m_head = head["depth"].size
    depth_max = max(int(s["depth"].max()) for s in subs)
    # global id of every subtree node: root -> its head node; depth l >= 1 -> level blocks
    maps = [np.empty(s["depth"].size, np.int64) for s in subs]
    next_id = m_head
    for lv in range(1, depth_max + 1):
        for sub, mp in zip(subs, maps):
            local = np.flatnonzero(sub["depth"] == lv)
            mp[local] = next_id + np.arange(local.size)
            next_id += local.size
    for root, mp in zip(roots, maps):
        mp[0] = root
    order = [np.flatnonzero(s["depth"] == lv) for lv in range(1, depth_max + 1) for s in subs]
    owner = [i for lv in range(1, depth_max + 1) for i in range(len(subs))]

    def gather(key: str, fn: Any = None) -> np.ndarray:
        parts = [head[key]]
        for i, local in zip(owner, order):
            vals = subs[i][key][local]
            parts.append(vals if fn is None else fn(i, vals))
        return np.concatenate(parts)

    def ids(i: int, vals: np.ndarray) -> np.ndarray:
        return np.where(vals >= 0, maps[i][np.maximum(vals, 0)], -1)

    def frames(i: int, vals: np.ndarray) -> np.ndarray:
        return np.where(vals >= 0, rows[i][np.maximum(vals, 0)], -1)

    out = {key: gather(key) for key in _STAT_KEYS if key != "end_frame"}
    out["end_frame"] = gather("end_frame", frames)
    out["parent"] = gather("parent", ids)
    out["depth"] = gather("depth", lambda i, v: v + top)
    out["children"] = gather("children", ids)
    out["split_origin"], out["split_normal"] = gather("split_origin"), gather("split_normal")
    for i, (root, sub) in enumerate(zip(roots, subs)):   # the roots split in the subtrees
        out["children"][root] = ids(i, sub["children"][0])
        out["split_origin"][root] = sub["split_origin"][0]
        out["split_normal"][root] = sub["split_normal"][0]
    fn = head["frame_node"]
    deeper = np.repeat(fn[-1:], depth_max, axis=0)
    for sub, mp, r in zip(subs, maps, rows):
        levels = sub["frame_node"]
        for lv in range(1, depth_max + 1):
            deeper[lv - 1, r] = mp[levels[min(lv, levels.shape[0] - 1)]]
    out["frame_node"] = np.concatenate([fn, deeper.astype(fn.dtype)])
    return out
