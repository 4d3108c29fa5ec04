"""Movement limits: a rollout too fast for the robot is time-scaled, one outside the box refused.

A DMP of a minimum-jerk reach is asked for a velocity bound half its peak: ``rollout(limits=)``
stretches its time constant by k = max(1, r_v, sqrt(r_a), cbrt(r_j)) = 2, so the path is the
same and the speed halves. A goal outside the workspace box cannot be repaired by time and
raises ``InfeasibleMovementError`` naming the dimension and the time.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP, Limits, Trajectory
from motorbase.errors import InfeasibleMovementError

t = np.linspace(0.0, 1.0, 201)
s = 10 * t**3 - 15 * t**4 + 6 * t**5
demo = Trajectory(t, np.c_[0.4 * s, -0.2 * s], meta={"units": "m"})
dmp = DMP(n_basis=20).fit(demo)
fast = dmp.rollout()
limits = Limits(velocity=0.375, units="m")                      # m/s, half the demo's peak
slow = dmp.rollout(limits=limits)
print(f"peak speed {np.abs(fast.yd[:, 0]).max():.3f} -> {np.abs(slow.yd[:, 0]).max():.3f} m/s, "
      f"stretch k = {slow.meta['time_scale']:.3f}, within the limits: {limits.check(slow).ok}")
try:
    dmp.rollout(goal=[0.8, -0.2], limits=Limits(lower=[-0.1, -0.3], upper=[0.5, 0.1]))
except InfeasibleMovementError as err:
    print(f"refused: {err.limit} in dimension {err.dim} at t = {err.time_s:.2f} s")
fig, ax = plt.subplots(figsize=(6, 3.4))
ax.plot(fast.t, fast.yd[:, 0], label="rollout as learned")
ax.plot(slow.t, slow.yd[:, 0], label=f"with limits (k = {slow.meta['time_scale']:.2f})")
ax.axhline(0.375, ls=":", color="k", label="velocity bound")
ax.set(xlabel="time (s)", ylabel="x velocity (m/s)", title="time scaling, never clipping")
ax.legend(fontsize="small")
fig.tight_layout()
fig.savefig("plot_limits_time_scaling.png", dpi=80)
