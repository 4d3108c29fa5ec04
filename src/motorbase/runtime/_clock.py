"""Absolute-time scheduling for fixed-rate loops.

Tick ``k`` of a loop started at ``t0`` is due at ``t0 + k P`` (``P = 1 / rate``), computed from
the start time, never from the previous wake-up, so errors do not accumulate (no drift).
Waiting sleeps with the operating system until ``spin`` before the deadline and then polls
the monotonic clock, which bounds the wake-up error by the clock read (~0.1 us) rather than
by the scheduler's timer slack (50 us - 1 ms on Linux).
"""

from __future__ import annotations

import time

__all__ = ["now_ns", "sleep_until"]

now_ns = time.perf_counter_ns


def sleep_until(deadline_ns: int, spin_ns: int = 300_000) -> int:
    """Return at (or just after) ``deadline_ns`` on :func:`time.perf_counter_ns`'s clock.

    Parameters
    ----------
    deadline_ns : int
        Absolute time (ns) to wake at.
    spin_ns : int, default 300 us
        Busy-wait for the last ``spin_ns`` before the deadline (0: sleep only).

    Returns
    -------
    int
        The clock reading at wake-up (ns); later than ``deadline_ns`` when it was already past.
    """
    while True:
        now = now_ns()
        remaining = deadline_ns - now
        if remaining <= 0:
            return now
        if remaining > spin_ns:
            time.sleep((remaining - spin_ns) * 1e-9)
