"""Policy improvement from a cost: PI-BB (default), cross-entropy method, CMA-ES.

``improve(primitive, cost, method="pibb", ...)`` searches the primitive's policy parameters
(:class:`PolicyParameters`: its weights, optionally goal and tau) for a lower ``cost(t, y)``;
the tasks in :mod:`motorbase.learning.tasks` are such costs. See ``docs/learning.md``.
"""

from .executors import executor_name, map_ordered
from .improve import (CostFailureWarning, History, InfeasibleMeanWarning, evaluate_costs, improve,
                      limit_violations, rollout_samples)
from .params import ParameterBlock, PolicyParameters
from .tasks import BallInCupTask, Box, ObstacleTask, ShapeViaPointTask, Sphere, ViaPointTask
from .updaters import CMAES, METHODS, PIBB, CrossEntropy, Updater, make_updater, pibb_weights

__all__ = [
           "CMAES",
           "METHODS",
           "PIBB",
           "BallInCupTask",
           "Box",
           "CostFailureWarning",
           "CrossEntropy",
           "History",
           "InfeasibleMeanWarning",
           "ObstacleTask",
           "ParameterBlock",
           "PolicyParameters",
           "ShapeViaPointTask",
           "Sphere",
           "Updater",
           "ViaPointTask",
           "evaluate_costs",
           "executor_name",
           "improve",
           "limit_violations",
           "make_updater",
           "map_ordered",
           "pibb_weights",
           "rollout_samples",
]
