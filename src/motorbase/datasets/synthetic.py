"""Synthetic demonstrations with closed-form derivatives, for tests, examples and benchmarks.

``minimum_jerk``     point-to-point minimum-jerk movement (Flash & Hogan 1985).
``sinusoid``         a sampled sine per dimension (for periodic primitives).
``workload_a_demo``  the benchmark's workload A: 7-D, 1000 samples at dt = 1 ms, minimum jerk
                     plus a Hann-windowed sinusoid per dimension, fixed seed
                     (``benchmarks/bench_dmp.py`` draws the same numbers in the same order).
``add_noise``        white Gaussian measurement noise on positions, seeded.

Every generator returns a :class:`~motorbase.core.Trajectory` whose velocities and
accelerations are the exact derivatives of the closed form, not finite differences.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..core.trajectory import Trajectory
from ..errors import ParameterError
from ..core.validation import as_float, as_int, as_positive, check_sample_count

__all__ = ["minimum_jerk", "sinusoid", "workload_a_demo", "add_noise", "uniform_grid"]

_GRID_RTOL = 1e-6



def _vector(value: ArrayLike, name: str) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be numeric, got {value!r}") from None
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be a finite scalar or vector (D,), got {value!r}")
    return arr


def _broadcast(**arrays: np.ndarray) -> list[np.ndarray]:
    try:
        return list(np.broadcast_arrays(*arrays.values()))
    except ValueError:
        shapes = ", ".join(f"{k} {v.shape}" for k, v in arrays.items())
        raise ParameterError(f"shapes do not match ({shapes}); give vectors of one length D "
                             "or scalars") from None


def uniform_grid(duration: float, dt: float) -> np.ndarray:
    """Sample times ``k dt`` for ``k = 0 .. n`` with ``n dt = duration``.

    Parameters
    ----------
    duration, dt : float
        Length and step in seconds; ``duration`` must be a whole number of steps
        (relative tolerance 1e-6), so the grid ends exactly at ``duration``.

    Returns
    -------
    ndarray, shape (n + 1,)
    """
    duration = as_positive(duration, "duration")
    dt = as_positive(dt, "dt")
    steps = duration / dt
    check_sample_count(steps + 1.0, f"duration = {duration:g} s with dt = {dt:g} s")
    n = round(steps)
    if n < 1 or abs(steps - n) > _GRID_RTOL * max(steps, 1.0):
        lo, hi = max(int(np.floor(steps)), 1) * dt, int(np.ceil(steps)) * dt
        raise ParameterError(
            f"duration = {duration!r} s is not a whole number of steps dt = {dt!r} s "
            f"({steps:.6g} steps); use e.g. duration = {lo:.6g} s or {hi:.6g} s"
        )
    t = dt * np.arange(n + 1)
    t[-1] = duration
    return t


def minimum_jerk(y0: ArrayLike, g: ArrayLike, duration: float, dt: float) -> Trajectory:
    """Minimum-jerk point-to-point movement from ``y0`` to ``g`` in ``duration`` seconds.

    The fifth-order polynomial with zero velocity and acceleration at both ends
    (Flash & Hogan 1985, J. Neurosci. 5(7):1688-1703, eq. 2)::

        y(t) = y0 + (g - y0) (10 s^3 - 15 s^4 + 6 s^5),   s = t / duration

    Velocities and accelerations are its exact derivatives; the peak speed is
    ``1.875 |g - y0| / duration`` at ``s = 1/2``.

    Parameters
    ----------
    y0, g : float or array-like, shape (D,)
        Start and goal (any unit); a scalar is broadcast against the other.
    duration : float
        Movement time (s); a whole number of steps ``dt``.
    dt : float
        Sampling step (s).

    Returns
    -------
    Trajectory
        ``t`` shape (T,) with ``T = duration / dt + 1``, ``y``, ``yd``, ``ydd`` shape (T, D).
    """
    y0_arr, g_arr = _broadcast(y0=_vector(y0, "y0"), g=_vector(g, "g"))
    t = uniform_grid(duration, dt)
    s = (t / t[-1])[:, None]
    amp = g_arr - y0_arr
    y = y0_arr + amp * (10 * s**3 - 15 * s**4 + 6 * s**5)
    yd = amp * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    ydd = amp * (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    meta = {"name": "minimum_jerk", "source": "motorbase.datasets.synthetic.minimum_jerk"}
    return Trajectory(t, y, yd, ydd, meta)


def sinusoid(amplitude: ArrayLike, frequency: float, duration: float, dt: float,
             offset: ArrayLike = 0.0, phase: ArrayLike = 0.0) -> Trajectory:
    """Sampled sine ``y(t) = offset + amplitude sin(2 pi frequency t + phase)`` per dimension.

    Parameters
    ----------
    amplitude, offset, phase : float or array-like, shape (D,)
        Amplitude and offset (any unit) and phase (rad), broadcast together.
    frequency : float
        Frequency (Hz).
    duration, dt : float
        Length and step (s); ``duration`` a whole number of steps.

    Returns
    -------
    Trajectory
        Shape (T, D) with exact derivatives.
    """
    amp, off, ph = _broadcast(amplitude=_vector(amplitude, "amplitude"),
                              offset=_vector(offset, "offset"), phase=_vector(phase, "phase"))
    omega = 2.0 * np.pi * np.float64(as_positive(frequency, "frequency"))
    t = uniform_grid(duration, dt)
    arg = omega * t[:, None] + ph
    y = off + amp * np.sin(arg)
    yd = amp * omega * np.cos(arg)
    ydd = -amp * omega**2 * np.sin(arg)
    meta = {"name": "sinusoid", "frequency_hz": float(frequency),
            "source": "motorbase.datasets.synthetic.sinusoid"}
    return Trajectory(t, y, yd, ydd, meta)


def workload_a_demo(n_steps: int = 1000, dt: float = 1e-3, n_dims: int = 7,
                    seed: int = 0) -> Trajectory:
    """The benchmark's workload-A demonstration: minimum jerk plus a windowed sinusoid.

    Per dimension ``d``, with ``s = t / t[-1]`` and ``t = k dt`` for ``k = 0 .. n_steps-1``::

        y_d(t) = a_d + (b_d - a_d) (10 s^3 - 15 s^4 + 6 s^5)
                 + c_d * 0.5 (1 - cos(2 pi s)) * sin(2 pi f_d t)

    Minimum jerk from ``a_d`` to ``b_d`` (Flash & Hogan 1985, eq. 2) plus a Hann-windowed
    sinusoid (Hann window: Blackman & Tukey 1958), so the movement starts and ends at rest
    at ``a`` and ``b``. ``rng = numpy.random.default_rng(seed)`` draws, in this order,
    ``a, b ~ U(-1, 1)^D``, ``c ~ U(0.05, 0.3)^D`` and ``f ~ U(1, 4)^D`` Hz -- the same
    draws as ``benchmarks/bench_dmp.py``.

    Parameters
    ----------
    n_steps : int, default 1000
        Number of samples T (duration ``(T - 1) dt``).
    dt : float, default 1e-3
        Step (s).
    n_dims : int, default 7
        Dimensions D (e.g. the joints of a 7-DoF arm; unitless, think radians).
    seed : int, default 0
        Random seed.

    Returns
    -------
    Trajectory
        Shape (T, D), exact derivatives; ``meta`` holds the drawn parameters.
    """
    for name, value, low in (("n_steps", n_steps, 3), ("n_dims", n_dims, 1)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ParameterError(f"{name} must be an integer >= {low}, got {value!r}")
    dt = as_positive(dt, "dt")
    rng = np.random.default_rng(as_int(seed, "seed", 0))
    check_sample_count(n_steps * n_dims, f"n_steps = {n_steps} in n_dims = {n_dims} dimensions")
    t = np.arange(n_steps) * dt
    span = t[-1]
    s = t / span
    start = rng.uniform(-1.0, 1.0, n_dims)
    goal = rng.uniform(-1.0, 1.0, n_dims)
    amplitude = rng.uniform(0.05, 0.3, n_dims)
    frequency = rng.uniform(1.0, 4.0, n_dims)  # Hz
    omega = 2.0 * np.pi * frequency
    min_jerk = 10 * s**3 - 15 * s**4 + 6 * s**5
    min_jerk_d = (30 * s**2 - 60 * s**3 + 30 * s**4) / span
    min_jerk_dd = (60 * s - 180 * s**2 + 120 * s**3) / span**2
    w = 2.0 * np.pi / span                       # Hann window 0.5 (1 - cos(w t))
    hann = 0.5 * (1.0 - np.cos(2.0 * np.pi * s))
    hann_d = 0.5 * w * np.sin(w * t)
    hann_dd = 0.5 * w**2 * np.cos(w * t)
    sin, cos = np.sin(omega * t[:, None]), np.cos(omega * t[:, None])
    y = start + (goal - start) * min_jerk[:, None] + amplitude * hann[:, None] * sin
    yd = ((goal - start) * min_jerk_d[:, None]
          + amplitude * (hann_d[:, None] * sin + hann[:, None] * omega * cos))
    ydd = ((goal - start) * min_jerk_dd[:, None]
           + amplitude * (hann_dd[:, None] * sin + 2.0 * hann_d[:, None] * omega * cos
                          - hann[:, None] * omega**2 * sin))
    meta = {"name": "workload_a", "seed": int(seed), "start": start.tolist(),
            "goal": goal.tolist(), "amplitude": amplitude.tolist(),
            "frequency_hz": frequency.tolist(),
            "source": "motorbase.datasets.synthetic.workload_a_demo"}
    return Trajectory(t, y, yd, ydd, meta)


def add_noise(traj: Trajectory, std: float, seed: int = 0) -> Trajectory:
    """Add white Gaussian noise of standard deviation ``std`` (units of y) to the positions.

    Derivatives are recomputed from the noisy positions (``Trajectory``'s finite
    differences), as they would be for a measured demonstration.
    """
    if not isinstance(traj, Trajectory):
        raise ParameterError(f"add_noise expects a Trajectory, got {type(traj).__name__}")
    std = as_float(std, "std")
    if not np.isfinite(std) or std < 0.0:
        raise ParameterError(f"std must be >= 0 and finite, got {std!r}")
    rng = np.random.default_rng(as_int(seed, "seed", 0))
    y = traj.y + rng.normal(scale=std, size=traj.y.shape)
    return Trajectory(traj.t, y, meta={**traj.meta, "noise_std": std, "noise_seed": int(seed)})
