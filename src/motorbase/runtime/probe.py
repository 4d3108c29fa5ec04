"""A DDS subscriber that records what arrives, for tests, benchmarks and the ``runtime`` scenario.

Run as ``python -m motorbase.runtime.probe TOPIC [--msgtype T] [--qos reliable] [--idle S]
[--priority P]``:
it waits until a publisher matches, prints ``ready``, then records every message with its
arrival time on the system-wide monotonic clock (``time.perf_counter_ns``, CLOCK_MONOTONIC on
Linux, shared by all processes of the machine, so arrival minus send time is the one-way
latency), and after ``--idle`` seconds without a message prints one JSON line
``{"recv_ns": [...], "stamp": [...], "values": [[...], ...]}`` and exits.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m motorbase.runtime.probe")
    parser.add_argument("topic")
    parser.add_argument("--msgtype", default="sensor_msgs/msg/JointState")
    parser.add_argument("--qos", default="reliable")
    parser.add_argument("--idle", type=float, default=1.0)
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--priority", type=int, default=0,
                        help="SCHED_FIFO priority of this process (0: normal); set before DDS "
                             "starts, so Cyclone's receive threads inherit it")
    args = parser.parse_args(argv)
    if args.priority > 0:
        import os

        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.priority))
        except (OSError, AttributeError):
            pass
    from .dds import DDSSource

    src = DDSSource(args.topic, args.msgtype, qos=args.qos)
    end = time.monotonic() + args.timeout
    while src.n_matched == 0 and time.monotonic() < end:
        time.sleep(0.002)
    print("ready", flush=True)
    recv, stamps, values = [], [], []
    last = time.monotonic()
    while time.monotonic() < end and time.monotonic() - last < args.idle:
        got = src.take()
        now = time.perf_counter_ns()
        for t, v in got:
            recv.append(now)
            stamps.append(t)
            values.append(v.tolist())
        if got:
            last = time.monotonic()
        else:
            time.sleep(0.0001)
    sys.stdout.write(json.dumps({"recv_ns": recv, "stamp": stamps, "values": values}) + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover - run as a subprocess
    raise SystemExit(main())
