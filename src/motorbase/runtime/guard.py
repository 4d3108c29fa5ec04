"""Every streamed command checked against :class:`motorbase.Limits` before it is sent.

A stream cannot be time-scaled after the fact, so the guard refuses instead: a command
``(y_k, yd_k)`` is not sent when its position leaves the workspace box, or when its velocity,
acceleration or jerk exceeds a bound by more than ``rtol``. The derivatives are those a
robot receives, over the command period ``dt``:

    v_k = max(|yd_k|, |y_k - y_{k-1}| / dt)      (commanded velocity, and the position step)
    a_k = (yd_k - yd_{k-1}) / dt,                 j_k = (a_k - a_{k-1}) / dt

The state before the first command is the robot's: at ``y0`` with velocity ``v0`` (default
at rest) and zero acceleration, so a plan that starts with a step in acceleration (a DMP
from rest does: ``ydd(0) = (alpha_z beta_z (g - y0) + f(1)) / tau^2``) is charged the jerk
``ydd(0) / dt`` of that step. Backward differences average over one period,
so they differ from a plan's exact derivatives by O(dt); ``rtol`` (default 2 %) absorbs that
for a plan that was time-scaled to sit exactly at a bound. :class:`~motorbase.runtime.
StreamLoop` stops safely from the last command that was sent. Nothing is clipped.
"""

from __future__ import annotations

import numpy as np

from ..core.limits import Limits
from ..errors import InfeasibleMovementError

__all__ = ["CommandGuard"]

_KINDS = ("velocity", "acceleration", "jerk")


class CommandGuard:
    """Check a stream of commanded positions, one at a time.

    Parameters
    ----------
    limits : Limits or None
        None checks only that commands are finite.
    dt : float
        Command period (s).
    y0 : ndarray, shape (D,)
        Position before the first command.
    v0 : ndarray, shape (D,), optional
        Velocity before the first command (default at rest).
    rtol : float, default 0.02
        Relative slack on every derivative bound (finite differences vs. exact derivatives);
        the workspace box is checked exactly.
    """

    def __init__(self, limits: Limits | None, dt: float, y0: np.ndarray,
                 rtol: float = 0.02, v0: np.ndarray | None = None) -> None:
        self.limits = limits
        self.dt = float(dt)
        self.rtol = float(rtol)
        y0 = np.asarray(y0, dtype=float)
        n = y0.shape[0]
        self._bounds = {k: (None if limits is None else limits.bound(k, n)) for k in _KINDS}
        self._speed = None if limits is None else limits.bound("speed", n)
        self._lower = None if limits is None else limits.bound("lower", n)
        self._upper = None if limits is None else limits.bound("upper", n)
        self.reset(y0, v0)

    def reset(self, y0: np.ndarray, v0: np.ndarray | None = None) -> None:
        """Restart from position ``y0`` with velocity ``v0`` (default at rest)."""
        self._y = np.asarray(y0, dtype=float).copy()
        self._v = np.zeros_like(self._y) if v0 is None else np.asarray(v0, dtype=float).copy()
        self._a = np.zeros_like(self._y)

    @property
    def position(self) -> np.ndarray:
        """Last accepted position (D,)."""
        return self._y.copy()

    @property
    def velocity(self) -> np.ndarray:
        """Commanded velocity of the last accepted command (D,)."""
        return self._v.copy()

    @property
    def acceleration(self) -> np.ndarray:
        """Finite-difference acceleration of the last accepted command (D,)."""
        return self._a.copy()

    def bound(self, kind: str) -> np.ndarray | None:
        """The bound array of ``kind`` ("velocity", "acceleration", "jerk") or None."""
        return self._bounds[kind]

    def check(self, y: np.ndarray, yd: np.ndarray, t: float) -> InfeasibleMovementError | None:
        """The violation command ``(y, yd)`` would cause at time ``t`` (s), or None (then it
        is accepted and becomes the guard's state)."""
        y = np.asarray(y, dtype=float)
        yd = np.asarray(yd, dtype=float)
        if (y.shape != self._y.shape or yd.shape != self._y.shape
                or not (np.all(np.isfinite(y)) and np.all(np.isfinite(yd)))):
            return InfeasibleMovementError(
                f"command at t = {t:.4g} s is not a finite vector of {self._y.shape[0]} values: "
                f"{np.array2string(y, precision=4)}", limit="finite", time_s=t)
        slack = 1.0 + self.rtol
        if self._lower is not None and np.any(y < self._lower):
            d = int(np.argmax(self._lower - y))
            return self._error("workspace", d, t, float(self._lower[d] - y[d]), "below lower")
        if self._upper is not None and np.any(y > self._upper):
            d = int(np.argmax(y - self._upper))
            return self._error("workspace", d, t, float(y[d] - self._upper[d]), "above upper")
        step = np.abs(y - self._y) / self.dt
        a = (yd - self._v) / self.dt
        j = (a - self._a) / self.dt
        v = np.maximum(np.abs(yd), step)
        for kind, value in zip(_KINDS, (v, a, j)):
            bound = self._bounds[kind]
            if bound is not None:
                ratio = np.abs(value) / bound
                if np.any(ratio > slack):
                    d = int(np.argmax(ratio))
                    return self._error(kind, d, t, float(ratio[d]), "")
        if self._speed is not None:
            ratio = float(np.linalg.norm(v) / self._speed[0])
            if ratio > slack:
                return self._error("speed", -1, t, ratio, "")
        self._y, self._v, self._a = y.copy(), yd.copy(), a
        return None

    def _error(self, kind: str, dim: int, t: float, amount: float,
               side: str) -> InfeasibleMovementError:
        if kind == "workspace":
            msg = (f"command at t = {t:.4g} s is {amount:.4g} {side} the workspace bound in "
                   f"dimension {dim}; not sent")
            return InfeasibleMovementError(msg, limit=kind, dim=dim, time_s=t,
                                           factor=float("inf"))
        where = "the speed (norm)" if dim == -1 else f"dimension {dim}"
        power = {"velocity": 1, "speed": 1, "acceleration": 2, "jerk": 3}[kind]
        msg = (f"command at t = {t:.4g} s exceeds the {kind} limit {amount:.4g}x in {where}; "
               f"not sent (a plan slower by {amount ** (1 / power):.4g}x would respect it)")
        return InfeasibleMovementError(msg, limit=kind, dim=dim, time_s=t,
                                       factor=amount ** (1 / power))
