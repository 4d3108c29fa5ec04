"""Search the database for a movement nobody demonstrated, join it and encode it as a DMP.

Demonstrations go from start regions on the left through a gap between two obstacles to
goals on the right; each goal is demonstrated from one start only. ``synthesize`` finds
partial paths in the transition graph from another start to that goal, joins them with
minimal jerk and fits a ModifiedDMP (Deniša & Ude 2015).
"""

import matplotlib.pyplot as plt

from motorbase.database import SearchIndex
from motorbase.database.synthesize import synthesize
from motorbase.scenarios.discovery import SMALL_CONFIG, make_demonstrations

demos, starts, goals, pairs = make_demonstrations(SMALL_CONFIG)    # positions in m
index = SearchIndex.build(demos)
demonstrated = {(s, g) for s, g in pairs}
s, g = next((s, g) for s in range(len(starts)) for g in range(len(goals))
            if (s, g) not in demonstrated)
traj, dmp, report = synthesize(index, starts[s], goals[g])
print(f"start {s} -> goal {g}: {report.n_partial_paths} partial path(s), level "
      f"{report.found_level}, goal error {report.goal_error:.1e} m")
rollout = dmp.rollout()

fig, ax = plt.subplots(figsize=(6, 4))
for d in demos:
    ax.plot(d.y[:, 0], d.y[:, 1], color="0.75", lw=0.8)
ax.plot(traj.y[:, 0], traj.y[:, 1], "C0", lw=2, label="joined partial paths")
ax.plot(rollout.y[:, 0], rollout.y[:, 1], "C1--", label="its ModifiedDMP")
ax.plot(*starts[s], "ko")
ax.plot(*goals[g], "kx", ms=8, mew=2)
ax.set(xlabel="x (m)", ylabel="y (m)", title="a new movement from the database",
       aspect="equal")
ax.legend(fontsize="small")
fig.savefig("plot_search_synthesize.png", dpi=80)
