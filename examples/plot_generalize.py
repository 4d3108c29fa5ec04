"""Generalise over task queries: predict the movement for an object position not demonstrated.

Each example reaches an object at query (x, y) in m; locally weighted regression over the
time-normalised examples (Ude et al. 2010) predicts the movement for new queries inside the
demonstrated range. The true movement to that position is drawn for comparison.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import Trajectory
from motorbase.generalize import Generalizer


def reach(q, t=None):
    """A 1 s reach from the origin to q with a detour that depends non-linearly on q[0]."""
    t = np.linspace(0.0, 1.0, 201) if t is None else t
    q = np.asarray(q, dtype=float)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    return Trajectory(t, np.c_[q[0] * s, q[1] * s + 0.1 * np.sin(np.pi * s) * np.cos(4 * q[0])])


queries = np.array([[x, y] for x in (0.3, 0.45, 0.6) for y in (-0.2, 0.0, 0.2)])
gen = Generalizer("lwr").fit(queries, [reach(q) for q in queries])
fig, ax = plt.subplots(figsize=(6, 4))
for q in queries:
    ax.plot(*reach(q).y.T, color="0.75", lw=0.8)
for c, q in enumerate(([0.5, 0.1], [0.35, -0.1])):
    pred = gen.predict_trajectory(q)
    true = reach(q, pred.t / pred.t[-1])          # the same normalised times
    err = np.sqrt(np.mean(np.sum((pred.y - true.y) ** 2, axis=1)))
    print(f"query {q}: RMSE {1e3 * err:.2f} mm against the true movement")
    ax.plot(*true.y.T, color=f"C{c}", lw=3, alpha=0.3)
    ax.plot(*pred.y.T, "--", color=f"C{c}", label=f"query {q}: RMSE {1e3 * err:.2f} mm")
ax.plot(queries[:, 0], queries[:, 1], "k.", label="demonstrated queries")
ax.set(xlabel="x (m)", ylabel="y (m)", title="LWR generalisation (thick: true movement)")
ax.legend(fontsize="small")
fig.savefig("plot_generalize.png", dpi=80)
