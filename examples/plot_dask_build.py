"""Build the motion database on a Dask cluster: the same tree, bit for bit, as the serial build.

Clips are turned into frame states on the workers of a two-process ``LocalCluster`` (one
thread each, 127.0.0.1, no dashboard) and the subtrees below the top levels grow as
independent tasks; the result equals the serial build exactly. The figure shows how many
nodes each level of the tree has. Needs the ``fleet`` extra.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from motorbase import Trajectory
from motorbase.database import MotionStore, build_index, dask_client

if __name__ == "__main__":
    path = Path(tempfile.mkdtemp()) / "motions.db"
    t = 0.01 * np.arange(300)
    rng = np.random.default_rng(0)
    with MotionStore(str(path)) as store:
        store.add_clips([Trajectory(t, np.c_[np.sin(t * f + p), np.cos(t * f - p)])
                         for f, p in rng.uniform(0.5, 2.0, size=(20, 2))])
        serial = build_index(store, "serial", epsilon=0.05)
        with dask_client(workers=2) as client:
            dask = build_index(store, "dask", epsilon=0.05, executor=client)
    a, b = serial.tree.to_arrays(), dask.tree.to_arrays()
    same = a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    sizes = [len(serial.tree.level_nodes(level)) for level in range(serial.tree.n_levels)]
    print(f"{serial.tree.n_levels} levels, nodes per level {sizes}; Dask == serial: {same}")
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.bar(range(len(sizes)), sizes)
    ax.set(xlabel="tree level", ylabel="nodes", yscale="log",
           title=f"6000 frames, serial == Dask: {same}")
    fig.tight_layout()
    fig.savefig("plot_dask_build.png", dpi=80)
