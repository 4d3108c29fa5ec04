"""Fast point-mass "arms" in contact: impedance control, unilateral spring surfaces, a spring box.

The light environment of the coupling / ILC experiments (D2.2.1 spec sec. 5.7 (i)-(iii)).
Each of ``A`` arms is a point mass ``p_a`` in R^D under impedance control towards a reference
``r_a`` (the DMP output)::

    m p_a'' = K (r_a - p_a) + B (r_a' - p_a') + sum_s F_s(p_a) + F_box,a
    F_s     = k_s max(0, delta_s) n_s,     delta_s = n_s . (c_s - p_a)      (unilateral spring)
    F_box,b = -k_b (p_b - p_a - d_b) - b_b (p_b' - p_a'),  F_box,a = -F_box,b  (box held by a, b)

``n_s`` is the outward unit normal of surface ``s`` through the point ``c_s`` (a table of
unknown height: ``n = e_z``), ``delta_s`` its penetration; the surface pushes, never pulls. The
box is a linear vector spring with rest displacement ``d_b`` (a stiff object rigidly grasped).

Integration. Within a contact mode (which arm touches which surface) the system is linear,
``x' = F x + G w`` with ``x = [p, p']`` and ``w = [r, r', 1]``. Each step uses the exact
discretisation of the mode in force at the start of the step, with the reference linear
between samples (first-order hold; Van Loan's block matrix exponential)::

    x_{k+1} = Phi x_k + (Gamma_0 - Gamma_1) w_k + Gamma_1 w_{k+1}

so the scheme is exact for piecewise-linear references between contact switches and
first-order accurate at a switch. Every operation is vectorised over a batch of B members
(used to build lifted ILC matrices from B impulse responses in one run).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import expm

from ..errors import ParameterError
from ..core.validation import as_float, as_int, as_positive

__all__ = ["Surface", "BoxSpring", "PointMassArms", "PointMassRecord", "Correction"]

Correction = Callable[..., "tuple[np.ndarray, np.ndarray] | None"]
"""``correction(k, position, velocity, contact_force, box_force) -> (dp, dv)``: reference offsets
(B, A, D) for sample k+1 from the sample-k state and forces, or ``None`` to stop after sample k."""



def _vector(value: ArrayLike, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be a finite vector, got {value!r:.60}")
    return arr


def _arm_indices(value: object, name: str) -> tuple[int, ...]:
    if isinstance(value, (str, bytes)) or not np.iterable(value) or not all(
            isinstance(a, (int, np.integer)) and not isinstance(a, bool) and a >= 0
            for a in value):
        raise ParameterError(f"{name} must be a sequence of arm indices (int >= 0), got "
                             f"{value!r:.60}")
    return tuple(int(a) for a in value)


@dataclass(frozen=True)
class Surface:
    """Unilateral spring surface (wall or table): point ``point`` (m), outward ``normal``.

    ``stiffness`` k_s (N/m); ``arms`` the arm indices it acts on (``None``: all).
    """

    point: np.ndarray
    normal: np.ndarray
    stiffness: float = 5000.0
    arms: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        point = _vector(self.point, "Surface.point")
        normal = _vector(self.normal, "Surface.normal")
        norm = float(np.linalg.norm(normal))
        if normal.shape != point.shape or norm == 0:
            raise ParameterError(f"Surface.normal must be a non-zero vector like point "
                                 f"{point.shape}, got {self.normal!r}")
        object.__setattr__(self, "point", point)
        object.__setattr__(self, "normal", normal / norm)
        object.__setattr__(self, "stiffness", as_positive(self.stiffness, "Surface.stiffness"))
        if self.arms is not None:
            object.__setattr__(self, "arms", _arm_indices(self.arms, "Surface.arms"))

    def penetration(self, p: ArrayLike) -> np.ndarray:
        """``delta = n . (c - p)`` (m), shape ``p.shape[:-1]``; positive inside the surface."""
        return (self.point - np.asarray(p, dtype=float)) @ self.normal


@dataclass(frozen=True)
class BoxSpring:
    """Object held between arms ``arms = (a, b)``: linear spring, rest ``p_b - p_a = rest`` (m)."""

    rest: np.ndarray
    stiffness: float = 2000.0
    damping: float = 0.0
    arms: tuple[int, int] = (0, 1)

    def __post_init__(self) -> None:
        object.__setattr__(self, "rest", _vector(self.rest, "BoxSpring.rest"))
        object.__setattr__(self, "stiffness", as_positive(self.stiffness, "BoxSpring.stiffness"))
        damping = as_float(self.damping, "BoxSpring.damping")
        if not np.isfinite(damping) or damping < 0:
            raise ParameterError(f"BoxSpring.damping must be >= 0, got {damping:g}")
        object.__setattr__(self, "damping", damping)
        arms = _arm_indices(self.arms, "BoxSpring.arms")
        if len(arms) != 2:
            raise ParameterError(f"BoxSpring.arms must name two arms, got {self.arms!r:.60}")
        a, b = arms
        if a == b:
            raise ParameterError(f"BoxSpring.arms must name two different arms, got {self.arms}")
        object.__setattr__(self, "arms", (a, b))


class PointMassRecord:
    """Samples of one (batched) run; arrays (B, T, A, D) unless noted (views, computed lazily).

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times (s).
    position, velocity : ndarray
        Arm positions (m) and velocities (m/s).
    reference, reference_velocity : ndarray
        The references the controllers tracked (base plus corrections).
    contact_force : ndarray
        Sum of surface forces on each arm (N).
    box_force : ndarray
        Force of the box spring on each arm (N); zeros without a box.
    n_valid : int
        Samples filled; ``< T`` when a correction stopped the run (later samples are NaN).
    stopped : bool
        Whether a correction stopped the run early.
    """

    def __init__(self, env: "PointMassArms", t: np.ndarray, states: np.ndarray,
                 inputs: np.ndarray, n_valid: int, stopped: bool) -> None:
        n_t, batch = states.shape[:2]
        shape = (n_t, batch, 2, env.n_arms, env.n_dims)
        self._env = env
        self.t = t
        self._states = states
        self.n_valid, self.stopped = n_valid, stopped
        st = states.reshape(shape)
        self.position = np.moveaxis(st[:, :, 0], 0, 1)
        self.velocity = np.moveaxis(st[:, :, 1], 0, 1)
        ins = inputs[:, :, :-1].reshape(shape)
        self.reference = np.moveaxis(ins[:, :, 0], 0, 1)
        self.reference_velocity = np.moveaxis(ins[:, :, 1], 0, 1)
        self._forces: tuple[np.ndarray, np.ndarray] | None = None

    def _compute_forces(self) -> tuple[np.ndarray, np.ndarray]:
        if self._forces is None:
            contact, box, _ = self._env.forces(self.position, self.velocity)
            self._forces = (contact, box)
        return self._forces

    @property
    def contact_force(self) -> np.ndarray:
        """Surface force on each arm (N), shape (B, T, A, D)."""
        return self._compute_forces()[0]

    @property
    def box_force(self) -> np.ndarray:
        """Box-spring force on each arm (N), shape (B, T, A, D)."""
        return self._compute_forces()[1]


class PointMassArms:
    """Impedance-controlled point masses with surfaces and a box (module docstring).

    Parameters
    ----------
    n_arms, n_dims : int
        Number of arms A and spatial dimension D.
    mass : float
        m (kg), the same for every arm.
    stiffness, damping : float
        Impedance K (N/m) and B (N s/m); ``damping`` defaults to ``2 sqrt(K m)`` (critical
        in free space).
    dt : float
        Step (s).
    surfaces : sequence of Surface
    box : BoxSpring, optional
    """

    def __init__(self, n_arms: int = 1, n_dims: int = 3, mass: float = 2.0,
                 stiffness: float = 2000.0, damping: float | None = None, dt: float = 1e-3,
                 surfaces: Sequence[Surface] = (), box: BoxSpring | None = None) -> None:
        as_int(n_arms, "n_arms", 1), as_int(n_dims, "n_dims", 1)
        self.n_arms, self.n_dims = int(n_arms), int(n_dims)
        self.mass = as_positive(mass, "mass")
        self.stiffness = as_positive(stiffness, "stiffness")
        self.damping = (2.0 * np.sqrt(self.stiffness * self.mass) if damping is None
                        else as_positive(damping, "damping"))
        self.dt = as_positive(dt, "dt")
        if box is not None and not isinstance(box, BoxSpring):
            raise ParameterError(f"box must be a BoxSpring or None, got {type(box).__name__}")
        if isinstance(surfaces, (str, bytes)) or not np.iterable(surfaces):
            raise ParameterError(f"surfaces must be a sequence of Surface objects, got "
                                 f"{type(surfaces).__name__}")
        self.surfaces = tuple(surfaces)
        for s in self.surfaces:
            if not isinstance(s, Surface) or s.point.size != self.n_dims:
                raise ParameterError(f"surfaces must be {self.n_dims}-D Surface objects, got "
                                     f"{type(s).__name__}")
            if s.arms is not None and any(not 0 <= a < self.n_arms for a in s.arms):
                raise ParameterError(f"surface arms {s.arms} outside 0..{self.n_arms - 1}")
        if box is not None:
            if self.n_arms < 2 or max(box.arms) >= self.n_arms or box.rest.size != self.n_dims:
                raise ParameterError(f"the box needs arms {box.arms} of {self.n_arms} and a "
                                     f"{self.n_dims}-D rest displacement, got {box.rest}")
        self.box = box
        self._pairs = [(a, s) for s in range(len(self.surfaces)) for a in range(self.n_arms)
                       if self.surfaces[s].arms is None or a in self.surfaces[s].arms]
        self._modes: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------ dynamics
    def _continuous(self, mode: int) -> tuple[np.ndarray, np.ndarray]:
        """``F`` (2N, 2N) and ``G`` (2N, 2N+1) of contact mode ``mode`` (bit j: pair j touches)."""
        a_n, d = self.n_arms, self.n_dims
        n = a_n * d
        stiff = self.stiffness * np.eye(n)
        damp = self.damping * np.eye(n)
        const = np.zeros(n)
        for j, (arm, s) in enumerate(self._pairs):
            if mode >> j & 1:
                surf = self.surfaces[s]
                nn = surf.stiffness * np.outer(surf.normal, surf.normal)
                sl = slice(arm * d, arm * d + d)
                stiff[sl, sl] += nn
                const[sl] += nn @ surf.point
        if self.box is not None:
            a, b = self.box.arms
            sa, sb = slice(a * d, a * d + d), slice(b * d, b * d + d)
            for coef, mat in ((self.box.stiffness, stiff), (self.box.damping, damp)):
                eye = coef * np.eye(d)
                mat[sa, sa] += eye
                mat[sb, sb] += eye
                mat[sa, sb] -= eye
                mat[sb, sa] -= eye
            const[sb] += self.box.stiffness * self.box.rest
            const[sa] -= self.box.stiffness * self.box.rest
        f = np.zeros((2 * n, 2 * n))
        f[:n, n:] = np.eye(n)
        f[n:, :n] = -stiff / self.mass
        f[n:, n:] = -damp / self.mass
        g = np.zeros((2 * n, 2 * n + 1))
        g[n:, :n] = self.stiffness * np.eye(n) / self.mass
        g[n:, n:2 * n] = self.damping * np.eye(n) / self.mass
        g[n:, -1] = const / self.mass
        return f, g

    def discrete(self, mode: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Phi, Gamma_0 - Gamma_1, Gamma_1)`` of a contact mode (memoised; see module docstring)."""
        hit = self._modes.get(mode)
        if hit is not None:
            return hit
        f, g = self._continuous(mode)
        n, nw = f.shape[0], g.shape[1]
        big = np.zeros((n + 2 * nw, n + 2 * nw))
        big[:n, :n] = f * self.dt
        big[:n, n:n + nw] = g * self.dt
        big[n:n + nw, n + nw:] = np.eye(nw)
        e = expm(big)
        phi, gam0, gam1 = e[:n, :n], e[:n, n:n + nw], e[:n, n + nw:]
        value = (phi.T.copy(), (gam0 - gam1).T.copy(), gam1.T.copy())
        self._modes[mode] = value
        return value

    def forces(self, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Surface forces, box forces (..., A, D) (N) and the contact-mode integer (...)."""
        contact = np.zeros_like(p)
        mode = np.zeros(p.shape[:-2], dtype=np.int64)
        for j, (arm, s) in enumerate(self._pairs):
            surf = self.surfaces[s]
            depth = surf.penetration(p[..., arm, :])
            touching = depth > 0
            contact[..., arm, :] += (surf.stiffness * np.maximum(depth, 0.0))[..., None] * surf.normal
            mode |= touching.astype(np.int64) << j
        box = np.zeros_like(p)
        if self.box is not None:
            a, b = self.box.arms
            f_b = -self.box.stiffness * (p[..., b, :] - p[..., a, :] - self.box.rest)
            if self.box.damping:
                f_b = f_b - self.box.damping * (v[..., b, :] - v[..., a, :])
            box[..., b, :] = f_b
            box[..., a, :] = -f_b
        return contact, box, mode

    # ---------------------------------------------------------- simulation
    def _shape_inputs(self, ref_p: ArrayLike, ref_v: ArrayLike | None):
        ref_p = np.asarray(ref_p, dtype=float)
        if ref_p.ndim == 3:
            ref_p = ref_p[None]
        shape_ok = ref_p.ndim == 4 and ref_p.shape[2:] == (self.n_arms, self.n_dims)
        if not shape_ok or ref_p.shape[1] < 2:
            raise ParameterError(f"the reference must have shape (T, {self.n_arms}, {self.n_dims})"
                                 f" or (B, T, {self.n_arms}, {self.n_dims}) with T >= 2, got "
                                 f"{np.shape(ref_p)}")
        if ref_v is None:
            ref_v = np.gradient(ref_p, self.dt, axis=1)
        ref_v = np.asarray(ref_v, dtype=float)
        ref_v = ref_v[None] if ref_v.ndim == 3 else ref_v
        if ref_v.shape[1:] != ref_p.shape[1:]:
            raise ParameterError(f"ref_v must have the shape of ref_p {ref_p.shape[1:]}, "
                                 f"got {ref_v.shape}")
        ref_v = np.broadcast_to(ref_v, ref_p.shape)
        if not (np.all(np.isfinite(ref_p)) and np.all(np.isfinite(ref_v))):
            raise ParameterError("the reference contains NaN or inf")
        return ref_p, ref_v

    def _contact_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``depth = offset - p_flat @ normals`` per (arm, surface) pair, and the mode bit weights."""
        n = self.n_arms * self.n_dims
        normals = np.zeros((n, len(self._pairs)))
        offset = np.zeros(len(self._pairs))
        for j, (arm, s) in enumerate(self._pairs):
            surf = self.surfaces[s]
            normals[arm * self.n_dims:(arm + 1) * self.n_dims, j] = surf.normal
            offset[j] = surf.point @ surf.normal
        return normals, offset, (1 << np.arange(len(self._pairs))).astype(np.int64)

    def simulate(self, ref_p: ArrayLike, ref_v: ArrayLike | None = None,
                 p0: ArrayLike | None = None, v0: ArrayLike | None = None,
                 correction: Correction | None = None) -> PointMassRecord:
        """Track references ``ref_p`` (T, A, D) or (B, T, A, D) sampled every ``dt``.

        Parameters
        ----------
        ref_p, ref_v : array-like
            Reference positions (m) and velocities (m/s); ``ref_v`` defaults to the gradient.
        p0, v0 : array-like, shape (A, D) or (B, A, D), optional
            Start state; default the reference's first sample, at rest.
        correction : callable, optional
            :data:`Correction` evaluated after every sample (in-trial feedback). It is called
            as ``correction(k, position, velocity, contact_force, box_force)`` with the sample-k
            arrays (B, A, D) and returns the reference offsets ``(dp, dv)`` for sample k+1, or
            ``None`` to stop the run after sample k.

        Returns
        -------
        PointMassRecord
            With a batch axis (B = 1 for an unbatched reference).
        """
        ref_p, ref_v = self._shape_inputs(ref_p, ref_v)
        batch, n_t, a_n, d = ref_p.shape
        n = a_n * d
        p0 = ref_p[:, 0] if p0 is None else np.broadcast_to(np.asarray(p0, float), (batch, a_n, d))
        v0 = np.zeros((batch, a_n, d)) if v0 is None else np.broadcast_to(
            np.asarray(v0, float), (batch, a_n, d))
        # time-major work arrays: w[k] = [r_k, r'_k, 1] (B, 2N+1), states[k] = [p_k, p'_k]
        w = np.empty((n_t, batch, 2 * n + 1))
        w[:, :, :n] = np.moveaxis(ref_p.reshape(batch, n_t, n), 1, 0)
        w[:, :, n:2 * n] = np.moveaxis(ref_v.reshape(batch, n_t, n), 1, 0)
        w[:, :, -1] = 1.0
        states = np.empty((n_t, batch, 2 * n))
        states[0, :, :n], states[0, :, n:] = p0.reshape(batch, n), v0.reshape(batch, n)
        normals, offset, bits = self._contact_geometry()
        modes_seen: dict[int, np.ndarray] = {}

        def driven(m: int) -> np.ndarray:
            """Input contribution of every step in mode m (no correction: known in advance)."""
            if m not in modes_seen:
                _, g0, g1 = self.discrete(m)
                flat = (w[:-1].reshape(-1, w.shape[2]) @ g0 + w[1:].reshape(-1, w.shape[2]) @ g1)
                modes_seen[m] = flat.reshape(n_t - 1, batch, 2 * n)
            return modes_seen[m]

        # a few members: evaluate the known input of all steps at once; many: per step
        precompute = correction is None and batch <= 4
        n_valid, stopped = n_t, False
        x = states[0]
        for k in range(n_t - 1):
            mode = ((offset - x[:, :n] @ normals) > 0) @ bits if bits.size else np.zeros(batch, int)
            if correction is not None:
                p, v = x[:, :n].reshape(batch, a_n, d), x[:, n:].reshape(batch, a_n, d)
                contact, box, _ = self.forces(p, v)
                offsets = correction(k, p, v, contact, box)
                if offsets is None:
                    n_valid, stopped = k + 1, True
                    break
                w[k + 1, :, :n] += np.reshape(offsets[0], (batch, n))
                w[k + 1, :, n:2 * n] += np.reshape(offsets[1], (batch, n))
            x = self._advance(x, w, k, mode, driven if precompute else None)
            states[k + 1] = x
        if stopped:
            states[n_valid:] = np.nan
        return PointMassRecord(self, self.dt * np.arange(n_t), states, w, n_valid, stopped)

    def _advance(self, x: np.ndarray, w: np.ndarray, k: int, mode: np.ndarray,
                 driven: Callable[[int], np.ndarray] | None) -> np.ndarray:
        first = int(mode[0])
        uniform = mode.size == 1 or bool(np.all(mode == first))
        out = None if uniform else np.empty_like(x)
        for m in ((first,) if uniform else np.unique(mode)):
            phi, g0, g1 = self.discrete(int(m))
            if driven is not None:
                u = driven(int(m))[k]
            else:
                u = w[k] @ g0 + w[k + 1] @ g1
            if uniform:
                return x @ phi + u
            idx = mode == m
            out[idx] = (x @ phi + u)[idx]
        return out
