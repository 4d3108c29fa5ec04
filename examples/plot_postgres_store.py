"""A motion store on PostgreSQL: four robots write at once, a builder sees every new clip.

A throw-away PostgreSQL server is started in a temporary folder on 127.0.0.1
(``LocalPostgres``: initdb + pg_ctl, as the ``postgres`` user when run as root); four writer
processes add clips concurrently (one transaction per clip); the builder waits for the change
notices (LISTEN/NOTIFY) and builds the index. The figure shows the clips by writer.
Needs the ``fleet`` extra and PostgreSQL's server binaries (Debian: ``postgresql``).
"""

import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from motorbase import Trajectory
from motorbase.database import LocalPostgres, MotionStore, build_index


def record(url: str, robot: int) -> list[int]:
    """One robot: three reaches, each stored in its own transaction."""
    t = 0.01 * np.arange(150)
    with MotionStore(url) as store:
        return [store.add_clip(Trajectory(t, np.c_[np.sin(t + robot + k / 3), np.cos(t - robot)],
                                          meta={"name": f"robot{robot}/{k}"}))
                for k in range(3)]


if __name__ == "__main__":
    base = Path(tempfile.mkdtemp())
    base.chmod(0o755)                        # the server's user must be able to enter it
    with LocalPostgres(base / "pg", durable=False) as server:
        with MotionStore(server.url) as store:
            before = store.revision()[1]
            with ProcessPoolExecutor(4) as pool:
                ids = list(pool.map(record, [server.url] * 4, range(4)))
            new = store.wait_for_clips(after=before, timeout=10.0)
            index = build_index(store, epsilon=0.1)
            clips = store.get_clips(sorted(new))
            print(f"{len(new)} clips from 4 writers, ids distinct: "
                  f"{len({i for r in ids for i in r}) == 12}; index levels: {index.tree.n_levels}")
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for clip in clips:
        robot = int(clip.meta["name"][5])
        ax.plot(clip.y[:, 0], clip.y[:, 1], color=f"C{robot}", lw=1)
    ax.set(xlabel="x", ylabel="y", title="12 clips written concurrently by 4 robots")
    fig.tight_layout()
    fig.savefig("plot_postgres_store.png", dpi=80)
