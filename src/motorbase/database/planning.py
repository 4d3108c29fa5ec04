"""A discrete face of the motion database for symbolic planners.

The nodes of a tree level are the *symbols* (their global node ids, ``int``); the level's
transition graph says which symbol may follow which (Yamane, Yamaguchi & Nakamura 2011:
planning as a maximum-probability path; Denisa & Ude 2015 for the movement).

``SymbolicPlanner.plan(a, b, level)``   cheapest symbol sequence a -> b (cost ``-log q``,
                                        :func:`~motorbase.database.search.edge_costs`) and the
                                        movement that realises it (joined node representatives
                                        + DMP).
``SymbolicPlanner.to_symbols(traj, level)``  the symbols an observed movement passes through
                                        (tree descent of every frame state, repeats merged).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse.csgraph import dijkstra

from ..core.limits import check_limits_argument
from ..core.trajectory import Trajectory
from ..errors import ParameterError
from ..primitives.dmp import DMP
from ..primitives.modified_dmp import ModifiedDMP
from .search import SearchIndex
from .synthesize import as_search_index, join_nodes

__all__ = ["Plan", "SymbolicPlanner"]


@dataclass(frozen=True)
class Plan:
    """A symbol sequence and the movement that realises it.

    Attributes
    ----------
    symbols : ndarray of int
        Node ids at ``level``, from the start symbol to the goal symbol.
    level : int
    cost : float
        ``sum -log q`` along the sequence; ``probability = exp(-cost)``.
    trajectory : Trajectory
        Jerk-minimal rest-to-rest movement through the symbols' representatives.
    primitive : ModifiedDMP or DMP
        The primitive fitted to ``trajectory`` (a ``ModifiedDMP`` by default, see
        :meth:`~motorbase.database.join.JoinResult.to_dmp`).
    """

    symbols: np.ndarray
    level: int
    cost: float
    trajectory: Trajectory
    primitive: DMP | ModifiedDMP

    @property
    def probability(self) -> float:
        """Product of the (self-transition-free) transition probabilities."""
        return float(np.exp(-self.cost))


class SymbolicPlanner:
    """Plan over the symbols of a tree level and map movements to symbols.

    Parameters
    ----------
    source : MotionStore, StoredIndex or SearchIndex
    index : str, default "default"
        Name of the index in a store.
    """

    def __init__(self, source: Any, index: str = "default") -> None:
        self.index: SearchIndex = as_search_index(source, index)

    def _level(self, level: int) -> int:
        return self.index.tree._level(level)

    def symbols(self, level: int = -1) -> np.ndarray:
        """The symbols (node ids) of ``level``, sorted."""
        return self.index.tree.level_nodes(self._level(level)).copy()

    def _check_symbol(self, symbol: Any, level: int, name: str) -> int:
        nodes = self.index.graphs.nodes[level]
        try:
            value = int(symbol)
        except (TypeError, ValueError):
            raise ParameterError(f"{name} must be a node id (int), got {symbol!r}") from None
        if value != symbol or not np.any(nodes == value):
            raise ParameterError(
                f"{name} {symbol!r} is not a symbol of level {level}; that level's symbols are "
                f"the {nodes.size} node ids {nodes[:8].tolist()}{' ...' if nodes.size > 8 else ''}"
                " (see SymbolicPlanner.symbols(level))")
        return value

    def plan(self, start_symbol: int, goal_symbol: int, level: int = -1,
             lam: float = 0.1, limits: Any = "index") -> Plan:
        """Cheapest symbol sequence from ``start_symbol`` to ``goal_symbol`` and its movement.

        ``limits`` as for :func:`~motorbase.database.synthesize.synthesize`: the index's
        derived limits by default (``"index"``), a ``Limits`` to override, ``None`` for none.

        Raises
        ------
        ParameterError
            Unknown symbols, equal start and goal, or no path at this level (the message
            names the finest level where the two are connected, if any).
        InfeasibleMovementError
            The movement cannot respect the limits (a node outside the box).
        """
        lv = self._level(level)
        a = self._check_symbol(start_symbol, lv, "start_symbol")
        b = self._check_symbol(goal_symbol, lv, "goal_symbol")
        if a == b:
            raise ParameterError(f"start and goal symbol are the same ({a}); nothing to plan")
        la, lb = self.index.graphs.local(lv, [a, b])
        dist, pred = dijkstra(self.index.costs(lv), indices=int(la), return_predecessors=True)
        if not np.isfinite(dist[lb]):
            raise ParameterError(f"symbol {b} cannot be reached from symbol {a} at level {lv} "
                                 f"(no demonstrated transitions connect them); "
                                 f"{self._connected_hint(a, b, lv)}")
        path = [int(lb)]
        while pred[path[-1]] >= 0:
            path.append(int(pred[path[-1]]))
        symbols = self.index.graphs.nodes[lv][path[::-1]]
        tree = self.index.tree
        if isinstance(limits, str) and limits == "index":
            limits = self.index.limits
        joined = join_nodes(self.index, [symbols], lv, tree.representative[a],
                            tree.representative[b], lam, limits=check_limits_argument(limits))
        return Plan(symbols, lv, float(dist[lb]), joined.trajectory, joined.to_dmp())

    def _connected_hint(self, a: int, b: int, level: int) -> str:
        tree = self.index.tree
        ancestors = [a, b]
        for lv in range(level - 1, -1, -1):
            ancestors = [n if tree.depth[n] <= lv else int(tree.parent[n]) for n in ancestors]
            la, lb = self.index.graphs.local(lv, ancestors)
            if np.isfinite(dijkstra(self.index.costs(lv), indices=int(la))[lb]):
                return (f"their ancestors {ancestors} are connected at level {lv}; "
                        "use synthesize() to bridge the gap with partial paths")
        return "they are connected at no level"

    def to_symbols(self, trajectory: Trajectory, level: int = -1,
                   collapse: bool = True) -> np.ndarray:
        """The symbols (node ids at ``level``) of every frame of ``trajectory``.

        Frame states ``[y, yd]`` are scaled like the database and located by tree descent
        (O(depth) per frame); with ``collapse`` consecutive repeats are merged.
        """
        if not isinstance(trajectory, Trajectory):
            raise ParameterError(f"to_symbols expects a Trajectory, got {type(trajectory).__name__}")
        d = self.index.scaler.n_position
        if trajectory.n_dims != d:
            raise ParameterError(f"the trajectory has D = {trajectory.n_dims}, the database's "
                                 f"clips have D = {d}")
        states = self.index.scaler.transform(np.hstack([trajectory.y, trajectory.yd]))
        nodes = self.index.tree.assign(states, self._level(level))
        if collapse:
            nodes = nodes[np.r_[True, nodes[1:] != nodes[:-1]]]
        return nodes

    def sequence_probability(self, symbols: ArrayLike, level: int = -1) -> float:
        """Product of transition probabilities ``q`` along a symbol sequence (0 if impossible)."""
        lv = self._level(level)
        loc = self.index.graphs.local(lv, symbols)
        costs = self.index.costs(lv)
        total = 0.0
        for i, j in pairwise(loc):
            c = costs[i, j]
            if c == 0:
                return 0.0
            total += float(c)
        return float(np.exp(-total))
