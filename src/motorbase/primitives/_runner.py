"""Step-by-step execution of a primitive for control loops.

A :class:`Runner` advances the exact discrete transformation system
(:class:`~motorbase.core.SpringDamperDiscretization`) one step per call. The known input
(attractor plus forcing term) is evaluated in vectorised chunks ahead of time, so a
``step`` costs one 2x2-by-(2, D) product and an addition. ``step`` and ``rollout`` use the
same discrete matrices and the same input samples, so they agree to rounding error.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from ..core.coupling import resolve_coupling
from ..core.lti import SpringDamperDiscretization

__all__ = ["InputSource", "Runner"]

_CHUNK = 512


class InputSource(Protocol):
    """Known input of a transformation system as a function of local time (s)."""

    def inputs(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``u(t)`` and ``du/dt``, each shape ``(len(t), D)``."""
        ...

    def phase(self, t: float) -> float:
        """Phase value at local time ``t``."""
        ...


class Runner:
    """Advance a primitive one step at a time.

    Parameters
    ----------
    disc : SpringDamperDiscretization
        Discrete system for the step ``disc.dt`` and time constant ``disc.tau``.
    source : InputSource
        Input schedule; local time 0 is the runner's time ``t0``.
    y0, z0 : ndarray, shape (D,)
        Start position and scaled velocity ``z = tau * dy/dt``.
    t0 : float
        Start time (s).
    """

    def __init__(self, disc: SpringDamperDiscretization, source: InputSource,
                 y0: np.ndarray, z0: np.ndarray, t0: float = 0.0) -> None:
        self._disc = disc
        self._source = source
        self._x = np.stack([np.asarray(y0, dtype=float), np.asarray(z0, dtype=float)])
        self._ad = disc.Ad
        self._inv_tau = 1.0 / disc.tau
        self._dt = disc.dt
        self._k = 0              # steps taken since t0
        self._t0 = t0
        self._source_k0 = 0      # step index at which the current source starts
        self._chunk_start = 0    # step index (relative to source) of _V[0]
        self._V = np.empty((0, 2) + self._x.shape[1:])
        self._j = 0
        self._c_v: np.ndarray | None = None

    # --------------------------------------------------------------- state
    @property
    def t(self) -> float:
        """Current time (s)."""
        return self._t0 + self._k * self._dt

    @property
    def dt(self) -> float:
        """Step (s)."""
        return self._dt

    @property
    def y(self) -> np.ndarray:
        """Current position, shape (D,)."""
        return self._x[0].copy()

    @property
    def yd(self) -> np.ndarray:
        """Current velocity ``(z + c_v) / tau``, shape (D,)."""
        z = self._x[1] if self._c_v is None else self._x[1] + self._c_v
        return z * self._inv_tau

    @property
    def phase(self) -> float:
        """Current phase value of the primitive."""
        return float(self._source.phase((self._k - self._source_k0) * self._dt))

    @property
    def n_steps(self) -> int:
        """Steps taken so far."""
        return self._k

    # ---------------------------------------------------------------- steps
    def _refill(self) -> None:
        self._load_inputs(_CHUNK)

    def _load_inputs(self, n_steps: int) -> None:
        """Precompute the input terms of the next ``n_steps`` steps from the current source.

        :meth:`step` refills a chunk of ``_CHUNK`` steps when these run out; a subclass that
        restarts its source at every step (``PeriodicRunner.step_at``) loads one step.
        """
        k_local = self._k - self._source_k0
        t = (k_local + np.arange(n_steps + 1)) * self._dt
        if hasattr(self._source, "input_terms"):       # a source with kinks splits its steps
            self._V = self._source.input_terms(self._disc, t)
        else:
            u, du = self._source.inputs(t)
            self._V = self._disc.input_terms(u, du)
        self._chunk_start = k_local
        self._j = 0

    def step(self, coupling: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance one step of ``dt``; return the new ``(y, yd)``, each shape (D,).

        Parameters
        ----------
        coupling : None, (c_v, c_a) or CouplingTerm, optional
            Coupling held over this step (see :mod:`motorbase.core.coupling`); a
            ``CouplingTerm`` is evaluated at the state before the step.
        """
        if self._j >= self._V.shape[0]:
            self._refill()
        x = self._ad @ self._x + self._V[self._j]
        if coupling is not None:
            c_v, c_a = resolve_coupling(coupling, self.t, self.phase, self._x[0], self.yd)
            if c_v is not None:
                x += self._disc.vel_zoh[:, None] * c_v
            if c_a is not None:
                x += self._disc.acc_zoh[:, None] * c_a
            self._c_v = c_v
        else:
            self._c_v = None
        self._x = x
        self._j += 1
        self._k += 1
        if self._c_v is None:
            return x[0], x[1] * self._inv_tau
        return x[0], (x[1] + self._c_v) * self._inv_tau

    def _rebase(self, disc: SpringDamperDiscretization, source: InputSource,
                z_scale: float = 1.0) -> None:
        """Switch to a new discretisation and input source from the current time on.

        ``z_scale`` rescales ``z`` so the physical velocity is continuous (``z = tau dy/dt``).
        """
        self._x = np.stack([self._x[0], self._x[1] * z_scale])
        self._disc = disc
        self._ad = disc.Ad
        self._inv_tau = 1.0 / disc.tau
        self._source = source
        self._source_k0 = self._k
        self._V = self._V[:0]
        self._j = 0
