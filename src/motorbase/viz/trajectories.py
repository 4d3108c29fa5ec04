"""Matplotlib plotting of trajectories and per-item metrics, written to PNG files.

Figures are built on :class:`matplotlib.figure.Figure` directly, never through
``pyplot``: no global figure state, no GUI backend, safe in threads and headless CI. PNG
output goes through matplotlib's Agg renderer. matplotlib is the optional extra
``motorbase[cli]``; it is imported inside the functions.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.trajectory import Trajectory
from ..errors import MissingExtraError, ParameterError

__all__ = ["new_figure", "save_figure", "plot_path_2d", "plot_components", "plot_bars",
           "mark_point", "PALETTE"]

# Okabe & Ito (2008) colour-blind safe palette
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442",
           "#000000")


def _matplotlib() -> Any:
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise MissingExtraError("matplotlib", "cli", "plotting figures") from None
    return Figure


def new_figure(n_rows: int = 1, n_cols: int = 1, size: tuple[float, float] | None = None,
               title: str | None = None, sharex: bool = False,
               sharey: bool = False) -> tuple[Any, np.ndarray]:
    """A constrained-layout figure with a grid of axes.

    Parameters
    ----------
    n_rows, n_cols : int
        Grid of subplots.
    size : (float, float), optional
        Width and height in inches; default ``(4 n_cols, 3.2 n_rows)``.
    title : str, optional
        Figure title (``suptitle``).

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : ndarray of Axes, shape (n_rows, n_cols)
    """
    figure_cls = _matplotlib()
    if n_rows < 1 or n_cols < 1:
        raise ParameterError(f"a figure needs at least one row and column, got {n_rows}x{n_cols}")
    size = size or (4.0 * n_cols, 3.2 * n_rows)
    fig = figure_cls(figsize=size, layout="constrained")
    axes = fig.subplots(n_rows, n_cols, squeeze=False, sharex=sharex, sharey=sharey)
    if title:
        fig.suptitle(title, fontsize="large", fontweight="bold")
    return fig, axes


def save_figure(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG to ``path`` (folders created) and return the path."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ParameterError(f"figures are written as PNG; {path} does not end in .png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, format="png")
    return path


def _positions(traj: Trajectory | np.ndarray) -> np.ndarray:
    y = traj.y if isinstance(traj, Trajectory) else np.asarray(traj, dtype=float)
    if y.ndim != 2:
        raise ParameterError(f"positions must have shape (T, D), got {y.shape}")
    return y


def plot_path_2d(ax: Any, traj: Trajectory | np.ndarray, label: str | None = None,
                 units: str = "", dims: tuple[int, int] = (0, 1), start_marker: bool = True,
                 axis_names: tuple[str, str] | None = None, label_axes: bool = True,
                 **style: Any) -> Any:
    """Plot a path in the plane of dimensions ``dims`` (y[:, dims[1]] against y[:, dims[0]]).

    Parameters
    ----------
    ax : matplotlib Axes
    traj : Trajectory or ndarray, shape (T, D), D >= 2
    label : str, optional
        Legend label.
    units : str
        Position unit for the axis labels (e.g. ``"mm"``).
    start_marker : bool
        Mark the start with a dot in the line's colour.
    axis_names : (str, str), optional
        Axis names (default ``"y<i>"``, ``"y<j>"``), shown with the unit.
    label_axes : bool
        Set the axis labels (off for inner panels of a grid).
    **style
        Passed to ``Axes.plot`` (``color``, ``lw``, ``ls``, ``alpha`` ...).

    Returns
    -------
    The line (``matplotlib.lines.Line2D``).
    """
    y = _positions(traj)
    i, j = dims
    if y.shape[1] <= max(i, j):
        raise ParameterError(f"plot_path_2d needs dimensions {dims}, the path has {y.shape[1]}")
    (line,) = ax.plot(y[:, i], y[:, j], label=label, **style)
    if start_marker:
        ax.plot(y[0, i], y[0, j], "o", color=line.get_color(), ms=3.5, alpha=line.get_alpha())
    if label_axes:
        unit = f" ({units})" if units else ""
        x_name, y_name = axis_names or (f"y{i}", f"y{j}")
        ax.set_xlabel(f"{x_name}{unit}")
        ax.set_ylabel(f"{y_name}{unit}")
    ax.set_aspect("equal", adjustable="datalim")
    return line


def mark_point(ax: Any, point: Sequence[float], label: str | None = None, **style: Any) -> None:
    """Mark a 2-D point (e.g. a goal) with a cross."""
    style = {"marker": "x", "ms": 7, "mew": 2, "ls": "none", **style}
    ax.plot([point[0]], [point[1]], label=label, **style)


def plot_components(ax: Any, traj: Trajectory, dims: Sequence[int] | None = None,
                    units: str = "", label: str | None = None, **style: Any) -> list[Any]:
    """Plot positions against time, one line per dimension in ``dims`` (default all).

    Dimension ``d`` is labelled ``"<label> y<d>"``; the x axis is time in s.
    """
    if not isinstance(traj, Trajectory):
        raise ParameterError(f"plot_components expects a Trajectory, got {type(traj).__name__}")
    dims = range(traj.n_dims) if dims is None else dims
    lines = []
    for d in dims:
        name = f"{label} y{d}" if label else f"y{d}"
        (line,) = ax.plot(traj.t, traj.y[:, d], label=name, **style)
        lines.append(line)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"position ({units})" if units else "position")
    return lines


def plot_bars(ax: Any, names: Sequence[str], values: Sequence[float], ylabel: str,
              log: bool = False, highlight_max: bool = True, color: str = PALETTE[0],
              label: str | None = None) -> None:
    """Bar chart of one value per named item (e.g. an error per shape), names rotated.

    ``log=True`` uses a logarithmic value axis (for errors spanning decades); the largest
    value is drawn in a second colour when ``highlight_max``; ``label`` names the bars in
    a legend.
    """
    values = np.asarray(values, dtype=float)
    if len(names) != values.size:
        raise ParameterError(f"{len(names)} names but {values.size} values")
    colors = [color] * values.size
    if highlight_max and values.size:
        colors[int(np.argmax(values))] = PALETTE[1]
    x = np.arange(values.size)
    ax.bar(x, values, color=colors, label=label)
    ax.set_xticks(x, list(names), rotation=70, ha="right", fontsize="small")
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    ax.grid(axis="y", alpha=0.3, which="both")
    ax.set_xlim(-0.7, values.size - 0.3)
