"""Benchmark the stream loop: jitter, latency and deadline misses at 100 / 250 / 500 Hz.

Usage::

    python benchmarks/bench_runtime.py            # writes RESULTS_runtime.md (~6 min)
    python benchmarks/bench_runtime.py --quick    # a tenth of the ticks; writes nothing

Workload: a 7-D DMP (50 bases) of a minimum-jerk reach, run there and back again
(:class:`motorbase.runtime.ShuttleController`) by a :class:`motorbase.runtime.StreamLoop`:

* **in-process** -- into an in-process sink, at normal priority and under ``SCHED_FIFO``
  (priority 50, as ros2_control runs its loop); 10,000 ticks per rate;
* **DDS** -- ``sensor_msgs/JointState`` messages (reliable QoS, loopback only) to a subscriber
  in a second process (:mod:`motorbase.runtime.probe`), one-way latency from the return of
  the write to the arrival in the other process on the shared monotonic clock.

Per run: wake-up jitter and per-tick CPU p50 / p99 / max, deadline misses per 10,000 ticks,
messages received. Targets (issue 18, this 2-core machine): 500 Hz in-process with p99 jitter
<= 1 ms and <= 1 miss per 10,000 ticks; 250 Hz over DDS with >= 99.9 % received and p99
latency <= 2 ms. Nothing here is cached: every tick steps the runner and checks the limits.
No peer library has a stream loop, so there are no ratios; the machine is shared (load below).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import sys
from pathlib import Path

import numpy as np
from _machine import cpu_model, load_average

HERE = Path(__file__).resolve().parent
RESULTS_PATH = HERE / "RESULTS_runtime.md"


def _primitive():
    from motorbase import DMP, Limits
    from motorbase.datasets import minimum_jerk

    demo = minimum_jerk(y0=np.zeros(7), g=np.linspace(0.1, 0.7, 7), duration=2.0, dt=0.002)
    return DMP(n_basis=50).fit(demo), Limits.from_demonstrations([demo])


def _controller(dmp, limits, rate):
    from motorbase.runtime import ShuttleController

    return ShuttleController(dmp, 1.0 / rate, limits=limits)


def in_process(rate, ticks, priority):
    from motorbase.runtime import ListSink, StreamLoop

    dmp, limits = _primitive()
    loop = StreamLoop(None, _controller(dmp, limits, rate), ListSink(), rate, limits=limits,
                      priority=priority)
    return loop.run(n_ticks=ticks).summary(), None


def over_dds(rate, ticks, priority):
    from motorbase.runtime.remote import stream_to_probe

    dmp, limits = _primitive()
    res = stream_to_probe(_controller(dmp, limits, rate), rate,
                          f"/motorbase_bench_{os.getpid()}_{int(rate)}_{priority or 0}",
                          limits=limits, priority=priority, duration=ticks / rate)
    lat = np.percentile(res.latency_us, [50, 99, 100]) if res.latency_us.size else [np.nan] * 3
    return res.report.summary(), {"sent": res.n_sent, "received": res.n_received,
                                  "received_pct": 100 * res.received_fraction,
                                  "p50": lat[0], "p99": lat[1], "max": lat[2]}


def _fmt(v, digits=0):
    return "-" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--results", type=Path, default=None)
    args = parser.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    scale = 0.1 if args.quick else 1.0
    rows = []
    load_before = load_average()
    for rate in (100.0, 250.0, 500.0):
        for priority in (None, 50):
            ticks = int((10_000 if priority else 5_000) * scale)
            s, _ = in_process(rate, ticks, priority)
            rows.append(("in-process", rate, priority, s, None))
            print(f"in-process {rate:g} Hz prio {priority}: jitter p99 "
                  f"{s['jitter_us']['p99']:.0f} us, misses/10k {s['misses_per_10k']:.1f}",
                  file=sys.stderr, flush=True)
    for rate in (250.0, 500.0):
        for priority in (None, 50):
            s, d = over_dds(rate, int(5_000 * scale), priority)
            rows.append(("DDS", rate, priority, s, d))
            print(f"DDS {rate:g} Hz prio {priority}: received {d['received_pct']:.2f} %, "
                  f"latency p99 {d['p99']:.0f} us", file=sys.stderr, flush=True)
    from importlib.metadata import version

    import motorbase

    lines = [
        "# Stream loop (issue 18)\n",
        f"{_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M UTC}; {cpu_model()}, "
        f"{os.cpu_count()} cores; Python {platform.python_version()}, numpy {np.__version__}, "
        f"cyclonedds {version('cyclonedds')}, motorbase {motorbase.__version__}; load average "
        f"{load_before} before, {load_average()} after (shared machine); "
        "`python benchmarks/bench_runtime.py`. Times in microseconds. Nothing is cached: every "
        "tick steps a 7-D, 50-basis DMP runner and checks Limits. `SCHED_FIFO 50` = the loop "
        "(and, for DDS, the subscriber process) under the real-time scheduler.\n",
        "| transport | rate (Hz) | scheduling | ticks | jitter p50 | jitter p99 | jitter max "
        "| CPU/tick p50 | CPU/tick p99 | misses / 10k | received | latency p50 | latency p99 "
        "| latency max |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for kind, rate, priority, s, d in rows:
        sched = "SCHED_FIFO 50" if s["realtime"] else "normal"
        j, c = s["jitter_us"], s["cpu_us"]
        rec = "-" if d is None else f"{d['received']}/{d['sent']} ({d['received_pct']:.2f} %)"
        lat = ("-", "-", "-") if d is None else (_fmt(d["p50"]), _fmt(d["p99"]), _fmt(d["max"]))
        lines.append(f"| {kind} | {rate:g} | {sched} | {s['n_ticks']} | {_fmt(j['p50'], 1)} | "
                     f"{_fmt(j['p99'])} | {_fmt(j['max'])} | {_fmt(c['p50'])} | {_fmt(c['p99'])} "
                     f"| {s['misses_per_10k']:.1f} | {rec} | {lat[0]} | {lat[1]} | {lat[2]} |")
    lines.append("\nTargets: 500 Hz in-process p99 jitter <= 1000 us and <= 1 miss / 10k; "
                 "250 Hz DDS >= 99.9 % received, p99 latency <= 2000 us.")
    text = "\n".join(lines) + "\n"
    print(text)
    out = args.results or (None if args.quick else RESULTS_PATH)
    if out is not None:
        Path(out).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
