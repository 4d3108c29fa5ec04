"""Tightly coupled agents: spring-coupled DMP pairs, obstacle fields, interaction learning.

Kulvicius et al. 2013 (RAS 61(12)) as summarised in D2.2.1 sec. 2.5: two point masses, each
driven by its own (modified) DMP, held together by a spring; the analytical shared fixed point
and its stability; potential-field obstacle avoidance usable by any primitive; and the
correlation-based learning of an interaction term from displacement and force.
"""

from .equilibrium import (
    PairEquilibrium,
    PairStability,
    pair_equilibrium,
    pair_jacobian,
    pair_stability,
)
from .interaction import DISPLACEMENTS, OUTPUTS, WEIGHTS, InteractionLearner, TrialRecord
from .potential_field import POTENTIALS, Box, PotentialField, Sphere
from .spring_pair import AgentPlan, ForceField, InteractionTerm, PairRollout, SpringPair, plan_gains

__all__ = [
    "DISPLACEMENTS",
    "OUTPUTS",
    "POTENTIALS",
    "WEIGHTS",
    "AgentPlan",
    "Box",
    "ForceField",
    "InteractionLearner",
    "InteractionTerm",
    "PairEquilibrium",
    "PairRollout",
    "PairStability",
    "PotentialField",
    "Sphere",
    "SpringPair",
    "TrialRecord",
    "pair_equilibrium",
    "pair_jacobian",
    "pair_stability",
    "plan_gains",
]
