"""Ball-in-cup in MuJoCo: a cup on a planar two-slide mechanism, a ball on a string.

Extra ``sim`` (``mujoco``, imported inside the functions; its absence raises
:class:`~motorbase.errors.MissingExtraError`).

Model (own MJCF, parameters below, SI units; gravity -9.81 m/s^2 along z). The cup moves in
the vertical x-z plane on two slide joints (``cup_x``, ``cup_z``), each driven by a position
servo ``F = kp (q_ref - q) - kv q'`` (kp = 2000 N/m, kv = 60 N s/m on 0.25 kg per axis, gravity
compensated): the references are what a movement primitive commands. The cup is a
two-dimensional "U": a bottom plate and two walls, inner half width ``CUP["inner"]``, wall
height ``CUP["height"]``. The ball (radius 1.5 cm, 20 g) slides in the same plane on two
slide joints (no rotation) and hangs from the cup bottom on a string: a spatial tendon
between two sites whose length is limited to ``CUP["string"]``, so it pulls only when taut
(a rope, not a rod). Ball and cup collide (walls and bottom).

:func:`simulate_ball_in_cup` rolls out reference sequences with ``mujoco.rollout`` (the
whole open-loop sequence in C, zero-order hold of each reference over ``substeps``
physics steps) and returns cup and ball positions per sample. The ball is "in the cup"
when its centre lies between the walls and below the rim:
``|x_b - x_c| < inner - r_ball`` and ``0 < z_b - z_c < height``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from .mujoco_arms import import_mujoco

__all__ = ["CUP", "ball_in_cup_success", "ball_in_cup_xml", "simulate_ball_in_cup"]

CUP = {"inner": 0.06, "height": 0.09, "wall": 0.006, "string": 0.30, "ball_radius": 0.015,
       "timestep": 0.002}


def ball_in_cup_xml(string: float = CUP["string"], timestep: float = CUP["timestep"]) -> str:
    """MJCF of the ball-in-cup model (module docstring); ``string`` length (m)."""
    c = CUP
    inner, height, wall, r = c["inner"], c["height"], c["wall"], c["ball_radius"]
    return f"""
<mujoco model="ball_in_cup">
  <option timestep="{timestep}" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <geom contype="1" conaffinity="1" condim="3" friction="0.3" solref="0.004 1"/>
  </default>
  <worldbody>
    <body name="carriage" pos="0 0 0" gravcomp="1">
      <joint name="cup_x" type="slide" axis="1 0 0" damping="0"/>
      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>
      <body name="cup" pos="0 0 0" gravcomp="1">
        <joint name="cup_z" type="slide" axis="0 0 1" damping="0"/>
        <geom name="bottom" type="box" pos="0 0 {-wall}" size="{inner + wall} 0.03 {wall}" mass="0.1"/>
        <geom name="wall_l" type="box" pos="{-inner - wall} 0 {height / 2}"
              size="{wall} 0.03 {height / 2}" mass="0.05"/>
        <geom name="wall_r" type="box" pos="{inner + wall} 0 {height / 2}"
              size="{wall} 0.03 {height / 2}" mass="0.05"/>
        <site name="anchor" pos="0 0 {-2 * wall}" size="0.004"/>
      </body>
    </body>
    <body name="ball" pos="0 0 {-2 * wall - string}">
      <joint name="ball_x" type="slide" axis="1 0 0"/>
      <joint name="ball_z" type="slide" axis="0 0 1"/>
      <geom name="ball" type="sphere" size="{r}" mass="0.02" rgba="0.9 0.3 0.2 1"/>
      <site name="knot" pos="0 0 0" size="0.004"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="string" limited="true" range="0 {string}" width="0.001"
             solreflimit="0.004 1">
      <site site="anchor"/>
      <site site="knot"/>
    </spatial>
  </tendon>
  <actuator>
    <position name="drive_x" joint="cup_x" kp="2000" kv="60"/>
    <position name="drive_z" joint="cup_z" kp="2000" kv="60"/>
  </actuator>
</mujoco>
"""


_MODELS: dict[tuple[float, float], Any] = {}


def _model(string: float, timestep: float):
    mujoco = import_mujoco()
    key = (float(string), float(timestep))
    if key not in _MODELS:
        _MODELS[key] = mujoco.MjModel.from_xml_string(ball_in_cup_xml(string, timestep))
    return mujoco, _MODELS[key]


def simulate_ball_in_cup(references: ArrayLike, dt: float, string: float = CUP["string"],
                         timestep: float = CUP["timestep"]) -> tuple[np.ndarray, np.ndarray]:
    """Simulate cup reference sequences; return cup and ball positions.

    Parameters
    ----------
    references : array-like, shape (K, T, 2) or (T, 2)
        Cup reference positions ``(x, z)`` (m) relative to the start, one row every ``dt``
        seconds (``dt`` a multiple of the physics ``timestep``); the first row must be 0 (the
        ball hangs at rest below the cup at t = 0).
    dt : float
        Reference sampling step (s).

    Returns
    -------
    cup, ball : ndarray, shape (K, T, 2)
        Cup and ball positions ``(x, z)`` at the reference times (m).
    """
    refs = np.asarray(references, dtype=float)
    single = refs.ndim == 2
    refs = refs[None] if single else refs
    if refs.ndim != 3 or refs.shape[2] != 2 or refs.shape[1] < 2:
        raise ParameterError(f"references must have shape (K, T, 2) (cup x, z in m), got {refs.shape}")
    if not np.all(np.isfinite(refs)):
        raise ParameterError("references contain non-finite values")
    substeps = round(dt / timestep)
    if substeps < 1 or abs(substeps * timestep - dt) > 1e-9 * dt:
        raise ParameterError(f"dt = {dt} s must be a multiple of the physics step {timestep} s")
    mujoco, model = _model(string, timestep)
    from mujoco import rollout
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    k = refs.shape[0]
    controls = np.repeat(refs[:, 1:], substeps, axis=1)                 # hold each reference
    states, _ = rollout.rollout(model, data, np.tile(state0, (k, 1)), controls)
    qpos = states[:, substeps - 1::substeps, 1:1 + model.nq]           # after each dt
    qpos = np.concatenate([np.broadcast_to(state0[1:1 + model.nq], (k, 1, model.nq)), qpos],
                          axis=1)
    hang = -2 * CUP["wall"] - string
    cup = qpos[:, :, :2]
    ball = qpos[:, :, 2:4] + np.array([0.0, hang])
    return (cup[0], ball[0]) if single else (cup, ball)


def ball_in_cup_success(cup: np.ndarray, ball: np.ndarray) -> np.ndarray:
    """Whether the ball is inside the cup (module docstring), for positions (..., 2)."""
    rel = np.asarray(ball) - np.asarray(cup)
    inside_x = np.abs(rel[..., 0]) < CUP["inner"] - CUP["ball_radius"]
    inside_z = (rel[..., 1] > 0.0) & (rel[..., 1] < CUP["height"])
    return inside_x & inside_z
