"""``MotionTree``: hierarchical binary clustering of frame states, stored as arrays.

Yamane, Yamaguchi & Nakamura (2011, Autonomous Robots 30, "Human motion database with a
binary tree and node transition graphs"): the root holds every frame; each node is split
into two children of similar frames until a stopping rule holds; every level of the tree
partitions all frames (a node that stops splitting is carried down unchanged). Each node
keeps the Gaussian statistics of its frames. Spec §1.5 and §2.1.

Split rules (both are a hyperplane ``(s - origin) . normal >= 0`` -> child 1, stored per
node, so :meth:`MotionTree.assign` reproduces the build's partition exactly):

* ``"pca"`` [MEM]: origin = node mean ``mu``, normal = first principal axis ``e1`` of the
  node covariance (sign fixed: its largest-magnitude entry is positive). Deterministic.
* ``"kmeans"`` [IMPL]: 2-means (Lloyd's algorithm) initialised with the PCA split, so it
  needs no random seed; the boundary of centroids ``c0, c1`` is origin ``(c0 + c1) / 2``,
  normal ``c1 - c0``.

Stopping rule [IMPL + DES]: a node is not split if the mean Euclidean distance of its frames
to its mean is below ``epsilon``, or it holds fewer than ``min_frames`` frames (default
``2 S`` for states of dimension ``S``), or it is at depth ``max_depth``, or the split would
leave a child empty. Mixed-node rule [DES] (``mixed_spread``; here default ``None``: off; on
at 0.05 in the search database's builders): a node
of fewer than ``min_frames`` frames is still split when it holds frames of several clips
whose means lie apart -- between-clip spread ``b = sum_c n_c ||mu_c - mu|| / n >=
mixed_spread`` -- so the deepest leaves no longer average clips far apart (their
representatives lay between the clips and deepest-level searches zigzagged). Nodes where
clips really meet (``b`` small: a shared hub) stay merged and keep the graph connected.

The build runs level by level; all nodes of a level are split in one vectorised pass over
node-contiguous frames (segment sums, see :mod:`._treebuild`), never a Python loop over
frames or nodes. Cost O(N S^2) per level, O(N S^2 log N) in all.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError, SerializationError
from ._treebuild import grow, side_of

__all__ = ["SPLITS", "SUGGESTED_MIXED_SPREAD", "TREE_FORMAT_VERSION", "MotionTree"]

SPLITS = ("pca", "kmeans")
# ``mixed_spread`` for states of ``frame_states`` (z-scored [x; xdot] blocks): build docstring
SUGGESTED_MIXED_SPREAD = 0.05
TREE_FORMAT_VERSION = 1
_NODE_ARRAYS = ("parent", "children", "depth", "mean", "cov", "n_frames", "n_clips", "spread",
                "split_origin", "split_normal", "end_frame", "representative")
_FRAME_ARRAYS = ("frame_node", "frame_clip", "frame_index")


def _check_states(states: ArrayLike) -> np.ndarray:
    try:
        x = np.ascontiguousarray(states, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("states must be a numeric array of shape (N, S)") from None
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise ParameterError(f"states must have shape (N, S) with N, S >= 1, got {x.shape}")
    bad = ~np.isfinite(x)
    if bad.any():
        r, c = (int(i) for i in np.argwhere(bad)[0])
        raise ParameterError(f"states contain a non-finite value ({x[r, c]!r}) at frame {r}, "
                             f"column {c}; every frame must be finite")
    return x


def _check_frame_arrays(n: int, clip_ids: Any, frame_index: Any, positions: Any,
                        states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    clip = np.zeros(n, np.int64) if clip_ids is None else np.asarray(clip_ids)
    fidx = np.arange(n, dtype=np.int64) if frame_index is None else np.asarray(frame_index)
    for name, arr in (("clip_ids", clip), ("frame_index", fidx)):
        if arr.shape != (n,) or not np.issubdtype(arr.dtype, np.integer):
            raise ParameterError(f"{name} must be integers of shape ({n},), got {arr.dtype} "
                                 f"{arr.shape}")
    pos = states if positions is None else np.ascontiguousarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[0] != n or not np.all(np.isfinite(pos)):
        raise ParameterError(f"positions must be finite with shape ({n}, P), got {pos.shape}")
    return clip.astype(np.int64), fidx.astype(np.int64), pos


def _check_mixed_spread(value: Any) -> float | None:
    if value is None:
        return None
    try:
        out = float(value)
    except (TypeError, ValueError):
        out = float("nan")
    if not (np.isfinite(out) and out >= 0):
        raise ParameterError(f"mixed_spread must be a finite number >= 0 (scaled state units) "
                             f"or None to switch the mixed-node rule off, got {value!r}")
    return out


def _last_frames(codes: np.ndarray, fidx: np.ndarray) -> np.ndarray:
    """Boolean mask of each clip's final frame; ``ParameterError`` on repeated frame numbers."""
    order = np.lexsort((fidx, codes))
    same_clip = codes[order][1:] == codes[order][:-1]
    dup = same_clip & (fidx[order][1:] == fidx[order][:-1])
    if dup.any():
        row = int(order[1:][dup][0])
        raise ParameterError(f"frame_index repeats within a clip (frame {row}, index {fidx[row]})")
    last = np.zeros(codes.shape[0], bool)
    last[order[np.r_[~same_clip, True]]] = True
    return last


class MotionTree:
    """Binary tree over frame states; every level partitions all N frames.

    Build with :meth:`build`. Nodes are numbered breadth-first (root 0); arrays, shape M
    nodes, S state dims, P representative dims, L levels, N frames:

    ``parent`` (M,) (-1 at the root), ``children`` (M, 2) (-1 at leaves), ``depth`` (M,),
    ``mean`` (M, S), ``cov`` (M, S, S) (population covariance + ``regularization`` I),
    ``n_frames``, ``n_clips`` (M,) (distinct clips), ``spread`` (M,) (mean distance to the
    mean), ``split_origin``, ``split_normal`` (M, S) (zero at leaves), ``end_frame`` (M,)
    (row of the final frame when the node holds the final frame of exactly one clip, else -1),
    ``representative`` (M, P) (mean position, or that final frame's position: spec §2.1),
    ``frame_node`` (L, N) (node of every frame at every level), ``frame_clip``,
    ``frame_index`` (N,).
    """

    def __init__(self, arrays: Mapping[str, np.ndarray], params: Mapping[str, Any]) -> None:
        for key in _NODE_ARRAYS + _FRAME_ARRAYS:
            setattr(self, key, arrays[key])
        self.params = dict(params)
        self._levels: dict[int, np.ndarray] = {}

    # ------------------------------------------------------------------ build
    @classmethod
    def build(cls, states: ArrayLike, *, clip_ids: ArrayLike | None = None,
              frame_index: ArrayLike | None = None, positions: ArrayLike | None = None,
              split: str = "pca", epsilon: float = 0.01, min_frames: int | None = None,
              max_depth: int = 20, regularization: float = 1e-6,
              kmeans_iter: int = 20, mixed_spread: float | None = None,
              executor: Any = None, top_levels: int = 3) -> MotionTree:
        """Divisive clustering of ``states`` (Yamane et al. 2011), level by level.

        Parameters
        ----------
        states : array-like, shape (N, S)
            Frame states, already scaled (see :func:`~motorbase.database.frame_states`).
        clip_ids, frame_index : array-like of int, shape (N,), optional
            Clip of each frame and its sample number in the clip (default: one clip, rows
            in order). Used for ``n_clips`` and the clip-final-frame flag.
        positions : array-like, shape (N, P), optional
            Raw positions for node representatives (default: the states).
        split : {"pca", "kmeans"}
        epsilon : float, default 0.01
            Do not split a node whose mean distance of frames to its mean is below this.
        min_frames : int, optional
            Do not split a node with fewer frames (default ``2 S``, at least 2).
        max_depth : int, default 20
            Depth of the deepest level (the tree has at most ``max_depth + 1`` levels).
        regularization : float, default 1e-6
            ``sigma^2`` added to every covariance diagonal.
        kmeans_iter : int, default 20
            Maximum Lloyd iterations of the ``"kmeans"`` split.
        mixed_spread : float or None, default None
            Split a node of fewer than ``min_frames`` frames (but at least 2, spread at
            least ``epsilon``) when its between-clip spread ``sum_c n_c ||mu_c - mu|| / n``
            (``mu_c``: mean of its ``n_c`` frames of clip ``c``; scaled state units, like
            ``epsilon``) is at least this. ``None``: the spec's rule (spec 1.5) only.
            For :func:`~motorbase.database.frame_states` states use
            ``SUGGESTED_MIXED_SPREAD`` = 0.05: on the discovery scenario (30
            demonstrations) it brings deepest-level reproduction from 10.9 % (max 16.2 %)
            to 0.9 % (max 1.8 %) RMSE and the reproductions' path length from up to 1.39x
            to at most 1.015x the demonstrations', every new movement still one partial
            path. The search database's builders (:func:`~motorbase.database.build_index`,
            ``SearchIndex.build``, ``motorbase db build``) use it by default; this
            low-level default stays the spec's rule because in spaces whose small leaves
            are wide (the 16-D handover features of the recogniser: leaf spread ~1.3) it
            splits nearly every leaf to single frames (1 205 -> 21 029 nodes).
        executor : None, dask.distributed.Client or concurrent.futures.Executor
            ``None``: one process (the reference). Otherwise the first ``top_levels``
            levels are split here, over all frames, and the subtree under every node of
            depth ``top_levels`` is grown as an independent task on the executor; the tree
            is the same, bit for bit (:mod:`._treedist`).
        top_levels : int, default 3
            Depth of the subtree roots (``2**top_levels`` subtrees at most).
        """
        x = _check_states(states)
        n, s = x.shape
        clip, fidx, pos = _check_frame_arrays(n, clip_ids, frame_index, positions, x)
        min_frames = 2 * s if min_frames is None else int(min_frames)
        if not isinstance(split, str) or split not in SPLITS:
            raise ParameterError(f"split must be one of {SPLITS}, got {split!r}")
        if min_frames < 2 or int(max_depth) < 0 or not epsilon >= 0 or not regularization >= 0:
            raise ParameterError(
                f"need min_frames >= 2, max_depth >= 0, epsilon >= 0, regularization >= 0; got "
                f"{min_frames}, {max_depth}, {epsilon}, {regularization}")
        mixed = _check_mixed_spread(mixed_spread)
        uniq, codes = np.unique(clip, return_inverse=True)
        ctx = (np.ascontiguousarray(x.T), codes.astype(np.int64), len(uniq),
               _last_frames(codes, fidx), np.ascontiguousarray(pos.T), float(regularization))
        if executor is None:
            levels = grow(ctx, split, float(epsilon), min_frames, int(max_depth),
                          int(kmeans_iter), mixed)
        else:
            from ._treedist import grow_split
            levels = grow_split(ctx, split, float(epsilon), min_frames, int(max_depth),
                                int(kmeans_iter), mixed, executor, int(top_levels))
        params = {"format": "motorbase.tree", "version": TREE_FORMAT_VERSION, "split": split,
                  "epsilon": float(epsilon), "min_frames": min_frames, "mixed_spread": mixed,
                  "max_depth": int(max_depth), "regularization": float(regularization),
                  "kmeans_iter": int(kmeans_iter), "n_frames": n, "n_state": s}
        levels.update(frame_clip=clip, frame_index=fidx)
        return cls(levels, params)

    # ---------------------------------------------------------------- queries
    @property
    def n_levels(self) -> int:
        """Number of levels L (level 0 is the root, level L - 1 the deepest)."""
        return int(self.frame_node.shape[0])

    @property
    def n_nodes(self) -> int:
        """Number of nodes M."""
        return int(self.parent.shape[0])

    @property
    def n_frames_total(self) -> int:
        """Number of frames N."""
        return int(self.frame_node.shape[1])

    @property
    def single_end(self) -> np.ndarray:
        """Boolean (M,): the node holds the final frame of exactly one clip (spec §2.1)."""
        return self.end_frame >= 0

    @property
    def is_leaf(self) -> np.ndarray:
        """Boolean (M,): the node has no children."""
        return self.children[:, 0] < 0

    def _level(self, level: int) -> int:
        lv = int(level)
        if lv < 0:
            lv += self.n_levels
        if not 0 <= lv < self.n_levels:
            raise ParameterError(f"level {level} is outside the tree's levels 0 .. "
                                 f"{self.n_levels - 1} (negative counts from the deepest)")
        return lv

    def level_nodes(self, level: int) -> np.ndarray:
        """Sorted node ids present at ``level``: nodes of that depth plus shallower leaves."""
        lv = self._level(level)
        if lv not in self._levels:
            d = self.depth
            self._levels[lv] = np.flatnonzero((d == lv) | ((d < lv) & self.is_leaf))
        return self._levels[lv]

    def frame_nodes(self, level: int) -> np.ndarray:
        """Node id of every frame at ``level``, shape (N,)."""
        return self.frame_node[self._level(level)].astype(np.int64)

    def node_frames(self, node: int) -> np.ndarray:
        """Rows of the frames a node holds."""
        if not 0 <= int(node) < self.n_nodes:
            raise ParameterError(f"node {node} is not in the tree (0 .. {self.n_nodes - 1})")
        return np.flatnonzero(self.frame_node[self.depth[node]] == node)

    def clip_path(self, clip_id: int, level: int, collapse: bool = True) -> np.ndarray:
        """Node sequence of one clip's frames (in frame order) at ``level``.

        With ``collapse`` consecutive repeats are merged (the path through the graph).
        """
        rows = np.flatnonzero(self.frame_clip == int(clip_id))
        if rows.size == 0:
            raise ParameterError(f"clip {clip_id} has no frames in this tree")
        nodes = self.frame_nodes(level)[rows[np.argsort(self.frame_index[rows], kind="stable")]]
        if collapse:
            nodes = nodes[np.r_[True, nodes[1:] != nodes[:-1]]]
        return nodes

    def node_duration(self, dt: float) -> np.ndarray:
        """Duration of each node, ``T = (n_frames / n_clips) dt`` s (spec §2.1), shape (M,)."""
        return self.n_frames / np.maximum(self.n_clips, 1) * float(dt)

    def assign(self, states: ArrayLike, level: int = -1) -> np.ndarray:
        """Node at ``level`` of each state (vectorised descent), shape (n,) of node ids.

        Descends from the root through the stored split hyperplanes, so the frames the
        tree was built from land exactly in their own nodes. Cost O(n depth).
        """
        lv = self._level(level)
        x = _check_states(np.atleast_2d(states))
        if x.shape[1] != self.mean.shape[1]:
            raise ParameterError(f"states must have {self.mean.shape[1]} columns (the tree's "
                                 f"state dimension), got {x.shape[1]}")
        xt = np.ascontiguousarray(x.T)
        node = np.zeros(x.shape[0], np.int64)
        origin_t = np.ascontiguousarray(self.split_origin.T)
        normal_t = np.ascontiguousarray(self.split_normal.T)
        for _ in range(lv):
            rows = np.flatnonzero(self.children[node, 0] >= 0)
            if rows.size == 0:
                break
            nr = node[rows]
            side = side_of(np.take(xt, rows, axis=1), origin_t, normal_t, nr)
            node[rows] = self.children[nr, side]
        return node

    def lookup(self, state: ArrayLike, level: int = -1) -> int:
        """Node at ``level`` of a single state, shape (S,), by descent in O(depth)."""
        state = np.asarray(state, dtype=float)
        if state.ndim != 1:
            raise ParameterError(f"lookup takes one state of shape (S,), got {state.shape}")
        return int(self.assign(state[None, :], level)[0])

    # ---------------------------------------------------------- serialisation
    def to_arrays(self) -> dict[str, np.ndarray]:
        """All arrays by name (plain numbers; store them with :meth:`params`)."""
        return {key: getattr(self, key) for key in _NODE_ARRAYS + _FRAME_ARRAYS}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], params: Mapping[str, Any]) -> MotionTree:
        """Rebuild from :meth:`to_arrays` and ``params``; ``SerializationError`` if inconsistent."""
        missing = [k for k in _NODE_ARRAYS + _FRAME_ARRAYS if k not in arrays]
        if missing or params.get("format") != "motorbase.tree":
            raise SerializationError(f"not a stored motorbase tree (missing arrays {missing})")
        if int(params.get("version", 0)) > TREE_FORMAT_VERSION:
            raise SerializationError(f"tree format version {params.get('version')} is newer than "
                                     f"this motorbase reads ({TREE_FORMAT_VERSION})")
        m = arrays["parent"].shape[0]
        s = arrays["mean"].shape[1] if arrays["mean"].ndim == 2 else -1
        n = arrays["frame_node"].shape[1] if arrays["frame_node"].ndim == 2 else -1
        bad = [k for k in _NODE_ARRAYS if arrays[k].shape[0] != m]
        bad += [k for k in ("frame_clip", "frame_index") if arrays[k].shape != (n,)]
        if arrays["cov"].shape != (m, s, s) or bad or (m and arrays["frame_node"].max() >= m):
            raise SerializationError(f"stored tree arrays have inconsistent shapes {bad}")
        # params stored before the mixed-node rule existed: the tree was built without it
        return cls({k: np.asarray(v) for k, v in arrays.items()},
                   {"mixed_spread": None, **params})

    def __repr__(self) -> str:
        return (f"MotionTree(frames={self.n_frames_total}, nodes={self.n_nodes}, "
                f"levels={self.n_levels}, split={self.params.get('split')!r})")
