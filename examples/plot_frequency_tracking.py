"""Track the frequency of an external periodic signal with an adaptive-frequency oscillator.

The oscillator (Righetti et al. 2006; Gams et al. 2009) locks onto the signal's frequency
and follows a step from 1.0 Hz to 1.4 Hz within a few periods.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase.primitives.frequency import AdaptiveFrequencyOscillator, lock_in_time

dt, t_step = 0.002, 10.0
t = np.arange(0.0, 20.0, dt)
f_true = np.where(t < t_step, 1.0, 1.4)                        # Hz
phase = 2 * np.pi * np.cumsum(f_true) * dt
signal = 0.2 * np.sin(phase) + 0.05 * np.sin(2 * phase)          # m

trace = AdaptiveFrequencyOscillator(frequency0=0.8).track(t, signal)
after = lock_in_time(t, trace.frequency, f_true, 0.01, t_start=t_step)
print(f"locked to 1 % within {after:.2f} s = {after * 1.4:.1f} periods after the step")

fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
ax.plot(t, signal, "k", lw=0.8, label="signal")
ax.plot(t, trace.estimate, "C1--", lw=0.8, label="oscillator's model")
ax.set(ylabel="position (m)")
ax.legend(loc="upper left", fontsize="small")
bx.plot(t, f_true, "k", label="true frequency")
bx.plot(t, trace.frequency, "C0", label="estimate")
bx.set(xlabel="time (s)", ylabel="frequency (Hz)")
bx.legend(fontsize="small")
fig.tight_layout()
fig.savefig("plot_frequency_tracking.png", dpi=80)
