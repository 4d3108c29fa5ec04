"""Iterative learning control of a phase-indexed coupling, with a lifted-system convergence check.

Learning law (P-type ILC with lead and robustness filter; Gams et al. 2014, IEEE T-RO 30(4);
Bristow, Tharayil, Alleyne 2006, IEEE Control Systems 26(3), eq. 9; D2.2.1 spec sec. 5.2)::

    C_{j+1}(i) = Q[ C_j(i) + L e_j(i + lead) ],     i = 0 .. M-1

``C_j`` (M, m) is the coupling of repetition j on the phase grid ``x_i`` of the nominal
execution, ``e_j`` the error of that repetition on the same grid, ``L`` the learning gain
(scalar, per channel, or an m x m matrix), ``lead`` the sample lead (default 1: the coupling
held over step i first shows in sample i+1). The last ``lead`` samples of ``C`` affect nothing
on the grid; they copy sample ``M - lead - 1`` so the table stays smooth when it is
interpolated at a new ``tau``. ``Q`` is a forgetting factor ``q`` in (0, 1] times, optionally,
a zero-phase Butterworth low-pass (``scipy.signal.filtfilt``, order 2, cut-off ``cutoff_hz``,
even padding of about three cut-off periods).

Lifted check (spec 5.3). With ``e_j = r - P C_j`` (P from coupling samples to error samples,
built numerically from impulse responses of the simulated loop by :func:`lifted_matrix`)::

    C_{j+1} = T C_j + Q E L S r,      T = Q E (I - L S P)

(S the lead shift, E the tail hold). ``C_j`` converges iff ``rho(T) < 1``, but that is
asymptotic only: T is highly non-normal (lower triangular with a long tail of Markov
parameters), so ``||T^j||_2`` may first grow by orders of magnitude (Bristow et al. 2006, Sec.
"Transient growth"; e.g. ``rho = 0.33`` with ``||T||_2 = 15``: RMS 0.01 -> 3e8 in 10
repetitions). The coupling error is guaranteed to decrease monotonically only if
``||T||_2 < 1``, so :meth:`ILC.learn` warns (:class:`ILCConvergenceWarning`) when the check
gives ``||T||_2 >= 1``, and again when the measured RMS error grows while the check predicted
monotone convergence (the lifted model does not describe the plant: a time-varying or
nonlinear loop, e.g. contact switching, lifted with the Toeplitz method); the fixed point is
``C_inf = (I - T)^-1 Q E L S r``, ``e_inf = r - P C_inf`` (zero beyond the first ``lead``
samples when Q = I). With Q diagonal and P causal, T is block lower triangular and its
eigenvalues are exactly those of its m x m diagonal blocks ``q (I - L p_1(i))``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..core.validation import as_float, as_gain_matrix, as_int
from ..errors import ParameterError
from ._history import MODEL_MISMATCH_TOL, ILCHistory
from .lifted import (ConvergenceReport, LiftedSystem, _spectral_radius, _two_norm, _unvec, _vec,
                     lifted_matrix)

__all__ = ["ILC", "Repetition", "LearningPlant", "LiftedSystem", "ConvergenceReport",
           "ILCHistory", "ILCConvergenceWarning", "lifted_matrix", "ON_DIVERGENCE"]

ON_DIVERGENCE = ("warn", "raise", "ignore")


class ILCConvergenceWarning(UserWarning):
    """The lifted check says the chosen gains do not converge, or not monotonically
    (``||T||_2 >= 1``), or the measured error grew although the check predicted monotone
    convergence."""


@dataclass
class Repetition:
    """Outcome of one execution with a given coupling.

    Attributes
    ----------
    error : ndarray, shape (M, m)
        Error on the ILC phase grid (may hold NaN after ``stopped_at`` when not completed).
    completed : bool
        False if the repetition was stopped (e.g. a sensor returned NaN).
    stopped_at : int, optional
        Sample index after which the run stopped.
    reason : str
        Why it stopped ("" if completed).
    data : dict
        Anything else the plant reports (trajectories, forces).
    """

    error: np.ndarray
    completed: bool = True
    stopped_at: int | None = None
    reason: str = ""
    data: dict = field(default_factory=dict)


class LearningPlant(Protocol):
    """A repeatable task execution the ILC can learn on.

    Required: ``phase_grid`` (M,), ``n_channels`` m, ``sample_time`` (s) of the grid, and
    ``run(coupling (M, m)) -> Repetition``. Optional: ``run_batch(couplings (B, M, m)) ->
    errors (B, M, m)`` (fast lifted matrix) and ``time_invariant: bool`` (Toeplitz lifting).
    """

    phase_grid: np.ndarray
    n_channels: int
    sample_time: float

    def run(self, coupling: np.ndarray) -> Repetition:
        """Execute once with ``coupling`` and return the error on the grid."""
        ...


class ILC:
    """Phase-indexed iterative learning of a coupling term (module docstring).

    Parameters
    ----------
    phase_grid : array-like, shape (M,)
        Phase values of the nominal execution (strictly monotonic).
    n_channels : int
        Number of error / coupling channels m.
    gain : float, array-like (m,) or (m, m)
        Learning gain L (coupling units per error unit: dimensionless for positions, m/N for
        forces; spec 5.3: ``L ~ beta_z`` for positions, ``beta_z / k_env`` for forces).
    lead : int
        Sample lead (default 1).
    forgetting : float
        ``q`` in (0, 1].
    cutoff_hz : float, optional
        Cut-off of the zero-phase Butterworth Q filter; needs ``sample_time``.
    sample_time : float, optional
        Grid step of the nominal execution (s).
    filter_order : int
        Butterworth order (applied forward and backward: twice the attenuation).
    on_divergence : {"warn", "raise", "ignore"}
        What :meth:`learn` does when the lifted check finds ``rho >= 1`` before running.
    tol : float
        Stop learning when the RMS error falls below ``tol``.

    Attributes
    ----------
    coupling_ : ndarray, shape (M, m)
        Current coupling table C_j.
    report_ : ConvergenceReport
        Last lifted check.
    """

    def __init__(self, phase_grid: ArrayLike, n_channels: int = 1, gain: ArrayLike = 1.0,
                 lead: int = 1, forgetting: float = 1.0, cutoff_hz: float | None = None,
                 sample_time: float | None = None, filter_order: int = 2,
                 on_divergence: str = "warn", tol: float = 0.0) -> None:
        try:
            grid = np.asarray(phase_grid, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"phase_grid must be a numeric 1-D array, got "
                                 f"{phase_grid!r:.60}") from None
        if grid.ndim != 1 or grid.size < 3 or not np.all(np.isfinite(grid)):
            raise ParameterError(f"phase_grid must be a finite 1-D array of >= 3 phases, got "
                                 f"shape {grid.shape}")
        step = np.diff(grid)
        if not (np.all(step > 0) or np.all(step < 0)):
            raise ParameterError("phase_grid must be strictly monotonic")
        self.phase_grid = grid
        if isinstance(n_channels, bool) or not isinstance(n_channels, (int, np.integer)):
            raise ParameterError(f"n_channels must be an integer >= 1, got {n_channels!r}")
        self.n_channels = int(n_channels)
        if not 1 <= self.n_channels <= 10_000:
            raise ParameterError(f"n_channels must lie in 1..10000, got {n_channels}")
        self.gain_matrix = self._gain(gain)
        self.gain = gain
        if isinstance(lead, bool) or not isinstance(lead, (int, float, np.integer, np.floating)) \
                or not np.isfinite(float(lead)) or int(lead) != lead or not 0 <= int(lead) < grid.size - 1:
            raise ParameterError(f"lead must be an integer in 0..{grid.size - 2}, got {lead!r}")
        self.lead = int(lead)
        self.forgetting = as_float(forgetting, "forgetting")
        if not 0.0 < self.forgetting <= 1.0:      # also refuses nan
            raise ParameterError(f"forgetting must lie in (0, 1], got {forgetting!r}")
        self.cutoff_hz, self.sample_time = cutoff_hz, sample_time
        self.filter_order = as_int(filter_order, "filter_order", 1)
        self._filter = self._butterworth()
        if not isinstance(on_divergence, str) or on_divergence not in ON_DIVERGENCE:
            raise ParameterError(f"on_divergence must be one of {ON_DIVERGENCE}, "
                                 f"got {on_divergence!r}")
        self.on_divergence = on_divergence
        self.tol = as_float(tol, "tol")
        if not 0.0 <= self.tol < np.inf:
            raise ParameterError(f"tol must be a finite RMS error >= 0, got {tol!r}")
        self.coupling_ = np.zeros((grid.size, self.n_channels))
        self.report_: ConvergenceReport | None = None

    def _gain(self, gain: ArrayLike) -> np.ndarray:
        return as_gain_matrix(gain, self.n_channels, "gain")

    def _butterworth(self):
        if self.cutoff_hz is None:
            return None
        if self.sample_time is None or self.sample_time <= 0:
            raise ParameterError("a Butterworth Q filter (cutoff_hz) needs sample_time > 0 (s)")
        nyquist = 0.5 / self.sample_time
        if not 0.0 < self.cutoff_hz < nyquist:
            raise ParameterError(f"cutoff_hz must lie in (0, {nyquist:g}) Hz (Nyquist of "
                                 f"sample_time = {self.sample_time:g} s), got {self.cutoff_hz!r}")
        from scipy.signal import butter

        b, a = butter(self.filter_order, self.cutoff_hz / nyquist)
        padlen = int(min(self.phase_grid.size - 1, np.ceil(3.0 / (self.cutoff_hz * self.sample_time))))
        return b, a, padlen

    @classmethod
    def for_plant(cls, plant: Any, **kwargs: Any) -> "ILC":
        """An ILC on ``plant.phase_grid`` with ``n_channels`` and ``sample_time`` from the plant."""
        kwargs.setdefault("sample_time", getattr(plant, "sample_time", None))
        return cls(plant.phase_grid, plant.n_channels, **kwargs)

    # --------------------------------------------------------------- update
    def apply_q(self, values: np.ndarray) -> np.ndarray:
        """``Q`` applied to a sequence (M, ...) along the phase axis."""
        out = self.forgetting * np.asarray(values, dtype=float)
        if self._filter is not None:
            b, a, padlen = self._filter
            from scipy.signal import filtfilt

            out = filtfilt(b, a, out, axis=0, padtype="even", padlen=padlen)
        return out

    def on_grid(self, error: ArrayLike, phase: ArrayLike | None = None) -> np.ndarray:
        """The error (N, m) moved onto the ILC grid (M, m), interpolating in phase if needed.

        Raises
        ------
        ParameterError
            When the samples do not match the grid (no ``phase``), the phases do not cover the
            grid, or the error has non-finite values.
        """
        e = np.asarray(error, dtype=float)
        e = e[:, None] if e.ndim == 1 else e
        m, n_s = self.n_channels, self.phase_grid.size
        if e.ndim != 2 or e.shape[1] != m:
            raise ParameterError(f"error must have shape (N, {m}), got {np.shape(error)}")
        if not np.all(np.isfinite(e)):
            raise ParameterError(f"error contains NaN or inf at sample "
                                 f"{int(np.argwhere(~np.isfinite(e))[0, 0])}; a stopped "
                                 "repetition cannot update the coupling")
        if phase is None:
            if e.shape[0] != n_s:
                raise ParameterError(f"mismatched phase grids: the error has {e.shape[0]} samples, "
                                     f"the ILC grid {n_s}; pass the samples' phases to interpolate")
            return e
        x = np.asarray(phase, dtype=float)
        if x.shape != (e.shape[0],) or np.any(np.diff(x) == 0) or not (
                np.all(np.diff(x) > 0) or np.all(np.diff(x) < 0)):
            raise ParameterError(f"phase must be strictly monotonic with one value per error "
                                 f"sample ({e.shape[0]}), got shape {x.shape}")
        lo, hi = self.phase_grid.min(), self.phase_grid.max()
        slack = 1e-9 * max(hi - lo, 1e-300)
        if x.min() > lo + slack or x.max() < hi - slack:
            raise ParameterError(f"mismatched phase grids: the samples cover phases "
                                 f"[{x.min():.6g}, {x.max():.6g}], the ILC grid [{lo:.6g}, {hi:.6g}]")
        order = np.argsort(x)
        return np.stack([np.interp(self.phase_grid, x[order], c[order]) for c in e.T], axis=-1)

    def update(self, error: ArrayLike, phase: ArrayLike | None = None) -> np.ndarray:
        """One learning step ``C <- Q[C + L e(i + lead)]``; returns the new ``coupling_``."""
        e = self.on_grid(error, phase)
        n_s, lead = self.phase_grid.size, self.lead
        shifted = np.zeros_like(e)
        shifted[:n_s - lead] = e[lead:]
        u = self.coupling_ + shifted @ self.gain_matrix.T
        u[n_s - lead:] = u[n_s - lead - 1]
        self.coupling_ = self.apply_q(u)
        return self.coupling_

    def reset(self, coupling: ArrayLike | None = None) -> None:
        """Set ``coupling_`` (default zeros)."""
        shape = (self.phase_grid.size, self.n_channels)
        self.coupling_ = np.zeros(shape) if coupling is None else np.array(coupling, dtype=float)
        if self.coupling_.shape != shape:
            raise ParameterError(f"coupling must have shape {shape}, got {self.coupling_.shape}")

    # ------------------------------------------------------------- analysis
    def _operators(self) -> tuple[np.ndarray, np.ndarray]:
        """``Q E`` (M, M) per channel and ``S`` (M, M)."""
        n_s, lead = self.phase_grid.size, self.lead
        hold = np.eye(n_s)
        hold[n_s - lead:] = 0.0
        hold[n_s - lead:, n_s - lead - 1] = 1.0
        shift = np.eye(n_s, k=lead)
        shift[n_s - lead:] = 0.0
        return self.apply_q(hold), shift

    def iteration_matrix(self, lifted: LiftedSystem) -> np.ndarray:
        """``T = Q E (I - L S P)``, shape (M m, M m), channel-major (block by block)."""
        n_s, m, lead = self.phase_grid.size, self.n_channels, self.lead
        p4 = lifted.P.reshape(m, n_s, m, n_s)
        sp4 = np.zeros_like(p4)
        sp4[:, :n_s - lead] = p4[:, lead:]                    # lead shift, tail rows zero
        a4 = -np.einsum("ac,cibj->aibj", self.gain_matrix, sp4)
        t4 = np.zeros_like(a4)
        for a in range(m):
            for b in range(m):
                block = a4[a, :, b, :]
                if a == b:
                    block[np.arange(n_s), np.arange(n_s)] += 1.0
                elif not np.any(block):
                    continue
                block[n_s - lead:] = block[n_s - lead - 1]     # tail hold E
                t4[a, :, b, :] = self.apply_q(block)
        return t4.reshape(m * n_s, m * n_s)

    def check(self, plant_or_lifted: Any, exact_radius: bool = False,
              **lift_kwargs: Any) -> ConvergenceReport:
        """Lifted convergence check; builds P with :func:`lifted_matrix` unless given one.

        The spectral radius of a (block) triangular T is read off its diagonal. Otherwise it
        needs a dense eigen-decomposition (O(n^3)); when ``||T||_2 < 1`` already proves
        convergence that is skipped unless ``exact_radius`` and the report gives the bound
        ``rho <= ||T||_2`` (``radius_is_bound``).
        """
        lifted = (plant_or_lifted if isinstance(plant_or_lifted, LiftedSystem)
                  else lifted_matrix(plant_or_lifted, **lift_kwargs))
        if lifted.P.shape[0] != self.phase_grid.size * self.n_channels:
            raise ParameterError(f"mismatched phase grids: P is {lifted.P.shape}, the ILC needs "
                                 f"{self.phase_grid.size * self.n_channels} rows")
        self.lifted_ = lifted
        t_mat = self.iteration_matrix(lifted)
        n_s, m = self.phase_grid.size, self.n_channels
        blocks = t_mat.reshape(m, n_s, m, n_s)
        tol = 1e-12 * max(np.abs(t_mat).max(), 1e-300)
        upper = [[np.abs(np.triu(blocks[a, :, b, :], 1)).max() for b in range(m)]
                 for a in range(m)]
        cross = max((np.abs(blocks[a, :, b, :]).max() for a in range(m) for b in range(m)
                     if a != b), default=0.0)
        if cross <= tol:
            # channels that do not interact: one M x M block each (cheaper, exact)
            groups, tri = [], []
            for c in range(m):            # channels with the same dynamics (to 1e-8) once
                g = blocks[c, :, c, :]
                if not any(np.abs(g - h).max() <= 1e-8 * np.abs(h).max() for h in groups):
                    groups.append(g)
                    tri.append(upper[c][c] <= tol)
            norm = max(_two_norm(g) for g in groups)
            triangular = all(tri)
            rho = (max(_spectral_radius(g, t) for g, t in zip(groups, tri))
                   if exact_radius or triangular or norm >= 1.0 else float("nan"))
        else:
            triangular = max(max(row) for row in upper) <= tol
            norm = _two_norm(t_mat)
            if triangular:                  # block lower triangular: m x m diagonal blocks
                diag = np.einsum("aibi->iab", blocks)
                rho = float(np.abs(np.linalg.eigvals(diag)).max())
            else:
                rho = (_spectral_radius(t_mat, False) if exact_radius or norm >= 1.0
                       else float("nan"))
        bound = not np.isfinite(rho)
        if bound:                   # skipped (norm < 1) or ARPACK failed: rho <= ||T||_2
            rho = norm
        p4 = lifted.P.reshape(m, n_s, m, n_s)
        rows = np.arange(n_s - self.lead)
        markov = np.moveaxis(p4[:, rows + self.lead][:, :, :, rows], 1, 0)   # (i, a, b, i')
        markov = markov[rows, :, :, rows]                                    # S P diagonal blocks
        p_eig = np.linalg.eigvals(markov)                  # first Markov parameters p_1(i)
        p_min, p_max = float(p_eig.real.min()), float(p_eig.real.max())
        interval = None
        isotropic = np.allclose(self.gain_matrix, self.gain_matrix[0, 0] * np.eye(m))
        if (self._filter is None and triangular and isotropic and p_min > 0
                and np.abs(p_eig.imag).max() <= 1e-12 * p_max):
            q = self.forgetting               # |q (1 - L p)| < 1 for every first Markov parameter
            interval = ((1.0 - 1.0 / q) / p_min, (1.0 + 1.0 / q) / p_max)
        self.report_ = ConvergenceReport(rho, norm, n_s, m, lifted.method, (p_min, p_max),
                                         interval, bool(triangular), bound)
        return self.report_

    def fixed_point(self, lifted: LiftedSystem | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Predicted ``(C_inf, e_inf)``, each (M, m), of the linearised loop (needs rho < 1)."""
        lifted = getattr(self, "lifted_", None) if lifted is None else lifted
        if lifted is None:
            raise ParameterError("fixed_point needs a lifted system; call check(plant) first")
        qe, shift = self._operators()
        m = self.n_channels
        t_mat = self.iteration_matrix(lifted)
        r = _vec(lifted.r)
        drive = np.kron(np.eye(m), qe) @ (np.kron(self.gain_matrix, shift) @ r)
        c_inf = np.linalg.solve(np.eye(t_mat.shape[0]) - t_mat, drive)
        shape = lifted.e0.shape
        return _unvec(c_inf, shape), _unvec(r - lifted.P @ c_inf, shape)

    # ------------------------------------------------------------- learning
    def _verdict(self, report: ConvergenceReport, n_iterations: int | None = None) -> None:
        """Raise / warn (``on_divergence``) for ``rho >= 1``; warn for ``||T||_2 >= 1``."""
        if self.on_divergence == "ignore" or report.monotone:
            return
        if not report.converges:
            message = (f"{report}. The chosen gains cannot converge: lower the gain (or add "
                       "forgetting / a lower Q cut-off) before learning")
            if self.on_divergence == "raise":
                raise ParameterError(message)
        else:
            n = 10 if n_iterations is None else int(n_iterations)
            message = (f"{report}. rho < 1 only guarantees convergence in the limit; with "
                       f"||T||_2 = {report.norm_bound:.3g} >= 1 the coupling error can grow by "
                       f"up to ||T||_2^j (up to {report.growth_bound(n):.3g}x in {n} "
                       "repetitions) before it decays. For monotone convergence lower the gain "
                       "or add forgetting / a lower Q cut-off until ||T||_2 < 1")
        warnings.warn(message, ILCConvergenceWarning, stacklevel=3)

    def learn(self, plant: Any, n_iterations: int = 10, check: bool = True,
              keep_errors: bool = True, lifted: LiftedSystem | None = None,
              **lift_kwargs: Any) -> ILCHistory:
        """Repeat the task ``n_iterations`` times, learning the coupling between repetitions.

        Before the first repetition (``check=True``) the lifted system is built from impulse
        responses of ``plant`` and checked; gains that cannot converge warn or raise
        (``on_divergence``) before any learning repetition runs (``lifted`` reuses a lifted
        system built beforehand; ``lift_kwargs`` go to :func:`lifted_matrix`). A repetition that does not
        complete (a sensor returned NaN) is recorded and the coupling is left unchanged. After
        the call, ``coupling_`` is the coupling of the last executed repetition.

        With the check, every measured error is compared with the lifted model's prediction
        (``ILCHistory.model_mismatch``); if the mismatch exceeds ``MODEL_MISMATCH_TOL`` (10 %
        of the first error) the verdict was about a model that does not describe the plant,
        and an :class:`ILCConvergenceWarning` says so with the best repetition and how the
        last compares with it.

        Returns
        -------
        ILCHistory
        """
        report = None
        if check:
            report = (self.check(lifted) if lifted is not None
                      else self.check(plant, coupling=self.coupling_, **lift_kwargs))
            self._verdict(report, int(n_iterations))
        m = self.n_channels
        rms, rms_ch, peak = [], [], []
        completed, reasons, errors, mismatch = [], [], [], []
        model = self.lifted_ if report is not None else None
        for j in range(int(n_iterations)):
            predicted = None if model is None else model.predict(self.coupling_)
            rep = plant.run(self.coupling_.copy())
            e = np.asarray(rep.error, dtype=float)
            ok = rep.completed and np.all(np.isfinite(e))
            if predicted is not None:
                mismatch.append(float(np.linalg.norm(e - predicted)) if ok else np.nan)
            completed.append(bool(ok))
            reasons.append("" if ok else (rep.reason or "non-finite error"))
            if not ok:
                rms.append(np.nan), rms_ch.append(np.full(m, np.nan)), peak.append(np.nan)
                errors.append(e) if keep_errors else None
                continue
            rms.append(float(np.sqrt(np.mean(e ** 2))))
            rms_ch.append(np.sqrt(np.mean(e ** 2, axis=0)))
            peak.append(float(np.abs(e).max()))
            if keep_errors:
                errors.append(e)
            if rms[-1] <= self.tol or j == int(n_iterations) - 1:
                break
            self.update(e)
        first = next((np.linalg.norm(err) for err, ok in zip(errors, completed) if ok), np.nan) \
            if keep_errors else (rms[0] * np.sqrt(self.phase_grid.size * m) if rms else np.nan)
        history = ILCHistory(np.array(rms), np.array(rms_ch), np.array(peak),
                             np.array(completed), reasons, errors, report,
                             np.array(mismatch) / first if model is not None and first > 0
                             else None)
        worst = (np.nanmax(history.model_mismatch) if history.model_mismatch is not None
                 and np.isfinite(history.model_mismatch).any() else 0.0)
        if worst > MODEL_MISMATCH_TOL and self.on_divergence != "ignore":
            warnings.warn(
                f"{report}; but the measured errors differ from the lifted model's prediction "
                f"by up to {100 * worst:.3g} % of the first error (best repetition "
                f"{history.best_iteration}, the last is {history.final_over_best:.3g}x the best): "
                f"P (by {report.method!r}) does not describe this plant (time-varying or "
                "nonlinear, e.g. contact switching), so the verdict above is about the model. "
                "Lift it with method='full' at the operating point, or lower the gain",
                ILCConvergenceWarning, stacklevel=2)
        return history
