"""Thin adapters around peer DMP libraries, used by ``bench_dmp.py``.

Every adapter is built from the same numpy inputs -- ``t`` of shape ``(T,)``,
``Y`` of shape ``(T, D)`` and ``n_basis`` -- and exposes the same four
methods, so the benchmark's timing loops are identical for every library:

``fit()``
    Build the library's DMP object and learn it from the demonstration.
``rollout()``
    Open-loop reproduction with the library's own rollout API; returns the
    positions at the ``T`` demonstration samples, shape ``(T, D)``.
``reset()``
    Untimed setup before a sequence of ``step()`` calls.
``step()``
    Exactly one call of the library's own per-step API; returns the position.

Peers covered (versions pinned in the ``bench`` extra):

* movement_primitives 0.9.1 (``movement_primitives.dmp.DMP``)
* pydmps 0.2 (``pydmps.DMPs_discrete``)
"""

from __future__ import annotations

import numpy as np


class _Adapter:
    """Common state of all adapters: the demonstration and the basis count."""

    name = "adapter"

    def __init__(self, t: np.ndarray, Y: np.ndarray, n_basis: int) -> None:
        t = np.asarray(t, dtype=float)
        Y = np.asarray(Y, dtype=float)
        if t.ndim != 1 or Y.ndim != 2 or Y.shape[0] != t.shape[0]:
            raise ValueError(f"need t (T,) and Y (T, D), got {t.shape} and {Y.shape}")
        self.t = t
        self.Y = Y
        self.n_basis = int(n_basis)
        self.n_steps, self.n_dims = Y.shape


class MovementPrimitivesAdapter(_Adapter):
    """``movement_primitives.dmp.DMP`` with a chosen integrator.

    Grid choice: ``dt`` (the step between outputs) *and* ``int_dt`` (the
    internal integration step) are both set to the demonstration's sampling
    interval. ``open_loop`` then produces exactly one output per demo sample,
    and each ``step()`` call performs one integration step of that size, so
    the peer integrates on the same grid as the other libraries. (The
    library's default ``int_dt`` is 1 ms; the Cython RK4 ignores ``int_dt``
    and takes one RK4 step per ``dt``; the Cython Euler sub-steps at
    ``int_dt`` inside each ``dt``.)

    Time is shifted to start at 0 because the library's forcing term assumes a
    start time of 0. The goal is set explicitly to the demonstration's end.
    """

    def __init__(self, t, Y, n_basis, step_function: str = "rk4-cython") -> None:
        super().__init__(t, Y, n_basis)
        self.step_function = step_function
        self.name = f"movement_primitives ({step_function})"
        self._t0 = self.t - self.t[0]
        self._dt = float(np.mean(np.diff(self._t0)))
        self._dmp = None
        self._y = self._yd = None

    def fit(self) -> None:
        """Construct the DMP and imitate the demonstration."""
        from movement_primitives.dmp import DMP

        dmp = DMP(
            n_dims=self.n_dims,
            execution_time=float(self._t0[-1]),
            dt=self._dt,
            int_dt=self._dt,
            n_weights_per_dim=self.n_basis,
        )
        dmp.imitate(self._t0, self.Y)
        dmp.configure(start_y=self.Y[0].copy(), goal_y=self.Y[-1].copy())
        self._dmp = dmp

    def rollout(self) -> np.ndarray:
        """Open-loop rollout over the demonstration's duration, ``(T, D)``."""
        _, Y = self._dmp.open_loop(run_t=float(self._t0[-1]), step_function=self.step_function)
        # open_loop builds its grid with np.arange, which can yield one extra
        # sample through rounding; keep the T samples of the demo grid.
        if Y.shape[0] < self.n_steps:
            raise RuntimeError(f"open_loop returned {Y.shape[0]} < {self.n_steps} samples")
        return Y[: self.n_steps]

    def reset(self) -> None:
        """Rewind the DMP to its start state."""
        self._dmp.reset()
        self._y = self._dmp.start_y.copy()
        self._yd = np.zeros(self.n_dims)

    def step(self) -> np.ndarray:
        """One ``DMP.step`` call, feeding back the previous output."""
        self._y, self._yd = self._dmp.step(self._y, self._yd, step_function=self.step_function)
        return self._y


class PydmpsAdapter(_Adapter):
    """``pydmps.DMPs_discrete`` on the demonstration's sample grid.

    pydmps works in normalised time: its canonical system always runs for
    1.0 time units and it derives a fixed ``timesteps = int(1 / dt)``. We
    map the demonstration's duration onto that unit interval with
    ``dt = 1 / (T - 1)`` so that sample ``k`` of the demo sits at normalised
    time ``k * dt``, and we set ``timesteps`` (of the DMP and of its canonical
    system) to ``T`` explicitly, because ``int(1 / dt)`` can round down. With
    that, ``imitate_path`` samples the demo exactly at its own points, and
    ``y0`` followed by ``T - 1`` steps lands on the ``T`` demo samples.
    Gains and the canonical decay are left at the library's defaults.
    """

    name = "pydmps"

    def __init__(self, t, Y, n_basis) -> None:
        super().__init__(t, Y, n_basis)
        self._dt = 1.0 / (self.n_steps - 1)
        self._dmp = None

    def fit(self) -> None:
        """Construct ``DMPs_discrete`` and call ``imitate_path``."""
        from pydmps import DMPs_discrete

        dmp = DMPs_discrete(n_dmps=self.n_dims, n_bfs=self.n_basis, dt=self._dt)
        dmp.timesteps = self.n_steps
        dmp.cs.timesteps = self.n_steps
        dmp.imitate_path(y_des=self.Y.T)  # goal = last demo sample (gen_goal)
        self._dmp = dmp

    def rollout(self) -> np.ndarray:
        """``y0`` plus ``rollout(timesteps=T - 1)``, shape ``(T, D)``.

        pydmps' rollout records the state *after* each step, so the start
        sample is prepended to align with the demonstration.
        """
        y_track, _, _ = self._dmp.rollout(timesteps=self.n_steps - 1)
        return np.vstack([self._dmp.y0[None, :], y_track])

    def reset(self) -> None:
        """Rewind state and canonical system."""
        self._dmp.reset_state()

    def step(self) -> np.ndarray:
        """One ``DMPs_discrete.step`` call (returns its internal arrays)."""
        y, _, _ = self._dmp.step()
        return y


def movement_primitives_rk4(t, Y, n_basis) -> MovementPrimitivesAdapter:
    """movement_primitives with its default integrator, Cython RK4."""
    return MovementPrimitivesAdapter(t, Y, n_basis, step_function="rk4-cython")


def movement_primitives_euler(t, Y, n_basis) -> MovementPrimitivesAdapter:
    """movement_primitives with the Cython Euler integrator."""
    return MovementPrimitivesAdapter(t, Y, n_basis, step_function="euler-cython")


def pydmps_discrete(t, Y, n_basis) -> PydmpsAdapter:
    """pydmps' discrete DMP."""
    return PydmpsAdapter(t, Y, n_basis)


#: Peer adapter factories in table order.
PEERS = {
    "movement_primitives (rk4-cython)": movement_primitives_rk4,
    "movement_primitives (euler-cython)": movement_primitives_euler,
    "pydmps": pydmps_discrete,
}


def check_cython_step_functions() -> list[str]:
    """Return the Cython step functions movement_primitives registered.

    The library falls back silently to pure Python when its extension did
    not build, so the benchmark checks for the Cython entries explicitly.
    """
    from movement_primitives.dmp._dmp import DMP_STEP_FUNCTIONS

    return sorted(k for k in DMP_STEP_FUNCTIONS if k.endswith("-cython"))
