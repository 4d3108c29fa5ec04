"""Stream a DMP at 500 Hz through the real-time loop, every command checked against limits.

The plan is first made feasible for limits derived from the demonstration (velocity,
acceleration and jerk up to 1.5x the demonstration's, its box + 10 %); the loop then sends
one command per 2 ms tick on an absolute-time schedule and ends with a stop within the
limits. The commands equal the primitive's rollout; the right panel shows the wake-up jitter.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase import DMP, Limits
from motorbase.datasets import minimum_jerk
from motorbase.runtime import ListSink, PrimitiveController, StreamLoop
from motorbase.runtime.plan import feasible_runner

demo = minimum_jerk(y0=[0.0, 0.0], g=[0.3, 0.1], duration=0.6, dt=0.002)      # m
dmp = DMP(n_basis=20).fit(demo)
limits = Limits.from_demonstrations([demo])
runner, plan, k = feasible_runner(dmp, dt=1 / 500, limits=limits)
sink = ListSink()
report = StreamLoop(None, PrimitiveController(runner, n_steps=plan.n_steps - 1), sink, 500.0,
                    limits=limits).run()
n = plan.n_steps - 1
s = report.summary()
print(f"plan stretched {k:.2f}x for the limits; {s['n_commands']} commands, "
      f"max |command - rollout| {np.abs(sink.y[:n] - plan.y[1:]).max():.1e} m, "
      f"jitter p99 {s['jitter_us']['p99']:.0f} us, {s['n_overruns']} overruns, "
      f"stop: {s['stop_reason']}")
fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
axes[0].plot(plan.t, plan.yd[:, 0], color="0.6", lw=4, label="rollout (plan)")
axes[0].plot(sink.t, sink.yd[:, 0], lw=1, label="commanded")
axes[0].axhline(limits.velocity[0], ls=":", color="k", label="velocity limit")
axes[0].set(xlabel="time (s)", ylabel="x velocity (m/s)", title="commands vs plan")
axes[0].legend(fontsize="small")
axes[1].hist(report.jitter_us, bins=40)
axes[1].set(xlabel="wake-up jitter (us)", ylabel="ticks", yscale="log", title="schedule")
fig.tight_layout()
fig.savefig("plot_stream_loop.png", dpi=80)
