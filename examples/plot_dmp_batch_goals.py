"""Roll out one DMP to 500 goals at once with ``rollout_batch`` (no Python loop over goals)."""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP
from motorbase.datasets import minimum_jerk

demo = minimum_jerk(y0=[0.0, 0.0], g=[0.3, 0.1], duration=1.0, dt=0.001)   # m, s
dmp = DMP(n_basis=20).fit(demo)
rng = np.random.default_rng(0)
goals = dmp.goal_ + rng.normal(scale=0.05, size=(500, 2))
paths = dmp.rollout_batch(goals=goals)                 # (500, T, 2)
end_error = np.linalg.norm(paths[:, -1] - goals, axis=1).max()
print(f"{paths.shape[0]} rollouts, largest end-point error {end_error:.2e} m")

fig, ax = plt.subplots(figsize=(5, 4))
for p in paths[::10]:
    ax.plot(p[:, 0], p[:, 1], color="C0", lw=0.6, alpha=0.5)
ax.plot(goals[:, 0], goals[:, 1], ".", color="C1", ms=2, label="goals")
ax.plot(demo.y[:, 0], demo.y[:, 1], "k", lw=2, label="demonstration")
ax.set(xlabel="x (m)", ylabel="y (m)", title="rollout_batch: 500 goals (every 10th drawn)")
ax.legend()
fig.savefig("plot_dmp_batch_goals.png", dpi=80)
