"""Real-time execution: a fixed-rate stream loop and its transports.

:class:`StreamLoop` steps a controller (a primitive's runner, a recogniser, a retargeting
stream) at a fixed rate between a source of observations and a sink of commands, enforces
:class:`motorbase.Limits` on every command and always ends with a stop within the limits.
Transports: in-process fakes (:mod:`.io`), ROS 2 bags through rosbags (:mod:`.bag`) and DDS
through Cyclone DDS with ROS 2 topic and type names (:mod:`.dds`, extra ``dds``).
"""

from ._report import STOP_REASONS, LoopReport
from .controllers import (Controller, PrimitiveController, RecognizerController,
                          RetargetController, ShuttleController)
from .guard import CommandGuard
from .io import ArraySource, ListSink, QueueSource, StdoutSink
from .loop import OVERRUN_POLICIES, TIMEOUT_POLICIES, StreamLoop
from .stop import plan_stop, stop_profile

__all__ = ["StreamLoop", "LoopReport", "STOP_REASONS", "OVERRUN_POLICIES", "TIMEOUT_POLICIES",
           "Controller", "PrimitiveController", "ShuttleController", "RecognizerController", "RetargetController",
           "CommandGuard", "ArraySource", "QueueSource", "ListSink", "StdoutSink", "plan_stop",
           "stop_profile"]
