"""Coupling terms and their learning by iterative learning control (Gams et al. 2014, T-RO 30(4)).

* :mod:`~motorbase.coupling.terms` -- constant and phase-indexed couplings (velocity,
  velocity + acceleration, exact offset), a virtual spring between two arms, superposition.
* :mod:`~motorbase.coupling.ilc` -- :class:`ILC` with the lifted-system convergence check.
* :mod:`~motorbase.coupling.errors_sources` -- contact force, relative position, squeeze force,
  orientation errors.
* :mod:`~motorbase.coupling.plants` -- repeatable executions on simulated arms for learning.
"""

from ..core.coupling import CouplingTerm
from .errors_sources import (ContactForceError, OrientationError, RelativeOrientationError,
                             RelativePositionError, SqueezeForceError)
from .ilc import (ILC, ConvergenceReport, ILCConvergenceWarning, ILCHistory, LiftedSystem,
                  Repetition, lifted_matrix)
from .plants import CoupledArmsPlant, GoalChange, KinematicPlant
from .terms import (ConstantCoupling, PhaseCoupling, PhaseProfile, VirtualSpringCoupling,
                    coupling_response)

__all__ = ["CouplingTerm", "ConstantCoupling", "PhaseCoupling", "PhaseProfile",
           "VirtualSpringCoupling", "coupling_response", "ILC", "ConvergenceReport",
           "ILCConvergenceWarning", "ILCHistory", "LiftedSystem", "Repetition", "lifted_matrix",
           "ContactForceError", "RelativePositionError", "SqueezeForceError", "OrientationError",
           "RelativeOrientationError", "CoupledArmsPlant", "KinematicPlant", "GoalChange"]
