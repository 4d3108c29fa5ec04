"""What a :class:`~motorbase.runtime.StreamLoop` steps once per tick.

A controller has ``n_dims`` and ``step(observation) -> (y, yd)``: the latest observation from
the loop's source (``None`` when there is no source or nothing new arrived) in, the command
(position and velocity, each shape (D,)) out, and ``start -> (y0, yd0)``, the state before the
first command. The adapters wrap what motorbase already has:

* :class:`PrimitiveController` -- a primitive's runner (``runner.step(coupling)``), optionally
  with a coupling term, e.g. the phase-indexed table an :class:`~motorbase.coupling.ILC`
  learned (``PhaseCoupling``), so an ILC-adapted movement runs online;
* :class:`RetargetController` -- a :class:`~motorbase.recognition.RetargetStream` tracking
  partner poses (joint commands);
* :class:`RecognizerController` -- a :class:`~motorbase.recognition.Recognizer` fed with the
  partner's observations, its matching robot pose retargeted to joint commands.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from ..errors import ParameterError

__all__ = ["Controller", "PrimitiveController", "ShuttleController", "RetargetController",
           "RecognizerController"]


class Controller(Protocol):
    """The controller protocol (see the module docstring)."""

    n_dims: int

    @property
    def start(self) -> tuple[np.ndarray, np.ndarray]: ...

    def step(self, observation: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]: ...


class PrimitiveController:
    """Step a primitive's runner once per tick.

    Parameters
    ----------
    runner : Runner
        From ``primitive.runner(...)``; its ``dt`` must equal the loop period.
    coupling : CouplingTerm, optional
        Passed to ``runner.step`` at every tick (e.g. an ILC-learned ``PhaseCoupling``).
    n_steps : int, optional
        Steps of the plan; defaults to the primitive's duration over ``runner.dt`` when the
        runner knows it. :attr:`done` turns True after that many steps.
    """

    def __init__(self, runner: Any, coupling: Any = None, n_steps: int | None = None) -> None:
        if not hasattr(runner, "step") or not hasattr(runner, "y"):
            raise ParameterError(f"PrimitiveController needs a primitive runner (from "
                                 f"prim.runner()), got {type(runner).__name__}")
        self.runner = runner
        self.coupling = coupling
        self.n_dims = int(np.asarray(runner.y).shape[0])
        self.n_steps = None if n_steps is None else int(n_steps)
        self._start = (np.asarray(runner.y, dtype=float), np.asarray(runner.yd, dtype=float))

    @property
    def dt(self) -> float:
        return float(self.runner.dt)

    @property
    def start(self) -> tuple[np.ndarray, np.ndarray]:
        return self._start

    @property
    def done(self) -> bool:
        return self.n_steps is not None and self.runner.n_steps >= self.n_steps

    def step(self, observation: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        y, yd = self.runner.step(self.coupling)
        return np.asarray(y, dtype=float), np.asarray(yd, dtype=float)


class ShuttleController:
    """Run a primitive there and back again, for as long as the loop runs (soak tests).

    Each leg is a fresh runner of ``primitive`` at period ``dt``: start -> goal, then back
    to the start from where the last leg ended (``y0`` = here, ``yd0`` = the velocity here),
    and so on, so positions and velocities are continuous across legs. With ``limits`` both
    directions are made feasible once, at construction
    (:func:`~motorbase.runtime.plan.feasible_runner`; the way back from where the first leg
    ends): the
    way back is a different movement -- with ``scaling="pastor"`` a moved goal shifts the
    shape instead of mirroring it -- and each leg's start is a step in acceleration,
    ``ydd(0) = (alpha_z beta_z (g - y0) + f(1)) / tau^2``, which the loop's check charges.
    Nothing is planned inside a tick (a new leg only builds a runner), so leg changes cost
    no deadline. A leg lasts ``settle`` times its (stretched) duration, so that it has come
    to rest. ``stretches`` holds the forward and the backward stretch.
    """

    def __init__(self, primitive: Any, dt: float, tau: float | None = None,
                 settle: float = 1.5, limits: Any = None) -> None:
        from .plan import feasible_runner

        self.primitive, self.dt, self.limits = primitive, float(dt), limits
        self.tau = float(primitive.tau_ if tau is None else tau)
        self.settle = float(settle)
        first, plan, k_fwd = feasible_runner(primitive, self.dt, limits, tau=self.tau)
        self._ends = (np.asarray(first.y, dtype=float), np.asarray(primitive.goal_, dtype=float))
        self.n_dims = int(self._ends[0].shape[0])
        self.stretches, self.legs = (k_fwd, k_fwd), 0
        probe = primitive.runner(dt=self.dt, tau=k_fwd * self.tau)
        for _ in range(self.leg_steps):                  # where the first leg will end
            probe.step()
        _, _, k_back = feasible_runner(primitive, self.dt, limits, goal=self._ends[0],
                                       y0=probe.y, yd0=probe.yd, tau=self.tau)
        self.stretches = (k_fwd, k_back)
        self._start = (self._ends[0].copy(), np.asarray(first.yd, dtype=float))
        self.runner, self.legs = first, 0

    @property
    def leg_steps(self) -> int:
        """Steps of the current leg."""
        return int(round(self.settle * self.stretches[self.legs % 2] * self.tau / self.dt))

    @property
    def start(self) -> tuple[np.ndarray, np.ndarray]:
        return self._start

    def step(self, observation: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        if self.runner.n_steps >= self.leg_steps:
            self.legs += 1
            back = self.legs % 2
            self.runner = self.primitive.runner(
                y0=self.runner.y, yd0=self.runner.yd, goal=self._ends[0 if back else 1],
                dt=self.dt, tau=self.stretches[back] * self.tau)
        y, yd = self.runner.step()
        return np.asarray(y, dtype=float), np.asarray(yd, dtype=float)


class RetargetController:
    """Track the latest partner pose with a :class:`~motorbase.recognition.RetargetStream`.

    Commands are the arm's joint angles ``q`` (rad) and rates ``qd`` (rad/s).
    """

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.n_dims = int(np.asarray(stream.q).shape[0])
        self._start = (np.asarray(stream.q, dtype=float).copy(), np.zeros(self.n_dims))

    @property
    def start(self) -> tuple[np.ndarray, np.ndarray]:
        return self._start

    def step(self, observation: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        if observation is not None:
            self.stream.set_target(observation)
        cmd = self.stream.step()
        return np.asarray(cmd.q, dtype=float), np.asarray(cmd.qd, dtype=float)


class RecognizerController:
    """Recognise the partner online and command the matching robot motion.

    Each new observation (the partner's pose, one frame of the recogniser's input) goes to
    ``recognizer.update``; the match's robot pose (``Match.partner_pose``) becomes the target
    of ``stream`` (a ``RetargetStream``), which is stepped every tick. Ticks without a new
    observation hold the last target. :attr:`matches` keeps every match.
    """

    def __init__(self, recognizer: Any, stream: Any) -> None:
        self.recognizer = recognizer
        self.retarget = RetargetController(stream)
        self.n_dims = self.retarget.n_dims
        self.matches: list[Any] = []

    @property
    def start(self) -> tuple[np.ndarray, np.ndarray]:
        return self.retarget.start

    def step(self, observation: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        target = None
        if observation is not None:
            match = self.recognizer.update(observation)
            self.matches.append(match)
            if not match.skipped:
                target = match.partner_pose
        return self.retarget.step(target)
