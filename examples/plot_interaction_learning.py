"""Interaction learning: the robot learns to move with a partner who avoids an obstacle.

Two agents carry a tray (a spring). The partner makes a detour; the robot pairs the
displacement D with the spring force F and learns a weight rho with mu = 0.04 (Kulvicius et
al. 2013); D falls below 10 % of the first trial within a few trials and learning stops.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase.agents import AgentPlan, InteractionLearner, SpringPair

h, alpha, beta = 2e-3, 25.0, 6.25
t = np.arange(round(2.5 / h) + 1) * h
s = np.clip(t / 2.0, 0, 1)
mj = 10 * s**3 - 15 * s**4 + 6 * s**5


def plan(y0, goal, detour=0.0):
    """A plan its agent alone follows exactly: r = p, f = p'' + alpha p'."""
    p = y0 + (np.asarray(goal) - y0) * mj[:, None]
    p[:, 1] += 0.1 * np.sin(np.pi * s) ** 2 + detour * np.exp(-((s - 0.5) / 0.15) ** 2)
    v = np.gradient(p, h, axis=0, edge_order=2)
    return AgentPlan(p, np.gradient(v, h, axis=0, edge_order=2) + alpha * v, h)


robot = plan(np.array([0.0, 0.0]), [1.0, 0.0])
partner = plan(np.array([0.0, 0.4]), [1.0, 0.4], detour=-0.12)            # avoids an obstacle
pair = SpringPair(k=100.0, d=0.4, alpha=alpha, beta=beta, dt=h)
learner = InteractionLearner(pair, robot.n_steps, 2, learners=(0,), dofs=(1,))   # mu = 0.04
learner.run_trials((robot, partner), 6)
peaks = np.array([r.peak_displacement for r in learner.history])
forces = np.array([r.peak_force for r in learner.history])
print("peak displacement relative to trial 0:", np.round(peaks / peaks[0], 3))

fig, ax = plt.subplots(figsize=(6, 3.4))
ax.plot(peaks / peaks[0], "o-", label="peak |D|")
ax.plot(forces / forces[0], "s--", label="peak spring force")
ax.axhline(0.1, color="0.6", ls=":")
ax.set(xlabel="trial", ylabel="relative to trial 0 (-)", title="interaction learning, mu = 0.04")
ax.legend()
fig.savefig("plot_interaction_learning.png", dpi=80)
