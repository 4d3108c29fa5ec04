"""``motorbase serve``: stream a saved primitive at a fixed rate (stdout, a ROS 2 bag, or DDS).

Registered on the main app by :mod:`motorbase.cli`. The plan is made feasible first
(:func:`motorbase.runtime.plan.feasible_runner`), then :class:`motorbase.runtime.StreamLoop`
sends it and a latency / deadline summary is printed at the end (to stderr, so that
``--transport stdout`` output stays clean CSV).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

from ._cli_common import Table, _cli_errors, _vector, err_console, typer
from .errors import ParameterError

__all__ = ["serve", "register"]

_MSGTYPES = {"multi-array": "std_msgs/msg/Float64MultiArray",
             "joint-state": "sensor_msgs/msg/JointState"}


def _read_limits(path: Path | None):
    if path is None:
        return None
    from .core.limits import Limits

    try:
        data = json.loads(Path(path).read_text())
    except json.JSONDecodeError as exc:
        raise ParameterError(f"--limits {path}: not JSON ({exc.msg} at line {exc.lineno})") \
            from None
    return Limits.from_dict(data)


def _sink(transport: str, topic: str, msgtype: str, bag: Path | None, names):
    from .runtime import StdoutSink

    if transport == "stdout":
        return StdoutSink()
    if transport == "bag":
        if bag is None:
            raise ParameterError("--transport bag needs --bag DIR (a new folder)")
        from .runtime.bag import BagSink

        return BagSink(bag, topic, msgtype, names)
    if transport == "dds":
        from .runtime.dds import DDSSink

        return DDSSink(topic, msgtype, names)
    raise ParameterError(f"--transport must be stdout, bag or dds, got {transport!r}")


def print_summary(report, title: str) -> None:
    """The loop's latency / deadline summary as a table on stderr."""
    s = report.summary()
    table = Table(title=title)
    for col in ("", "p50", "p99", "max"):
        table.add_column(col, justify="right")
    for key in ("jitter_us", "latency_us", "cpu_us"):
        row = s[key]
        table.add_row(key.replace("_us", " (us)"),
                      *[("-" if row[p] is None else f"{row[p]:.0f}") for p in ("p50", "p99", "max")])
    err_console.print(table)
    err_console.print(
        f"{s['n_commands']} commands at {s['rate_hz']:g} Hz, {s['n_overruns']} deadline misses "
        f"({s['misses_per_10k']:.1f} per 10k), stop: {s['stop_reason']}"
        + (f" ({s['error']})" if s["error"] else "")
        + f", final speed {s['final_speed']:.3g}")


def serve(
    primitive: Annotated[Path, typer.Argument(help="primitive JSON written by 'motorbase fit'")],
    rate: Annotated[float, typer.Option("--rate", help="command rate (Hz)")] = 250.0,
    transport: Annotated[str, typer.Option("--transport", help="stdout | bag | dds")] = "stdout",
    topic: Annotated[str, typer.Option("--topic", help="ROS 2 topic of the commands")] =
        "/forward_position_controller/commands",
    msgtype: Annotated[str, typer.Option("--msgtype", help="multi-array | joint-state")] =
        "multi-array",
    bag: Annotated[Optional[Path], typer.Option("--bag", help="bag folder (transport bag)")] = None,
    goal: Annotated[Optional[str], typer.Option("--goal", help="new goal, e.g. 1,2")] = None,
    tau: Annotated[Optional[float], typer.Option("--tau", help="duration (s)")] = None,
    limits: Annotated[Optional[Path], typer.Option(
        "--limits", help="Limits JSON (Limits.to_dict); the plan is slowed to respect it")] = None,
    duration: Annotated[Optional[float], typer.Option(
        "--duration", help="stop after S seconds (default: the plan's end)")] = None,
    overrun: Annotated[str, typer.Option("--overrun", help="hold | skip | stop")] = "hold",
    wait: Annotated[float, typer.Option(
        "--wait", help="dds: seconds to wait for a subscriber (0: don't)")] = 0.0,
    priority: Annotated[Optional[int], typer.Option(
        "--priority", help="run the loop under SCHED_FIFO at this priority (1-99)")] = None,
) -> None:
    """Stream a primitive at a fixed rate; print the latency / deadline summary at the end."""
    with _cli_errors():
        from .primitives import load_primitive
        from .runtime import PrimitiveController, StreamLoop
        from .runtime.plan import feasible_runner

        if msgtype not in _MSGTYPES:
            raise ParameterError(f"--msgtype must be one of {sorted(_MSGTYPES)}, got {msgtype!r}")
        if not rate > 0:
            raise ParameterError(f"--rate must be > 0 Hz, got {rate}")
        prim = load_primitive(primitive)
        lim = _read_limits(limits)
        runner, plan, k = feasible_runner(prim, 1.0 / rate, lim, goal=_vector(goal, "goal"),
                                          tau=tau)
        if k > 1.0:
            err_console.print(f"the plan was slowed by {k:.3g}x to respect the limits")
        names = [f"joint_{j}" for j in range(plan.n_dims)]
        sink = _sink(transport, topic, _MSGTYPES[msgtype], bag, names)
        if wait > 0 and hasattr(sink, "wait_for_subscribers"):
            if not sink.wait_for_subscribers(1, wait):
                err_console.print(f"no subscriber on {topic} after {wait:g} s; streaming anyway")
        loop = StreamLoop(None, PrimitiveController(runner, n_steps=plan.n_steps - 1), sink,
                          rate, limits=lim, overrun=overrun, priority=priority)
        report = loop.run(duration=duration)
        print_summary(report, f"motorbase serve {primitive.name} ({transport})")
        if report.stop_reason == "limit":
            raise typer.Exit(2)


def recognize_live(db: str, index: str, live: str, rate: float, duration: float | None,
                   timeout: float, command_topic: str | None, priority: int | None) -> None:
    """``motorbase recognize --live dds:TOPIC``: recognise a partner streamed over DDS.

    Each ``std_msgs/Float64MultiArray`` on TOPIC is one frame of the partner's markers; a
    :class:`~motorbase.runtime.RecognizerController` runs at ``rate`` Hz, its retargeted arm
    command is published on ``command_topic`` when given; the run ends after ``timeout`` s
    without a frame (or ``duration`` s) and prints the match and the loop summary.
    """
    from .database import MotionStore
    from .recognition import Recognizer, RetargetStream, load_paired
    from .runtime import ListSink, RecognizerController, StreamLoop

    kind, sep, topic = live.partition(":")
    if kind != "dds" or not sep or not topic:
        raise ParameterError(f"--live must be dds:TOPIC (e.g. dds:/partner/markers), got {live!r}")
    if not rate > 0 or not timeout > 0:
        raise ParameterError(f"--rate and --timeout must be > 0, got {rate}, {timeout}")
    from .runtime.dds import DDSSink, DDSSource

    with MotionStore(db, readonly=True) as store:
        recognizer = Recognizer(load_paired(store, index))
    stream = RetargetStream(rate_hz=rate)
    stream.reset(recognizer.rest_pose)
    controller = RecognizerController(recognizer, stream)
    source = DDSSource(topic, "std_msgs/msg/Float64MultiArray", qos="reliable")
    sink = (DDSSink(command_topic, "std_msgs/msg/Float64MultiArray") if command_topic
            else ListSink())
    err_console.print(f"listening on {topic} (DDS, loopback unless configured); "
                      f"stops after {timeout:g} s without a frame")
    report = StreamLoop(source, controller, sink, rate, source_timeout=timeout,
                        priority=priority).run(duration=duration)
    last = next((m for m in reversed(controller.matches) if not m.skipped), None)
    print_summary(report, f"motorbase recognize --live {live}")
    if last is None:
        err_console.print("no frame was recognised")
        return
    labels = ", ".join(f"{k}={v}" for k, v in last.labels.items())
    started = next((m.frame for m in controller.matches if m.started), None)
    err_console.print(f"{len(controller.matches)} frames; last match: node {last.node}, "
                      f"progress {last.progress:.2f}, {labels}; partner started at frame "
                      f"{started if started is not None else '-'}")


def register(app) -> None:
    """Add ``serve`` to the main typer app."""
    app.command("serve")(serve)
