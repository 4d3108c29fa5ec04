"""Runtime: a primitive streamed to a second process over DDS, and the recogniser fed live.

Three parts, on this machine's loopback only (:func:`motorbase.runtime.dds.loopback_config`):

* **DDS streaming** -- a DMP of a real LASA demonstration (Lemme et al. 2015's handwriting
  set, shape ``Sshape``, mm) is made feasible for limits derived from the shape's seven
  demonstrations (:meth:`motorbase.Limits.from_demonstrations`) and streamed by a
  :class:`~motorbase.runtime.StreamLoop` at each rate in ``rates_hz`` as
  ``sensor_msgs/JointState`` messages (reliable QoS) to a subscriber in a second process
  (:mod:`motorbase.runtime.probe`). Reported: messages sent and received, one-way latency
  (send to arrival, shared monotonic clock) p50 / p99 / max, loop jitter, deadline misses
  per 10,000 ticks, and the largest difference between the received path and the rollout.
* **In-process loop** -- the same primitive at the highest rate into an in-process sink for
  ``in_process_s`` seconds, there and back again
  (:class:`~motorbase.runtime.ShuttleController`), every command checked against the limits:
  jitter and misses without a transport.
* **Live recognition** -- a handover recording held out of the paired database (synthetic
  handover set, Yamane et al. 2013's setting) is written to a ROS 2 bag and replayed into the
  loop: each passer frame updates the :class:`~motorbase.recognition.Recognizer`, whose
  matching receiver pose drives a 4-DoF arm (:class:`~motorbase.recognition.RetargetStream`)
  at ``recognizer_rate_hz``. Reported: frames used, onset and object recognition, CPU per
  tick, misses.

The loops run with ``SCHED_FIFO`` priority ``priority`` when the system allows (root or
``CAP_SYS_NICE``), as a robot's control loop would; ``realtime`` in the metrics says whether
it did. Targets from issue 18 (this 2-core machine).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .. import viz
from ._base import ProgressCallback, ScenarioResult, Target, merge_config

__all__ = ["DEFAULT_CONFIG", "SMALL_CONFIG", "TITLE", "TARGETS", "run", "ABOUT", "CAPTIONS"]

TITLE = "Runtime: a primitive streamed over DDS to a second process, and live recognition"

DEFAULT_CONFIG: dict[str, Any] = {
    "shape": "Sshape", "n_basis": 50, "limit_factor": 1.5, "rates_hz": [250.0, 500.0],
    "in_process_s": 20.0, "priority": 50,
    "recognizer_rate_hz": 250.0, "handover": {"n_per_object": 8, "seed": 0},
}
SMALL_CONFIG: dict[str, Any] = {**DEFAULT_CONFIG, "rates_hz": [250.0], "in_process_s": 2.0,
                                "handover": {"n_per_object": 4, "seed": 0}}

TARGETS = [
    Target("dds_250hz_received_pct", ">=", 99.9, "issue 18",
           "messages of the 250 Hz stream that reached the second process"),
    Target("dds_250hz_latency_us_p99", "<=", 2000.0, "issue 18",
           "one-way DDS latency to the second process, 99th percentile"),
    Target("in_process_misses_per_10k", "<=", 1.0, "issue 18 (this 2-core machine)",
           "deadline misses of the in-process loop at the highest rate (full run only: "
           "timing depends on the machine's load)", small=False),
    Target("in_process_jitter_us_p99", "<=", 1000.0, "issue 18 (this 2-core machine)",
           "wake-up jitter of the in-process loop, 99th percentile (full run only)",
           small=False),
    Target("dds_path_error_mm_max", "<=", 1e-9, "exactness of the stream",
           "received path vs the primitive's rollout"),
    Target("final_speed_mm_s_max", "==", 0.0, "issue 18 (clean stop)",
           "commanded speed after every run's stop"),
    Target("recognition_object_correct", "==", 1.0, "Yamane et al. 2013",
           "held-out passer's object recognised from the live stream"),
]


ABOUT = (
    "Runs movements the way a robot's controller does: a fixed-rate loop on an absolute "
    "schedule that steps a primitive (or the recogniser), checks every command against limits "
    "derived from the demonstrations and ends with a stop within them. A DMP of the real LASA "
    "Sshape demonstration (mm) is streamed as ROS 2 JointState messages over DDS (loopback only) "
    "to a subscriber in a second process at each rate; the same loop runs in-process, there and "
    "back, at the highest rate; and a handover passer replayed from a ROS 2 bag drives the "
    "recogniser live. Timing targets hold under SCHED_FIFO on an otherwise idle machine; "
    "`realtime` in the metrics says whether real-time scheduling was granted.")
CAPTIONS = {
    "latency": "Left: one-way latency from the publisher's write to the arrival in the second "
               "process (us, log count) per rate. Right: wake-up jitter of the in-process loop "
               "(us): how late each tick started against its absolute schedule.",
    "paths": "Left: the path received over DDS (blue) on the primitive's rollout (grey, mm). "
             "Right: the retargeted arm's joint commands (rad) while the recogniser follows "
             "the replayed handover passer.",
}

def _primitive(cfg: dict[str, Any]):
    from ..core.limits import Limits
    from ..datasets import lasa
    from ..primitives import DMP

    demos = lasa.load_shape(cfg["shape"])
    # goal-start scaling: the shuttle's back legs (goal = start) mirror the learned stroke
    dmp = DMP(n_basis=int(cfg["n_basis"]), scaling="goal-start").fit(demos[0])
    return dmp, Limits.from_demonstrations(demos, factor=float(cfg["limit_factor"])), demos


def _dds_part(cfg: dict[str, Any], dmp: Any, limits: Any, out: dict[str, Any]) -> dict:
    from ..runtime import PrimitiveController
    from ..runtime.plan import feasible_runner
    from ..runtime.remote import stream_to_probe

    runs = {}
    for rate in cfg["rates_hz"]:
        runner, plan, k = feasible_runner(dmp, 1.0 / rate, limits)
        res = stream_to_probe(PrimitiveController(runner, n_steps=plan.n_steps - 1), rate,
                              f"/motorbase_runtime_{os.getpid()}_{int(rate)}/joint_command",
                              limits=limits, priority=cfg["priority"])
        n = plan.n_steps - 1
        err = float(np.max(np.abs(res.values[:n] - plan.y[1:]))) if res.n_received >= n else \
            float("inf")
        key = f"dds_{int(rate)}hz"
        s = res.report.summary()
        lat = np.percentile(res.latency_us, [50, 99, 100])
        out.update({
            f"{key}_sent": res.n_sent, f"{key}_received": res.n_received,
            f"{key}_received_pct": 100.0 * res.received_fraction,
            f"{key}_latency_us_p50": float(lat[0]), f"{key}_latency_us_p99": float(lat[1]),
            f"{key}_latency_us_max": float(lat[2]),
            f"{key}_jitter_us_p99": s["jitter_us"]["p99"],
            f"{key}_misses_per_10k": s["misses_per_10k"], f"{key}_time_stretch": k,
            f"{key}_path_error_mm": err, f"{key}_final_speed_mm_s": s["final_speed"],
            f"{key}_realtime": s["realtime"],
        })
        runs[rate] = (res, plan)
    return runs


def _in_process(cfg: dict[str, Any], dmp: Any, limits: Any, out: dict[str, Any]) -> Any:
    from ..runtime import ListSink, ShuttleController, StreamLoop

    rate = max(cfg["rates_hz"])
    n = int(round(cfg["in_process_s"] * rate))
    controller = ShuttleController(dmp, 1.0 / rate, limits=limits)
    sink = ListSink()
    loop = StreamLoop(None, controller, sink, rate, limits=limits, priority=cfg["priority"])
    report = loop.run(n_ticks=n)
    s = report.summary()
    out.update({"in_process_rate_hz": rate, "in_process_ticks": report.n_ticks,
                "in_process_jitter_us_p50": s["jitter_us"]["p50"],
                "in_process_jitter_us_p99": s["jitter_us"]["p99"],
                "in_process_jitter_us_max": s["jitter_us"]["max"],
                "in_process_cpu_us_p50": s["cpu_us"]["p50"],
                "in_process_misses_per_10k": s["misses_per_10k"],
                "in_process_realtime": s["realtime"], "in_process_legs": controller.legs + 1,
                "in_process_stop_reason": s["stop_reason"]})
    return report


def _recognition(cfg: dict[str, Any], out_dir: Path, out: dict[str, Any]) -> Any:
    from ..datasets.handover import make_handover_set
    from ..recognition import Recognizer, RetargetStream, build_paired
    from ..runtime import ListSink, RecognizerController, StreamLoop
    from ..runtime.bag import BagSink, BagSource

    h = cfg["handover"]
    recs = make_handover_set(int(h["n_per_object"]), ("cup", "box", "pen"), seed=int(h["seed"]))
    held = recs[0]
    recognizer = Recognizer(build_paired(recs[1:]))
    bag = out_dir / "handover_passer_bag"
    if bag.exists():
        import shutil

        shutil.rmtree(bag)
    passer = held.passer
    writer = BagSink(bag, "/passer/markers")
    for i in range(passer.n_steps):
        writer.write(float(passer.t[i] - passer.t[0]), passer.y[i], np.zeros(passer.n_dims))
    writer.close()
    source = BagSource(bag, "/passer/markers")
    rate = float(cfg["recognizer_rate_hz"])
    stream = RetargetStream(rate_hz=rate)
    stream.reset(recognizer.rest_pose)          # the arm starts at the receiver's rest posture
    ctrl = RecognizerController(recognizer, stream)
    sink = ListSink()
    report = StreamLoop(source, ctrl, sink, rate, priority=cfg["priority"],
                        source_timeout=0.5).run()
    matches = ctrl.matches
    started = next((m.frame for m in matches if m.started), None)
    t_start = None if started is None else float(source.t[started])
    true_start = float(held.passer.meta.get("passer_start_s", np.nan))
    final_object = matches[-1].labels.get("object") if matches else None
    s = report.summary()
    out.update({
        "recognition_messages": s["n_messages"], "recognition_updates": len(matches),
        "recognition_bad_messages": s["n_bad_messages"],
        "recognition_onset_s": t_start if t_start is not None else float("nan"),
        "recognition_true_onset_s": true_start,
        "recognition_object": final_object, "recognition_true_object": held.labels["object"],
        "recognition_object_correct": float(final_object == held.labels["object"]),
        "recognition_cpu_us_p50": s["cpu_us"]["p50"], "recognition_cpu_us_p99": s["cpu_us"]["p99"],
        "recognition_misses_per_10k": s["misses_per_10k"],
        "recognition_final_speed_rad_s": s["final_speed"],
    })
    return sink


def _figures(out_dir: Path, runs: dict, in_proc: Any, rec_sink: Any) -> dict[str, Path]:
    figures = {}
    fig, axes = viz.new_figure(1, 2, size=(10, 3.6), title="Latency and jitter")
    for rate, (res, _) in runs.items():
        axes[0, 0].hist(res.latency_us, bins=60, histtype="step",
                        label=f"DDS {rate:g} Hz (n={res.n_received})")
    axes[0, 0].set_xlabel("one-way latency to the second process (us)")
    axes[0, 0].set_ylabel("messages")
    axes[0, 0].set_yscale("log")
    axes[0, 0].legend(fontsize="small")
    axes[0, 1].hist(in_proc.jitter_us, bins=60, histtype="step", color="C2",
                    label=f"in-process {in_proc.rate_hz:g} Hz")
    axes[0, 1].set_xlabel("wake-up jitter (us)")
    axes[0, 1].set_ylabel("ticks")
    axes[0, 1].set_yscale("log")
    axes[0, 1].legend(fontsize="small")
    figures["latency"] = viz.save_figure(fig, out_dir / "latency.png")
    fig, axes = viz.new_figure(1, 2, size=(10, 3.8), title="Commanded vs planned")
    rate = max(runs)
    res, plan = runs[rate]
    axes[0, 0].plot(plan.y[:, 0], plan.y[:, 1], color="0.6", lw=4, label="rollout (plan)")
    axes[0, 0].plot(res.values[:, 0], res.values[:, 1], color="C0", lw=1,
                    label=f"received over DDS ({rate:g} Hz)")
    axes[0, 0].set_xlabel("x (mm)")
    axes[0, 0].set_ylabel("y (mm)")
    axes[0, 0].set_aspect("equal", adjustable="datalim")
    axes[0, 0].legend(fontsize="small")
    for j in range(rec_sink.y.shape[1]):
        axes[0, 1].plot(rec_sink.t, rec_sink.y[:, j], lw=1, label=f"joint {j + 1}")
    axes[0, 1].legend(fontsize="small")
    axes[0, 1].set_xlabel("time (s)")
    axes[0, 1].set_ylabel("robot joint command (rad)")
    axes[0, 1].set_title("live recognition -> retargeted arm", fontsize="medium")
    figures["paths"] = viz.save_figure(fig, out_dir / "paths.png")
    return figures


def run(config: dict[str, Any] | None, out_dir: Path,
        progress: ProgressCallback | None = None) -> ScenarioResult:
    """Run the three parts (see the module docstring); return metrics and figures."""
    cfg = merge_config(DEFAULT_CONFIG, config, where="runtime")
    out_dir = Path(out_dir)
    step = (lambda d, w: progress(d, 4, w)) if progress else (lambda d, w: None)
    metrics: dict[str, Any] = {"shape": cfg["shape"], "rates_hz": list(cfg["rates_hz"])}
    step(0, "fitting the primitive")
    dmp, limits, _ = _primitive(cfg)
    step(1, "streaming over DDS")
    runs = _dds_part(cfg, dmp, limits, metrics)
    step(2, "in-process loop")
    in_proc = _in_process(cfg, dmp, limits, metrics)
    step(3, "live recognition")
    rec_sink = _recognition(cfg, out_dir, metrics)
    metrics["dds_250hz_received_pct"] = metrics.get("dds_250hz_received_pct", float("nan"))
    metrics["dds_path_error_mm_max"] = max(metrics[f"dds_{int(r)}hz_path_error_mm"]
                                           for r in cfg["rates_hz"])
    metrics["final_speed_mm_s_max"] = max(metrics[f"dds_{int(r)}hz_final_speed_mm_s"]
                                          for r in cfg["rates_hz"])
    figures = _figures(out_dir, runs, in_proc, rec_sink)
    step(4, "done")
    return ScenarioResult(metrics, figures)
