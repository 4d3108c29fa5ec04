"""Join movement segments without stopping: a sequence of modified DMPs (Kulvicius et al. 2012).

One demonstration is cut at two times into three strokes; the joined primitive passes the
via-goals with non-zero speed, and new via-goals give a new "word" from the same strokes.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import JoinedModifiedDMP, Trajectory

t = np.arange(3001) * 1e-3
u = 10 * (t / 3) ** 3 - 15 * (t / 3) ** 4 + 6 * (t / 3) ** 5
demo = Trajectory(t, np.c_[1.2 * u + 0.12 * np.sin(6 * np.pi * u), 0.35 * np.sin(3 * np.pi * u)])

seq = JoinedModifiedDMP.from_demonstration(demo, cut_times=[1.0, 2.0])
same = seq.rollout()
moved = seq.rollout(via_goals=seq.via_goals + np.array([0.0, 0.15]))
speed = np.linalg.norm(same.yd, axis=1)
print("speed at the junctions (m/s):", np.round(np.interp(seq.junction_times, same.t, speed), 3))

fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6))
ax.plot(demo.y[:, 0], demo.y[:, 1], "k", lw=3, alpha=0.3, label="demonstration")
ax.plot(same.y[:, 0], same.y[:, 1], "C0", label="joined strokes")
ax.plot(moved.y[:, 0], moved.y[:, 1], "C1", label="new via-goals")
ax.plot(*np.asarray(seq.via_goals).T, "kx", ms=8, mew=2)
ax.set(xlabel="x (m)", ylabel="y (m)", title="joining")
ax.legend(fontsize="small")
bx.plot(same.t, speed, "C0")
for tj in seq.junction_times:
    bx.axvline(tj, color="0.6", ls=":")
bx.set(xlabel="time (s)", ylabel="speed (m/s)", title="no stop at the junctions (dotted)")
fig.tight_layout()
fig.savefig("plot_modified_dmp_joining.png", dpi=80)
