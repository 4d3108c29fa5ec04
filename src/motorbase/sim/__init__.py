"""Simulated environments for coupling and learning experiments.

* :mod:`motorbase.sim.point_mass` -- fast, vectorised impedance-controlled point masses with
  unilateral spring walls/tables and a spring "box" between two arms (numpy + scipy only).
* :mod:`motorbase.sim.mujoco_arms` -- two 7-DOF KUKA LWR 4-like arms in MuJoCo (extra ``sim``;
  ``mujoco`` is imported inside its functions).
"""

from .point_mass import BoxSpring, PointMassArms, PointMassRecord, Surface

__all__ = ["PointMassArms", "PointMassRecord", "Surface", "BoxSpring"]
