"""Learn an orientation movement with a unit-quaternion DMP and send it to a new goal.

The QuaternionDMP (Ude et al. 2014) integrates on the unit sphere, so every output sample is
a unit quaternion; the output approaches a new goal orientation.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import QuaternionDMP, Trajectory
from motorbase.core.quaternion import quat_from_rotvec, rotation_angle

t = np.linspace(0.0, 1.0, 501)
s = 10 * t**3 - 15 * t**4 + 6 * t**5
rotvec = np.c_[0.8 * np.sin(2 * s), 0.5 * s**2 + 0.3 * np.sin(np.pi * s), -s]   # rad
demo = Trajectory(t, quat_from_rotvec(rotvec))                                  # (T, 4) [w,x,y,z]

dmp = QuaternionDMP(n_basis=30).fit(demo)
repro = dmp.rollout()
new_goal = quat_from_rotvec([0.3, 0.9, -0.6])
moved = dmp.rollout(goal=new_goal)
print(f"largest | |q| - 1 |: {np.abs(np.linalg.norm(moved.y, axis=1) - 1).max():.1e}; "
      f"final angle to the new goal {np.degrees(rotation_angle(moved.y[-1], new_goal)):.2e} deg")

fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
for ax, traj, title in ((axes[0], repro, "reproduction"), (axes[1], moved, "new goal")):
    for c, name in enumerate("wxyz"):
        ax.plot(demo.t, demo.y[:, c], color=f"C{c}", lw=3, alpha=0.25)
        ax.plot(traj.t, traj.y[:, c], color=f"C{c}", label=f"q_{name}")
    ax.set(xlabel="time (s)", title=f"{title} (thick: demonstration)")
axes[0].set_ylabel("quaternion component (-)")
axes[0].legend(ncol=4, fontsize="small")
fig.tight_layout()
fig.savefig("plot_quaternion_dmp.png", dpi=80)
