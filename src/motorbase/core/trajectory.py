"""``Trajectory``: an immutable, validated, time-stamped sequence of states.

A trajectory holds sample times ``t`` (shape ``(T,)``, seconds, strictly increasing),
positions ``y`` (shape ``(T, D)``) and their first and second time derivatives
``yd`` and ``ydd`` (same shape). When derivatives are not given they are computed
by second-order finite differences (``numpy.gradient`` with ``edge_order=2``, which
handles non-uniform spacing and is exact for quadratic signals).
"""

from __future__ import annotations

import csv
import io
import json
import zipfile
import zlib
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError, SerializationError, TrajectoryError
from .csvfile import read_csv_table
from .validation import as_path, as_positive, n_samples

__all__ = ["Trajectory", "as_finite_array", "as_trajectory", "TRAJECTORY_FORMAT_VERSION"]

TRAJECTORY_FORMAT_VERSION = 1
_UNIFORM_RTOL = 1e-6


def as_finite_array(value: ArrayLike, name: str, ndim: int | None = None) -> np.ndarray:
    """Convert ``value`` to a float64 array, raising ``TrajectoryError`` on NaN/inf.

    Parameters
    ----------
    value : array-like
        The values to check.
    name : str
        Name used in the error message.
    ndim : int, optional
        Required number of dimensions.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be numeric, got {type(value).__name__}: {exc}") from None
    if ndim is not None and arr.ndim != ndim:
        raise TrajectoryError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise TrajectoryError(
            f"{name} contains a non-finite value ({float(arr[idx]):g}) at index {idx}; "
            "all samples must be finite"
        )
    return arr


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float, copy=True)
    arr.setflags(write=False)
    return arr


def _as_2d(y: np.ndarray, name: str, n_steps: int) -> np.ndarray:
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2:
        raise TrajectoryError(f"{name} must have shape (T, D) or (T,), got {y.shape}")
    if y.shape[0] != n_steps:
        raise TrajectoryError(f"{name} has {y.shape[0]} samples but t has {n_steps}")
    if y.shape[1] == 0:
        raise TrajectoryError(f"{name} has no dimensions (shape {y.shape})")
    return y


class Trajectory:
    """Immutable sampled trajectory ``y(t)`` with derivatives.

    Parameters
    ----------
    t : array-like, shape (T,)
        Sample times in seconds, strictly increasing, at least 2 samples.
    y : array-like, shape (T, D) or (T,)
        Positions (any unit; say which in ``meta["units"]``). A 1-D array is one dimension.
    yd, ydd : array-like, shape (T, D), optional
        Velocities and accelerations. Computed by second-order finite differences
        (``numpy.gradient``, ``edge_order=2``; first-order with only 2 samples) when absent.
    meta : mapping, optional
        JSON-serialisable metadata (name, units, labels ...).

    Raises
    ------
    TrajectoryError
        On non-finite values (with the offending index), wrong shapes, fewer than 2
        samples, or time that does not strictly increase (with the offending index).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> traj = Trajectory(t, np.c_[t, t**2])
    >>> traj.n_dims, traj.duration
    (2, 1.0)
    """

    __slots__ = ("_t", "_y", "_yd", "_ydd", "_meta")

    def __init__(
        self,
        t: ArrayLike,
        y: ArrayLike,
        yd: ArrayLike | None = None,
        ydd: ArrayLike | None = None,
        meta: Mapping[str, Any] | None = None,
    ) -> None:
        t_arr = as_finite_array(t, "t", ndim=1)
        n = t_arr.shape[0]
        if n < 2:
            raise TrajectoryError(f"a trajectory needs at least 2 samples, got {n}")
        steps = np.diff(t_arr)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise TrajectoryError(
                f"t must be strictly increasing; t[{i + 1}] = {float(t_arr[i + 1])!r} "
                f"is not after t[{i}] = {float(t_arr[i])!r}"
            )
        y_arr = _as_2d(as_finite_array(y, "y"), "y", n)
        derivs = []
        for name, value in (("yd", yd), ("ydd", ydd)):
            if value is None:
                derivs.append(None)
                continue
            arr = _as_2d(as_finite_array(value, name), name, n)
            if arr.shape != y_arr.shape:
                raise TrajectoryError(f"{name} has shape {arr.shape}, y has {y_arr.shape}")
            derivs.append(_frozen(arr))
        object.__setattr__(self, "_t", _frozen(t_arr))
        object.__setattr__(self, "_y", _frozen(y_arr))
        object.__setattr__(self, "_yd", derivs[0])
        object.__setattr__(self, "_ydd", derivs[1])
        if meta is not None and not isinstance(meta, Mapping):
            raise TrajectoryError(f"meta must be a mapping (dict), got {type(meta).__name__}")
        object.__setattr__(self, "_meta", dict(meta or {}))

    def _derivative(self, values: np.ndarray) -> np.ndarray:
        order = 2 if self._t.shape[0] >= 3 else 1
        return _frozen(np.gradient(values, self._t, axis=0, edge_order=order))

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Trajectory is immutable; build a new one instead")

    # ------------------------------------------------------------------ views
    @property
    def t(self) -> np.ndarray:
        """Sample times, shape (T,), seconds (read-only)."""
        return self._t

    @property
    def y(self) -> np.ndarray:
        """Positions, shape (T, D) (read-only)."""
        return self._y

    @property
    def yd(self) -> np.ndarray:
        """Velocities, shape (T, D), units of y per second (read-only; computed on first use)."""
        if self._yd is None:
            object.__setattr__(self, "_yd", self._derivative(self._y))
        return self._yd

    def start_velocity(self) -> np.ndarray:
        """``yd[0]``, shape (D,) (a copy), without differentiating the whole trajectory.

        When velocities were not given, ``yd`` is ``numpy.gradient(y, t, edge_order=2)``,
        whose first row is the one-sided second-order formula on the first three samples
        (uniform or non-uniform branch, chosen as numpy does); it is evaluated here with the
        same coefficients, so the value is the same at the cost of three rows instead of T.
        """
        if self._yd is not None or self.n_steps < 3:   # given (or 2-sample) velocities
            return self.yd[0].copy()
        y, steps = self._y, np.diff(self._t)
        if (steps == steps[0]).all():                    # numpy.gradient's uniform branch
            a, b, c = -1.5 / steps[0], 2.0 / steps[0], -0.5 / steps[0]
        else:
            dx1, dx2 = steps[0], steps[1]
            a = -(2.0 * dx1 + dx2) / (dx1 * (dx1 + dx2))
            b = (dx1 + dx2) / (dx1 * dx2)
            c = -dx1 / (dx2 * (dx1 + dx2))
        return a * y[0] + b * y[1] + c * y[2]

    @property
    def ydd(self) -> np.ndarray:
        """Accelerations, shape (T, D), units of y per second squared (read-only; computed on
        first use as the finite-difference derivative of ``yd``)."""
        if self._ydd is None:
            object.__setattr__(self, "_ydd", self._derivative(self.yd))
        return self._ydd

    @property
    def meta(self) -> dict[str, Any]:
        """A copy of the metadata."""
        return dict(self._meta)

    @property
    def n_steps(self) -> int:
        """Number of samples T."""
        return int(self._t.shape[0])

    @property
    def n_dims(self) -> int:
        """Number of dimensions D."""
        return int(self._y.shape[1])

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` in seconds."""
        return float(self._t[-1] - self._t[0])

    @property
    def dt(self) -> float | None:
        """The sampling step if uniform (relative tolerance 1e-6), else ``None``."""
        steps = np.diff(self._t)
        mean = float(steps.mean())
        if np.all(np.abs(steps - mean) <= _UNIFORM_RTOL * mean):
            return mean
        return None

    def __len__(self) -> int:
        return self.n_steps

    def __repr__(self) -> str:
        name = self._meta.get("name")
        label = f" {name!r}" if name else ""
        return (
            f"Trajectory{label}(T={self.n_steps}, D={self.n_dims}, "
            f"t=[{self._t[0]:.6g}, {self._t[-1]:.6g}] s)"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Trajectory):
            return NotImplemented
        return (
            np.array_equal(self._t, other._t)
            and np.array_equal(self._y, other._y)
            and np.array_equal(self.yd, other.yd)
            and np.array_equal(self.ydd, other.ydd)
            and self._meta == other._meta
        )

    __hash__ = None  # type: ignore[assignment]

    # -------------------------------------------------------------- transforms
    def with_meta(self, **meta: Any) -> "Trajectory":
        """Return a copy with ``meta`` updated by the keyword arguments."""
        merged = {**self._meta, **meta}
        return Trajectory(self._t, self._y, self._yd, self._ydd, merged)

    def resample(self, dt: float) -> "Trajectory":
        """Resample on a uniform grid of step ``dt`` from ``t[0]`` to at most ``t[-1]``.

        The grid may hold at most :func:`motorbase.core.validation.max_samples` samples
        (checked before allocating). Positions and velocities are interpolated by a piecewise
        cubic Hermite spline
        through ``(t, y, yd)`` (``scipy.interpolate.CubicHermiteSpline``); velocities and
        accelerations are the spline's first and second derivatives.
        """
        from scipy.interpolate import CubicHermiteSpline

        try:
            dt = as_positive(dt, "dt")
            n = n_samples(self.duration, dt, "the trajectory's duration")
        except ParameterError as exc:
            raise TrajectoryError(str(exc)) from None
        t_new = self._t[0] + dt * np.arange(n)
        spline = CubicHermiteSpline(self._t, self._y, self.yd, axis=0)
        return Trajectory(t_new, spline(t_new), spline(t_new, 1), spline(t_new, 2), self._meta)

    def slice(self, t0: float, t1: float) -> "Trajectory":
        """The samples with ``t0 <= t <= t1`` (at least 2), derivatives kept."""
        mask = (self._t >= t0) & (self._t <= t1)
        if mask.sum() < 2:
            raise TrajectoryError(
                f"slice [{t0}, {t1}] s holds {int(mask.sum())} samples; at least 2 are needed "
                f"(trajectory spans [{self._t[0]}, {self._t[-1]}] s)"
            )
        return Trajectory(self._t[mask], self._y[mask], self.yd[mask], self.ydd[mask], self._meta)

    # --------------------------------------------------------------------- I/O
    def to_npz(self, path: str | Path) -> None:
        """Write ``t, y, yd, ydd`` and JSON metadata to an ``.npz`` file (no pickle)."""
        header = json.dumps({"format": "motorbase.trajectory", "version": TRAJECTORY_FORMAT_VERSION,
                             "meta": self._meta})
        np.savez(Path(path), t=self._t, y=self._y, yd=self.yd, ydd=self.ydd,
                 header=np.array(header))

    @classmethod
    def from_npz(cls, path: str | Path) -> "Trajectory":
        """Read a trajectory from ``.npz``.

        Files written by :meth:`to_npz` are read with derivatives and metadata; any other
        NPZ with arrays ``t`` and ``y`` is accepted too (derivatives then computed).
        """
        path = Path(as_path(path))
        if path.is_dir():
            raise SerializationError(f"{path}: is a folder, not an NPZ file")
        try:
            with open(path, "rb") as fh:
                magic = fh.read(4)
        except OSError as exc:
            raise SerializationError(f"{path}: cannot read NPZ trajectory: "
                                     f"{exc.strerror or exc}") from None
        if magic not in (b"PK\x03\x04", b"PK\x05\x06"):
            raise SerializationError(f"{path}: not an NPZ file (not a zip archive); write one "
                                     "with Trajectory.to_npz or numpy.savez")
        try:
            with np.load(path, allow_pickle=False) as data:
                keys = set(data.files)
                if not {"t", "y"} <= keys:
                    raise SerializationError(
                        f"{path}: an NPZ trajectory needs arrays 't' and 'y', found {sorted(keys)}"
                    )
                meta: dict[str, Any] = {}
                if "header" in keys:
                    header = json.loads(str(data["header"]))
                    if not isinstance(header, dict):
                        raise SerializationError(f"{path}: the NPZ header is not a JSON object")
                    version = header.get("version")
                    if header.get("format") != "motorbase.trajectory":
                        raise SerializationError(f"{path}: unknown NPZ format {header.get('format')!r}")
                    if version != TRAJECTORY_FORMAT_VERSION:
                        raise SerializationError(
                            f"{path}: trajectory file version {version!r} is not supported "
                            f"(this motorbase reads version {TRAJECTORY_FORMAT_VERSION})"
                        )
                    meta = header.get("meta", {})
                    if not isinstance(meta, dict):
                        raise SerializationError(f"{path}: the NPZ header's meta is not an object")
                yd = data["yd"] if "yd" in keys else None
                ydd = data["ydd"] if "ydd" in keys else None
                arrays = data["t"], data["y"], yd, ydd
        except (SerializationError, TrajectoryError):
            raise
        except zipfile.BadZipFile:
            raise SerializationError(f"{path}: not an NPZ file (not a zip archive); write one "
                                     "with Trajectory.to_npz or numpy.savez") from None
        except (OSError, ValueError, EOFError, KeyError, RecursionError, zipfile.LargeZipFile,
                NotImplementedError, zlib.error) as exc:
            raise SerializationError(f"{path}: cannot read NPZ trajectory: {exc}") from None
        try:
            return cls(*arrays, meta)
        except TrajectoryError as exc:
            raise TrajectoryError(f"{path}: {exc}") from None

    def to_csv(self, path: str | Path | None = None) -> str:
        """Write ``t, y_0 .. y_{D-1}`` as CSV with a header row; return the text.

        Only positions are written; derivatives are recomputed on reading.
        """
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["t"] + [f"y{i}" for i in range(self.n_dims)])
        for ti, yi in zip(self._t, self._y):
            writer.writerow([repr(float(ti))] + [repr(float(v)) for v in yi])
        text = buf.getvalue()
        if path is not None:
            Path(path).write_text(text)
        return text

    @classmethod
    def from_csv(cls, path: str | Path, meta: Mapping[str, Any] | None = None) -> "Trajectory":
        """Read a CSV by the one CSV rule of :mod:`motorbase.core.csvfile`.

        Time (s) is the column named ``t``/``time``/``times``/``timestamp``/``time_s`` in the
        header, else the first column; the other columns are positions. A header row (a first
        row that is not all numbers) is optional. Errors name the file, line and column.
        """
        table = read_csv_table(path, error=TrajectoryError)
        if table.data.shape[1] < 2:
            raise TrajectoryError(f"{path}: need a time column and at least one value column")
        tcol = table.time_index
        values = np.delete(table.data, tcol, axis=1)
        try:
            return cls(table.data[:, tcol], values, meta=meta or {"source": str(path)})
        except TrajectoryError as exc:
            raise TrajectoryError(f"{path}: {exc}") from None


def as_trajectory(value: Any, name: str = "traj") -> Trajectory:
    """``value`` if it is a :class:`Trajectory`, else ``TrajectoryError`` naming ``name``."""
    if not isinstance(value, Trajectory):
        raise TrajectoryError(f"{name} must be a motorbase.Trajectory, got "
                              f"{type(value).__name__}; build one with Trajectory(t, y)")
    return value
