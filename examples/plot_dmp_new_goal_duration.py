"""Move the goal and change the duration of a learned DMP.

Goal-start scaling maps the learned shape affinely onto a new goal; ``tau`` stretches time
(Ijspeert et al. 2013, eq. 1-2): the path is the same, only slower or faster.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP
from motorbase.datasets import lasa

demo = lasa.load_shape("Angle")[0]                  # mm
dmp = DMP(n_basis=50).fit(demo)

fig, (ax, bx) = plt.subplots(1, 2, figsize=(9, 3.8))
ax.plot(demo.y[:, 0], demo.y[:, 1], "k", lw=2, label="demonstration")
for offset in ([10.0, 0.0], [-10.0, 10.0], [0.0, -15.0]):
    goal = dmp.goal_ + np.array(offset)
    out = dmp.rollout(goal=goal)
    line, = ax.plot(out.y[:, 0], out.y[:, 1], label=f"goal moved by {offset} mm")
    ax.plot(*goal, "x", color=line.get_color(), ms=8, mew=2)
ax.set(xlabel="x (mm)", ylabel="y (mm)", title="new goals")
ax.legend(fontsize="small")
for k in (0.5, 1.0, 2.0):
    out = dmp.rollout(tau=k * dmp.tau_)
    bx.plot(out.t, out.y[:, 0], label=f"tau = {k:g} x demonstrated")
bx.set(xlabel="time (s)", ylabel="x (mm)", title="new durations")
bx.legend(fontsize="small")
fig.tight_layout()
fig.savefig("plot_dmp_new_goal_duration.png", dpi=80)
