"""Retarget the retrieved partner pose to a robot arm and stream it at a controller's rate.

Spec §3.2 step 6: smooth the retrieved receiver pose (first-order low-pass), retarget it to
the robot by inverse kinematics on the hand position, send it to the controller.

**Arm model** (:class:`ArmModel`, metres and radians, in the receiver frame: ``x`` towards
the passer, ``y`` left, ``z`` up; the robot's shoulder at ``base``). Four revolute joints
and two links, zero pose = arm straight forward along ``+x``::

    q1 shoulder yaw    about z            R1 = Rz(q1)
    q2 shoulder pitch  about y (down > 0) R2 = Ry(q2)
    q3 upper-arm roll  about x            R3 = Rx(q3)
    q4 elbow flexion   about -y (up > 0)  R4 = Ry(-q4)

    elbow = base + R1 R2 (l1 e_x),    hand = elbow + R1 R2 R3 R4 (l2 e_x)

with ``l1 = 0.30``, ``l2 = 0.32`` by default. The hand position (3) has four joints, one
redundant (the elbow may swivel); a wrist-roll joint and a parallel gripper (aperture, m)
take the hand configuration directly. The position Jacobian is the geometric one,
``J_i = a_i x (hand - o_i)`` with joint axes ``a1 = e_z, a2 = R1 e_y, a3 = R1 R2 e_x,
a4 = -R1 R2 R3 e_y`` and joint origins ``o1 = o2 = o3 = base``, ``o4 = elbow``. With the
upper arm hanging (``q2 = pi/2``) a positive elbow flexion brings the forearm forward.

**IK** (:meth:`ArmModel.ik_step`): damped least squares (Wampler 1986; Nakamura & Hanafusa
1986), ``dq = J^T (J J^T + lambda^2 I)^-1 e`` for the position error ``e`` (clamped to
5 cm per step), plus a posture term
``(I - J^+ J) k (q_rest - q)`` in the null space of the hand position (``J^+`` the
Moore-Penrose inverse) [DES], clipped to the joint limits.

**Stream** (:class:`RetargetStream`): each controller tick (rate ``rate_hz``) low-pass filters
the latest target, ``y_{k+1} = a y_k + (1 - a) u_k`` with ``a = exp(-dt / tau)`` (the exact
zero-order-hold discretisation of ``tau y' = u - y``), runs ``iterations`` DLS steps from the
previous joint angles and limits every joint's speed to ``max_joint_speed``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..core.validation import as_float, as_int
from ..errors import ParameterError

__all__ = ["ArmModel", "RetargetStream", "RobotCommand", "RobotTrajectory", "low_pass_gain"]


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def low_pass_gain(dt: float, tau: float) -> float:
    """``1 - exp(-dt / tau)``: the exact ZOH step of ``tau y' = u - y`` (1 when tau = 0)."""
    return 1.0 if tau <= 0 else float(-np.expm1(-dt / tau))


@dataclass(frozen=True)
class ArmModel:
    """The 4-DoF arm of the module docstring (+ wrist roll and gripper, commanded directly).

    Attributes
    ----------
    upper, fore : float
        Link lengths l1, l2 (m).
    base : ndarray, shape (3,)
        Shoulder position in the receiver frame (m).
    lower, upper_limit : ndarray, shape (4,)
        Joint limits (rad).
    rest : ndarray, shape (4,)
        Rest posture (arm hanging, elbow slightly bent), the posture-term target.
    gripper_max : float
        Largest gripper aperture (m).
    """

    upper: float = 0.30
    fore: float = 0.32
    base: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lower: np.ndarray = field(default_factory=lambda: np.array([-1.6, -1.6, -2.6, 0.0]))
    upper_limit: np.ndarray = field(default_factory=lambda: np.array([1.6, 2.4, 2.6, 2.6]))
    rest: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.3, 0.0, 0.3]))
    gripper_max: float = 0.15

    def __post_init__(self) -> None:
        for name in ("upper", "fore", "gripper_max"):
            value = as_float(getattr(self, name), name)
            if not 0.0 < value < np.inf:
                raise ParameterError(f"{name} must be a positive finite length (m), got {value:g}")
        for name, size in (("base", 3), ("lower", 4), ("upper_limit", 4), ("rest", 4)):
            try:
                arr = np.asarray(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                arr = np.array([np.nan])
            if arr.shape != (size,) or not np.all(np.isfinite(arr)):
                raise ParameterError(f"{name} must be {size} finite numbers, got "
                                     f"{getattr(self, name)!r:.60}")
            object.__setattr__(self, name, arr)
        if np.any(self.lower > self.upper_limit):
            raise ParameterError(f"joint limits must satisfy lower <= upper_limit, got "
                                 f"{self.lower} and {self.upper_limit}")

    @property
    def reach(self) -> float:
        """``l1 + l2`` (m)."""
        return self.upper + self.fore

    def forward(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(elbow, hand)`` positions (3,) of joint angles ``q`` (4,)."""
        q = np.asarray(q, dtype=float)
        r12 = _rot(2, q[0]) @ _rot(1, q[1])
        elbow = self.base + r12[:, 0] * self.upper
        hand = elbow + (r12 @ _rot(0, q[2]) @ _rot(1, -q[3]))[:, 0] * self.fore
        return elbow, hand

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """Position Jacobian ``d hand / d q`` (3, 4), geometric form (module docstring)."""
        q = np.asarray(q, dtype=float)
        r1 = _rot(2, q[0])
        r12 = r1 @ _rot(1, q[1])
        r123 = r12 @ _rot(0, q[2])
        elbow = self.base + r12[:, 0] * self.upper
        hand = elbow + (r123 @ _rot(1, -q[3]))[:, 0] * self.fore
        axes = (np.array([0.0, 0.0, 1.0]), r1[:, 1], r12[:, 0], -r123[:, 1])
        origins = (self.base, self.base, self.base, elbow)
        return np.stack([np.cross(a, hand - o) for a, o in zip(axes, origins)], axis=1)

    def ik_step(self, q: ArrayLike, target: ArrayLike, damping: float = 0.05,
                posture_gain: float = 0.05, max_error: float = 0.05) -> np.ndarray:
        """One damped-least-squares step towards ``target`` (3,); returns new ``q`` (4,).

        ``dq = J^T (J J^T + lambda^2 I)^-1 e + (I - J^+ J) k (q_rest - q)``, clipped to the
        joint limits (Wampler 1986, eq. 7; the posture term moves only the elbow swivel).
        The error is clamped to ``|e| <= max_error`` m first (Buss & Kim 2005), so far or
        unreachable targets are approached in steady steps instead of oscillating.
        """
        q = np.asarray(q, dtype=float)
        _, hand = self.forward(q)
        jac = self.jacobian(q)
        pinv = jac.T @ np.linalg.inv(jac @ jac.T + damping**2 * np.eye(3))
        err = np.asarray(target, dtype=float) - hand
        norm = float(np.linalg.norm(err))
        if norm > max_error:
            err *= max_error / norm
        dq = pinv @ err
        dq += (np.eye(4) - np.linalg.pinv(jac, rcond=1e-6) @ jac) @ (posture_gain * (self.rest - q))
        return np.clip(q + dq, self.lower, self.upper_limit)

    def solve(self, target: ArrayLike, q0: ArrayLike | None = None, iterations: int = 100,
              damping: float = 0.05, tol: float = 1e-6) -> np.ndarray:
        """Iterate :meth:`ik_step` from ``q0`` (default the rest posture) until the hand is
        within ``tol`` m of ``target`` or ``iterations`` steps have run."""
        q = self.rest.copy() if q0 is None else np.asarray(q0, dtype=float).copy()
        target = np.asarray(target, dtype=float)
        for _ in range(int(iterations)):
            if np.linalg.norm(self.forward(q)[1] - target) < tol:
                break
            q = self.ik_step(q, target, damping)
        return q


@dataclass(frozen=True)
class RobotCommand:
    """One controller tick: time ``t`` (s), joints ``q`` (4,) rad and ``qd`` (4,) rad/s,
    ``wrist_roll`` (rad), gripper ``aperture`` (m), the resulting ``hand`` (3,) and the
    filtered ``target`` (3,) it tracks (m)."""

    t: float
    q: np.ndarray
    qd: np.ndarray
    wrist_roll: float
    aperture: float
    hand: np.ndarray
    target: np.ndarray


@dataclass(frozen=True)
class RobotTrajectory:
    """A streamed run: ``t`` (T,), ``q``, ``qd`` (T, 4), ``wrist_roll``, ``aperture`` (T,),
    ``hand``, ``target`` (T, 3); sampled at the controller rate."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    wrist_roll: np.ndarray
    aperture: np.ndarray
    hand: np.ndarray
    target: np.ndarray


class RetargetStream:
    """Turn partner poses (at the recognizer's rate) into arm commands at the controller's.

    Parameters
    ----------
    arm : ArmModel, optional
    rate_hz : float, default 500.0
        Controller rate.
    tau : float, default 0.05
        Low-pass time constant (s) on hand target and hand configuration (0: no filter).
    max_joint_speed : float, default 3.0
        Joint speed limit (rad/s).
    iterations : int, default 2
        DLS steps per tick.
    damping : float, default 0.05
        ``lambda`` (m).
    hand_columns : sequence of int, default (0, 1, 2)
        Partner-pose columns of the hand position.
    config_columns : sequence of int, default (6, 7)
        Partner-pose columns of (aperture, wrist roll); empty -> gripper and roll held.
    position_scale : float, default 1.0
        Human hand position -> robot target, ``base + scale (p - human_shoulder)``.
    """

    def __init__(self, arm: ArmModel | None = None, *, rate_hz: float = 500.0,
                 tau: float = 0.05, max_joint_speed: float = 3.0, iterations: int = 2,
                 damping: float = 0.05, hand_columns: Sequence[int] = (0, 1, 2),
                 config_columns: Sequence[int] = (6, 7), position_scale: float = 1.0) -> None:
        if arm is not None and not isinstance(arm, ArmModel):
            raise ParameterError(f"arm must be an ArmModel or None, got {type(arm).__name__}")
        rate_hz, tau, max_joint_speed, damping, position_scale = (
            as_float(v, n) for v, n in ((rate_hz, "rate_hz"), (tau, "tau"),
                                        (max_joint_speed, "max_joint_speed"),
                                        (damping, "damping"), (position_scale, "position_scale")))
        iterations = as_int(iterations, "iterations", 1)
        for name, cols in (("hand_columns", hand_columns), ("config_columns", config_columns)):
            if isinstance(cols, (str, bytes)) or np.ndim(cols) != 1 or not all(
                    isinstance(c, (int, np.integer)) and not isinstance(c, bool) for c in cols):
                raise ParameterError(f"{name} must be a sequence of column indices, got "
                                     f"{cols!r:.60}")
        if not (0 < rate_hz < np.inf and 0 <= tau < np.inf and 0 < max_joint_speed < np.inf
                and 0 < damping < np.inf and 0 < position_scale < np.inf):
            raise ParameterError(
                f"need rate_hz > 0, tau >= 0, max_joint_speed > 0, iterations >= 1, damping "
                f"> 0, position_scale > 0; got {rate_hz}, {tau}, {max_joint_speed}, "
                f"{iterations}, {damping}, {position_scale}")
        if len(hand_columns) != 3 or len(config_columns) not in (0, 1, 2):
            raise ParameterError(f"hand_columns must name 3 columns and config_columns 0-2, got "
                                 f"{list(hand_columns)}, {list(config_columns)}")
        self.arm = arm or ArmModel()
        self.dt = 1.0 / float(rate_hz)
        self.gain = low_pass_gain(self.dt, float(tau))
        self.max_step = float(max_joint_speed) * self.dt
        self.iterations, self.damping = int(iterations), float(damping)
        self.hand_columns, self.config_columns = list(hand_columns), list(config_columns)
        self.scale = float(position_scale)
        self.reset()

    def reset(self, pose: ArrayLike | None = None) -> None:
        """Start at the rest posture (or solved for ``pose``'s hand) with the filter at it."""
        self.t = 0.0
        self._target: np.ndarray | None = None
        self.q = self.arm.rest.copy()
        self._filtered = self.arm.forward(self.q)[1]
        self._config = np.array([0.0, 0.0])
        if pose is not None:
            self.set_target(pose)
            self._filtered = self._target[:3].copy()
            self._config = self._target[3:].copy()
            self.q = self.arm.solve(self._filtered, self.q)

    def _map(self, pose: ArrayLike) -> np.ndarray:
        p = np.asarray(pose, dtype=float).reshape(-1)
        need = max(self.hand_columns + self.config_columns) + 1
        if p.size < need or not np.all(np.isfinite(p)):
            raise ParameterError(f"a partner pose must be finite with at least {need} values, "
                                 f"got {p.size}: {p[:8]}")
        hand = self.arm.base + self.scale * p[self.hand_columns]
        config = np.array([p[c] for c in self.config_columns] + [0.0] * (2 - len(self.config_columns)))
        if len(self.config_columns) < 2 and self._target is not None:
            config[len(self.config_columns):] = self._target[3 + len(self.config_columns):]
        return np.concatenate([hand, config])

    def set_target(self, pose: ArrayLike) -> None:
        """The latest partner pose (D_r,) to track (held until the next one)."""
        self._target = self._map(pose)

    def step(self) -> RobotCommand:
        """One controller tick (see the class docstring)."""
        if self._target is None:
            self._target = np.concatenate([self._filtered, self._config])
        self._filtered = self._filtered + self.gain * (self._target[:3] - self._filtered)
        self._config = self._config + self.gain * (self._target[3:] - self._config)
        q = self.q
        for _ in range(self.iterations):
            q = self.arm.ik_step(q, self._filtered, self.damping)
        q = self.q + np.clip(q - self.q, -self.max_step, self.max_step)
        qd = (q - self.q) / self.dt
        self.q, self.t = q, self.t + self.dt
        aperture = float(np.clip(self._config[0], 0.0, self.arm.gripper_max))
        return RobotCommand(self.t, q, qd, float(self._config[1]), aperture,
                            self.arm.forward(q)[1], self._filtered.copy())

    def run(self, poses: ArrayLike, input_dt: float) -> RobotTrajectory:
        """Stream partner poses (T, D_r) sampled every ``input_dt`` s; returns every tick.

        Pose ``k`` becomes the target at ``t = k input_dt`` and is held until the next one
        (causal: a tick never sees a later pose). Starts from :meth:`reset` at the first pose.
        """
        poses = np.asarray(poses, dtype=float)
        if poses.ndim != 2 or poses.shape[0] < 1 or not input_dt > 0:
            raise ParameterError(f"poses must have shape (T, D_r) and input_dt > 0, got "
                                 f"{poses.shape}, {input_dt}")
        self.reset(poses[0])
        n_ticks = round(poses.shape[0] * input_dt / self.dt)
        out = []
        for tick in range(n_ticks):
            k = min(int((tick * self.dt + 1e-9) // input_dt), poses.shape[0] - 1)
            self.set_target(poses[k])
            out.append(self.step())
        return RobotTrajectory(np.array([c.t for c in out]), np.array([c.q for c in out]),
                               np.array([c.qd for c in out]),
                               np.array([c.wrist_roll for c in out]),
                               np.array([c.aperture for c in out]),
                               np.array([c.hand for c in out]), np.array([c.target for c in out]))
