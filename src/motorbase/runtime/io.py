"""In-process sources and sinks for :class:`~motorbase.runtime.StreamLoop`.

A *source* has ``read(t) -> ndarray | None`` (the newest observation available at loop time
``t`` s, or None when nothing new arrived) and ``exhausted`` (True once it will never deliver
again). A *sink* has ``write(t, y, yd)`` (one command: loop time in s, position and velocity,
each shape (D,)) and ``close()``. These fakes stand in for a robot in tests and examples; the
ROS bag and DDS transports in :mod:`motorbase.runtime.bag` and :mod:`motorbase.runtime.dds`
have the same two methods.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError

__all__ = ["ArraySource", "QueueSource", "ListSink", "StdoutSink"]


class ArraySource:
    """Replay observations (T, D) stamped with times ``t`` (T,) s (default: one per tick).

    ``read(t)`` returns the newest row whose stamp is ``<= t`` that was not returned before
    (rows overtaken between two reads are dropped, as a real subscriber with a queue of one
    would), so a source at a lower rate than the loop yields None on the ticks in between.
    """

    def __init__(self, observations: ArrayLike, t: ArrayLike | None = None,
                 rate_hz: float | None = None) -> None:
        obs = np.asarray(observations, dtype=float)
        if obs.ndim == 1:
            obs = obs[:, None]
        if obs.ndim != 2 or obs.shape[0] == 0:
            raise ParameterError(f"ArraySource: observations must have shape (T, D) with T >= 1, "
                                 f"got {obs.shape}")
        if t is None:
            if rate_hz is None:
                stamps = None
            else:
                if not rate_hz > 0:
                    raise ParameterError(f"ArraySource: rate_hz must be > 0, got {rate_hz}")
                stamps = np.arange(obs.shape[0]) / float(rate_hz)
        else:
            stamps = np.asarray(t, dtype=float)
            if stamps.shape != (obs.shape[0],) or np.any(np.diff(stamps) <= 0):
                raise ParameterError("ArraySource: t must be strictly increasing, one per row")
        self._obs, self._t = obs, stamps
        self._next = 0

    @property
    def exhausted(self) -> bool:
        return self._next >= self._obs.shape[0]

    def read(self, t: float) -> np.ndarray | None:
        if self.exhausted:
            return None
        if self._t is None:
            i = self._next
        else:
            i = int(np.searchsorted(self._t, t + 1e-12, side="right")) - 1
            if i < self._next:
                return None
        self._next = i + 1
        return self._obs[i]


class ListSink:
    """Keep every command in memory: :attr:`t` (n,), :attr:`y`, :attr:`yd` (n, D) after close."""

    def __init__(self) -> None:
        self._t: list[float] = []
        self._y: list[np.ndarray] = []
        self._yd: list[np.ndarray] = []
        self.closed = False

    def write(self, t: float, y: np.ndarray, yd: np.ndarray) -> None:
        self._t.append(float(t))
        self._y.append(np.array(y, dtype=float))
        self._yd.append(np.array(yd, dtype=float))

    def close(self) -> None:
        self.closed = True

    @property
    def t(self) -> np.ndarray:
        return np.asarray(self._t)

    @property
    def y(self) -> np.ndarray:
        return np.asarray(self._y)

    @property
    def yd(self) -> np.ndarray:
        return np.asarray(self._yd)


class StdoutSink:
    """Print each command as one CSV line ``t,y_0..y_{D-1},yd_0..yd_{D-1}``."""

    def __init__(self, stream: TextIO | None = None, precision: int = 6) -> None:
        self.stream: Any = stream if stream is not None else sys.stdout
        self.precision = int(precision)

    def write(self, t: float, y: np.ndarray, yd: np.ndarray) -> None:
        p = self.precision
        values = ",".join(f"{v:.{p}g}" for v in np.concatenate([y, yd]))
        self.stream.write(f"{t:.6f},{values}\n")

    def close(self) -> None:
        self.stream.flush()


class QueueSource:
    """Observations pushed from another thread (e.g. a ROS 2 subscription callback).

    ``push(values)`` is thread-safe; ``read(t)`` returns the newest pushed observation since
    the last read (older ones are dropped, as with a subscriber queue of one) or None.
    ``close()`` marks the source exhausted.
    """

    def __init__(self) -> None:
        import threading

        self._lock = threading.Lock()
        self._latest: np.ndarray | None = None
        self.n_pushed = 0
        self.exhausted = False

    def push(self, values: ArrayLike) -> None:
        arr = np.asarray(values, dtype=float).reshape(-1)
        with self._lock:
            self._latest = arr
            self.n_pushed += 1

    def close(self) -> None:
        self.exhausted = True

    def read(self, t: float) -> np.ndarray | None:
        with self._lock:
            latest, self._latest = self._latest, None
        return latest
