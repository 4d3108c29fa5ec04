"""One DMP for the start-up from rest and the rhythm: TransientRhythmicDMP (Ernesti et al. 2012).

A wiping demonstration starts at rest away from the table spot and settles into a figure-8.
The standard rhythmic DMP jumps onto its cycle; the transient-rhythmic DMP reproduces the
start-up because its phase starts inside a limit cycle and spirals out to it.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import RhythmicDMP, Trajectory, TransientRhythmicDMP

dt, period, t_tr = 0.005, 1.2, 2.5
t = np.arange(0.0, 8 * period, dt)
ramp = np.clip(t / t_tr, 0, 1)
ramp = (ramp**3 * (10 - 15 * ramp + 6 * ramp**2))[:, None]        # smooth 0 -> 1
rest, centre = np.array([0.0, -0.2]), np.array([0.3, 0.0])       # m
pattern = np.c_[0.12 * np.sin(2 * np.pi * t / period), 0.06 * np.sin(4 * np.pi * t / period)]
demo = Trajectory(t, rest + (centre - rest) * ramp + ramp * pattern)

model = TransientRhythmicDMP().fit(demo)
learned = model.rollout(y0=rest, yd0=np.zeros(2))
steady = demo.slice(t_tr + period, t[-1])
rhythmic = RhythmicDMP().fit(steady).rollout(y0=rest, yd0=np.zeros(2), duration=t[-1])
n = min(learned.n_steps, demo.n_steps)
err = np.linalg.norm(learned.y[:n] - demo.y[:n], axis=1)
print(f"transient-rhythmic DMP: RMSE {1e3 * np.sqrt(np.mean(err**2)):.2f} mm over "
      f"{t[n - 1]:.1f} s")

fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8))
ax.plot(demo.y[:, 0], demo.y[:, 1], "k", lw=3, alpha=0.3, label="demonstration")
ax.plot(learned.y[:, 0], learned.y[:, 1], "C0", lw=1, label="TransientRhythmicDMP")
ax.plot(*rest, "ko")
ax.set(xlabel="x (m)", ylabel="y (m)", title="from rest into the cycle", aspect="equal")
ax.legend(fontsize="small")
bx.plot(demo.t, demo.y[:, 0], "k", lw=3, alpha=0.3, label="demonstration")
bx.plot(learned.t, learned.y[:, 0], "C0", label="TransientRhythmicDMP")
bx.plot(rhythmic.t, rhythmic.y[:, 0], "C1", lw=0.8, label="RhythmicDMP from rest")
bx.set(xlabel="time (s)", ylabel="x (m)", xlim=(0, 4), title="start-up")
bx.legend(fontsize="small")
fig.tight_layout()
fig.savefig("plot_transient_rhythmic_dmp.png", dpi=80)
