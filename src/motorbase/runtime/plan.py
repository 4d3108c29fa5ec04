"""A primitive's plan made feasible before it is streamed.

A stream cannot be slowed down after it has started, so :func:`feasible_runner` checks the
whole plan first, exactly as the loop will check its commands: the rollout at the loop's
period goes through a :class:`~motorbase.runtime.guard.CommandGuard` that starts from the
plan's start state with zero acceleration (so the step in acceleration a DMP makes at its
start is charged as jerk ``ydd(0) / dt``), and through :meth:`motorbase.Limits.check` (central
differences); both must pass. When a bound is broken the primitive's time
constant is stretched uniformly, ``tau' = k tau`` with the stretch the violation asks for
(``r``, ``sqrt(r)``, ``cbrt(r)`` for velocity, acceleration and jerk; see
:mod:`motorbase.core.limits`), at least 1 %, and the plan is checked again. A workspace
violation cannot be repaired by time and raises.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits
from ..errors import InfeasibleMovementError, ParameterError
from .guard import CommandGuard

__all__ = ["feasible_runner"]


def _first_violation(plan: Any, limits: Limits, dt: float) -> InfeasibleMovementError | None:
    guard = CommandGuard(limits, dt, plan.y[0], v0=plan.yd[0])
    for i in range(1, plan.n_steps):
        violation = guard.check(plan.y[i], plan.yd[i], float(plan.t[i]))
        if violation is not None:
            return violation
    return None


def feasible_runner(primitive: Any, dt: float, limits: Limits | None = None,
                    goal: ArrayLike | None = None, y0: ArrayLike | None = None,
                    tau: float | None = None, max_tries: int = 50,
                    yd0: ArrayLike | None = None) -> tuple[Any, Any, float]:
    """``(runner, plan, k)``: a runner whose whole plan respects ``limits``.

    Parameters
    ----------
    primitive : a fitted discrete primitive (DMP, ModifiedDMP, ...)
        With ``rollout(y0=, goal=, tau=, dt=)``, ``runner(...)`` and ``tau_``.
    dt : float
        Command period (s).
    limits : Limits, optional
    goal, y0 : array-like, shape (D,), optional
    tau : float, optional
        Requested time constant (s); default the primitive's.
    yd0 : array-like, shape (D,), optional
        Start velocity (units/s); default the primitive's (scaled by the stretch).

    Returns
    -------
    runner
        ``primitive.runner(y0=, goal=, dt=, tau=k tau)``.
    plan : Trajectory
        Its rollout (the commands the loop will send, sample 0 being the start).
    k : float
        The stretch applied (1 when the plan was feasible as asked).

    Raises
    ------
    InfeasibleMovementError
        When the plan leaves the workspace box.
    """
    if not hasattr(primitive, "runner") or not hasattr(primitive, "tau_"):
        raise ParameterError(f"streaming needs a fitted discrete primitive with runner() and "
                             f"tau_, got {type(primitive).__name__}")
    tau = float(primitive.tau_ if tau is None else tau)
    plan = primitive.rollout(y0=y0, yd0=yd0, goal=goal, tau=tau, dt=dt)
    k = 1.0
    if limits is not None:
        check = limits.check(plan)
        if not check.in_workspace:
            raise check.error("the plan")
        for _ in range(max_tries):
            check = limits.check(plan)
            violation = _first_violation(plan, limits, dt)
            if violation is None and check.ok:
                break
            if violation is not None and violation.limit == "workspace":
                raise violation
            need = max(check.factor, 1.0 if violation is None else float(violation.factor or 1))
            k *= max(1.01, need)
            plan = primitive.rollout(y0=y0, yd0=yd0, goal=goal, tau=k * tau, dt=dt)
        else:
            raise InfeasibleMovementError(
                f"the plan still breaks its limits after stretching tau by {k:.4g}x",
                limit=violation.limit if violation is not None else (check.worst() or ""),
                factor=k)
    runner = primitive.runner(y0=y0, yd0=yd0, goal=goal, dt=dt, tau=k * tau)
    if not np.allclose(runner.y, plan.y[0]):
        raise ParameterError("runner and rollout disagree on the start; report this as a bug")
    return runner, plan, k
