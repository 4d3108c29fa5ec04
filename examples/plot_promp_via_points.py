"""A ProMP learned from six LASA demonstrations, conditioned on via-points of the seventh.

The distribution over weights (Paraschos et al. 2013) gives the mean and a confidence band;
conditioning on two points taken from the held-out demonstration passes through them exactly
and pulls the whole mean towards that demonstration.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import ProMP
from motorbase.datasets import lasa

demos = lasa.load_shape("GShape")                                # 7 real demonstrations, mm
promp = ProMP(n_basis=20).fit(demos[:6])
held = demos[6]
n = 200
T = promp.duration_
mean = promp.mean_trajectory(n_points=n)
std = np.sqrt(promp.var_trajectory(n_points=n))
idx = [300, 700]
times = [held.t[i] / held.t[-1] * T for i in idx]
via = promp.condition(times, held.y[idx])
cond = via.mean_trajectory(n_points=n)
ref = np.array([np.interp(np.linspace(0, 1, n), held.t / held.t[-1], held.y[:, d])
                for d in range(2)]).T
rmse = lambda a: float(np.sqrt(np.mean(np.sum((a - ref) ** 2, axis=1))))       # noqa: E731
print(f"held-out RMSE: prior mean {rmse(mean.y):.2f} mm, conditioned {rmse(cond.y):.2f} mm; "
      f"via-point error {np.abs(via.mean_at(times) - held.y[idx]).max():.1e} mm")
fig, ax = plt.subplots(figsize=(5, 4))
for d in demos[:6]:
    ax.plot(d.y[:, 0], d.y[:, 1], color="0.8", lw=1)
ax.fill_between(mean.y[:, 0], mean.y[:, 1] - 2 * std[:, 1], mean.y[:, 1] + 2 * std[:, 1],
                color="C0", alpha=0.2, label="prior mean +- 2 sd (y)")
ax.plot(mean.y[:, 0], mean.y[:, 1], color="C0", label="prior mean")
ax.plot(held.y[:, 0], held.y[:, 1], "k--", lw=1, label="held-out demonstration")
ax.plot(cond.y[:, 0], cond.y[:, 1], color="C3", label="conditioned mean")
ax.plot(held.y[idx, 0], held.y[idx, 1], "o", color="C3", label="via-points")
ax.set(xlabel="x (mm)", ylabel="y (mm)", title="ProMP on LASA GShape")
ax.legend(fontsize="x-small")
fig.tight_layout()
fig.savefig("plot_promp_via_points.png", dpi=80)
