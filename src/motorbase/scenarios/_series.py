"""Data for the interactive report's figures, in the series format of
:mod:`motorbase.report.interactive` (plain lists, thinned to a few hundred points per curve).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["database_series", "path_trace", "rounded", "thin", "time_traces"]


def rounded(values: Any, digits: int = 5) -> list[float]:
    """Values as a list rounded to ``digits`` significant digits (short JSON, no float noise)."""
    return [float(f"{v:.{digits}g}") for v in np.asarray(values, dtype=float).ravel()]


def thin(values: np.ndarray, max_points: int = 300) -> np.ndarray:
    """Every k-th row of ``values`` (T, ...) so that at most ``max_points`` remain, last kept."""
    values = np.asarray(values)
    if len(values) <= max_points:
        return values
    idx = np.unique(np.r_[np.linspace(0, len(values) - 1, max_points).round().astype(int)])
    return values[idx]


def path_trace(y: np.ndarray, name: str, step: str | None = None, dims: tuple[int, int] = (0, 1),
               dash: bool = False, scale: float = 1.0, **extra: Any) -> dict[str, Any]:
    """A path in the plane of ``dims`` (positions (T, D) times ``scale``) as one trace."""
    p = thin(np.asarray(y, dtype=float)[:, list(dims)]) * scale
    return {"name": name, "x": rounded(p[:, 0]), "y": rounded(p[:, 1]), "mode": "lines",
            "step": step, "dash": dash, **extra}


def time_traces(t: np.ndarray, y: np.ndarray, names: list[str], step: str | None = None,
                dash: bool = False, scale: float = 1.0) -> list[dict[str, Any]]:
    """One trace per column of ``y`` (T, D) against time ``t`` (T,) s."""
    idx = thin(np.arange(len(t)))
    y = np.asarray(y, dtype=float).reshape(len(t), -1)
    return [{"name": name, "x": rounded(np.asarray(t)[idx]), "y": rounded(y[idx, d] * scale),
             "mode": "lines", "step": step, "dash": dash} for d, name in enumerate(names)]


def database_series(index: Any, demos: list[Any], new: list[Any], units: str = "m",
                    scale: float = 1.0) -> dict[str, Any]:
    """The database browsable by level, and the demonstrations with the new movements.

    Parameters
    ----------
    index : SearchIndex
        Its tree (node representatives per level, frames per node) and transition graphs.
    demos, new : lists of Trajectory
        Demonstrations and newly found movements (first two dimensions are plotted).
    units : str
        Position unit of the axes; ``scale`` multiplies positions first.

    Returns
    -------
    dict
        ``{"tree_graph": series, "movements": series}`` (format of
        :mod:`motorbase.report.interactive`); the tree series has one slider step per level.
    """
    tree, graphs = index.tree, index.graphs
    traces = []
    for lv in range(tree.n_levels):
        nodes = np.asarray(tree.level_nodes(lv))
        rep = np.asarray(tree.representative)[nodes][:, :2] * scale
        coo = graphs.matrix(lv).tocoo()
        ex: list[float | None] = []
        ey: list[float | None] = []
        for i, j in zip(coo.row, coo.col):
            if i != j and i < nodes.size and j < nodes.size:
                ex += [*rounded(rep[[i, j], 0]), None]
                ey += [*rounded(rep[[i, j], 1]), None]
        step = f"{lv} ({nodes.size} nodes)"
        traces.append({"name": "transitions", "x": ex, "y": ey, "mode": "lines", "step": step,
                       "color": "#888888", "width": 0.8})
        frames = np.asarray(tree.n_frames)[nodes]
        traces.append({"name": "nodes", "x": rounded(rep[:, 0]), "y": rounded(rep[:, 1]),
                       "mode": "markers", "step": step, "color": "#D55E00", "size": 6,
                       "text": [f"node {int(n)}, {int(f)} frames" for n, f in zip(nodes, frames)]})
    movements = [path_trace(d.y, "demonstrations", color="#0072B2", width=1.0,
                            showlegend=k == 0, scale=scale) for k, d in enumerate(demos)]
    movements += [path_trace(m.y, "new movements", color="#009E73", width=0.8,
                             showlegend=k == 0, scale=scale) for k, m in enumerate(new)]
    return {
        "tree_graph": {"title": "Database tree and transition graph by level",
                       "xlabel": f"x ({units})", "ylabel": f"y ({units})", "equal": True,
                       "step_label": "level", "traces": traces,
                       "caption": "Node representatives (hover: node id and frames) and the "
                                  "transitions between nodes; browse the levels with the "
                                  "slider, from the root (0) to the deepest level."},
        "movements": {"title": "Demonstrations and new movements", "xlabel": f"x ({units})",
                      "ylabel": f"y ({units})", "equal": True, "traces": movements,
                      "caption": "Demonstrated (blue) and newly found (green) movements; "
                                 "click a legend entry to hide a group, drag to zoom."}}
