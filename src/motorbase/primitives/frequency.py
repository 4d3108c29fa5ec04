"""Period estimation, transient detection and online frequency/phase tracking for periodic motion.

* :func:`estimate_period` -- offline: the peak of the Hann-windowed, zero-padded power spectrum
  (parabolic interpolation), harmonic disambiguation by the normalised autocorrelation
  (the true period may be a multiple of the strongest line), then **least-squares refinement**:
  the period minimising the residual of a Fourier-series fit (variable projection, bounded
  scalar search). The fit's explained variance is the quality; too little means "no periodicity".
* :func:`transient_end` -- when a demonstration that starts at rest has settled into its rhythm.
* :class:`AdaptiveFrequencyOscillator` -- online: an adaptive-frequency phase oscillator
  (Righetti, Buchli, Ijspeert 2006, Physica D 216) with the Fourier-series feedback of
  Gams, Ijspeert, Schaal, Lenarcic 2009 (Auton. Robots 27) / Petric et al. 2011 (IJRR 30).
* :func:`lock_in_time`, :func:`fundamental_phase`, :func:`drive` -- lock-in measurement and
  driving a rhythmic primitive in phase with an external signal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.trajectory import Trajectory, as_finite_array
from ..errors import ParameterError, TrajectoryError
from ..core.validation import as_float
from ._base import as_positive

__all__ = ["PeriodEstimate", "estimate_period", "transient_end", "AdaptiveFrequencyOscillator",
           "OscillatorTrace", "lock_in_time", "fundamental_phase", "drive", "DrivenRollout"]


@dataclass(frozen=True)
class PeriodEstimate:
    """Result of :func:`estimate_period`.

    Attributes
    ----------
    period : float
        Refined period (s). ``frequency`` = 1 / period (Hz).
    spectral_period : float
        Period of the spectrum peak before disambiguation and refinement (s).
    quality : float
        Fraction of the (detrended) variance explained by the Fourier series at ``period``.
    n_periods : float
        Number of periods in the signal.
    """

    period: float
    spectral_period: float
    quality: float
    n_periods: float

    @property
    def frequency(self) -> float:
        """Hz."""
        return 1.0 / self.period


def _signal(traj_or_t: Trajectory | ArrayLike, y: ArrayLike | None) -> tuple[np.ndarray, np.ndarray]:
    """Uniformly sampled ``(t (T,), y (T, D))`` from a Trajectory or from arrays."""
    traj = traj_or_t if isinstance(traj_or_t, Trajectory) else Trajectory(
        as_finite_array(traj_or_t, "t", ndim=1), as_finite_array(y, "y"))
    if traj.dt is None:
        traj = traj.resample(float(np.median(np.diff(traj.t))))
    return traj.t - traj.t[0], np.asarray(traj.y)


def _fourier_residual(t: np.ndarray, x: np.ndarray, period: float, n_harmonics: int) -> float:
    """``min_c ||x - B c||^2``, ``B = [1, t/t_end, cos(2 pi k t/P), sin(2 pi k t/P)]_{k<=H}``.

    Solved by the normal equations (B has 2H + 2 well-conditioned columns).
    """
    w = 2.0 * np.pi * t / period
    k = np.arange(1, n_harmonics + 1)
    design = np.column_stack([np.ones_like(t), t / t[-1], np.cos(np.outer(w, k)),
                              np.sin(np.outer(w, k))])
    rhs = design.T @ x
    coef = np.linalg.lstsq(design.T @ design, rhs, rcond=None)[0]
    return float(np.sum(x * x) - np.sum(coef * rhs))


def _acf(x: np.ndarray) -> np.ndarray:
    """Normalised unbiased autocorrelation summed over dimensions, lags 0 .. T-1."""
    n = x.shape[0]
    spec = np.fft.rfft(x, 2 * n, axis=0)
    acf = np.fft.irfft(np.sum(np.abs(spec) ** 2, axis=1), 2 * n)[:n]
    acf = acf / (n - np.arange(n))
    return acf / acf[0]


def estimate_period(traj_or_t: Trajectory | ArrayLike, y: ArrayLike | None = None, *,
                    min_periods: float = 2.0, n_harmonics: int = 5,
                    min_quality: float = 0.5) -> PeriodEstimate:
    """Estimate the period of a (multi-dimensional) periodic signal.

    Parameters
    ----------
    traj_or_t : Trajectory or array-like, shape (T,)
        The signal, or its sample times (s) with ``y``.
    y : array-like, shape (T, D) or (T,), optional
        Samples when ``traj_or_t`` holds times.
    min_periods : float, default 2
        The signal must hold at least this many periods (sets the longest detectable period).
    n_harmonics : int, default 5
        Harmonics of the Fourier series used for refinement and quality.
    min_quality : float, default 0.5
        Minimum explained variance for the signal to count as periodic.

    Returns
    -------
    PeriodEstimate

    Raises
    ------
    TrajectoryError
        NaN/inf samples, a constant signal, a signal too short for ``min_periods`` periods of
        its dominant component, or no periodicity (quality below ``min_quality``).
    """
    min_periods = as_positive(min_periods, "min_periods")
    if min_periods < 1.0:
        raise ParameterError(f"min_periods must be >= 1 (the signal must hold at least one "
                             f"period), got {min_periods:g}")
    if isinstance(n_harmonics, bool) or not isinstance(n_harmonics, (int, np.integer)) \
            or not 1 <= n_harmonics <= 64:
        raise ParameterError(f"n_harmonics must be an integer in 1..64, got {n_harmonics!r}")
    min_quality = as_float(min_quality, "min_quality")
    if not 0.0 <= min_quality <= 1.0:
        raise ParameterError(f"min_quality must lie in [0, 1], got {min_quality:g}")
    t, y = _signal(traj_or_t, y)
    n, duration = t.shape[0], float(t[-1])
    dt = duration / (n - 1)
    if n < 16:
        raise TrajectoryError(f"a period estimate needs at least 16 samples, got {n}")
    trend = np.column_stack([np.ones(n), t])
    x = y - trend @ np.linalg.lstsq(trend, y, rcond=None)[0]
    total = float(np.sum(x * x))
    if total <= 1e-24 * n * (1.0 + float(np.max(np.abs(y))) ** 2):
        raise TrajectoryError("the signal is constant (after removing a linear trend): "
                              "no periodicity found")
    n_fft = min(1 << int(np.ceil(np.log2(8 * n))), 1 << 22)
    power = np.sum(np.abs(np.fft.rfft(x * np.hanning(n)[:, None], n_fft, axis=0)) ** 2, axis=1)
    freqs = np.fft.rfftfreq(n_fft, dt)
    f_low = min_periods / duration
    peak_all = int(np.argmax(power[1:])) + 1
    if freqs[peak_all] < f_low:
        raise TrajectoryError(
            f"the signal ({duration:.4g} s) is too short: its dominant component has a period of "
            f"about {1.0 / freqs[peak_all]:.4g} s or more, and a period estimate needs at least "
            f"{min_periods:g} periods; record longer or pass the period explicitly")
    band = np.flatnonzero(freqs >= f_low)
    i = band[int(np.argmax(power[band]))]
    f_peak = freqs[i]
    if 0 < i < power.size - 1:
        la, lb, lc = np.log(power[i - 1:i + 2] + 1e-300)
        f_peak += 0.5 * (la - lc) / (la - 2 * lb + lc) * (freqs[1] - freqs[0])
    p_spec = 1.0 / f_peak
    p_coarse = _disambiguate(x, p_spec, dt, duration / min_periods)
    y = y - y.mean(axis=0)
    p_best = _refine(t, y, p_coarse, duration, n_harmonics)
    quality = 1.0 - _fourier_residual(t, y, p_best, n_harmonics) / total
    if quality < min_quality:
        raise TrajectoryError(
            f"no periodicity found: the best period candidate {p_best:.4g} s explains only "
            f"{100 * quality:.1f}% of the variance (at least {100 * min_quality:.0f}% needed); "
            "is the demonstration periodic?")
    return PeriodEstimate(p_best, float(p_spec), float(quality), duration / p_best)


def _disambiguate(x: np.ndarray, p_spec: float, dt: float, p_max: float) -> float:
    """The smallest multiple ``m p_spec`` (m <= 4) whose autocorrelation is near the best."""
    acf = _acf(x)
    scores = []
    for m in range(1, 5):
        lag = m * p_spec / dt
        if m * p_spec > p_max * (1 + 1e-9) or lag >= acf.size - 2:
            break
        lo, hi = max(1, int(lag * 0.95)), min(acf.size - 1, int(np.ceil(lag * 1.05)) + 1)
        scores.append(float(acf[lo:hi].max()))
    if not scores:
        return p_spec
    best = max(scores)
    m = next(k for k, s in enumerate(scores, 1) if s >= best - 0.1 * abs(best))
    return m * p_spec


def _refine(t: np.ndarray, x: np.ndarray, p0: float, duration: float, n_harmonics: int) -> float:
    """Period minimising the Fourier-series residual near ``p0`` (grid, then bounded Brent).

    The grid search runs on a decimated copy (>= 16 H samples per period), Brent on all samples.
    """
    from scipy.optimize import minimize_scalar   # lazy: scipy.optimize takes ~0.3 s to import

    half_width = min(0.25, 0.5 * p0 / duration)
    grid = p0 * (1.0 + np.linspace(-half_width, half_width, 4 * n_harmonics + 1))
    stride = max(1, int(p0 / (t[1] - t[0]) / (16 * n_harmonics)))
    res = [_fourier_residual(t[::stride], x[::stride], p, n_harmonics) for p in grid]
    j = int(np.argmin(res))
    step = grid[1] - grid[0]
    lo, hi = grid[j] - step, grid[j] + step
    out = minimize_scalar(lambda p: _fourier_residual(t, x, p, n_harmonics), bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-10 * p0})
    return float(out.x)


def transient_end(traj: Trajectory, period: float, tol: float = 0.05) -> float:
    """Time (s from the start) at which a start-up has settled into its rhythm.

    Over a sliding window of one period, the local centre ``c`` (mean) and amplitude ``a``
    (RMS deviation from the mean, Euclidean over dimensions) are compared with the last
    window's. The transient ends at the centre time of the first window from which on every
    window has ``|a - a_end| <= tol a_end`` and ``||c - c_end|| <= tol a_end``
    (spec section 4.2 step 1 [DES]; the local period is not checked separately).

    Raises
    ------
    TrajectoryError
        When the demonstration is shorter than two periods or never settles.
    """
    t, y = _signal(traj, None)
    period = as_positive(period, "period")
    dt = float(t[1] - t[0])
    m = int(round(period / dt))
    if t[-1] < 2 * period or m < 4:
        raise TrajectoryError(f"detecting the end of the transient needs at least two periods "
                              f"({2 * period:.4g} s) sampled at >= 4 samples per period; got "
                              f"{t[-1]:.4g} s at {m} samples per period")
    cs = np.concatenate([np.zeros((1, y.shape[1])), np.cumsum(y, axis=0)])
    cs2 = np.concatenate([np.zeros(1), np.cumsum(np.sum(y * y, axis=1))])
    centre = (cs[m:] - cs[:-m]) / m
    amp = np.sqrt(np.maximum((cs2[m:] - cs2[:-m]) / m - np.sum(centre**2, axis=1), 0.0))
    a_end = amp[-1]
    if a_end <= 0:
        raise TrajectoryError("the demonstration does not oscillate at its end: no rhythm found")
    ok = (np.abs(amp - a_end) <= tol * a_end) & (
        np.linalg.norm(centre - centre[-1], axis=1) <= tol * a_end)
    bad = np.flatnonzero(~ok)
    first = 0 if bad.size == 0 else int(bad[-1]) + 1
    t_end = float(t[first] + 0.5 * m * dt)
    if t[-1] - t_end < period:
        raise TrajectoryError(
            f"the demonstration does not settle into a rhythm: its local amplitude and centre "
            f"stay within {100 * tol:g}% only from t = {t_end:.4g} s, less than one period before "
            f"its end ({t[-1]:.4g} s); record at least one full steady period")
    return t_end


# ----------------------------------------------------------------------- online tracking
@dataclass(frozen=True)
class OscillatorTrace:
    """Per-sample output of :meth:`AdaptiveFrequencyOscillator.track`.

    ``t`` (T,) s, ``frequency`` (T,) Hz, ``phase`` (T,) rad (unwrapped), ``estimate`` (T,) the
    Fourier-series reconstruction ``yhat`` of the input.
    """

    t: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    estimate: np.ndarray


class AdaptiveFrequencyOscillator:
    """Adaptive-frequency phase oscillator with a Fourier-series model of the input.

    Equations (Righetti et al. 2006; Gams et al. 2009; Petric et al. 2011), input ``y(t)``::

        e         = y - yhat(phi),   yhat = a_0 + sum_{k=1..H} a_k cos(k phi) + b_k sin(k phi)
        dphi/dt   = Omega - K_phi e sin(phi)
        dOmega/dt =       - K_Omega e sin(phi)
        da_k/dt   = 2 eta e cos(k phi),  db_k/dt = 2 eta e sin(k phi),  da_0/dt = eta e

    Choices of motorbase [DES]: ``b_1 = 0`` is held, so phase 0 is the maximum of the input's
    fundamental (the phase is anchored, and the model cannot absorb a phase drift in its
    fundamental); the gains follow the current frequency and amplitude,
    ``K_phi = 4 zeta kappa Omega / A``, ``K_Omega = 2 kappa^2 Omega^2 / A``, ``eta = lambda Omega``
    (``A = max(a_1, sigma/2)``, ``sigma`` a running standard deviation of ``y``), so the averaged
    loop is ``s^2 + 2 zeta kappa Omega s + (kappa Omega)^2`` -- lock-in in a fixed number of
    periods at any frequency and amplitude. Integration: explicit Euler with ``substeps`` per
    sample, the input held over the sample.

    Parameters
    ----------
    frequency0 : float, default 1
        Initial frequency guess (Hz).
    n_harmonics : int, default 4
        H.
    kappa : float, default 0.3
        Loop bandwidth in units of the oscillation frequency (rad/rad).
    zeta : float, default 1
        Damping ratio of the averaged loop.
    learning_rate : float, default 0.3
        ``lambda``: Fourier coefficients' rate in units of the frequency.
    substeps : int, default 2
    """

    def __init__(self, frequency0: float = 1.0, n_harmonics: int = 4, kappa: float = 0.3,
                 zeta: float = 1.0, learning_rate: float = 0.3, substeps: int = 2) -> None:
        self.frequency0 = as_positive(frequency0, "frequency0")
        if not isinstance(n_harmonics, (int, np.integer)) or n_harmonics < 1:
            raise ParameterError(f"n_harmonics must be an integer >= 1, got {n_harmonics!r}")
        if not isinstance(substeps, (int, np.integer)) or substeps < 1:
            raise ParameterError(f"substeps must be an integer >= 1, got {substeps!r}")
        if n_harmonics > 64 or substeps > 1000:
            raise ParameterError(f"n_harmonics <= 64 and substeps <= 1000 are supported, got "
                                 f"{n_harmonics} and {substeps}")
        self.n_harmonics, self.substeps = int(n_harmonics), int(substeps)
        self.kappa = as_positive(kappa, "kappa")
        self.zeta = as_positive(zeta, "zeta")
        self.learning_rate = as_positive(learning_rate, "learning_rate")
        self.reset()

    def reset(self) -> None:
        """Back to phase 0, the initial frequency and an empty waveform model."""
        self.phase = 0.0
        self.omega = 2.0 * math.pi * self.frequency0
        self.a = [0.0] * (self.n_harmonics + 1)
        self.b = [0.0] * (self.n_harmonics + 1)
        self._mean: float | None = None
        self._var = 0.0

    @property
    def frequency(self) -> float:
        """Current frequency estimate (Hz)."""
        return self.omega / (2.0 * math.pi)

    def update(self, value: float, dt: float) -> tuple[float, float]:
        """Feed one sample held for ``dt`` s; return ``(phase (rad, unwrapped), frequency (Hz))``."""
        value, dt = float(value), float(dt)
        if not math.isfinite(value):
            raise TrajectoryError(f"the tracked signal has a non-finite sample {value!r}")
        if not 0.0 < dt < math.inf:
            raise ParameterError(f"dt must be a positive finite sample time (s), got {dt!r}; "
                                 "samples must arrive in increasing time")
        if self._mean is None:
            self._mean = value
        h = dt / self.substeps
        a, b, n_h = self.a, self.b, self.n_harmonics
        for _ in range(self.substeps):
            phi, om = self.phase, self.omega
            lam = min(1.0, h * om / (4.0 * math.pi))        # running moments over ~2 periods
            self._mean += lam * (value - self._mean)
            self._var += lam * ((value - self._mean) ** 2 - self._var)
            c1, s1 = math.cos(phi), math.sin(phi)
            cos_k, sin_k = [1.0, c1], [0.0, s1]
            for k in range(2, n_h + 1):                      # Chebyshev recurrences
                cos_k.append(2.0 * c1 * cos_k[-1] - cos_k[-2])
                sin_k.append(2.0 * c1 * sin_k[-1] - sin_k[-2])
            e = value - sum(a[k] * cos_k[k] + b[k] * sin_k[k] for k in range(n_h + 1))
            amp = max(a[1], 0.5 * math.sqrt(self._var), 1e-12)
            drive = e * s1 / amp
            eta = self.learning_rate * om
            for k in range(n_h + 1):
                a[k] += h * eta * (2.0 if k else 1.0) * e * cos_k[k]
                if k >= 2:
                    b[k] += h * eta * 2.0 * e * sin_k[k]
            self.phase = phi + h * (om - 4.0 * self.zeta * self.kappa * om * drive)
            self.omega = max(om - h * 2.0 * (self.kappa * om) ** 2 * drive, 1e-3 * self.frequency0)
        return self.phase, self.frequency

    def estimate(self) -> float:
        """The model's current reconstruction ``yhat(phi)``."""
        return sum(self.a[k] * math.cos(k * self.phase) + self.b[k] * math.sin(k * self.phase)
                   for k in range(self.n_harmonics + 1))

    def track(self, t: ArrayLike, y: ArrayLike) -> OscillatorTrace:
        """Run :meth:`update` over a recorded 1-D signal (``t`` (T,) s, ``y`` (T,))."""
        t = as_finite_array(t, "t", ndim=1)
        y = as_finite_array(y, "y", ndim=1)
        if t.shape != y.shape or t.size < 2:
            raise TrajectoryError(f"t and y must be equal 1-D shapes (>= 2), got {t.shape}, {y.shape}")
        _increasing(t, "t")
        dts = np.diff(t, prepend=t[0] - (t[1] - t[0]))
        out = np.empty((3, t.size))
        for j in range(t.size):
            out[0, j], out[1, j] = self.update(y[j], dts[j])[::-1]
            out[2, j] = self.estimate()
        return OscillatorTrace(t, out[0], out[1], out[2])


def _increasing(t: np.ndarray, name: str) -> None:
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        i = int(np.argmax(steps <= 0.0))
        raise TrajectoryError(f"{name} must be strictly increasing; {name}[{i + 1}] = "
                              f"{float(t[i + 1]):g} s is not after {name}[{i}] = {float(t[i]):g} s")


def lock_in_time(t: ArrayLike, estimate: ArrayLike, reference: ArrayLike, tol: float = 0.01,
                 t_start: float | None = None) -> float:
    """Time (s after ``t_start``) from which ``|estimate - reference| <= tol |reference|`` holds
    for every later sample; ``inf`` if it never does. ``reference`` scalar or shape (T,)."""
    t = as_finite_array(t, "t", ndim=1)
    est = as_finite_array(estimate, "estimate", ndim=1)
    if t.size < 1 or est.shape != t.shape:
        raise ParameterError(f"t and estimate must be 1-D of the same length (>= 1), got "
                             f"shapes {t.shape} and {est.shape}")
    reference = as_finite_array(reference, "reference")
    if reference.shape not in ((), t.shape):
        raise ParameterError(f"reference must be a scalar or of shape {t.shape}, got "
                             f"{reference.shape}")
    ref = np.broadcast_to(reference, est.shape)
    tol = as_float(tol, "tol")
    if not 0.0 <= tol < math.inf:
        raise ParameterError(f"tol must be a finite relative tolerance >= 0, got {tol:g}")
    t_start = float(t[0]) if t_start is None else as_float(t_start, "t_start")
    if not math.isfinite(t_start):
        raise ParameterError(f"t_start must be finite, got {t_start:g}")
    after = t >= t_start
    bad = after & ~(np.abs(est - ref) <= tol * np.abs(ref))
    if not bad.any():
        return 0.0
    last = int(np.flatnonzero(bad)[-1])
    return float(t[last + 1] - t_start) if last + 1 < t.size else math.inf


def fundamental_phase(values: ArrayLike) -> np.ndarray:
    """Angle ``theta`` with ``fundamental(phi) ~ cos(phi - theta)`` for samples on ``phi = 2 pi j/M``.

    ``values`` shape (M, ...) over one period; returns shape (...).
    """
    v = as_finite_array(values, "values")
    if v.ndim < 1 or v.shape[0] < 3:
        raise TrajectoryError(f"values must hold at least 3 samples of one period along axis 0, "
                              f"got shape {v.shape}")
    phi = 2.0 * np.pi * np.arange(v.shape[0]) / v.shape[0]
    c1 = np.tensordot(np.exp(-1j * phi), v, axes=(0, 0))   # = (M/2) A exp(-i theta)
    return -np.angle(c1)


@dataclass(frozen=True)
class DrivenRollout:
    """Result of :func:`drive`: the primitive's output, the oscillator's estimates, lock-in."""

    trajectory: Trajectory
    frequency: np.ndarray
    phase: np.ndarray
    lock_in_time: float


def drive(primitive: Any, t: ArrayLike, signal: ArrayLike, oscillator: AdaptiveFrequencyOscillator | None = None,
          dim: int = 0, y0: ArrayLike | None = None, tol: float = 0.01,
          reference_frequency: ArrayLike | None = None) -> DrivenRollout:
    """Drive a fitted rhythmic primitive in phase with an external 1-D signal.

    Each sample updates the oscillator; the primitive's runner then steps at phase
    ``phi_osc + theta`` and ``tau = 1/Omega`` (``theta``: :func:`fundamental_phase` of the
    primitive's learned cycle in dimension ``dim``), so the fundamentals of output ``dim`` and
    signal peak together. Lock-in is measured against ``reference_frequency`` (Hz) if given,
    else against the final estimate.
    """
    t = as_finite_array(t, "t", ndim=1)
    signal = as_finite_array(signal, "signal", ndim=1)
    if t.size < 2 or signal.shape != t.shape:
        raise TrajectoryError(f"t and signal must be 1-D of the same length (>= 2), got shapes "
                              f"{t.shape} and {signal.shape}")
    _increasing(t, "t")
    n_dims = primitive.n_dims_
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or not 0 <= dim < n_dims:
        raise ParameterError(f"dim must be an integer in 0..{n_dims - 1} (the primitive has "
                             f"{n_dims} dimensions), got {dim!r}")
    osc = oscillator or AdaptiveFrequencyOscillator(frequency0=1.0 / primitive.period_)
    cycle = primitive.cycle()
    theta = float(fundamental_phase(cycle.y[:-1, dim]))
    dt = float(np.median(np.diff(t)))
    runner = primitive.runner(y0=y0, dt=dt)
    ys, yds = [runner.y], [runner.yd]
    freq, phase = np.empty(t.size), np.empty(t.size)
    for j in range(t.size):
        phase[j], freq[j] = osc.phase, osc.frequency       # estimates at t_j from samples < j
        if j:   # the step t_{j-1} -> t_j starts at the phase estimated for t_{j-1}
            y, yd = runner.step_at(phase[j - 1] + theta, 1.0 / (2.0 * math.pi * freq[j - 1]))
            ys.append(y.copy())
            yds.append(yd.copy())
        osc.update(signal[j], dt)
    ref = freq[-1] if reference_frequency is None else reference_frequency
    traj = Trajectory(t, np.array(ys), np.array(yds), meta={"primitive": "driven"})
    return DrivenRollout(traj, freq, phase, lock_in_time(t, freq, ref, tol))
