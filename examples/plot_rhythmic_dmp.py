"""A rhythmic DMP: learn one period of a figure-8, then change amplitude and period.

The period is estimated from the data when not given; ``amplitude`` and ``tau`` (period / 2 pi)
are parameters of the rollout (Ijspeert et al. 2013).
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import RhythmicDMP, Trajectory

t = np.arange(0.0, 6.0, 0.005)
period = 1.5
y = np.c_[0.1 * np.sin(2 * np.pi * t / period), 0.05 * np.sin(4 * np.pi * t / period)]   # m
demo = Trajectory(t, y)
dmp = RhythmicDMP(n_basis=25).fit(demo)
print(f"estimated period {dmp.period_:.4f} s (true {period} s)")

same = dmp.rollout(duration=3 * period)
big = dmp.rollout(duration=3 * period, amplitude=1.5 * np.asarray(dmp.amplitude_))
fast = dmp.rollout(duration=3 * period, tau=0.5 * dmp.tau_)

fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6))
ax.plot(same.y[:, 0], same.y[:, 1], "k", label="learned cycle")
ax.plot(big.y[:, 0], big.y[:, 1], "C1", label="amplitude x 1.5")
ax.set(xlabel="x (m)", ylabel="y (m)", title="amplitude", aspect="equal")
ax.legend(fontsize="small")
bx.plot(same.t, same.y[:, 0], "k", label=f"period {dmp.period_:.2f} s")
bx.plot(fast.t, fast.y[:, 0], "C2", label=f"period {dmp.period_ / 2:.2f} s")
bx.set(xlabel="time (s)", ylabel="x (m)", title="period")
bx.legend(fontsize="small")
fig.tight_layout()
fig.savefig("plot_rhythmic_dmp.png", dpi=80)
