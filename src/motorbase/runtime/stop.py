"""A stop that brings a commanded velocity to zero within the acceleration and jerk limits.

From position ``y0``, velocity ``v0`` and acceleration ``a0`` (per dimension) the stop's
velocity over ``T`` seconds is the cubic Hermite blend (``s = t / T``)

    v(t) = v0 (1 - 3 s^2 + 2 s^3) + a0 T (s - 2 s^2 + s^3),
    y(t) = y0 + v0 T (s - s^3 + s^4 / 2) + a0 T^2 (s^2 / 2 - 2 s^3 / 3 + s^4 / 4),

so the velocity and acceleration are continuous with the movement at ``t = 0`` and both
are zero at ``t = T``. Without ``a0`` the peaks are ``|a| = 1.5 |v0| / T`` and
``|jerk| = 6 |v0| / T^2``, which gives the first guess

    T = max_d max(1.5 |v0_d| / a_max_d, sqrt(6 |v0_d| / j_max_d));

every dimension stops together. :func:`plan_stop` then lengthens ``T`` by 25 % steps until
the finite differences of the sampled stop, checked exactly as the loop checks every command
(:class:`~motorbase.runtime.guard.CommandGuard`), respect every bound.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from .guard import CommandGuard

__all__ = ["stop_profile", "plan_stop"]

DEFAULT_STOP_S = 0.2
"""Stop time (s) when neither an acceleration nor a jerk bound is given."""


def stop_profile(y0: np.ndarray, v0: np.ndarray, a0: np.ndarray, T: float, dt: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of the stop at ``t = dt, 2 dt, ..., T``.

    Returns
    -------
    y, v : ndarray, shape (n, D)
        ``n = round(T / dt)``; the last row has ``v = 0`` exactly.
    """
    n = max(1, int(round(T / dt)))
    T = n * dt
    s = (np.arange(1, n + 1) / n)[:, None]
    y0, v0, a0 = (np.asarray(x, dtype=float)[None, :] for x in (y0, v0, a0))
    y = (y0 + v0 * T * (s - s**3 + 0.5 * s**4)
         + a0 * T**2 * (0.5 * s**2 - 2.0 * s**3 / 3.0 + 0.25 * s**4))
    v = v0 * (1.0 - 3.0 * s**2 + 2.0 * s**3) + a0 * T * (s - 2.0 * s**2 + s**3)
    v[-1] = 0.0
    # one more tick at the end position: the finite-difference velocity reaches 0 too
    return y, v


def _first_guess(v0: np.ndarray, a0: np.ndarray, guard: CommandGuard, dt: float) -> float:
    v, a = np.abs(v0), np.abs(a0)
    acc, jerk = guard.bound("acceleration"), guard.bound("jerk")
    guesses = [2 * dt]
    if acc is not None:
        guesses.append(float(np.max(1.5 * v / acc + a / acc)))
    if jerk is not None:
        guesses.append(float(np.max(np.sqrt(6.0 * v / jerk) + 4.0 * a / jerk)))
    if acc is None and jerk is None and np.any(v > 1e-9):
        guesses.append(DEFAULT_STOP_S)
    return max(guesses)


def plan_stop(guard: CommandGuard, dt: float, t: float, max_tries: int = 60
              ) -> tuple[np.ndarray, np.ndarray, bool]:
    """The stop from the guard's last accepted command, verified against its limits.

    Parameters
    ----------
    guard : CommandGuard
        Holds the last command's position, velocity and acceleration.
    dt : float
        Command period (s).
    t : float
        Time of the last command (s), for messages.

    Returns
    -------
    y, v : ndarray, shape (n, D)
        The stop's commands.
    within_limits : bool
        False only when no stop of up to ``1.25**max_tries`` times the first guess respects
        the limits (then the longest one tried is returned).
    """
    y0, v0, a0 = guard.position, guard.velocity, guard.acceleration
    T = math.ceil(_first_guess(v0, a0, guard, dt) / dt) * dt
    for _ in range(max_tries):
        y, v = stop_profile(y0, v0, a0, T, dt)
        trial = copy.deepcopy(guard)
        if all(trial.check(y[i], v[i], t + (i + 1) * dt) is None for i in range(y.shape[0])):
            return y, v, True
        T = math.ceil(1.25 * T / dt) * dt
    return y, v, False
