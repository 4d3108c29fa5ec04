"""Time normalisation of example movements into output vectors (Ude et al. 2010, spec 1.4).

``normalize_examples`` samples every example at the same normalised instants
``s_j = j / (M - 1)`` of its own duration and stacks ``Z_k = [y_k(s_0 T_k) .. y_k(s_{M-1} T_k),
T_k]``; ``outputs_to_trajectory`` turns one such vector back into a trajectory;
``lwr_output_scale`` gives the per-output scales that make the LWR cross-validation criterion
a relative movement error.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from ..core.trajectory import Trajectory
from ..core.validation import check_sample_count
from ..errors import ParameterError, TrajectoryError

__all__ = ["as_trajectory", "lwr_output_scale", "normalize_examples", "outputs_to_trajectory"]


def as_trajectory(example: Any, index: int) -> Trajectory:
    """A Trajectory as is; a fitted primitive is rolled out with its defaults."""
    if isinstance(example, Trajectory):
        return example
    rollout = getattr(example, "rollout", None)
    if callable(rollout):
        traj = rollout()
        if isinstance(traj, Trajectory):
            return traj
    raise TrajectoryError(f"example {index} must be a Trajectory or a fitted primitive with "
                          f"rollout(), got {type(example).__name__}")


def normalize_examples(examples: Sequence[Any], n_samples: int) -> tuple[np.ndarray, int]:
    """Output matrix ``Z`` of shape ``(K, M n + 1)`` and the number of dimensions ``n``.

    Row k holds the positions of example k at ``t_0 + s_j T_k`` (cubic Hermite interpolation
    through the samples and velocities), flattened sample-major, then the duration ``T_k``
    (Ude, Gams, Asfour & Morimoto 2010, IEEE T-RO 26(5), sec. III).

    Parameters
    ----------
    examples : sequence of Trajectory or fitted primitive
        K example movements of equal dimension n.
    n_samples : int
        M, the number of normalised instants (>= 2).
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) \
            or n_samples < 2:
        raise ParameterError(f"n_samples must be an integer >= 2, got {n_samples!r:.60}")
    check_sample_count(n_samples, "n_samples")
    if isinstance(examples, (str, bytes, Trajectory)) or not np.iterable(examples):
        raise ParameterError(f"examples must be a sequence of Trajectory objects or fitted "
                             f"primitives, got {type(examples).__name__}")
    trajs = [as_trajectory(e, i) for i, e in enumerate(examples)]
    if not trajs:
        raise ParameterError("at least one example is needed")
    dims = {tr.n_dims for tr in trajs}
    if len(dims) != 1:
        raise TrajectoryError(f"all examples must have the same dimension, got {sorted(dims)}")
    s = np.linspace(0.0, 1.0, int(n_samples))
    rows = []
    for tr in trajs:
        spline = CubicHermiteSpline(tr.t, tr.y, tr.yd, axis=0)
        positions = spline(tr.t[0] + s * tr.duration)
        rows.append(np.r_[positions.ravel(), tr.duration])
    return np.vstack(rows), dims.pop()


def outputs_to_trajectory(z: np.ndarray, n_dims: int, meta: dict[str, Any] | None = None
                          ) -> Trajectory:
    """The trajectory of one output vector ``z`` (M n + 1,): ``t = s_j T``, positions (M, n).

    Raises
    ------
    ParameterError
        If the duration in ``z`` is not positive (a query far outside the examples).
    """
    duration = float(z[-1])
    if not np.isfinite(duration) or duration <= 0:
        raise ParameterError(f"the predicted duration is {duration!r} s; the query is probably "
                             "far outside the demonstrated range")
    y = np.asarray(z[:-1]).reshape(-1, n_dims)
    t = np.linspace(0.0, duration, y.shape[0])
    return Trajectory(t, y, meta=meta or {})


def lwr_output_scale(outputs: np.ndarray, n_dims: int) -> np.ndarray:
    """Scales ``s_c`` (M n + 1,) of the outputs for the LWR leave-one-out criterion [DES].

    ``s = R sqrt(M)`` for every position and ``s = mean_k T_k`` for the duration, with ``R``
    the movement range (largest per-dimension span of all example positions; 1 if zero), so
    that for one example ``sum_c (dZ_c / s_c)^2 = (position RMSE / R)^2 + (dT / T)^2``: the
    relative errors the generalisation is judged by, independent of units.

    Parameters
    ----------
    outputs : ndarray, shape (K, M n + 1)
        Rows of :func:`normalize_examples`.
    n_dims : int
        n, the movement dimension.
    """
    positions = outputs[:, :-1].reshape(-1, n_dims)
    n_samples = (outputs.shape[1] - 1) // n_dims
    span = float(np.ptp(positions, axis=0).max())
    span = span if span > 0 else 1.0
    duration = float(np.mean(outputs[:, -1]))
    return np.r_[np.full(outputs.shape[1] - 1, span * np.sqrt(n_samples)), duration]
