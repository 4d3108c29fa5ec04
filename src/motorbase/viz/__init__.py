"""Plotting with matplotlib (extra ``motorbase[cli]``): trajectories, paths, per-item metrics.

Used by :mod:`motorbase.scenarios` and the CLI; nothing in the library core imports it.
"""

from .trajectories import (
                           PALETTE,
                           mark_point,
                           new_figure,
                           plot_bars,
                           plot_components,
                           plot_path_2d,
                           save_figure,
)

__all__ = ["new_figure", "save_figure", "plot_path_2d", "plot_components", "plot_bars",
           "mark_point", "PALETTE"]
