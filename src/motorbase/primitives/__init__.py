"""Movement primitives: discrete, modified (joining), Cartesian and rhythmic DMPs."""

from ._base import Primitive, load_primitive
from ._runner import Runner
from .cartesian_dmp import CartesianDMP, CartesianDMPRunner
from .dmp import DMP, DMPRunner, FIT_METHODS, PRESETS, SCALINGS
from .quaternion_dmp import (QUATERNION_FIT_METHODS, QUATERNION_PRESETS, QUATERNION_SCALINGS,
                             QuaternionDMP, QuaternionDMPRunner)

__all__ = ["Primitive", "load_primitive", "Runner", "DMP", "DMPRunner", "FIT_METHODS",
           "PRESETS", "SCALINGS", "QuaternionDMP", "QuaternionDMPRunner", "QUATERNION_FIT_METHODS",
           "QUATERNION_PRESETS", "QUATERNION_SCALINGS", "CartesianDMP", "CartesianDMPRunner"]
