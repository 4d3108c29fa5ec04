"""motorbase: a working motor memory for robots.

Learn movements from demonstrations as dynamic movement primitives, keep them in a
searchable database, and adapt them online. See the README for the quick start.
"""

from . import errors
from .core import Limits, Trajectory
from .primitives import (DMP, CartesianDMP, JoinedModifiedDMP, ModifiedDMP, PeriodicCartesianDMP,
                         QuaternionDMP, RhythmicDMP, TransientRhythmicDMP, load_primitive)
from .primitives import ProDMP, ProMP, blend_promps

__version__ = "0.1.0"

__all__ = ["Trajectory", "DMP", "ModifiedDMP", "JoinedModifiedDMP", "QuaternionDMP", "CartesianDMP",
           "RhythmicDMP", "TransientRhythmicDMP", "PeriodicCartesianDMP",
           "load_primitive", "errors", "Limits",
           "ProMP", "ProDMP", "blend_promps",
           "__version__"]
