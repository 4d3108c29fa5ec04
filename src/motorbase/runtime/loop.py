"""A fixed-rate control loop: read an observation, step a controller, check, send.

Tick ``k`` is due at ``t0 + k P`` (``P = 1 / rate_hz``; absolute-time scheduling, no drift):
the loop wakes, reads the newest observation from the source, steps the controller with it,
checks the command against the limits (:class:`~motorbase.runtime.guard.CommandGuard`) and
hands it to the sink. Its deadline is the next tick's start. Per tick it records the wake-up
jitter, the latency from the scheduled time to the sent command, and the CPU time.

Policies (documented choices, never silent):

* **Overrun** (a command sent after its deadline): ``"hold"`` -- the missed ticks are not
  run; the robot keeps the last command and the plan pauses (the schedule is re-anchored by
  whole periods, so the plan ends that much later); ``"skip"`` -- the controller is advanced
  through the missed ticks without sending them (the plan stays on wall-clock time);
  ``"stop"`` -- stop safely at the first overrun. Every overrun is counted.
* **Bad messages** (non-finite, or of another size than the first message): refused, counted,
  never passed to the controller.
* **Source timeout** (no valid message for ``source_timeout`` s, or the source is exhausted):
  ``"stop"`` -- stop safely; ``"hold"`` -- keep stepping the controller without observations.
* **Controller errors**: a ``motorbase.errors`` exception from the controller (e.g. a next
  leg that cannot be planned within the limits) stops the loop safely
  (``stop_reason = "controller-error"``, the message in ``error``).
* **Limits**: a command that would break a bound is not sent; the loop stops safely from the
  last sent command and reports the violation (``stop_reason = "limit"``).
* **Stop**: every run ends with the stop of :func:`~motorbase.runtime.stop.plan_stop`, which
  brings the commanded velocity to zero within the acceleration and jerk bounds.
  :meth:`StreamLoop.stop` (thread-safe) and Ctrl-C request it.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from ..core.limits import Limits
from ..errors import MotorbaseError, ParameterError
from ._clock import now_ns, sleep_until
from ._report import LoopReport
from .guard import CommandGuard
from .stop import plan_stop

__all__ = ["StreamLoop", "OVERRUN_POLICIES", "TIMEOUT_POLICIES"]

OVERRUN_POLICIES = ("hold", "skip", "stop")
TIMEOUT_POLICIES = ("stop", "hold")


class StreamLoop:
    """Run ``controller`` at ``rate_hz`` between ``source`` and ``sink``.

    Parameters
    ----------
    source : object with ``read(t)`` and ``exhausted``, or None
        Observations (see :mod:`motorbase.runtime.io`); None for a plan that needs none.
    controller : Controller
        See :mod:`motorbase.runtime.controllers`.
    sink : object with ``write(t, y, yd)`` and ``close()``
        Where commands go.
    rate_hz : float
        Command rate (Hz); a primitive runner's ``dt`` must be ``1 / rate_hz``.
    limits : Limits, optional
        Checked on every command (velocity, acceleration and jerk by finite differences
        over the period, workspace box); also bounds the final stop.
    overrun : {"hold", "skip", "stop"}, default "hold"
    source_timeout : float, optional
        Seconds without a valid observation before ``on_timeout`` applies (None: never).
    on_timeout : {"stop", "hold"}, default "stop"
    spin_us : float, default 300
        Busy-wait before each deadline (see :func:`~motorbase.runtime._clock.sleep_until`).
    rtol : float, default 0.02
        Slack of the derivative checks (:class:`~motorbase.runtime.guard.CommandGuard`).
    priority : int, optional
        Run the loop thread under the real-time ``SCHED_FIFO`` policy at this priority
        (1-99; Linux, needs root or ``CAP_SYS_NICE``) for the duration of :meth:`run`. When
        the system refuses, the loop runs at normal priority and the report says so
        (``LoopReport.realtime``).
    """

    def __init__(self, source: Any, controller: Any, sink: Any, rate_hz: float,
                 limits: Limits | None = None, *, overrun: str = "hold",
                 source_timeout: float | None = None, on_timeout: str = "stop",
                 spin_us: float = 300.0, rtol: float = 0.02,
                 priority: int | None = None) -> None:
        if not (isinstance(rate_hz, (int, float)) and np.isfinite(rate_hz) and rate_hz > 0):
            raise ParameterError(f"StreamLoop: rate_hz must be a positive number, got {rate_hz!r}")
        if overrun not in OVERRUN_POLICIES:
            raise ParameterError(f"StreamLoop: overrun must be one of {OVERRUN_POLICIES}, "
                                 f"got {overrun!r}")
        if on_timeout not in TIMEOUT_POLICIES:
            raise ParameterError(f"StreamLoop: on_timeout must be one of {TIMEOUT_POLICIES}, "
                                 f"got {on_timeout!r}")
        if source_timeout is not None and not source_timeout > 0:
            raise ParameterError(f"StreamLoop: source_timeout must be > 0 s, got {source_timeout}")
        if limits is not None and not isinstance(limits, Limits):
            raise ParameterError(f"StreamLoop: limits must be a motorbase.Limits, got "
                                 f"{type(limits).__name__}")
        for name, obj, methods in (("controller", controller, ("step", "start")),
                                   ("sink", sink, ("write", "close"))):
            missing = [m for m in methods if not hasattr(obj, m)]
            if missing:
                raise ParameterError(f"StreamLoop: the {name} has no {missing}; see "
                                     "motorbase.runtime.controllers / .io for the protocol")
        if source is not None and not hasattr(source, "read"):
            raise ParameterError("StreamLoop: the source needs a read(t) method")
        self.period = 1.0 / float(rate_hz)
        runner_dt = getattr(controller, "dt", None)
        if runner_dt is not None and abs(runner_dt - self.period) > 1e-9 * self.period:
            raise ParameterError(f"StreamLoop: the controller steps dt = {runner_dt} s but the "
                                 f"loop runs at {rate_hz} Hz (period {self.period} s); make the "
                                 f"runner with dt=1/rate_hz")
        self.source, self.controller, self.sink = source, controller, sink
        self.rate_hz = float(rate_hz)
        self.limits = limits
        self.overrun, self.on_timeout = overrun, on_timeout
        self.source_timeout = source_timeout
        self.spin_ns = int(spin_us * 1e3)
        self.rtol = float(rtol)
        if priority is not None and not (isinstance(priority, int) and 1 <= priority <= 99):
            raise ParameterError(f"StreamLoop: priority must be an integer 1..99, got {priority!r}")
        self.priority = priority
        self._stop = threading.Event()
        self._obs_size: int | None = None

    def stop(self) -> None:
        """Ask the running loop to stop safely at its next tick (thread-safe)."""
        self._stop.set()

    # ------------------------------------------------------------------ helpers
    def _observe(self, t: float, report: LoopReport) -> np.ndarray | None:
        raw = self.source.read(t)
        if raw is None:
            return None
        obs = np.asarray(raw, dtype=float).reshape(-1)
        report.n_messages += 1
        if self._obs_size is None and np.all(np.isfinite(obs)):
            self._obs_size = obs.size
        if obs.size != self._obs_size or not np.all(np.isfinite(obs)):
            report.n_bad_messages += 1
            return None
        return obs

    @contextlib.contextmanager
    def _scheduling(self, report: LoopReport) -> Iterator[None]:
        if self.priority is None:
            yield
            return
        try:
            old = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            report.realtime = True
        except (OSError, AttributeError) as exc:
            report.realtime, old = False, None
            report.notes.append(f"SCHED_FIFO refused ({exc}); ran at normal priority")
        try:
            yield
        finally:
            if old is not None:
                os.sched_setscheduler(0, old[0], old[1])

    def run(self, duration: float | None = None, n_ticks: int | None = None) -> LoopReport:
        """Run until the controller is done, ``duration`` s or ``n_ticks`` ticks pass, the
        source times out or a stop is requested; then stop safely and close the sink.

        Returns
        -------
        LoopReport
        """
        report = LoopReport(rate_hz=self.rate_hz)
        with self._scheduling(report):
            return self._run(report, duration, n_ticks)

    def _run(self, report: LoopReport, duration: float | None,
             n_ticks: int | None) -> LoopReport:
        if duration is not None and not duration > 0:
            raise ParameterError(f"StreamLoop.run: duration must be > 0 s, got {duration}")
        limit_ticks = None if duration is None else int(round(duration * self.rate_hz))
        if n_ticks is not None:
            limit_ticks = int(n_ticks) if limit_ticks is None else min(limit_ticks, int(n_ticks))
        y0, v0 = self.controller.start
        guard = CommandGuard(self.limits, self.period, np.asarray(y0, dtype=float),
                             rtol=self.rtol, v0=np.asarray(v0, dtype=float))
        jitter, latency, cpu = [], [], []
        period_ns = int(round(self.period * 1e9))
        start_wall = time.perf_counter()
        t0 = now_ns() + period_ns
        k = 0                     # tick index on the plan (loop time k * P)
        slot = 0                  # tick index on the clock
        last_obs_t = 0.0
        reason = None
        try:
            while reason is None:
                if limit_ticks is not None and k >= limit_ticks:
                    reason = "duration"
                    break
                if getattr(self.controller, "done", False):
                    reason = "completed"
                    break
                if self._stop.is_set():
                    reason = "requested"
                    break
                scheduled = t0 + slot * period_ns
                wake = sleep_until(scheduled, self.spin_ns)
                cpu0 = time.thread_time_ns()
                t = k * self.period
                obs = None
                if self.source is not None:
                    try:
                        obs = self._observe(t, report)
                    except Exception as exc:  # a transport fault: stop safely, say why
                        reason, report.error = "source-error", f"{type(exc).__name__}: {exc}"
                        break
                    if obs is not None:
                        last_obs_t = t
                    elif self.on_timeout == "stop":
                        if getattr(self.source, "exhausted", False):
                            reason = "source-exhausted"
                            break
                        if self.source_timeout is not None and t - last_obs_t > self.source_timeout:
                            reason = "source-timeout"
                            break
                try:
                    y, yd = self.controller.step(obs)
                except MotorbaseError as exc:   # e.g. a next leg that cannot be planned
                    reason, report.error = "controller-error", f"{type(exc).__name__}: {exc}"
                    break
                violation = guard.check(y, yd, t + self.period)
                if violation is not None:
                    reason, report.error = "limit", str(violation)
                    break
                self.sink.write(t + self.period, y, yd)
                done = now_ns()
                report.n_commands += 1
                jitter.append(wake - scheduled)
                latency.append(done - scheduled)
                cpu.append(time.thread_time_ns() - cpu0)
                k += 1
                slot += 1
                late = done - (t0 + slot * period_ns)
                if late > 0:
                    report.n_overruns += 1
                    missed = late // period_ns + 1 if late >= period_ns else 0
                    if self.overrun == "stop":
                        reason = "overrun"
                        report.error = f"tick {k - 1} sent {late / 1e3:.0f} us after its deadline"
                        break
                    if missed and self.overrun == "skip":
                        for _ in range(int(missed)):
                            y, yd = self.controller.step(None)
                            violation = guard.check(y, yd, k * self.period + self.period)
                            if violation is not None:
                                reason, report.error = "limit", str(violation)
                                break
                            k += 1
                        report.n_skipped_ticks += int(missed)
                        slot += int(missed)
                    elif missed:
                        report.n_held_ticks += int(missed)
                        slot += int(missed)
        except KeyboardInterrupt:
            reason = "interrupted"
        report.stop_reason = reason or "completed"
        self._safe_stop(guard, k, slot, t0, period_ns, report, jitter, latency, cpu)
        report.jitter_us = np.asarray(jitter, dtype=float) / 1e3
        report.latency_us = np.asarray(latency, dtype=float) / 1e3
        report.cpu_us = np.asarray(cpu, dtype=float) / 1e3
        report.wall_s = time.perf_counter() - start_wall
        return report

    def _safe_stop(self, guard: CommandGuard, k: int, slot: int, t0: int, period_ns: int,
                   report: LoopReport, jitter: list, latency: list, cpu: list) -> None:
        t_last = k * self.period
        ys, vs, ok = plan_stop(guard, self.period, t_last)
        if not ok:
            report.error = (report.error + "; " if report.error else "") + \
                "no stop within the acceleration/jerk limits was found; the longest was sent"
        try:
            for i in range(ys.shape[0]):
                scheduled = t0 + (slot + i) * period_ns
                wake = sleep_until(scheduled, self.spin_ns)
                cpu0 = time.thread_time_ns()
                guard.check(ys[i], vs[i], t_last + (i + 1) * self.period)
                self.sink.write(t_last + (i + 1) * self.period, ys[i], vs[i])
                done = now_ns()
                jitter.append(wake - scheduled)
                latency.append(done - scheduled)
                cpu.append(time.thread_time_ns() - cpu0)
                report.n_commands += 1
                report.n_stop_commands += 1
        finally:
            report.final_velocity = guard.velocity
            self.sink.close()


