"""Tasks as readable cost functions ``cost(t, y) -> float`` (with a vectorised ``batch``).

* :class:`ViaPointTask` -- dmpbbo's via-point task (distance + acceleration penalty);
* :class:`ObstacleTask` with :class:`Sphere` / :class:`Box` -- penetration depth + path length;
* :class:`ShapeViaPointTask` -- keep a reference path (e.g. a database-synthesized movement)
  and pass a new via-point;
* :class:`BallInCupTask` -- MuJoCo ball-in-cup (``sim`` extra), in
  :mod:`motorbase.learning.tasks.ball_in_cup`.
"""

from .ball_in_cup import BallInCupTask
from .obstacle import Box, ObstacleTask, Sphere
from .shape import ShapeViaPointTask
from .viapoint import ViaPointTask

__all__ = ["BallInCupTask", "Box", "ObstacleTask", "ShapeViaPointTask", "Sphere", "ViaPointTask"]
