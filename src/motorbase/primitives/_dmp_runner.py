"""Step-by-step execution of a discrete DMP: :class:`DMPRunner`, with online goal and tau."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ._base import as_positive, as_vector
from ._runner import Runner

if TYPE_CHECKING:
    from .dmp import DMP

__all__ = ["DMPRunner"]


class _DMPSource:
    """Input schedule of a DMP from a given phase value on (local time 0 = phase ``x_start``)."""

    def __init__(self, dmp: "DMP", y0: np.ndarray, goal: np.ndarray, tau: float,
                 x_start: float) -> None:
        self.dmp, self.y0, self.goal, self.tau = dmp, y0, goal, tau
        self.t_shift = -tau * np.log(x_start) / dmp.phase_system.alpha_x

    def inputs(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u, du, _ = self.dmp._input(t + self.t_shift, self.tau, self.y0, self.goal,
                                   self.dmp.weights_)
        return u, du

    def phase(self, t: float) -> float:
        return float(self.dmp.phase_system.value(t + self.t_shift, self.tau))


class DMPRunner(Runner):
    """Step-by-step DMP execution; ``goal`` and ``tau`` may change between steps.

    A goal change takes effect from the next step (the phase is unaffected). A ``tau``
    change keeps the phase and the physical velocity continuous.
    """

    def __init__(self, dmp: "DMP", y0: np.ndarray, yd0: np.ndarray, goal: np.ndarray,
                 tau: float, dt: float) -> None:
        self._dmp = dmp
        self._y_start = y0.copy()
        self._goal = goal.copy()
        self._tau = tau
        super().__init__(dmp.discretization(tau, dt), _DMPSource(dmp, y0, goal, tau, 1.0),
                         y0, tau * yd0)

    @property
    def goal(self) -> np.ndarray:
        """Current goal, shape (D,)."""
        return self._goal.copy()

    @goal.setter
    def goal(self, value: ArrayLike) -> None:
        self._goal = as_vector(value, self._goal.size, "goal")
        self._rebase(self._disc, _DMPSource(self._dmp, self._y_start, self._goal, self._tau,
                                            self.phase))

    @property
    def tau(self) -> float:
        """Current temporal scaling (s)."""
        return self._tau

    @tau.setter
    def tau(self, value: float) -> None:
        tau = as_positive(value, "tau")
        phase = self.phase
        scale = tau / self._tau
        self._tau = tau
        self._rebase(self._dmp.discretization(tau, self.dt),
                     _DMPSource(self._dmp, self._y_start, self._goal, tau, phase), scale)
