"""Exception types of motorbase.

Every error raised on bad input is one of these, so callers can catch
``motorbase.errors.MotorbaseError`` and know the library said no on purpose.
Each message says what was wrong, where, and what would be right.
"""

from __future__ import annotations

__all__ = [
    "MotorbaseError",
    "TrajectoryError",
    "ParameterError",
    "NotFittedError",
    "SerializationError",
    "MissingExtraError",
    "DatasetError",
    "InfeasibleMovementError",
    "ServiceError",
]


class MotorbaseError(Exception):
    """Base class of every error raised by motorbase on purpose."""


class TrajectoryError(MotorbaseError, ValueError):
    """A demonstration or trajectory is malformed (shape, NaN/inf, time order, too short)."""


class ParameterError(MotorbaseError, ValueError):
    """A hyper-parameter or call argument is out of its valid range or has the wrong shape."""


class NotFittedError(MotorbaseError, RuntimeError):
    """A primitive was used before ``fit`` (or ``from_dict``) gave it learned parameters."""


class SerializationError(MotorbaseError, ValueError):
    """A saved file is unreadable, of an unknown format or version, or inconsistent."""


class DatasetError(MotorbaseError, RuntimeError):
    """A bundled or imported data set could not be read."""


class MissingExtraError(MotorbaseError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""

    def __init__(self, package: str, extra: str, purpose: str = "") -> None:
        what = f" for {purpose}" if purpose else ""
        super().__init__(
            f"the optional package {package!r} is needed{what}; "
            f"install it with: pip install 'motorbase[{extra}]'"
        )
        self.package = package
        self.extra = extra


class InfeasibleMovementError(MotorbaseError, ValueError):
    """A movement would break a :class:`motorbase.Limits` bound and cannot (or may not) be
    time-scaled to respect it.

    Attributes
    ----------
    limit : str
        ``"velocity"``, ``"speed"``, ``"acceleration"``, ``"jerk"`` or ``"workspace"``.
    dim : int or None
        The dimension of the worst violation (``-1`` for the speed norm).
    time_s : float or None
        When it happens, seconds from the movement's start time.
    factor : float or None
        The time stretch that would repair it (``inf`` for a workspace violation).
    """

    def __init__(self, message: str, limit: str = "", dim: int | None = None,
                 time_s: float | None = None, factor: float | None = None) -> None:
        super().__init__(message)
        self.limit = limit
        self.dim = dim
        self.time_s = time_s
        self.factor = factor
class ServiceError(MotorbaseError, RuntimeError):
    """An external service (e.g. a local PostgreSQL server) could not be started or reached."""
