"""A Cartesian DMP: position and orientation of a tool learned together on one phase.

``y`` holds ``[x, y, z, qw, qx, qy, qz]`` (m, unit quaternion); the position part is a DMP and
the orientation part a QuaternionDMP, so goals can be moved in both.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import CartesianDMP, Trajectory
from motorbase.core.quaternion import quat_from_rotvec, rotation_angle

t = np.linspace(0.0, 2.0, 801)
s = 10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5
position = np.c_[0.4 * s, 0.1 * np.sin(np.pi * s) + 0.05 * s, 0.3 - 0.2 * s]           # m
orientation = quat_from_rotvec(np.c_[0.2 * s, 0.6 * s, 0.3 * np.sin(np.pi * s) + 0.1 * s])
demo = Trajectory(t, np.hstack([position, orientation]))

dmp = CartesianDMP(n_basis=30).fit(demo)
goal = np.r_[0.5, 0.05, 0.05, quat_from_rotvec([0.0, 0.9, 0.0])]
out = dmp.rollout(goal=goal)
print(f"end position error {np.linalg.norm(out.y[-1, :3] - goal[:3]):.1e} m, "
      f"orientation error {np.degrees(rotation_angle(out.y[-1, 3:], goal[3:])):.1e} deg")

fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6))
ax.plot(demo.y[:, 0], demo.y[:, 2], "k", lw=2, label="demonstration")
ax.plot(out.y[:, 0], out.y[:, 2], "C1", label="new goal")
ax.plot(goal[0], goal[2], "x", color="C1", ms=8, mew=2)
ax.set(xlabel="x (m)", ylabel="z (m)", title="position")
ax.legend()
angle = np.degrees(rotation_angle(out.y[:, 3:], np.tile(demo.y[0, 3:], (out.n_steps, 1))))
bx.plot(demo.t, np.degrees(rotation_angle(demo.y[:, 3:], np.tile(demo.y[0, 3:], (demo.n_steps, 1)))),
        "k", lw=2, label="demonstration")
bx.plot(out.t, angle, "C1", label="new goal")
bx.set(xlabel="time (s)", ylabel="rotation from the start (deg)", title="orientation")
bx.legend()
fig.tight_layout()
fig.savefig("plot_cartesian_dmp.png", dpi=80)
