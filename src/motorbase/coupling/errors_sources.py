"""Error sources for learned coupling: contact force, relative position, squeeze force, orientation.

An error source turns measurements into the ILC error ``e`` of ``m`` channels (D2.2.1 spec
sec. 5.1, variants 1-4; Gams et al. 2014, IEEE T-RO 30(4)) and maps a channel coupling
``c`` (m,) back onto the primitives' velocity-level couplings, one (D,) vector per agent
(:meth:`distribute`). The map is chosen so that ``c += L e`` with ``L > 0`` reduces ``e``:
the lifted plant from ``c`` to ``e`` has a positive DC gain.

Measurements are read from a record with arrays of shape (B, T, A, D) (batch, time, agent,
dimension): ``position``, ``contact_force`` (force of the environment on each agent),
``box_force`` (force of a held object on each agent) and ``orientation`` (B, T, A, 4) -- the
names used by :class:`motorbase.sim.PointMassRecord` and the MuJoCo scene. Desired profiles
are functions of the phase: a constant, a callable ``f(phase (T,)) -> (T, ...)``, or a
:class:`~motorbase.coupling.terms.PhaseProfile`.

Leader/follower flags ``lf = (lf_1, lf_2)`` split a two-agent correction: agent 2 gets the share
``lf_2 / (lf_1 + lf_2)`` with sign +, agent 1 the share ``lf_1 / (lf_1 + lf_2)`` with sign -
(spec 5.1 [DES]). ``lf = (0, 1)``: agent 1 leads and is never changed.
"""

from __future__ import annotations

from typing import Any, Callable, Protocol, Union

import numpy as np
from numpy.typing import ArrayLike

from ..core.quaternion import quat_conjugate, quat_error, quat_multiply
from ..errors import ParameterError
from .terms import PhaseProfile, _lf_weights

__all__ = ["ErrorSource", "ContactForceError", "RelativePositionError", "SqueezeForceError",
           "OrientationError", "RelativeOrientationError", "profile"]

Profile = Union[float, ArrayLike, Callable[[np.ndarray], np.ndarray], PhaseProfile]


class ErrorSource(Protocol):
    """What :class:`~motorbase.coupling.ILC` plants need from an error model."""

    n_channels: int
    n_agents: int
    n_dims: int

    def error(self, phase: np.ndarray, record: Any,
              desired: np.ndarray | None = None) -> np.ndarray:
        """Channel errors (B, T, m) at the phases (T,) of the record's samples.

        ``desired`` -- ``self.desired(phase)`` evaluated beforehand (plants cache it).
        """
        ...

    def distribute(self, c: np.ndarray) -> np.ndarray:
        """Per-agent velocity-level couplings (..., A, D) from channel couplings (..., m)."""
        ...


def profile(desired: Profile, width: int, name: str) -> Callable[[np.ndarray], np.ndarray]:
    """A desired profile as a function ``phase (T,) -> (T, width)`` (constants broadcast)."""
    if callable(desired):
        def fn(phase: np.ndarray) -> np.ndarray:
            out = np.asarray(desired(np.asarray(phase, dtype=float)), dtype=float)
            out = out.reshape(np.size(phase), -1)
            if out.shape[1] not in (1, width):
                raise ParameterError(f"{name} returned {out.shape[1]} columns, expected {width}")
            return np.broadcast_to(out, (np.size(phase), width))
        return fn
    value = np.asarray(desired, dtype=float).ravel()
    if value.size not in (1, width) or not np.all(np.isfinite(value)):
        raise ParameterError(f"{name} must be a finite scalar, {width} numbers or a function "
                             f"of the phase, got {desired!r}")
    return lambda phase: np.broadcast_to(value, (np.size(phase), width))


def _unit(v: ArrayLike, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    norm = float(np.linalg.norm(v)) if v.ndim == 1 else 0.0
    if norm == 0 or not np.isfinite(norm):
        raise ParameterError(f"{name} must be a non-zero finite vector, got {v!r}")
    return v / norm


def _agents(agents: ArrayLike, n_agents: int) -> tuple[int, int]:
    a, b = (int(i) for i in agents)
    if a == b or not (0 <= a < n_agents and 0 <= b < n_agents):
        raise ParameterError(f"agents must be two different indices below {n_agents}, got {agents}")
    return a, b


def _field(record: Any, name: str) -> np.ndarray:
    value = getattr(record, name, None)
    if value is None:
        raise ParameterError(f"this error source reads record.{name}, which the record lacks")
    return np.asarray(value, dtype=float)


class ContactForceError:
    """Contact-force error along a surface normal: ``e = F_d(x) - n . F`` (N), one channel.

    ``F`` is the measured force of the environment on the agent (F/T sensor), ``n`` the
    outward surface normal (e.g. ``e_z`` for a table). ``distribute(c) = -n c`` moves the
    trajectory into the surface for ``c > 0``, raising the contact force; against a surface of
    effective stiffness ``k`` the DC gain is ``k / beta_z`` (choose ``L ~ beta_z / k``, m/N).

    Parameters
    ----------
    desired : profile
        Desired normal force ``F_d(x)`` (N).
    normal : array-like, shape (D,)
    agent, n_agents : int
        Which agent touches, of how many.
    """

    n_channels = 1

    def __init__(self, desired: Profile, normal: ArrayLike = (0.0, 0.0, 1.0), agent: int = 0,
                 n_agents: int = 1) -> None:
        self.normal = _unit(normal, "normal")
        self.n_dims = self.normal.size
        self.agent, self.n_agents = int(agent), int(n_agents)
        if not 0 <= self.agent < self.n_agents:
            raise ParameterError(f"agent {agent} outside 0..{n_agents - 1}")
        self.desired = profile(desired, 1, "desired force")

    def measured(self, record: Any) -> np.ndarray:
        """Normal force ``n . F`` (N), shape (B, T)."""
        return _field(record, "contact_force")[:, :, self.agent] @ self.normal

    def error(self, phase: np.ndarray, record: Any,
              desired: np.ndarray | None = None) -> np.ndarray:
        """``F_d - n . F`` (N), shape (B, T, 1)."""
        fd = self.desired(phase) if desired is None else desired
        return (fd[:, 0] - self.measured(record))[..., None]

    def distribute(self, c: np.ndarray) -> np.ndarray:
        """``-n c`` on the touching agent, zeros elsewhere; shape (..., A, D)."""
        c = np.asarray(c, dtype=float)
        out = np.zeros(c.shape[:-1] + (self.n_agents, self.n_dims))
        out[..., self.agent, :] = -c[..., :1] * self.normal
        return out


class RelativePositionError:
    """Bimanual relative position: ``e = d_d(x) - (p_b - p_a)`` (m), D channels.

    ``distribute(c)``: agent b gets ``+w_b c``, agent a gets ``-w_a c`` (``w = lf / sum lf``),
    so the relative displacement moves by ``c / beta_z`` whatever the split (DC gain
    ``1/beta_z`` with ideal tracking; choose ``L ~ beta_z``).
    """

    def __init__(self, desired: Profile, lf: ArrayLike = (0.0, 1.0), agents: ArrayLike = (0, 1),
                 n_agents: int = 2, n_dims: int = 3) -> None:
        self.n_agents, self.n_dims = int(n_agents), int(n_dims)
        self.n_channels = self.n_dims
        self.agents = _agents(agents, self.n_agents)
        self.lf = tuple(float(v) for v in np.asarray(lf, dtype=float))
        self.weights = _lf_weights(lf)
        self.desired = profile(desired, self.n_dims, "desired displacement")

    def measured(self, record: Any) -> np.ndarray:
        """``p_b - p_a`` (m), shape (B, T, D)."""
        p = _field(record, "position")
        return p[:, :, self.agents[1]] - p[:, :, self.agents[0]]

    def error(self, phase: np.ndarray, record: Any,
              desired: np.ndarray | None = None) -> np.ndarray:
        """``d_d - (p_b - p_a)`` (m), shape (B, T, D)."""
        dd = self.desired(phase) if desired is None else desired
        return dd - self.measured(record)

    def distribute(self, c: np.ndarray) -> np.ndarray:
        """``(-w_a c, +w_b c)`` on agents (a, b); shape (..., A, D)."""
        c = np.asarray(c, dtype=float)
        out = np.zeros(c.shape[:-1] + (self.n_agents, self.n_dims))
        out[..., self.agents[0], :] = -self.weights[0] * c
        out[..., self.agents[1], :] = self.weights[1] * c
        return out


class SqueezeForceError:
    """Squeeze force on an object held by agents a and b: ``e = F_d(x) - F_sq`` (N), one channel.

    ``F_sq = a_hat . F_box,b`` is the push of the object on agent b along the grasp axis
    ``a_hat`` (from a towards b); positive when the object is compressed.
    ``distribute(c)`` moves a by ``+w_a a_hat c`` and b by ``-w_b a_hat c`` (towards each other
    for ``c > 0``).
    """

    n_channels = 1

    def __init__(self, desired: Profile, axis: ArrayLike = (0.0, 1.0, 0.0),
                 lf: ArrayLike = (1.0, 1.0), agents: ArrayLike = (0, 1), n_agents: int = 2) -> None:
        self.axis = _unit(axis, "axis")
        self.n_dims = self.axis.size
        self.n_agents = int(n_agents)
        self.agents = _agents(agents, self.n_agents)
        self.weights = _lf_weights(lf)
        self.desired = profile(desired, 1, "desired squeeze force")

    def measured(self, record: Any) -> np.ndarray:
        """Squeeze force (N), shape (B, T)."""
        return _field(record, "box_force")[:, :, self.agents[1]] @ self.axis

    def error(self, phase: np.ndarray, record: Any,
              desired: np.ndarray | None = None) -> np.ndarray:
        """``F_d - F_sq`` (N), shape (B, T, 1)."""
        fd = self.desired(phase) if desired is None else desired
        return (fd[:, 0] - self.measured(record))[..., None]

    def distribute(self, c: np.ndarray) -> np.ndarray:
        """``(+w_a a c, -w_b a c)``; shape (..., A, D)."""
        c = np.asarray(c, dtype=float)[..., :1]
        out = np.zeros(c.shape[:-1] + (self.n_agents, self.n_dims))
        out[..., self.agents[0], :] = self.weights[0] * c * self.axis
        out[..., self.agents[1], :] = -self.weights[1] * c * self.axis
        return out


class OrientationError:
    """Orientation error of a quaternion DMP: ``e = 2 log(q_d(x) * conj(q))`` (rad), 3 channels.

    The rotation vector that turns ``q`` onto ``q_d`` (world frame; spec 5.1 variant 4). A
    velocity-level coupling ``c`` (added to ``eta = tau omega``) rotates about ``c``, so
    ``distribute(c) = c`` on the agent (DC gain ``1/beta_z``; choose ``L ~ beta_z``).

    Parameters
    ----------
    desired : callable(phase (T,)) -> (T, 4), or array-like (4,)
        Desired unit quaternions ``[w, x, y, z]``.
    """

    n_channels = 3
    n_dims = 3

    def __init__(self, desired: Profile, agent: int = 0, n_agents: int = 1) -> None:
        self.agent, self.n_agents = int(agent), int(n_agents)
        self.desired = profile(desired, 4, "desired orientation")

    def error(self, phase: np.ndarray, record: Any,
              desired: np.ndarray | None = None) -> np.ndarray:
        """``2 log(q_d * conj(q))`` (rad), shape (B, T, 3)."""
        q = _field(record, "orientation")[:, :, self.agent]
        qd = self.desired(phase) if desired is None else desired
        return quat_error(np.asarray(qd)[None], q)

    def distribute(self, c: np.ndarray) -> np.ndarray:
        """``c`` on the agent; shape (..., A, 3)."""
        c = np.asarray(c, dtype=float)
        out = np.zeros(c.shape[:-1] + (self.n_agents, 3))
        out[..., self.agent, :] = c
        return out


class RelativeOrientationError:
    """Relative orientation of two agents: ``e = 2 log(r_d(x) * conj(q_b * conj(q_a)))`` (rad).

    ``q_b * conj(q_a)`` is b's orientation relative to a (world frame); to first order a
    rotation of b by ``+w_b c`` and of a by ``-w_a c`` changes it by ``c``.
    """

    n_channels = 3
    n_dims = 3

    def __init__(self, desired: Profile, lf: ArrayLike = (0.0, 1.0), agents: ArrayLike = (0, 1),
                 n_agents: int = 2) -> None:
        self.n_agents = int(n_agents)
        self.agents = _agents(agents, self.n_agents)
        self.weights = _lf_weights(lf)
        self.desired = profile(desired, 4, "desired relative orientation")

    def error(self, phase: np.ndarray, record: Any,
              desired: np.ndarray | None = None) -> np.ndarray:
        """Relative rotation-vector error (rad), shape (B, T, 3)."""
        q = _field(record, "orientation")
        rel = quat_multiply(q[:, :, self.agents[1]], quat_conjugate(q[:, :, self.agents[0]]))
        qd = self.desired(phase) if desired is None else desired
        return quat_error(np.asarray(qd)[None], rel)

    def distribute(self, c: np.ndarray) -> np.ndarray:
        """``(-w_a c, +w_b c)``; shape (..., A, 3)."""
        c = np.asarray(c, dtype=float)
        out = np.zeros(c.shape[:-1] + (self.n_agents, 3))
        out[..., self.agents[0], :] = -self.weights[0] * c
        out[..., self.agents[1], :] = self.weights[1] * c
        return out
