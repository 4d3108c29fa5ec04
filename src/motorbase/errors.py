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


class ServiceError(MotorbaseError, RuntimeError):
    """An external service (e.g. a local PostgreSQL server) could not be started or reached."""
