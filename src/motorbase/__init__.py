"""motorbase: a working motor memory for robots.

Learn movements from demonstrations as dynamic movement primitives, keep them in a
searchable database, and adapt them online. See the README for the quick start.
"""

from typing import TYPE_CHECKING, Any

from . import errors

if TYPE_CHECKING:  # the names below are imported on first use (PEP 562), see __getattr__
    from .core import Limits, Trajectory
    from .primitives import (DMP, CartesianDMP, JoinedModifiedDMP, ModifiedDMP,
                             PeriodicCartesianDMP, ProDMP, ProMP, QuaternionDMP, RhythmicDMP,
                             TransientRhythmicDMP, blend_promps, load_primitive)

__version__ = "0.1.0"

_LAZY = {"Trajectory": "core", "DMP": "primitives", "ModifiedDMP": "primitives",
         "JoinedModifiedDMP": "primitives", "QuaternionDMP": "primitives",
         "CartesianDMP": "primitives", "RhythmicDMP": "primitives",
         "TransientRhythmicDMP": "primitives", "PeriodicCartesianDMP": "primitives",
         "load_primitive": "primitives", "Limits": "core", "ProMP": "primitives",
         "ProDMP": "primitives", "blend_promps": "primitives"}


def __getattr__(name: str) -> Any:
    """Import the public classes on first use, so ``import motorbase`` (and the command
    line's start-up) does not pay for scipy until a primitive or trajectory is needed."""
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = ["Trajectory", "DMP", "ModifiedDMP", "JoinedModifiedDMP", "QuaternionDMP", "CartesianDMP",
           "RhythmicDMP", "TransientRhythmicDMP", "PeriodicCartesianDMP",
           "load_primitive", "errors", "Limits",
           "ProMP", "ProDMP", "blend_promps",
           "__version__"]
