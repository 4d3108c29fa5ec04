"""One DMP for a periodic movement *and* its start-up transient (Ernesti et al. 2012, reconstructed).

J. Ernesti, L. Righetti, M. Do, T. Asfour, S. Schaal, "Encoding of periodic and their transient
motions by a single dynamic movement primitive", IEEE-RAS Humanoids 2012. The paper's text was not
available; this follows the reconstruction of spec section 4 ([MEM] structure, [DES] details), and
every constant is a parameter. The 1-D phase of the rhythmic DMP is replaced by the 2-D canonical
system of :class:`~motorbase.core.limit_cycle.LimitCycle` (stable unit cycle), whose approach to
the cycle indexes the transient of the movement::

    tau drho/dt = gamma rho (1 - rho^2)   ("hopf")   or   gamma (1 - rho)   ("linear")
    tau dphi/dt = 1
    tau dz/dt   = alpha_z (beta_z (g - y) - z) + r f(rho, phi) + c_a,      tau dy/dt = z + c_v
    f(rho, phi) = sum_{a,b} w_ab psi_ab / sum_{a,b} psi_ab,
    psi_ab      = exp(h_phi (cos(phi - c_a) - 1)) * exp(-h_rho,b (rho - rho_b)^2)

The basis is separable, so the normalised 2-D basis is the product of the normalised angular
(von Mises) and radial (Gaussian ring) bases. Both canonical coordinates have closed forms, so the
input is known in advance and the exact integrator of :mod:`motorbase.core.lti` applies. With
``rho0 = 1`` the canonical state stays on the cycle and the model *is* a :class:`RhythmicDMP`
with ``w_a = sum_b w_ab phi_b(1)`` (:meth:`TransientRhythmicDMP.to_rhythmic`).

Learning (spec 4.2): period from the demonstration's second half; transient end ``T_tr`` by
:func:`~motorbase.primitives.frequency.transient_end`; ``g`` = mean over the last whole steady
periods; ``gamma`` so that the radius reaches ``reach`` (0.99) at ``T_tr``; weights by ridge
least squares of the exact rollout on the demonstrated positions (or on the forcing target).

Several transients (different start postures) in one primitive [DES]: demonstration k gets its own
canonical start ``(rho0_k, phi0_k)``; ``phi0_k`` aligns its steady cycle with demonstration 0's
(phase of the fundamental), ``rho0_k`` puts its spiral in its own region of the phase plane:
the second demonstration starts *outside* the cycle, at the radius from which the radial law
reaches ``2 - reach`` at its own ``T_tr``. More demonstrations need explicit ``start_radii``
(inner spirals interleave, so they need enough rings). A rollout picks the start of the
demonstration whose start posture is nearest to ``y0``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.basis import GaussianBasis
from ..core.limit_cycle import RADIAL_LAWS, LimitCycle
from ..core.limits import Limits
from ..core.serialization import array_from_json
from ..core.trajectory import Trajectory
from ..core.vonmises import DEFAULT_WIDTH_FACTOR, VonMisesBasis
from ..core.validation import as_float
from ..errors import ParameterError, TrajectoryError
from ._base import as_positive
from .frequency import estimate_period, transient_end
from .rhythmic_dmp import RhythmicDMP, Start, _PeriodicPrimitive

__all__ = ["TransientRhythmicDMP", "RING_SPACINGS", "TRANSIENT_FIT_METHODS",
           "HopfTransientsWarning"]


class HopfTransientsWarning(UserWarning):
    """Several transients fitted with the Hopf radial law, which represents them poorly.

    From outside the cycle the Hopf radius falls to it within ``~3.9 tau / (2 gamma)``
    whatever the start radius, so a second transient as long as the first cannot be
    encoded: measured 2.2-2.7 % of the amplitude against 0.1 % with ``radial="linear"``
    (docs/periodic.md, "Several transients in one primitive").
    """

RING_SPACINGS = ("radius", "time")
TRANSIENT_FIT_METHODS = ("positions", "forcing-ls")
_MAX_START_RADIUS = 4.0


class TransientRhythmicDMP(_PeriodicPrimitive):
    """Transient + periodic movement in one DMP with a 2-D limit-cycle canonical system.

    Parameters
    ----------
    n_phase_basis : int, default 25
        Angular kernels N_phi, ``c_a = 2 pi (a-1)/N_phi``, ``h_phi = width_factor N_phi`` [DES].
    n_rings : int, default 5
        Radial kernels N_rho per side of the cycle (inside / outside), the ring at 1 included [DES].
    rho0 : float, default 0.05
        Canonical start radius of the first demonstration, in (0, 1) (``[0, 1)`` for
        ``radial="linear"``) [DES].
    radial : {"hopf", "linear"}
        Radial law of the canonical system (:mod:`motorbase.core.limit_cycle`) [MEM / DES].
    alpha_z : float, default 25
    beta_z : float, optional
        Default ``alpha_z / 4``.
    width_factor : float, default 1.0
        ``h_phi = width_factor N_phi``; as :class:`RhythmicDMP` (narrower kernels put a ripple
        at N_phi x the frequency into yd and ydd).
    ring_spacing : {"radius", "time"}
        Ring centres equally spaced in radius on ``[rho0, 1]`` (spec 4.1 [DES]) or at equal
        times along the canonical approach from ``rho0`` to ``reach`` (last ring at 1) [DES].
        Widths ``h_rho,b = 1 / (rho_{b+1} - rho_b)^2``.
    reach : float, default 0.99
        Canonical radius at the end of the demonstrated transient (sets gamma) [DES].
    transient_tol : float, default 0.05
        Relative tolerance of the transient-end detection [DES].
    start_radii : sequence of float, optional
        Canonical start radius per demonstration (default: ``rho0`` for the first, an
        outside radius for the second; required for three or more).
    fit_method : {"positions", "forcing-ls"}
    alpha_g : float or None, default 12.5
        Goal / amplitude filter rate of the runner.
    ridge : float, default 1e-8
    hold : {"cubic", "linear"}

    Attributes
    ----------
    weights_ : ndarray, shape (R * N_phi, D)
        Ring-major: ``weights_.reshape(R, N_phi, D)[b, a]`` is ``w_ab``.
    gamma_ : float
        Radial rate. ``tau_`` (s) = period / 2 pi. ``goal_`` (D,) the cycle centre.
    starts_ : ndarray, shape (K, 2)
        Canonical start ``(rho0, phi0)`` of each demonstration.
    demo_y0s_, demo_yd0s_ : ndarray, shape (K, D)
        Start states of the demonstrations (the first also as ``y0_``, ``yd0_``).
    ring_centers_ : ndarray, shape (R,)
    transient_ends_ : ndarray, shape (K,)
        Detected (or given) transient durations (s).
    """

    def __init__(self, n_phase_basis: int = 25, n_rings: int = 5, rho0: float = 0.05,
                 radial: str = "hopf", alpha_z: float = 25.0, beta_z: float | None = None,
                 width_factor: float = DEFAULT_WIDTH_FACTOR, ring_spacing: str = "radius",
                 reach: float = 0.99, transient_tol: float = 0.05,
                 start_radii: Sequence[float] | None = None, fit_method: str = "positions",
                 alpha_g: float | None = 12.5, ridge: float = 1e-8, hold: str = "cubic") -> None:
        for name, value, low in (("n_phase_basis", n_phase_basis, 2), ("n_rings", n_rings, 2)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ParameterError(f"{name} must be an integer >= {low}, got {value!r}")
        self.n_phase_basis, self.n_rings = int(n_phase_basis), int(n_rings)
        for name, value, allowed in (("radial", radial, RADIAL_LAWS),
                                     ("ring_spacing", ring_spacing, RING_SPACINGS),
                                     ("fit_method", fit_method, TRANSIENT_FIT_METHODS)):
            if not isinstance(value, str) or value not in allowed:
                raise ParameterError(f"{name} must be one of {allowed}, got {value!r}")
        self.radial, self.ring_spacing, self.fit_method = radial, ring_spacing, fit_method
        self.rho0 = LimitCycle(1.0, radial).check_start(rho0)
        if self.rho0 >= 1.0:
            raise ParameterError(f"rho0 must lie inside the unit cycle (< 1), got {rho0!r}")
        self.width_factor = as_positive(width_factor, "width_factor")
        self.reach = as_float(reach, "reach")
        if not self.rho0 < self.reach < 1.0:
            raise ParameterError(f"reach must lie in (rho0, 1) = ({self.rho0}, 1), got {reach!r}")
        self.transient_tol = as_positive(transient_tol, "transient_tol")
        if start_radii is not None and (isinstance(start_radii, (str, bytes))
                                        or np.ndim(start_radii) != 1):
            raise ParameterError(f"start_radii must be a sequence of radii, got {start_radii!r:.60}")
        self.start_radii = None if start_radii is None else [as_float(r, "start_radii")
                                                             for r in start_radii]
        if self.start_radii is not None:
            for r in self.start_radii:
                LimitCycle(1.0, radial).check_start(r)
                if abs(r - 1.0) < 1e-6:
                    raise ParameterError(f"a start radius of {r} lies on the cycle; a transient "
                                         "needs a start off the cycle")
        self._init_dynamics(alpha_z, beta_z, alpha_g, ridge, hold)

    # -------------------------------------------------------------------- parts
    @property
    def canonical_system(self) -> LimitCycle:
        """The fitted 2-D canonical system."""
        self._check_fitted()
        return LimitCycle(self.gamma_, self.radial)

    @property
    def phase_basis(self) -> VonMisesBasis:
        """Angular kernels."""
        return VonMisesBasis.uniform(self.n_phase_basis, self.width_factor)

    @property
    def ring_basis(self) -> GaussianBasis:
        """Radial kernels (rings), widths ``1 / spacing^2``."""
        if not hasattr(self, "ring_centers_"):
            self._check_fitted()
        return GaussianBasis.from_centers(self.ring_centers_, "jsi")

    def _n_features(self) -> int:
        return self.ring_centers_.size * self.n_phase_basis

    def _advance(self, start: Start, t, tau: float) -> Start:
        cs = LimitCycle(self.gamma_, self.radial)
        return cs.radius(t, tau, start[0]), start[1] + np.asarray(t, dtype=float) / tau

    def _features(self, t, start, tau):
        cs = LimitCycle(self.gamma_, self.radial)
        rho, phi = cs.state(t, tau, start[0], start[1])
        ang, ang_slope = self.phase_basis.normalized_with_slope(phi)
        ring, ring_slope = self.ring_basis.normalized_with_slope(rho)
        n = rho.shape[0]
        values = (ring[:, :, None] * ang[:, None, :]).reshape(n, -1)
        rate = (ring_slope * cs.radius_rate(rho, tau)[:, None])[:, :, None] * ang[:, None, :]
        rate += ring[:, :, None] * (ang_slope / tau)[:, None, :]
        return values, rate.reshape(n, -1)

    def _choose_starts(self, y0s: np.ndarray, yd0s: np.ndarray) -> np.ndarray:
        """Canonical start of the demonstration whose start posture is nearest (B, 2)."""
        dist = np.linalg.norm(y0s[:, None, :] - self.demo_y0s_[None], axis=2)
        return self.starts_[np.argmin(dist, axis=1)]

    # ---------------------------------------------------------------------- fit
    def fit(self, demos: Trajectory | Sequence[Trajectory], period: float | None = None,
            transient_ends: float | Sequence[float] | None = None) -> "TransientRhythmicDMP":
        """Learn transient(s) and cycle from demonstrations that start at rest and settle.

        Parameters
        ----------
        demos : Trajectory or sequence of Trajectory
            Each shape (T_k, D); the first is the reference (its start, period and centre).
        period : float, optional
            Period (s); default :func:`estimate_period` on the second half of the first demo.
        transient_ends : float or sequence of float, optional
            Transient durations (s from each demo's start); default detected.

        Returns
        -------
        self
        """
        demos = [demos] if isinstance(demos, Trajectory) else list(demos)
        if not demos:
            raise TrajectoryError("fit needs at least one demonstration")
        demos = [self._uniform(d) for d in demos]
        if len({d.n_dims for d in demos}) != 1:
            raise TrajectoryError(f"all demonstrations need the same dimensions, got "
                                  f"{[d.n_dims for d in demos]}")
        if len(demos) > 1 and self.radial == "hopf":
            warnings.warn(f"fitting {len(demos)} transients with radial='hopf': from outside the "
                          "cycle the Hopf radius settles too fast to encode a second transient "
                          "(measured 2.2-2.7 % of the amplitude against 0.1 % with "
                          "radial='linear'); use TransientRhythmicDMP(radial='linear')",
                          HopfTransientsWarning, stacklevel=2)
        first = demos[0]
        if period is None:
            period = estimate_period(first.slice(first.t[0] + 0.5 * first.duration,
                                                 first.t[-1])).period
        for d in demos:
            period = self._period(d, period)
        tau = period / (2 * math.pi)
        ends = self._transient_ends(demos, period, transient_ends)
        steady = self._whole_periods(first.slice(first.t[0] + ends[0], first.t[-1]), period, True)
        goal = self._centre(steady, period)
        self.gamma_ = LimitCycle.gamma_for(ends[0], tau, self.rho0, self.reach, self.radial)
        radii = self._start_radii(ends, tau)
        phases = self._align_phases(demos, ends, period, tau)
        self.starts_ = np.column_stack([radii, phases])
        self.ring_centers_ = self._ring_centers(radii, ends, tau)
        rows = [{"t": d.t - d.t[0], "dt": float(d.dt), "traj": d, "start": tuple(s)}
                for d, s in zip(demos, self.starts_)]
        self.weights_ = self._fit_rows(rows, tau, goal, self.fit_method)
        self.goal_, self.tau_, self.dt_ = goal, tau, float(first.dt)
        self.demo_y0s_ = np.array([d.y[0] for d in demos])
        self.demo_yd0s_ = np.array([d.yd[0] for d in demos])
        self.y0_, self.yd0_ = self.demo_y0s_[0].copy(), self.demo_yd0s_[0].copy()
        self.amplitude_ = 0.5 * np.ptp(steady.y, axis=0)
        self.transient_ends_ = np.asarray(ends, dtype=float)
        self.duration_ = float(first.duration)
        return self

    def _transient_ends(self, demos, period, given) -> list[float]:
        if given is None:
            return [transient_end(d, period, self.transient_tol) for d in demos]
        given = [given] if np.ndim(given) == 0 else list(given)
        if len(given) != len(demos):
            raise ParameterError(f"transient_ends has {len(given)} entries for {len(demos)} demos")
        for d, e in zip(demos, given):
            as_positive(e, "transient end")
            if e > d.duration - period:
                raise TrajectoryError(f"transient end {e} s leaves less than one steady period "
                                      f"in a demonstration of {d.duration:.4g} s")
        return [float(e) for e in given]

    def _start_radii(self, ends: list[float], tau: float) -> np.ndarray:
        if self.start_radii is not None:
            if len(self.start_radii) != len(ends):
                raise ParameterError(f"start_radii has {len(self.start_radii)} entries for "
                                     f"{len(ends)} demonstrations")
            return np.array(self.start_radii)
        if len(ends) > 2:
            raise ParameterError(
                "automatic canonical starts cover at most two demonstrations (one inside, one "
                "outside the cycle); pass start_radii=[...] (one per demonstration) for more")
        radii = [self.rho0]
        if len(ends) == 2:   # outside: the radius from which 2 - reach is reached at T_tr
            s = self.gamma_ * ends[1] / tau
            target = 2.0 - self.reach
            if self.radial == "linear":
                r = 1.0 + (target - 1.0) * math.exp(s)
            else:
                denom = 1.0 + (1.0 / target**2 - 1.0) * math.exp(2.0 * s)
                r = 1.0 / math.sqrt(denom) if denom > 1.0 / _MAX_START_RADIUS**2 else _MAX_START_RADIUS
            radii.append(min(r, _MAX_START_RADIUS))
        return np.array(radii)

    @staticmethod
    def _fundamental(traj: Trajectory, t_from: float, period: float, tau: float) -> np.ndarray:
        """Complex fundamental ``C_d`` (y ~ Re(C e^{i t/tau})) over the steady whole periods."""
        part = _PeriodicPrimitive._whole_periods(traj.slice(traj.t[0] + t_from, traj.t[-1]),
                                                 period, True)
        theta = np.outer((part.t - traj.t[0]) / tau, np.arange(1, 5))     # harmonics 1..4
        design = np.column_stack([np.ones(theta.shape[0]), np.cos(theta), np.sin(theta)])
        coef = np.linalg.lstsq(design, part.y, rcond=None)[0]
        return coef[1] - 1j * coef[5]

    def _align_phases(self, demos, ends, period, tau) -> np.ndarray:
        ref = self._fundamental(demos[0], ends[0], period, tau)
        out = [0.0]
        for d, e in zip(demos[1:], ends[1:]):
            c = self._fundamental(d, e, period, tau)
            out.append(float(np.angle(np.sum(c * np.conj(ref)))))
        return np.array(out)

    def _ring_centers(self, radii: np.ndarray, ends: list[float], tau: float) -> np.ndarray:
        cs = LimitCycle(self.gamma_, self.radial)
        sides = []
        for lo_side, r0 in ((True, radii.min()), (False, radii.max())):
            if (lo_side and r0 >= 1.0) or (not lo_side and r0 <= 1.0):
                continue
            if self.ring_spacing == "radius":
                sides.append(np.linspace(r0, 1.0, self.n_rings))
            else:
                end = self.reach if lo_side else 2.0 - self.reach
                t_end = cs.time_to_radius(r0, end, tau)
                sides.append(np.append(cs.radius(np.linspace(0, t_end, self.n_rings)[:-1],
                                                 tau, r0), 1.0))
        return np.unique(np.concatenate(sides))

    # ------------------------------------------------------------------ execution
    def rollout(self, y0: ArrayLike | None = None, yd0: ArrayLike | None = None,
                goal: ArrayLike | None = None, tau: float | None = None,
                amplitude: ArrayLike | None = None, canonical_start: Start | None = None,
                dt: float | None = None, duration: float | None = None,
                coupling: Any = None, limits: Limits | None = None,
                policy: str = "scale") -> Trajectory:
        """Execute the primitive from rest (default: the first demonstration's start).

        Parameters
        ----------
        y0, yd0 : array-like, shape (D,), optional
            Start state; the canonical start is that of the demonstration whose start posture
            is nearest to ``y0`` unless ``canonical_start = (rho0, phi0)`` is given.
        goal, tau, amplitude, dt, duration, coupling
            As for :meth:`RhythmicDMP.rollout`; ``tau`` scales period and transient alike.
        limits, policy
            As for :meth:`RhythmicDMP.rollout` (the stretch scales period and transient).

        Returns
        -------
        Trajectory
        """
        if canonical_start is not None:
            self._check_fitted()
            canonical_start = (LimitCycle(self.gamma_, self.radial).check_start(canonical_start[0]),
                               float(canonical_start[1]))
        return self._execute(y0, yd0, goal, tau, amplitude, dt, duration, coupling,
                             canonical_start, limits, policy)

    def to_rhythmic(self) -> RhythmicDMP:
        """The standard rhythmic DMP this model equals on the cycle (rho = 1).

        ``w_a = sum_b w_ab phi_b(1)`` with ``phi_b`` the normalised ring kernels (separability).
        """
        self._check_fitted()
        ring = self.ring_basis.normalized(np.array([1.0]))[0]
        w = np.einsum("b,bad->ad", ring, self.weights_.reshape(ring.size, self.n_phase_basis, -1))
        out = RhythmicDMP(n_basis=self.n_phase_basis, alpha_z=self.alpha_z, beta_z=self.beta_z,
                          width_factor=self.width_factor, alpha_g=self.alpha_g, ridge=self.ridge,
                          hold=self.hold)
        out.weights_ = w
        out.goal_, out.y0_, out.yd0_ = self.goal_.copy(), self.y0_.copy(), self.yd0_.copy()
        out.amplitude_ = self.amplitude_.copy()
        out.tau_, out.dt_, out.duration_ = self.tau_, self.dt_, self.duration_
        return out

    # --------------------------------------------------------------- serialisation
    def _learned_to_dict(self) -> dict[str, Any]:
        return {**super()._learned_to_dict(), "gamma": self.gamma_,
                "starts": self.starts_.tolist(), "demo_y0s": self.demo_y0s_.tolist(),
                "demo_yd0s": self.demo_yd0s_.tolist(), "ring_centers": self.ring_centers_.tolist(),
                "transient_ends": self.transient_ends_.tolist()}

    def _learned_from_dict(self, learned: dict[str, Any]) -> None:
        self.ring_centers_ = array_from_json(learned["ring_centers"], "ring_centers", (None,))
        self.gamma_ = as_positive(learned["gamma"], "gamma")
        self.starts_ = array_from_json(learned["starts"], "starts", (None, 2))
        k = self.starts_.shape[0]
        self.transient_ends_ = array_from_json(learned["transient_ends"], "transient_ends", (k,))
        super()._learned_from_dict(learned)
        d = self.weights_.shape[1]
        self.demo_y0s_ = array_from_json(learned["demo_y0s"], "demo_y0s", (k, d))
        self.demo_yd0s_ = array_from_json(learned["demo_yd0s"], "demo_yd0s", (k, d))
