"""What a :class:`~motorbase.runtime.StreamLoop` run measured."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["LoopReport", "STOP_REASONS"]

STOP_REASONS = ("completed", "duration", "source-exhausted", "source-timeout", "source-error",
                "limit", "overrun", "requested", "interrupted", "controller-error")


def _percentiles(values: np.ndarray) -> dict[str, float | None]:
    if values.size == 0:
        return {"p50": None, "p99": None, "max": None}
    p50, p99 = np.percentile(values, [50, 99])
    return {"p50": float(p50), "p99": float(p99), "max": float(values.max())}


@dataclass
class LoopReport:
    """Per-tick timing and counts of one run (times in microseconds unless named otherwise).

    Attributes
    ----------
    rate_hz : float
        Command rate.
    jitter_us : ndarray, shape (n,)
        Wake-up time minus the tick's scheduled time ``t0 + k / rate`` (>= 0).
    latency_us : ndarray, shape (n,)
        Scheduled time to the command handed to the sink (jitter + compute + send).
    cpu_us : ndarray, shape (n,)
        CPU time of the tick (this thread: read, controller step, check, send).
    n_commands : int
        Commands sent, the safe stop's included.
    n_overruns : int
        Ticks whose command was sent after the tick's deadline (the next tick's start).
    n_skipped_ticks, n_held_ticks : int
        Ticks dropped (``overrun="skip"``: the plan advanced, nothing sent) or held
        (``overrun="hold"``: the plan paused, the robot kept the last command).
    n_messages, n_bad_messages : int
        Observations read, and those refused (non-finite or of the wrong size; never used).
    n_stop_commands : int
        Commands of the safe stop at the end.
    stop_reason : str
        One of :data:`STOP_REASONS`.
    error : str
        The message of the limit violation / fault that ended the run ("" otherwise).
    final_velocity : ndarray, shape (D,)
        Commanded velocity of the last command (0 after a safe stop).
    wall_s : float
        Wall-clock time of the run (s).
    realtime : bool
        The loop ran under ``SCHED_FIFO`` (``StreamLoop(priority=...)``).
    notes : list of str
        Anything the run could not do as asked (e.g. real-time scheduling refused).
    """

    rate_hz: float
    jitter_us: np.ndarray = field(default_factory=lambda: np.zeros(0))
    latency_us: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cpu_us: np.ndarray = field(default_factory=lambda: np.zeros(0))
    n_commands: int = 0
    n_overruns: int = 0
    n_skipped_ticks: int = 0
    n_held_ticks: int = 0
    n_messages: int = 0
    n_bad_messages: int = 0
    n_stop_commands: int = 0
    stop_reason: str = "completed"
    error: str = ""
    final_velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wall_s: float = 0.0
    realtime: bool = False
    notes: list[str] = field(default_factory=list)

    @property
    def n_ticks(self) -> int:
        """Ticks timed (the safe stop's included)."""
        return int(self.latency_us.size)

    @property
    def misses_per_10k(self) -> float:
        """Deadline overruns per 10,000 ticks."""
        return 1e4 * self.n_overruns / max(self.n_ticks, 1)

    def summary(self) -> dict[str, Any]:
        """Percentiles and counts, JSON-friendly."""
        return {
            "rate_hz": self.rate_hz, "n_ticks": self.n_ticks, "n_commands": self.n_commands,
            "jitter_us": _percentiles(self.jitter_us), "latency_us": _percentiles(self.latency_us),
            "cpu_us": _percentiles(self.cpu_us), "n_overruns": self.n_overruns,
            "misses_per_10k": self.misses_per_10k, "n_skipped_ticks": self.n_skipped_ticks,
            "n_held_ticks": self.n_held_ticks, "n_messages": self.n_messages,
            "n_bad_messages": self.n_bad_messages, "n_stop_commands": self.n_stop_commands,
            "stop_reason": self.stop_reason, "error": self.error,
            "final_speed": float(np.linalg.norm(self.final_velocity)), "wall_s": self.wall_s,
            "realtime": self.realtime, "notes": list(self.notes),
        }
