"""Fit a DMP to one real LASA handwriting demonstration and roll it out again.

The demonstration (Khansari-Zadeh & Billard 2011, positions in mm) is learned by a discrete
DMP with 50 kernels (Ijspeert et al. 2013); the rollout from the demonstration's start state
reproduces it to about 0.01 mm.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP
from motorbase.datasets import lasa

demo = lasa.load_shape("Sshape")[0]              # Trajectory: t (1000,) s, y (1000, 2) mm
dmp = DMP(n_basis=50).fit(demo)
repro = dmp.rollout()                            # same start, goal and duration
rmse = float(np.sqrt(np.mean(np.sum((repro.y - demo.y) ** 2, axis=1))))
print(f"reproduction RMSE {rmse:.4f} mm")

fig, ax = plt.subplots(figsize=(5, 4))
ax.plot(demo.y[:, 0], demo.y[:, 1], "k", lw=3, alpha=0.4, label="demonstration")
ax.plot(repro.y[:, 0], repro.y[:, 1], "C1--", label=f"DMP rollout (RMSE {rmse:.3f} mm)")
ax.set(xlabel="x (mm)", ylabel="y (mm)", title="LASA Sshape: fit and rollout", aspect="equal")
ax.legend()
fig.savefig("plot_dmp_fit_rollout.png", dpi=80)
