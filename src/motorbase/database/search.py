"""Search for partial paths between two states in the motion database (spec 2.2).

Denisa & Ude 2015 (IJARS 12, DOI 10.5772/61036), following the structure of their
re-implementation: find the nodes nearest to the start and goal states at the target level
L; search the transition graph of L; where no path exists, climb to coarser levels until one
does (at the root start and goal share a node), then refine that path back down one level at
a time, which may leave it as a *sequence* of partial paths separated by gaps.

``SearchIndex``         tree + graphs + state scaler + sampling step of one database index.
``find_partial_paths``  the search; returns a :class:`SearchResult`.
``edge_costs``          the graph search's edge costs.

Graph search: Dijkstra (``scipy.sparse.csgraph.dijkstra``) with edge cost ``-log q_kl``,
``q_kl = m_kl / sum_{j != k} m_kj`` the probability of the next *other* node (the
self-transition and the END state removed, as in the Denisa re-implementation's graph) [DES].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike
from scipy.sparse.csgraph import dijkstra

from ..core.limits import DEFAULT_FACTOR, DEFAULT_MARGIN, Limits
from ..core.trajectory import Trajectory
from ..errors import ParameterError
from .graphs import TransitionGraphs
from .states import StateScaler, demo_limits, frame_states
from .tree import SUGGESTED_MIXED_SPREAD, MotionTree

__all__ = ["SearchIndex", "SearchResult", "edge_costs", "find_partial_paths"]

_MIN_COST = 1e-9          # csgraph drops explicit zeros: p = 1 edges cost this instead


@dataclass(frozen=True)
class SearchIndex:
    """What the search needs from a database index.

    Attributes
    ----------
    tree : MotionTree
    graphs : TransitionGraphs
    scaler : StateScaler
        Raw ``[x; xdot]`` -> the scaled state space of the tree.
    dt : float
        Sampling step of the indexed clips (s).
    limits : Limits or None
        Limits derived from the indexed clips (:meth:`Limits.from_demonstrations`, factor
        and margin as built, default 1.5 and 10 %); :func:`~motorbase.database.synthesize`
        applies them by default. None for an index saved without them.
    """

    tree: MotionTree
    graphs: TransitionGraphs
    scaler: StateScaler
    dt: float
    limits: Limits | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_stored(cls, stored: Any) -> SearchIndex:
        """From a :class:`~motorbase.database.StoredIndex` (``store.load_index(name)``)."""
        if stored.scaler is None or "dt" not in stored.params:
            raise ParameterError(f"index {stored.name!r} has no state scaler or dt; rebuild it "
                                 "with motorbase.database.build_index")
        stored_limits = stored.params.get("limits")
        return cls(stored.tree, stored.graphs, stored.scaler, float(stored.params["dt"]),
                   None if stored_limits is None else Limits.from_dict(stored_limits))

    @classmethod
    def from_store(cls, store: Any, name: str = "default") -> SearchIndex:
        """Load index ``name`` of a :class:`~motorbase.database.MotionStore`."""
        return cls.from_stored(store.load_index(name))

    @classmethod
    def build(cls, trajectories: Sequence[Trajectory], dt: float | None = None,
              scaling: str = "block", velocity_weight: float = 1.0,
              mixed_spread: float | None = SUGGESTED_MIXED_SPREAD,
              limit_factor: float = DEFAULT_FACTOR, limit_margin: float = DEFAULT_MARGIN,
              **tree_params: Any) -> SearchIndex:
        """Build in memory from trajectories (no store): states, tree, graphs, limits.

        ``tree_params`` go to :meth:`MotionTree.build` (``split``, ``epsilon`` ...);
        ``mixed_spread`` as in :func:`~motorbase.database.build_index` (on by default for a
        search database; ``None`` gives the spec's stopping rule); ``limit_factor`` and
        ``limit_margin`` to :meth:`Limits.from_demonstrations` of the clips (at ``dt``).
        """
        trajectories = list(trajectories)
        limits = demo_limits(trajectories, dt, limit_factor, limit_margin)
        frames = frame_states(trajectories, dt=dt, scaling=scaling,
                              velocity_weight=velocity_weight)
        tree = MotionTree.build(frames.states, clip_ids=frames.clip_ids,
                                frame_index=frames.frame_index, positions=frames.positions,
                                mixed_spread=mixed_spread, **tree_params)
        return cls(tree, TransitionGraphs.build(tree), frames.scaler, frames.dt, limits)

    def state(self, position: ArrayLike, velocity: ArrayLike | None = None) -> np.ndarray:
        """Scaled state (2 D,) of a position (D,) or raw state (2 D,); velocity default 0."""
        arr = np.asarray(position, dtype=float).reshape(-1)
        d = self.scaler.n_position
        if velocity is None and arr.size == 2 * d:
            arr, velocity = arr[:d], arr[d:]
        if arr.size != d:
            raise ParameterError(f"a start/goal must be a position ({d},) or a state "
                                 f"({2 * d},) of the database's clips, got {arr.size} values")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"start/goal contains non-finite values: {arr}")
        return self.scaler.state_of(arr, velocity)

    def costs(self, level: int) -> sp.csr_matrix:
        """Edge costs at ``level`` (memoised), see :func:`edge_costs`."""
        key = ("costs", level)
        if key not in self._cache:
            self._cache[key] = edge_costs(self.graphs, level)
        return self._cache[key]


@dataclass(frozen=True)
class SearchResult:
    """Partial paths between a start and a goal at one level.

    Attributes
    ----------
    partial_paths : list of ndarray of int
        Global node ids at ``level``; ``partial_paths[0][0]`` is the start node,
        ``partial_paths[-1][-1]`` the goal node; consecutive paths are separated by a gap.
    level : int
        The requested level L (non-negative).
    found_level : int
        The level l* <= L at which start and goal were first connected.
    levels_searched : list of int
        Levels searched while climbing (L, L-1, ..., l*).
    start_node, goal_node : int
        Nodes nearest to the start and goal states at ``level``.
    """

    partial_paths: list
    level: int
    found_level: int
    levels_searched: list
    start_node: int
    goal_node: int

    @property
    def n_gaps(self) -> int:
        """Number of gaps between partial paths."""
        return len(self.partial_paths) - 1

    @property
    def nodes(self) -> np.ndarray:
        """All nodes of all partial paths, in order."""
        return np.concatenate(self.partial_paths)


def edge_costs(graphs: TransitionGraphs, level: int) -> sp.csr_matrix:
    """Cost ``-log q_kl`` between the K nodes of ``level`` (local indices), shape (K, K).

    ``q_kl`` is the transition probability without self-transitions and without END
    (rows renormalised over the remaining edges); an edge of probability 1 costs 1e-9.
    """
    counts = graphs.counts[graphs._level(level)].tocoo()
    k = graphs.end_index(level)
    keep = (counts.row != counts.col) & (counts.row < k) & (counts.col < k)
    rows, cols, data = counts.row[keep], counts.col[keep], counts.data[keep].astype(float)
    totals = np.bincount(rows, weights=data, minlength=k)
    cost = np.maximum(-np.log(data / totals[rows]), _MIN_COST)
    return sp.csr_matrix((cost, (rows, cols)), shape=(k, k))


def _nearest(index: SearchIndex, level: int, state: np.ndarray) -> int:
    """Global id of the node of ``level`` whose mean state is nearest (Euclidean) to ``state``.

    The level's node ids and mean states are memoised (contiguous) in the index's cache.
    """
    key = ("means", level)
    if key not in index._cache:
        nodes = index.tree.level_nodes(level)
        index._cache[key] = (nodes, np.ascontiguousarray(index.tree.mean[nodes]))
    nodes, means = index._cache[key]
    diff = means - state
    return int(nodes[int(np.argmin(np.einsum("ij,ij->i", diff, diff)))])


def _path_to(pred: np.ndarray, target: int) -> list[int]:
    path = [target]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    return path[::-1]


def _search_level(index: SearchIndex, level: int, a: int, b: int) -> np.ndarray | None:
    """Cheapest node path a -> b at ``level`` (global ids), or None if unreachable."""
    if a == b:
        return np.array([a])
    la, lb = index.graphs.local(level, [a, b])
    dist, pred = dijkstra(index.costs(level), indices=int(la), return_predecessors=True)
    if not np.isfinite(dist[lb]):
        return None
    return index.graphs.nodes[level][_path_to(pred, int(lb))]


def _ancestor_at(tree: MotionTree, nodes: np.ndarray, level: int) -> np.ndarray:
    """The node of ``level`` containing each node of level ``level + 1``."""
    return np.where(tree.depth[nodes] == level + 1, tree.parent[nodes], nodes)


def _positions_in(path: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Index in ``path`` (distinct ids) of each value, -1 where absent (vectorised)."""
    order = np.argsort(path)
    at = np.minimum(np.searchsorted(path[order], values), path.size - 1)
    return np.where(path[order][at] == values, order[at], -1)


def _submatrix(matrix: sp.csr_matrix, keep: np.ndarray) -> sp.csr_matrix:
    """``matrix[keep][:, keep]`` for sorted distinct ``keep`` (CSR arrays, no sparse indexing).

    Equal to scipy's fancy indexing, without its per-call validation (a refinement takes
    one per level, so that overhead was a large part of a search's time).
    """
    indptr, indices = matrix.indptr, matrix.indices
    first, counts = indptr[keep], np.diff(indptr)[keep]
    total = int(counts.sum())
    offsets = np.repeat(first - np.cumsum(counts) + counts, counts) + np.arange(total)
    remap = np.full(matrix.shape[1], -1, dtype=np.int64)
    remap[keep] = np.arange(keep.size)
    cols = remap[indices[offsets]]
    inside = cols >= 0
    row_of = np.repeat(np.arange(keep.size), counts)[inside]
    new_ptr = np.zeros(keep.size + 1, dtype=np.int64)
    np.cumsum(np.bincount(row_of, minlength=keep.size), out=new_ptr[1:])
    return sp.csr_matrix((matrix.data[offsets][inside], cols[inside], new_ptr),
                         shape=(keep.size, keep.size))


def _refine(index: SearchIndex, parent_path: np.ndarray, level: int, start_child: int | None,
            goal_child: int | None) -> list[np.ndarray]:
    """Refine one partial path of ``level`` into partial paths of ``level + 1`` (spec 2.2 c).

    The search is restricted to the corridor of children of the parent path; ``pos`` of a
    child is the position of its parent in ``parent_path``. From the current sources the
    reachable child furthest along the parent path ends a partial path; the search restarts
    from the siblings of that node and the children of the next parent node, preferring
    (greedily) the start whose mean state is nearest to the previous path's last node.
    """
    tree, child = index.tree, level + 1
    nodes = index.graphs.nodes[child]
    pos = _positions_in(np.asarray(parent_path, dtype=np.int64), _ancestor_at(tree, nodes, level))
    for extra, value in ((start_child, 0), (goal_child, len(parent_path) - 1)):
        if extra is not None:
            pos[index.graphs.local(child, extra)[0]] = value
    corridor = np.flatnonzero(pos >= 0)
    sub = _submatrix(index.costs(child), corridor)
    cpos = pos[corridor]
    where = {int(n): i for i, n in enumerate(corridor)}
    loc = (lambda g: where[int(index.graphs.local(child, g)[0])])
    last_pos = len(parent_path) - 1
    sources = [loc(start_child)] if start_child is not None else list(np.flatnonzero(cpos == 0))
    goal = loc(goal_child) if goal_child is not None else None
    paths: list[list[int]] = []
    reached_pos = -1
    while True:
        best = _best_branch(sub, cpos, sources, goal, reached_pos, tree, nodes[corridor],
                            paths[-1][-1] if paths else None)
        if best is None:                    # nothing reaches further: jump to the next region
            reached_pos += 1
            if reached_pos > last_pos:
                if goal is not None:
                    paths.append([goal])
                break
            sources = list(np.flatnonzero(cpos == reached_pos))
            continue
        path, furthest, at_goal = best
        paths.append(path)
        reached_pos = furthest
        if at_goal or (goal is None and furthest == last_pos):
            break
        if furthest == last_pos:            # goal child not reachable: it stands alone
            paths.append([goal])
            break
        visited = set(path)
        sources = [int(i) for i in np.flatnonzero((cpos == furthest) | (cpos == furthest + 1))
                   if int(i) not in visited]
    return [nodes[corridor[np.asarray(p)]] for p in paths]


def _best_branch(sub: sp.csr_matrix, cpos: np.ndarray, sources: list, goal: int | None,
                 reached_pos: int, tree: MotionTree, corridor_nodes: np.ndarray,
                 previous: int | None):
    """Among paths from each source, the one reaching furthest (the goal if it can).

    Returns ``(path, furthest position, reached goal)`` or None if no source gets past
    ``reached_pos``. Ties: start nearest to ``previous`` (mean state), then lower cost.
    """
    if not sources:
        return None
    dist, pred = dijkstra(sub, indices=np.asarray(sources, dtype=int), return_predecessors=True)
    dist, pred = np.atleast_2d(dist), np.atleast_2d(pred)
    ref = tree.mean[corridor_nodes[previous]] if previous is not None else None
    best_key, best = None, None
    for row, src in enumerate(sources):
        reach = np.isfinite(dist[row])
        if goal is not None and reach[goal]:
            target, furthest, at_goal = goal, int(cpos[goal]), True
        else:
            furthest = int(cpos[reach].max())
            cands = np.flatnonzero(reach & (cpos == furthest))
            target, at_goal = int(cands[np.argmin(dist[row, cands])]), False
        if furthest <= reached_pos and not at_goal:
            continue
        gap = 0.0 if ref is None else float(np.sum((tree.mean[corridor_nodes[src]] - ref) ** 2))
        key = (not at_goal, -furthest, gap, float(dist[row, target]))
        if best_key is None or key < best_key:
            best_key, best = key, (_path_to(pred[row], target), furthest, at_goal)
    return best


def find_partial_paths(tree_or_index: MotionTree | SearchIndex,
                       graphs: TransitionGraphs | None = None,
                       start_state: ArrayLike | None = None, goal_state: ArrayLike | None = None,
                       level: int = -1, max_climb: int | None = None) -> SearchResult:
    """Partial paths from the start to the goal state at ``level`` (Denisa & Ude 2015; spec 2.2).

    1. ``n_A``, ``n_B`` = nodes of ``level`` whose mean state is nearest to the start / goal.
    2. Dijkstra in the level's graph (cost ``-log q``). A path is one partial path.
    3. Otherwise climb (``level - 1``, ...) until the nearest nodes are connected; at the
       root they coincide, so this always ends.
    4. Refine back down one level at a time (:func:`_refine`): each partial path becomes one
       or more partial paths of the finer level, which keeps the first at the start node
       and the last at the goal node of that level.

    Parameters
    ----------
    tree_or_index : MotionTree or SearchIndex
        With a tree, ``graphs`` must be given too.
    graphs : TransitionGraphs, optional
    start_state, goal_state : array-like, shape (S,)
        *Scaled* states (``scaler.transform([x, xdot])``; see :meth:`SearchIndex.state`).
    level : int, default -1
        Target level L (negative counts from the deepest).
    max_climb : int, optional
        Climb at most this many levels; ``0`` means L only.

    Raises
    ------
    ParameterError
        Bad level or state shape, or no path within ``max_climb`` levels (unreachable goal).
    """
    if isinstance(tree_or_index, SearchIndex):
        index = tree_or_index
    else:
        if graphs is None:
            raise ParameterError("find_partial_paths(tree, graphs, ...) needs the graphs")
        index = SearchIndex(tree_or_index, graphs, None, 1.0)  # type: ignore[arg-type]
    tree = index.tree
    target = tree._level(level)
    states = []
    for name, s in (("start_state", start_state), ("goal_state", goal_state)):
        arr = np.asarray(s, dtype=float).reshape(-1) if s is not None else None
        if arr is None or arr.shape != (tree.mean.shape[1],) or not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name} must be a finite scaled state of shape "
                                 f"({tree.mean.shape[1]},), got {None if s is None else np.shape(s)}")
        states.append(arr)
    limit = target if max_climb is None else min(int(max_climb), target)
    searched, found = [], None
    nearest = {}                    # level -> (start node, goal node), reused when refining
    for lv in range(target, target - limit - 1, -1):
        searched.append(lv)
        nearest[lv] = (_nearest(index, lv, states[0]), _nearest(index, lv, states[1]))
        found = _search_level(index, lv, *nearest[lv])
        if found is not None:
            break
    if found is None:
        raise ParameterError(
            f"the goal is unreachable from the start within levels {searched[-1]}..{target} "
            f"(max_climb = {max_climb}); allow climbing to coarser levels (max_climb=None)")
    paths = [found]
    for lv in range(searched[-1], target):
        paths = _refine_level(index, paths, lv, nearest[lv + 1])
    return SearchResult(paths, target, searched[-1], searched, int(paths[0][0]),
                        int(paths[-1][-1]))


def _refine_level(index: SearchIndex, paths: list, level: int,
                  children: tuple[int, int]) -> list:
    a_child, b_child = children
    out: list = []
    for i, path in enumerate(paths):
        out.extend(_refine(index, path, level, a_child if i == 0 else None,
                           b_child if i == len(paths) - 1 else None))
    return out
