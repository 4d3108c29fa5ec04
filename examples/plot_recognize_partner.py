"""Recognise a passer's motion online and answer with the receiver's motion (handover).

Paired recordings (passer and receiver, a clearly labelled synthetic set) form a paired
database (Yamane, Revfi & Asfour 2013). A held-out passer is replayed frame by frame; per
frame the recogniser returns the matched node, the progress, the object and the receiver
pose that went with it, using only the frames seen so far.
"""

import matplotlib.pyplot as plt
import numpy as np

from motorbase.datasets.handover import make_handover_set
from motorbase.recognition import Recognizer, build_paired

recordings = make_handover_set(15, ["cup", "box", "pen"], dt=0.01, noise_m=0.003)   # metres
held_out, others = recordings[0], recordings[1:]
# passer features: windows of 5 frames, 2 apart, velocity weighted (the handover scenario's)
db = build_paired(others, window=5, delta=2, n_components=16, velocity_weight=5.0)
recognizer = Recognizer(db)
matches = [recognizer.update(frame) for frame in held_out.passer.y]     # causal, per frame
hand = np.array([m.hand_position for m in matches])
objects = [m.labels.get("object") for m in matches]
progress = np.array([m.progress for m in matches])
true_hand = held_out.receiver.y[:, :3]
final_error = np.linalg.norm(hand[-1] - true_hand[-1])
late = objects[int(0.3 * len(objects)):]
print(f"object {held_out.labels['object']!r}: recognised as {objects[-1]!r} in "
      f"{100 * np.mean([o == held_out.labels['object'] for o in late]):.0f} % of the frames "
      f"after 30 %; final hand error {100 * final_error:.1f} cm")

t = held_out.passer.t
fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6))
for c, axis in enumerate("xyz"):
    ax.plot(t, true_hand[:, c], color=f"C{c}", lw=3, alpha=0.3)
    ax.plot(t, hand[:, c], "--", color=f"C{c}", label=f"{axis}, retrieved")
ax.set(xlabel="time (s)", ylabel="receiver hand position (m)",
       title="receiver hand: recorded (thick) and retrieved")
ax.legend(fontsize="small")
bx.plot(t, progress, "C0")
bx.set(xlabel="time (s)", ylabel="estimated progress (0-1)", title="progress through the motion")
fig.tight_layout()
fig.savefig("plot_recognize_partner.png", dpi=80)
