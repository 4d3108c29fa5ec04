"""Build a motion database from CSV files: import, build the tree and graphs, inspect levels.

Twelve reaching recordings are written as CSV files (time column, then x, y in m), imported
into a SQLite ``MotionStore`` in one transaction, and indexed: a binary tree of frame
clusters with one transition graph per level (Deniša & Ude 2015).
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from motorbase.database import MotionStore, build_index
from motorbase.datasets import minimum_jerk
from motorbase.datasets.importers import read_csv

folder = Path("recordings")
folder.mkdir(exist_ok=True)
rng = np.random.default_rng(1)
for k in range(12):
    start = rng.uniform([-0.05, -0.3], [0.05, 0.3])
    goal = rng.uniform([0.45, -0.3], [0.55, 0.3])
    minimum_jerk(y0=start, g=goal, duration=1.0, dt=0.01).to_csv(folder / f"reach{k:02d}.csv")

trajs = [read_csv(p, units="m") for p in sorted(folder.glob("*.csv"))]
with MotionStore("reaching.db") as store:
    store.add_clips(trajs, kind="demonstration")
    index = build_index(store, "default")
    tree = index.tree
    print(f"{store.count_clips()} clips, {tree.n_frames_total} frames, {tree.n_levels} levels, "
          f"{tree.n_nodes} nodes")

fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
for ax, level in zip(axes, (1, 3, tree.n_levels - 1)):
    for tr in trajs:
        ax.plot(tr.y[:, 0], tr.y[:, 1], color="0.8", lw=0.8)
    rep = tree.representative[tree.level_nodes(level)]
    ax.scatter(rep[:, 0], rep[:, 1], s=12, color="C1", zorder=3)
    ax.set(xlabel="x (m)", title=f"level {level}: {len(rep)} nodes")
axes[0].set_ylabel("y (m)")
fig.tight_layout()
fig.savefig("plot_database_from_csv.png", dpi=80)
