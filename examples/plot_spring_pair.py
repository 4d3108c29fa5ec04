"""Two DMP agents joined by a spring settle into the analytical shared equilibrium.

Each agent pulls towards its own goal; the spring (stiffness k, rest length d) pulls them
together (Kulvicius et al. 2013). The simulated end positions equal ``pair_equilibrium`` and
the linearisation's eigenvalues (``pair_stability``) have negative real parts.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase.agents import AgentPlan, SpringPair, pair_equilibrium, pair_stability

alpha, beta, d, dt = 25.0, 6.25, 0.4, 2e-3
goals = np.array([[1.0, 0.0], [1.0, 0.8]])                   # m: 0.8 m apart, spring rest 0.4 m
plans = tuple(AgentPlan.constant(g, 2001, dt) for g in goals)          # 4 s
y0 = np.array([[0.0, 0.0], [0.0, 0.4]])
fig, ax = plt.subplots(figsize=(6, 3.6))
for k in (10.0, 50.0, 200.0):                                  # N/m
    out = SpringPair(k=k, d=d, alpha=alpha, beta=beta, dt=dt).simulate(plans, y0=y0)
    eq = pair_equilibrium(goals[0], goals[1], k, d, 1.0, alpha, beta)
    sep = np.linalg.norm(out.y[:, 0] - out.y[:, 1], axis=1)
    lam = pair_stability(goals[0], goals[1], k, d, 1.0, alpha, beta).max_real_part
    print(f"k = {k:g} N/m: end error {np.abs(out.y[-1, 0] - eq.y1).max():.1e} m, "
          f"largest eigenvalue real part {lam:.2f} 1/s")
    line, = ax.plot(np.arange(sep.size) * dt, sep, label=f"k = {k:g} N/m")
    ax.axhline(eq.separation, color=line.get_color(), ls=":")
ax.set(xlabel="time (s)", ylabel="agent separation (m)",
       title="spring pair: simulated (solid) and analytical equilibrium (dotted)")
ax.legend(fontsize="small")
fig.savefig("plot_spring_pair.png", dpi=80)
