"""Policy improvement: PI-BB moves a DMP through a via-point it was never shown.

The demonstration misses the via-point (3, 3) by 0.41; reward-weighted averaging over ten
sampled weight vectors per update (PI-BB, Stulp & Sigaud 2013) brings the rollout through it.
Every sampled rollout costs one matrix product per dimension (``rollout_batch(weights=)``).
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP, Trajectory
from motorbase.learning import ViaPointTask, improve

t = np.linspace(0.0, 0.5, 101)
s = t / 0.5
y = np.array([1.8, 2.0]) + np.array([2.2, 1.0]) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
dmp = DMP(n_basis=10, scaling="none").fit(Trajectory(t, y))
task = ViaPointTask([3.0, 3.0], radius=0.1)
best, history = improve(dmp, task, method="pibb", n_updates=25, n_samples=10, sigma=200.0,
                        seed=3)
before, after = dmp.rollout(), best.rollout()
d0 = task.distances(before.t, before.y[None])[0]
d1 = task.distances(after.t, after.y[None])[0]
print(f"distance to the via-point {d0:.3f} -> {d1:.3f} in {len(history.mean_costs) - 1} updates")
fig, axes = plt.subplots(1, 2, figsize=(8, 3.4))
axes[0].plot(before.y[:, 0], before.y[:, 1], label="demonstration")
axes[0].plot(after.y[:, 0], after.y[:, 1], label="after PI-BB")
axes[0].plot(3.0, 3.0, "k*", ms=10, label="via-point")
axes[0].set(xlabel="x", ylabel="y", title="movement")
axes[0].legend(fontsize="small")
axes[1].plot(history.mean_costs, marker=".")
axes[1].set(xlabel="update", ylabel="cost of the mean", yscale="log", title="learning curve")
fig.tight_layout()
fig.savefig("plot_policy_improvement.png", dpi=80)
