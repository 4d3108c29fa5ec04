"""A primitive's plan made feasible before it is streamed.

A stream cannot be slowed down after it has started, so :func:`feasible_runner` checks the
whole plan first: the rollout at the loop's period is checked against the limits
(:meth:`motorbase.Limits.check`); when it is too fast, the primitive's time constant is
stretched uniformly, ``tau' = k tau`` with ``k = max(1, r_v, sqrt(r_a), cbrt(r_j))`` (see
:mod:`motorbase.core.limits`), and the stretched rollout is checked again (the discrete
system at a fixed period is not exactly self-similar, so ``k`` is raised by 1 % until it
passes). A workspace violation cannot be repaired by time and raises.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import Limits
from ..errors import InfeasibleMovementError, ParameterError

__all__ = ["feasible_runner"]


def feasible_runner(primitive: Any, dt: float, limits: Limits | None = None,
                    goal: ArrayLike | None = None, y0: ArrayLike | None = None,
                    tau: float | None = None, max_tries: int = 50) -> tuple[Any, Any, float]:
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
    plan = primitive.rollout(y0=y0, goal=goal, tau=tau, dt=dt)
    k = 1.0
    if limits is not None:
        check = limits.check(plan)
        if not check.in_workspace:
            raise check.error("the plan")
        tries = 0
        while not check.ok:
            k = max(k * 1.01, k * check.factor)
            plan = primitive.rollout(y0=y0, goal=goal, tau=k * tau, dt=dt)
            check = limits.check(plan)
            tries += 1
            if tries >= max_tries:
                raise InfeasibleMovementError(
                    f"the plan still breaks its limits after stretching tau by {k:.4g}x",
                    limit=check.worst() or "", factor=k)
    runner = primitive.runner(y0=y0, goal=goal, dt=dt, tau=k * tau)
    if not np.allclose(runner.y, plan.y[0]):
        raise ParameterError("runner and rollout disagree on the start; report this as a bug")
    return runner, plan, k
