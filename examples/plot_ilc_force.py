"""Learn a contact force with iterative learning control (Gams et al. 2014).

A wiping DMP was demonstrated on a table 4 mm lower and 2 degrees tilted compared with the
real one. A phase-indexed coupling term, learned over ten repetitions, makes the simulated
impedance-controlled arm press with the desired 10 N; the lifted-system check says before
learning whether the gain converges.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP, Trajectory
from motorbase.coupling import ILC, ContactForceError, CoupledArmsPlant
from motorbase.sim import PointMassArms, Surface


def smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5


dt, tau = 0.005, 2.0
t = dt * np.arange(round(tau / dt) + 1)
s = t / tau
x = 0.3 * smooth((s - 0.15) / 0.7)                                       # wipe 0.3 m along x
z = 0.05 - 0.057 * (smooth(s / 0.25) - smooth((s - 0.8) / 0.2))          # 7 mm into the table
dmp = DMP.preset("jsi", n_basis=40).fit(Trajectory(t, np.c_[x, 0 * x, z]))

tilt = np.radians(2.0)
table = Surface([0.0, 0.0, 0.004], [np.sin(tilt), 0.0, np.cos(tilt)], 5000.0)   # N/m
arm = PointMassArms(1, 3, 2.0, 2000.0, dt=dt, surfaces=[table])             # kg, N/m
alpha_x = dmp.phase_system.alpha_x


def desired(phase):                                                       # N, over the phase
    u = -np.log(np.asarray(phase)) / alpha_x
    return 10.0 * (smooth((u - 0.25) / 0.1) - smooth((u - 0.75) / 0.08))


k_series = 2000.0 * 5000.0 / 7000.0                                       # arm + table, N/m
plant = CoupledArmsPlant([dmp], arm, ContactForceError(desired), mode="velocity+acceleration")
ilc = ILC.for_plant(plant, gain=dmp.beta / k_series, cutoff_hz=5.0, lead=1)
history = ilc.learn(plant, n_iterations=10)                               # checks the gains
print(f"converges: {history.report.converges}; RMS force error (N): "
      f"{np.round(history.rms, 2)}")

before, after = plant.run(np.zeros_like(ilc.coupling_)), plant.run(ilc.coupling_)
fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6))
ax.plot(history.rms, "o-")
ax.set(xlabel="repetition", ylabel="RMS force error (N)", title="learning", yscale="log")
phase_t = np.linspace(0, tau, before.error.shape[0])
bx.plot(phase_t, before.error[:, 0], label="before learning")
bx.plot(phase_t, after.error[:, 0], label="after 10 repetitions")
bx.set(xlabel="time (s)", ylabel="force error (N)", title="force error over the stroke")
bx.legend(fontsize="small")
fig.tight_layout()
fig.savefig("plot_ilc_force.png", dpi=80)
