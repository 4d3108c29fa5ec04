"""Step a DMP in a control loop and change its goal while it runs.

``runner.step()`` uses the same exact discretisation as ``rollout()``, so without changes the
two agree to rounding error; a goal set mid-way is approached smoothly.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP
from motorbase.datasets import minimum_jerk

demo = minimum_jerk(y0=[0.0], g=[1.0], duration=1.0, dt=0.001)
dmp = DMP(n_basis=20).fit(demo)
reference = dmp.rollout()

runner = dmp.runner()
ys = [runner.y.copy()]
for k in range(reference.n_steps - 1):
    if k == 400:
        runner.goal = [0.5]                       # new goal at t = 0.4 s
    y, _ = runner.step()
    ys.append(np.array(y))
ys = np.array(ys)
same = dmp.runner()
steps = np.array([same.y.copy()] + [np.array(same.step()[0]) for _ in range(reference.n_steps - 1)])
print(f"step vs rollout, no change: max difference {np.abs(steps - reference.y).max():.1e}")

fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(reference.t, reference.y[:, 0], "k", label="rollout, goal 1")
ax.plot(reference.t, ys[:, 0], "C1--", label="runner, goal -> 0.5 at 0.4 s")
ax.axvline(0.4, color="0.6", ls=":")
ax.set(xlabel="time (s)", ylabel="position (m)", title="goal change while stepping")
ax.legend()
fig.savefig("plot_dmp_runner_goal_change.png", dpi=80)
