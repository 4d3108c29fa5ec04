"""Step-by-step orientation DMP: :class:`QuaternionDMPRunner` (online goal and tau).

Runs the plain-float kernel :func:`~motorbase.primitives._quaternion_integrator._scalar_step`
(Ude, Nemec, Petric, Morimoto 2014, ICRA) on :class:`~motorbase.primitives.Runner`'s chunked
input schedule of the goal-chart DMP.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.coupling import resolve_coupling
from ..core.quaternion import as_unit_quaternions, quat_error
from ._base import as_positive, as_vector
from ._dmp_runner import _DMPSource
from ._quaternion_integrator import _scalar_step, chart_step_constants
from ._runner import Runner

if TYPE_CHECKING:
    from .dmp import DMP

__all__ = ["QuaternionDMPRunner"]


class QuaternionDMPRunner(Runner):
    """Step-by-step orientation DMP: ``step(coupling) -> (q (4,), omega (3,) rad/s)``.

    Reuses :class:`~motorbase.primitives.Runner`'s chunked input schedule (the chart DMP's
    forcing input) and runs :func:`_scalar_step`, the arithmetic of ``rollout``. ``goal`` and
    ``tau`` may change between steps (phase kept; a tau change keeps omega continuous).
    """

    def __init__(self, chart: DMP, q0: np.ndarray, omega0: np.ndarray, goal: np.ndarray,
                 tau: float, dt: float, unit_tol: float = 1e-3) -> None:
        self._chart, self._unit_tol = chart, unit_tol
        self._q_start, self._tau = q0.copy(), tau
        self._qt, self._gt = tuple(q0.tolist()), tuple(goal.tolist())
        self._eta = tuple((tau * omega0).tolist())
        disc = chart.discretization(tau, dt)
        e0 = quat_error(goal, q0)
        super().__init__(disc, _DMPSource(chart, -e0, np.zeros(3), tau, 1.0), -e0, tau * omega0)
        self._consts = chart_step_constants(disc, chart.alpha_z * chart.beta)
        self._c_v_t: tuple | None = None

    @property
    def y(self) -> np.ndarray:
        """Current orientation (unit quaternion [w, x, y, z]), shape (4,)."""
        return np.array(self._qt)

    @property
    def yd(self) -> np.ndarray:
        """Current angular velocity ``(eta + c_v) / tau`` (rad/s, world frame), shape (3,)."""
        eta = self._eta if self._c_v_t is None else [a + b for a, b in zip(self._eta, self._c_v_t)]
        return np.array(eta) * self._inv_tau

    @property
    def goal(self) -> np.ndarray:
        """Current goal orientation, shape (4,)."""
        return np.array(self._gt)

    @goal.setter
    def goal(self, value: ArrayLike) -> None:
        goal = as_unit_quaternions(as_vector(value, 4, "goal"), "goal", self._unit_tol)
        self._gt = tuple(goal.tolist())
        e0 = quat_error(goal, self._q_start)
        self._rebase(self._disc, _DMPSource(self._chart, -e0, np.zeros(3), self._tau, self.phase))

    @property
    def tau(self) -> float:
        """Current temporal scaling (s)."""
        return self._tau

    @tau.setter
    def tau(self, value: float) -> None:
        tau = as_positive(value, "tau")
        phase, scale = self.phase, tau / self._tau
        e0 = quat_error(self.goal, self._q_start)
        self._tau = tau
        self._eta = tuple(scale * c for c in self._eta)
        self._rebase(self._chart.discretization(tau, self.dt),
                     _DMPSource(self._chart, -e0, np.zeros(3), tau, phase), scale)

    def _rebase(self, disc, source, z_scale: float = 1.0) -> None:
        super()._rebase(disc, source, z_scale)
        self._consts = chart_step_constants(disc, self._chart.alpha_z * self._chart.beta)

    def step(self, coupling: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance one step of ``dt``; return ``(q (4,), omega (3,) rad/s)``.

        Parameters
        ----------
        coupling : None, (c_v, c_a) or CouplingTerm, optional
            Held over the step (see :meth:`QuaternionDMP.rollout`); a CouplingTerm is
            evaluated at the state before the step.
        """
        if self._j >= self._V.shape[0]:
            self._refill()
            self._v_list = self._V.tolist()
        c_v = c_a = None
        if coupling is not None:
            if callable(coupling):
                coupling = coupling(self.t, self.phase, self.y, self.yd)
            omega = self.yd
            c_v, c_a = (None if c is None else tuple(c.tolist())
                        for c in resolve_coupling(coupling, self.t, self.phase, omega, omega))
        v = self._v_list[self._j]
        self._qt, self._eta = _scalar_step(self._consts, self._qt, self._gt, self._eta,
                                           v[0], v[1], c_v, c_a)
        self._c_v_t = c_v
        self._j += 1
        self._k += 1
        return np.array(self._qt), self.yd
