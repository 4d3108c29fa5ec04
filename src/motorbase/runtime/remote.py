"""Stream to a subscriber in a second process over DDS and measure what it received.

:func:`stream_to_probe` starts :mod:`motorbase.runtime.probe` in a new process, waits until
both sides match, runs a :class:`~motorbase.runtime.StreamLoop` into a :class:`DDSSink` that
logs each send time, and pairs the sent and received messages (reliable QoS keeps their
order) into one-way latencies on the shared monotonic clock.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import MotorbaseError
from ._report import LoopReport
from .dds import DDSSink
from .loop import StreamLoop

__all__ = ["RemoteResult", "stream_to_probe"]


class _TimedSink(DDSSink):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.sent_ns: list[int] = []

    def write(self, t: float, y: np.ndarray, yd: np.ndarray) -> None:
        super().write(t, y, yd)
        self.sent_ns.append(time.perf_counter_ns())


@dataclass
class RemoteResult:
    """A run to a second process: the loop's report and what arrived there.

    ``latency_us`` pairs the i-th received message with the i-th sent one (after the
    writer returned), ``values`` (n, D) and ``stamp`` (n,) are the received messages.
    """

    report: LoopReport
    n_sent: int
    n_received: int
    latency_us: np.ndarray
    values: np.ndarray
    stamp: np.ndarray

    @property
    def received_fraction(self) -> float:
        return self.n_received / max(self.n_sent, 1)


def stream_to_probe(controller: Any, rate_hz: float, topic: str, *, limits: Any = None,
                    priority: int | None = None, duration: float | None = None,
                    timeout: float = 30.0) -> RemoteResult:
    """Run ``controller`` at ``rate_hz`` into a DDS topic read by a second process."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    proc = subprocess.Popen([sys.executable, "-m", "motorbase.runtime.probe", topic,
                             "--msgtype", "sensor_msgs/msg/JointState", "--timeout",
                             str(timeout), "--priority", str(priority or 0)], stdout=subprocess.PIPE, text=True, env=env)
    try:
        sink = _TimedSink(topic, "sensor_msgs/msg/JointState")
        if not sink.wait_for_subscribers(1, timeout):
            raise MotorbaseError(f"no subscriber matched on {topic} within {timeout} s")
        if proc.stdout.readline().strip() != "ready":
            raise MotorbaseError("the probe process did not start")
        loop = StreamLoop(None, controller, sink, rate_hz, limits=limits, priority=priority)
        report = loop.run(duration=duration)
        out, _ = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
    got = json.loads(out.strip().splitlines()[-1])
    recv = np.asarray(got["recv_ns"], dtype=np.int64)
    sent = np.asarray(sink.sent_ns, dtype=np.int64)
    n = min(recv.size, sent.size)
    return RemoteResult(report, int(sent.size), int(recv.size), (recv[:n] - sent[:n]) / 1e3,
                        np.asarray(got["values"], dtype=float), np.asarray(got["stamp"]))
