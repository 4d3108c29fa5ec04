"""Core building blocks: trajectories, phase systems, bases, exact LTI integration."""

from .basis import WIDTH_RULES, GaussianBasis, widths_from_centers
from .lti import HOLDS, SpringDamperDiscretization
from .phase import ExponentialPhase, LinearPhase, SigmoidGate
from .trajectory import Trajectory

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
]
