"""Two arms carry a box; the leader's goal changes mid-way; the follower learns to keep up.

Leader/follower weights ``lf = (0, 1)``: the leader runs its own DMP unchanged, the follower
learns a coupling term by ILC so that the relative position of the arms stays as
demonstrated (Gams et al. 2014).
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP, Trajectory
from motorbase.coupling import ILC, CoupledArmsPlant, GoalChange, RelativePositionError
from motorbase.sim import BoxSpring, PointMassArms

dt, tau = 0.005, 2.0
t = dt * np.arange(round(tau / dt) + 1)
s = t / tau
mj = 10 * s**3 - 15 * s**4 + 6 * s**5
leader = np.c_[0.4 * mj, 0 * s, 0.1 * np.sin(np.pi * s)]                  # m
offset = np.array([0.0, 0.3, 0.0])                                        # box width, m
dmps = [DMP.preset("jsi", n_basis=40).fit(Trajectory(t, y)) for y in (leader, leader + offset)]

arms = PointMassArms(2, 3, 2.0, 2000.0, dt=dt, box=BoxSpring(offset, 2000.0, damping=20.0))
change = GoalChange(0.6, dmps[0].goal_ + np.array([0.05, 0.0, 0.06]))    # at 0.6 s
plant = CoupledArmsPlant(dmps, arms, RelativePositionError(offset, lf=(0.0, 1.0)),
                         mode="velocity+acceleration", goal_changes=[change, None])
ilc = ILC.for_plant(plant, gain=dmps[0].beta * 3.0, cutoff_hz=5.0)
history = ilc.learn(plant, n_iterations=10)
print(f"relative position RMS (mm): {np.round(1e3 * history.rms, 3)}")

fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6))
ax.plot(1e3 * history.rms, "o-")
ax.set(xlabel="repetition", ylabel="relative position RMS (mm)", yscale="log",
       title="learning")
for label, coupling in (("before", np.zeros_like(ilc.coupling_)), ("after", ilc.coupling_)):
    rep = plant.run(coupling)
    bx.plot(np.linspace(0, tau, rep.error.shape[0]), 1e3 * np.linalg.norm(rep.error, axis=1),
            label=f"{label} learning")
bx.axvline(0.6, color="0.6", ls=":")
bx.set(xlabel="time (s)", ylabel="relative position error (mm)",
       title="goal change at 0.6 s (dotted)")
bx.legend(fontsize="small")
fig.tight_layout()
fig.savefig("plot_bimanual_coupling.png", dpi=80)
