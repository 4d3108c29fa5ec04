"""``TransitionGraphs``: one sparse node-transition matrix per level of a ``MotionTree``.

Yamane, Yamaguchi & Nakamura (2011), spec §1.5: at level ``l`` the nodes of the level are
the states of a Markov chain whose transition probabilities come from consecutive frames
of the same clip,

    p_kj = m_kj / n_k,

with ``n_k`` the number of frames in node ``k`` and ``m_kj`` the number of those whose next
frame (same clip) lies in node ``j``. A clip's final frame has no next frame; it moves to an
explicit absorbing ``END`` state (index ``K_l``, the last row and column), so every row sums
to 1. Self-transitions ``p_kk`` (how long clips stay in a node) are kept by default; with
``self_transitions=False`` they are dropped and each row is renormalised by
``n_k - m_kk`` (the Deniša & Ude re-implementation's graph). ``END -> END`` is always 1.

Matrices are ``scipy.sparse.csr_matrix`` of shape ``(K_l + 1, K_l + 1)`` indexed by the
*local* node index: position in ``tree.level_nodes(l)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from ..errors import ParameterError, SerializationError
from .tree import MotionTree

__all__ = ["GRAPHS_FORMAT_VERSION", "TransitionGraphs"]

GRAPHS_FORMAT_VERSION = 1


def _successors(clip: np.ndarray, fidx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(src, dst, last)`` rows: frame ``dst`` follows ``src`` in its clip; ``last`` end rows.

    Frames are ordered by (clip, frame index); consecutive frames of one clip form a pair.
    """
    order = np.lexsort((fidx, clip))
    same = clip[order][1:] == clip[order][:-1]
    if np.any(same & (fidx[order][1:] == fidx[order][:-1])):
        raise ParameterError("frame_index repeats within a clip; each frame needs its own index")
    return order[:-1][same], order[1:][same], order[np.r_[~same, True]]


class TransitionGraphs:
    """Per-level transition counts and probabilities of a :class:`MotionTree`.

    Attributes
    ----------
    nodes : list of ndarray
        ``nodes[l]`` = global node ids of level ``l`` (``tree.level_nodes(l)``), sorted.
    counts : list of scipy.sparse.csr_matrix of int64
        ``counts[l][k, j] = m_kj`` (self-transitions removed if ``self_transitions`` is
        False); row/column ``K_l`` is ``END``.
    self_transitions : bool
    """

    def __init__(self, nodes: list[np.ndarray], counts: list[sp.csr_matrix],
                 self_transitions: bool = True) -> None:
        self.nodes = nodes
        self.counts = counts
        self.self_transitions = bool(self_transitions)
        self._prob: dict[int, sp.csr_matrix] = {}

    @classmethod
    def build(cls, tree: MotionTree, clip_ids: ArrayLike | None = None,
              frame_index: ArrayLike | None = None, *,
              self_transitions: bool = True) -> TransitionGraphs:
        """Count transitions between consecutive frames of each clip at every level.

        Parameters
        ----------
        tree : MotionTree
        clip_ids, frame_index : array-like of int, shape (N,), optional
            Clip and sample number of each frame; default the tree's own
            (``tree.frame_clip``, ``tree.frame_index``).
        self_transitions : bool, default True
            Keep ``p_kk`` (Yamane 2011) or drop it and renormalise (Deniša & Ude).
        """
        if not isinstance(tree, MotionTree):
            raise ParameterError(f"build needs a MotionTree, got {type(tree).__name__}")
        n = tree.n_frames_total
        clip = tree.frame_clip if clip_ids is None else np.asarray(clip_ids)
        fidx = tree.frame_index if frame_index is None else np.asarray(frame_index)
        for name, arr in (("clip_ids", clip), ("frame_index", fidx)):
            if arr.shape != (n,) or not np.issubdtype(arr.dtype, np.integer):
                raise ParameterError(f"{name} must be integers of shape ({n},) (one per frame "
                                     f"of the tree), got {arr.dtype} {arr.shape}")
        src, dst, last = _successors(clip.astype(np.int64), fidx.astype(np.int64))
        nodes, counts = [], []
        for level in range(tree.n_levels):
            ids = tree.level_nodes(level)
            local = np.searchsorted(ids, tree.frame_node[level])
            k = ids.size
            rows = np.concatenate([local[src], local[last], [k]])
            cols = np.concatenate([local[dst], np.full(last.size, k), [k]])
            if not self_transitions:
                keep = (rows != cols) | (rows == k)
                rows, cols = rows[keep], cols[keep]
            m = sp.coo_matrix((np.ones(rows.size, np.int64), (rows, cols)), shape=(k + 1, k + 1))
            nodes.append(ids)
            counts.append(m.tocsr())
        return cls(nodes, counts, self_transitions)

    # ---------------------------------------------------------------- queries
    @property
    def n_levels(self) -> int:
        """Number of levels (as in the tree)."""
        return len(self.counts)

    @property
    def params(self) -> dict[str, Any]:
        """How the graphs were built (JSON)."""
        return {"format": "motorbase.graphs", "version": GRAPHS_FORMAT_VERSION,
                "self_transitions": self.self_transitions, "n_levels": self.n_levels}

    def _level(self, level: int) -> int:
        lv = int(level) + (self.n_levels if int(level) < 0 else 0)
        if not 0 <= lv < self.n_levels:
            raise ParameterError(f"level {level} is outside 0 .. {self.n_levels - 1}")
        return lv

    def end_index(self, level: int) -> int:
        """Local index of the ``END`` state at ``level`` (= number of nodes ``K_l``)."""
        return int(self.nodes[self._level(level)].size)

    def matrix(self, level: int) -> sp.csr_matrix:
        """Transition probabilities ``P`` (K+1, K+1) at ``level``; every row sums to 1."""
        lv = self._level(level)
        if lv not in self._prob:
            c = self.counts[lv].astype(float)
            totals = np.asarray(c.sum(axis=1)).ravel()
            self._prob[lv] = sp.csr_matrix(sp.diags(1.0 / totals) @ c)
        return self._prob[lv]

    def local(self, level: int, node_ids: ArrayLike) -> np.ndarray:
        """Local indices of global node ids at ``level`` (``ParameterError`` if absent)."""
        ids = self.nodes[self._level(level)]
        q = np.atleast_1d(np.asarray(node_ids, dtype=np.int64))
        pos = np.minimum(np.searchsorted(ids, q), ids.size - 1)
        bad = ids[pos] != q
        if bad.any():
            raise ParameterError(f"node {int(q[bad][0])} is not a node of level {level} "
                                 f"(that level has {ids.size} nodes)")
        return pos

    def probability(self, level: int, from_node: int, to_node: int) -> float:
        """``p(to | from)`` between two global node ids at ``level``."""
        a, b = self.local(level, [from_node, to_node])
        return float(self.matrix(level)[a, b])

    def path_probabilities(self, level: int, node_path: ArrayLike) -> np.ndarray:
        """``p`` of each consecutive pair of a node path (global ids), shape (len - 1,)."""
        loc = self.local(level, node_path)
        if loc.size < 2:
            return np.zeros(0)
        return np.asarray(self.matrix(level)[loc[:-1], loc[1:]]).ravel()

    # ---------------------------------------------------------- serialisation
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Per-level node ids and CSR counts as plain arrays (``nodes_l``, ``indptr_l`` ...)."""
        out: dict[str, np.ndarray] = {}
        for lv, (ids, c) in enumerate(zip(self.nodes, self.counts)):
            out[f"nodes_{lv}"] = np.asarray(ids, np.int64)
            out[f"indptr_{lv}"] = c.indptr.astype(np.int64)
            out[f"indices_{lv}"] = c.indices.astype(np.int64)
            out[f"data_{lv}"] = c.data.astype(np.int64)
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray],
                    params: Mapping[str, Any]) -> TransitionGraphs:
        """Inverse of :meth:`to_arrays` (``SerializationError`` if inconsistent)."""
        if params.get("format") != "motorbase.graphs":
            raise SerializationError("not stored motorbase transition graphs")
        if int(params.get("version", 0)) > GRAPHS_FORMAT_VERSION:
            raise SerializationError(f"graphs format version {params.get('version')} is newer "
                                     f"than this motorbase reads ({GRAPHS_FORMAT_VERSION})")
        nodes, counts = [], []
        try:
            for lv in range(int(params["n_levels"])):
                ids = np.asarray(arrays[f"nodes_{lv}"], np.int64)
                k = ids.size + 1
                counts.append(sp.csr_matrix((arrays[f"data_{lv}"], arrays[f"indices_{lv}"],
                                             arrays[f"indptr_{lv}"]), shape=(k, k)))
                nodes.append(ids)
        except (KeyError, ValueError, TypeError) as exc:
            raise SerializationError(f"stored transition graphs are incomplete: {exc!r}") from None
        return cls(nodes, counts, bool(params["self_transitions"]))

    def __repr__(self) -> str:
        sizes = [ids.size for ids in self.nodes]
        return f"TransitionGraphs(levels={self.n_levels}, nodes per level={sizes})"
