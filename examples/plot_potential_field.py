"""Avoid an obstacle with a potential-field coupling term on a DMP.

The field's repulsive acceleration (the gradient of a Gaussian potential, as in Kulvicius et
al. 2013) is added to the transformation system while the DMP runs; the goal is still
reached (to a few mm: the field still pushes near the goal). The straight demonstration needs Pastor et al.'s (2009) scaling: its y goal equals
its start, so the default goal-start scaling would vanish.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP
from motorbase.agents import PotentialField, Sphere
from motorbase.datasets import minimum_jerk

demo = minimum_jerk(y0=[0.0, 0.0], g=[1.0, 0.0], duration=2.0, dt=0.002)     # m
dmp = DMP(n_basis=20, scaling="pastor").fit(demo)
obstacle = Sphere([0.5, 0.02], 0.08)                                            # m
fig, ax = plt.subplots(figsize=(6, 3.4))
ax.plot(demo.y[:, 0], demo.y[:, 1], "k", label="demonstration")
for strength in (3.0, 5.0, 20.0):                              # m^2/s^2
    field = PotentialField([obstacle], strength=strength, width=0.05, tau=dmp.tau_)
    out = dmp.rollout(coupling=field, duration=3.0)            # 1 s to settle at the goal
    clearance = np.linalg.norm(out.y - obstacle.center, axis=1).min() - obstacle.radius
    print(f"strength {strength}: clearance {1e3 * clearance:.0f} mm, "
          f"end error {np.linalg.norm(out.y[-1] - dmp.goal_):.1e} m")
    ax.plot(out.y[:, 0], out.y[:, 1], label=f"strength {strength}")
ax.add_patch(plt.Circle(obstacle.center, obstacle.radius, color="C3", alpha=0.4))
ax.set(xlabel="x (m)", ylabel="y (m)", title="potential-field obstacle avoidance",
       aspect="equal")
ax.legend(fontsize="small")
fig.savefig("plot_potential_field.png", dpi=80)
