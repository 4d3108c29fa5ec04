"""Core building blocks: trajectories, phase systems, bases, exact LTI integration."""

from .basis import WIDTH_RULES, GaussianBasis, widths_from_centers
from .limit_cycle import RADIAL_LAWS, SETTLING_FACTOR, LimitCycle
from .limits import LimitCheck, Limits
from .lti import HOLDS, SpringDamperDiscretization, discretize
from .phase import ExponentialPhase, LinearPhase, SigmoidGate
from .trajectory import Trajectory
from .vonmises import DEFAULT_WIDTH_FACTOR, VonMisesBasis

__all__ = [
    "Trajectory",
    "ExponentialPhase",
    "LinearPhase",
    "SigmoidGate",
    "GaussianBasis",
    "WIDTH_RULES",
    "widths_from_centers",
    "SpringDamperDiscretization",
    "HOLDS",
    "discretize",
    "VonMisesBasis",
    "DEFAULT_WIDTH_FACTOR",
    "LimitCycle",
    "RADIAL_LAWS",
    "SETTLING_FACTOR",
    "Limits",
    "LimitCheck",
]
