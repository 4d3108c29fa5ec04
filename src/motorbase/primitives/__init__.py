"""Movement primitives: discrete, modified (joining), Cartesian and rhythmic DMPs."""

from ._base import Primitive, load_primitive
from ._runner import Runner
from .dmp import DMP, DMPRunner, FIT_METHODS, PRESETS, SCALINGS

__all__ = ["Primitive", "load_primitive", "Runner", "DMP", "DMPRunner", "FIT_METHODS",
           "PRESETS", "SCALINGS"]
