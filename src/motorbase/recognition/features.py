"""Passer features: marker positions in the receiver frame, stacked over a short past window.

Yamane, Revfi & Asfour (2013), spec §3.1 [MEM/DES]: the feature of frame ``n`` is

    p_n = [m_n, m_{n-delta}, ..., m_{n-(W-1) delta}]                    (W = 5, delta = 2)

with ``m_n`` (M,) the observed passer markers (hand, elbow, shoulder, object ...) in the
receiver-centred frame; the window carries velocity and direction. Before ``(W-1) delta``
frames exist, missing past frames are the first frame (the passer is assumed to have been
where it was first seen), so the feature is causal from the first sample on.

:class:`FeatureMap` chains, all linear [DES]: :func:`augment` (marker pairs appended as
differences, e.g. the object relative to the hand), :func:`stack_window`,
:func:`difference_matrix` (the motion between stacked frames weighted by ``g``; ``None``
keeps plain positions) and a projection onto the first ``r`` principal axes (the stacked
window is highly redundant: 16 axes hold everything above the 3 mm sensor noise on the
synthetic set), centred and divided by one common scale so the tree sees unit-free, still
Euclidean states ``z = V^T (s D - mu) / sigma``; :meth:`FeatureMap.linear_map` folds the
chain into one matrix. :class:`FeatureStream` is the online, causal ring buffer for one
stream of observations (NaN handling).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError, SerializationError

__all__ = ["FeatureMap", "FeatureStream", "augment", "difference_matrix", "stack_window",
           "window_activity"]

FEATURE_FORMAT = "motorbase.passer_features"
FEATURE_VERSION = 1


def _check_window(window: int, delta: int) -> tuple[int, int]:
    for name, value, high in (("window", window, 1000), ("delta", delta, 100_000)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                or not 1 <= value <= high:
            raise ParameterError(f"{name} must be an integer in 1..{high}, got {value!r:.60}")
    return int(window), int(delta)


def stack_window(markers: ArrayLike, window: int = 5, delta: int = 2) -> np.ndarray:
    """Stacked past-window features of one clip, ``p_n = [m_n, m_{n-delta}, ...]``.

    Parameters
    ----------
    markers : array-like, shape (T, M)
        Marker coordinates per frame (receiver frame, m).
    window, delta : int
        Number of stacked frames W and their spacing in frames.

    Returns
    -------
    ndarray, shape (T, W M)
        Block ``j`` (columns ``j M .. (j+1) M``) is ``m_{max(n - j delta, 0)}``.
    """
    window, delta = _check_window(window, delta)
    try:
        m = np.asarray(markers, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"markers must be a numeric array (T, M), got {markers!r:.60}"
                             ) from None
    if m.ndim != 2 or m.shape[0] < 1:
        raise ParameterError(f"markers must have shape (T, M), got {m.shape}")
    n = np.arange(m.shape[0])
    return np.hstack([m[np.maximum(n - j * delta, 0)] for j in range(window)])


def window_activity(features: ArrayLike, n_markers_dims: int,
                    frame_width: int | None = None) -> np.ndarray:
    """RMS displacement across the window, ``a_n = |m_n - m_{n-(W-1) delta}| / sqrt(M)``.

    Used to tell a resting passer from one that has started (spec §3.2 step 7).

    Parameters
    ----------
    features : array-like, shape (N, W M') or (W M',)
    n_markers_dims : int
        M, the number of observed marker coordinates (the first M of each frame block).
    frame_width : int, optional
        M', the width of one frame block (default M).

    Returns
    -------
    ndarray, shape (N,) or float
        In the units of the markers (m).
    """
    p = np.asarray(features, dtype=float)
    width = n_markers_dims if frame_width is None else int(frame_width)
    last = p.shape[-1] - width
    diff = p[..., :n_markers_dims] - p[..., last:last + n_markers_dims]
    return np.sqrt(np.mean(diff * diff, axis=-1))


def augment(markers: ArrayLike, relative: Sequence[tuple[int, int]] = (),
            weight: float = 1.0) -> np.ndarray:
    """Append ``weight (m_a - m_b)`` for each pair ``(a, b)`` of 3-D markers [DES].

    ``m_a`` is marker ``a`` (columns ``3a .. 3a+2``). With the object marker relative to
    the hand this exposes how the object is held, which the absolute positions bury under
    the spread of hand-over points. Shape (T, M) -> (T, M + 3 P) or (M,) -> (M + 3 P,).
    """
    m = np.asarray(markers, dtype=float)
    if not relative:
        return m
    extra = [weight * (m[..., 3 * a:3 * a + 3] - m[..., 3 * b:3 * b + 3]) for a, b in relative]
    return np.concatenate([m, *extra], axis=-1)


def difference_matrix(window: int, width: int, velocity_weight: float | None) -> np.ndarray:
    """Linear map ``p = s D`` of a stacked window ``s`` (W M',) to its weighted form [DES].

    ``velocity_weight = None``: ``D = I`` (the stacked positions of spec §3.1). Otherwise
    block 0 stays ``m_n`` and block ``j >= 1`` becomes ``g (m_{n-(j-1) delta} -
    m_{n-j delta})``: the same information, with the motion between the stacked frames
    weighted by ``g`` so that *how* the passer moves counts as much as *where* it stands.
    """
    n = window * width
    if velocity_weight is None:
        return np.eye(n)
    g = float(velocity_weight)
    blocks = np.eye(window)
    for j in range(1, window):
        blocks[j] = 0.0
        blocks[j, j - 1], blocks[j, j] = g, -g
    return np.kron(blocks, np.eye(width)).T


@dataclass(frozen=True)
class FeatureMap:
    """Augment, stack, weight and project: ``z = V^T (s D - mu) / sigma``.

    Attributes
    ----------
    window, delta : int
        W and delta of :func:`stack_window`.
    n_markers_dims : int
        M, coordinates per observed frame.
    mean : ndarray, shape (W M',)
        Mean of the weighted features ``s D``.
    components : ndarray, shape (W M', r)
        Orthonormal principal axes (columns), largest variance first.
    scale : float
        ``sigma = sqrt(mean of the r kept variances)`` (units of the markers).
    explained : float
        Fraction of the total variance the ``r`` axes keep.
    relative : tuple of (int, int)
        Marker pairs appended by :func:`augment` (``M' = M + 3 len(relative)``).
    relative_weight : float
    velocity_weight : float or None
        ``g`` of :func:`difference_matrix` (None: plain stacked positions).
    """

    window: int
    delta: int
    n_markers_dims: int
    mean: np.ndarray
    components: np.ndarray
    scale: float
    explained: float
    relative: tuple[tuple[int, int], ...] = ()
    relative_weight: float = 1.0
    velocity_weight: float | None = None

    @classmethod
    def fit(cls, markers: Sequence[ArrayLike], *, window: int = 5, delta: int = 2,
            n_components: int | None = 16, relative: Sequence[Sequence[int]] = (),
            relative_weight: float = 1.0, velocity_weight: float | None = None) -> FeatureMap:
        """Fit the projection to the frames of several clips (each (T_i, M)).

        Principal axes by ``numpy.linalg.eigh`` of the covariance of the weighted stacked
        features (Pearson 1901); ``n_components=None`` keeps every axis (a rotation).
        """
        window, delta = _check_window(window, delta)
        clips = [np.asarray(m, dtype=float) for m in markers]
        if not clips or any(c.ndim != 2 or c.shape[1] != clips[0].shape[1] for c in clips):
            raise ParameterError("FeatureMap.fit needs clips of marker frames (T_i, M) with one M")
        n_markers = clips[0].shape[1]
        rel = _check_relative(relative, n_markers)
        if velocity_weight is not None and not (np.isfinite(velocity_weight)
                                                and velocity_weight > 0):
            raise ParameterError(f"velocity_weight must be positive or None, got "
                                 f"{velocity_weight!r}")
        width = n_markers + 3 * len(rel)
        stacked = np.vstack([stack_window(augment(c, rel, relative_weight), window, delta)
                             for c in clips])
        p = stacked @ difference_matrix(window, width, velocity_weight)
        if p.shape[0] < 2:
            raise ParameterError(f"FeatureMap.fit needs at least 2 frames, got {p.shape[0]}")
        mean = p.mean(axis=0)
        var, vec = np.linalg.eigh(np.cov(p.T, bias=True).reshape(p.shape[1], p.shape[1]))
        var, vec = np.maximum(var[::-1], 0.0), vec[:, ::-1]
        r = p.shape[1] if n_components is None else int(n_components)
        if not 1 <= r <= p.shape[1]:
            raise ParameterError(f"n_components must be in 1 .. {p.shape[1]}, got {n_components}")
        sign = np.sign(vec[np.argmax(np.abs(vec), axis=0), np.arange(vec.shape[1])])
        vec = vec * np.where(sign == 0, 1.0, sign)  # deterministic orientation
        scale = float(np.sqrt(var[:r].mean())) or 1.0
        explained = float(var[:r].sum() / var.sum()) if var.sum() > 0 else 1.0
        return cls(window, delta, int(n_markers), mean, np.ascontiguousarray(vec[:, :r]), scale,
                   explained, rel, float(relative_weight),
                   None if velocity_weight is None else float(velocity_weight))

    @property
    def frame_width(self) -> int:
        """Coordinates per augmented frame ``M' = M + 3 len(relative)``."""
        return self.n_markers_dims + 3 * len(self.relative)

    @property
    def n_features(self) -> int:
        """Stacked feature length F = W M'."""
        return self.window * self.frame_width

    @property
    def n_state(self) -> int:
        """Projected state dimension r."""
        return int(self.components.shape[1])

    def augment(self, markers: ArrayLike) -> np.ndarray:
        """:func:`augment` with this map's ``relative`` pairs and weight."""
        return augment(markers, self.relative, self.relative_weight)

    def stack(self, markers: ArrayLike) -> np.ndarray:
        """Augmented stacked window of one clip, (T, M) -> (T, W M')."""
        m = np.asarray(markers, dtype=float)
        if m.ndim != 2 or m.shape[1] != self.n_markers_dims:
            raise ParameterError(f"markers must have shape (T, {self.n_markers_dims}), got "
                                 f"{m.shape}")
        return stack_window(self.augment(m), self.window, self.delta)

    def project(self, stacked: ArrayLike) -> np.ndarray:
        """States ``z = V^T (s D - mu) / sigma`` of stacked windows, (N, W M') -> (N, r)."""
        s = np.asarray(stacked, dtype=float)
        if s.shape[-1] != self.n_features:
            raise ParameterError(f"stacked features must have {self.n_features} columns, got "
                                 f"shape {s.shape}")
        d = difference_matrix(self.window, self.frame_width, self.velocity_weight)
        return (s @ d - self.mean) @ self.components / self.scale

    def linear_map(self) -> tuple[np.ndarray, np.ndarray]:
        """``(B, c)`` with ``z = p_raw B - c`` for the stacked *raw* window ``p_raw`` (W M,).

        Augmentation, weighting and projection are linear, so they fold into one matrix:
        ``B = (I_W kron T) D V / sigma`` with ``T`` (M, M') the augmentation of one frame,
        and ``c = mu V / sigma``. One product per frame instead of four steps.
        """
        t = self.augment(np.eye(self.n_markers_dims))  # (M, M'): row i = augment(e_i)
        d = difference_matrix(self.window, self.frame_width, self.velocity_weight)
        lift = np.kron(np.eye(self.window), t) @ d
        return lift @ self.components / self.scale, self.mean @ self.components / self.scale

    def states(self, markers: ArrayLike) -> np.ndarray:
        """Projected states of one clip's markers, (T, M) -> (T, r)."""
        return self.project(self.stack(markers))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (format, version, arrays as lists)."""
        return {"format": FEATURE_FORMAT, "version": FEATURE_VERSION, "window": self.window,
                "delta": self.delta, "n_markers_dims": self.n_markers_dims,
                "mean": self.mean.tolist(), "components": self.components.tolist(),
                "scale": self.scale, "explained": self.explained,
                "relative": [list(r) for r in self.relative],
                "relative_weight": self.relative_weight, "velocity_weight": self.velocity_weight}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FeatureMap:
        """Inverse of :meth:`to_dict`; ``SerializationError`` if inconsistent."""
        try:
            if data["format"] != FEATURE_FORMAT or int(data["version"]) > FEATURE_VERSION:
                raise SerializationError(f"not a readable passer feature map: format "
                                         f"{data['format']!r}, version {data['version']}")
            w, d, m = int(data["window"]), int(data["delta"]), int(data["n_markers_dims"])
            mean = np.asarray(data["mean"], dtype=float)
            comp = np.asarray(data["components"], dtype=float)
            rel = tuple((int(a), int(b)) for a, b in data.get("relative", []))
            vw = data.get("velocity_weight")
            out = cls(w, d, m, mean, comp, float(data["scale"]), float(data["explained"]),
                      rel, float(data.get("relative_weight", 1.0)),
                      None if vw is None else float(vw))
        except (KeyError, TypeError, ValueError) as exc:
            raise SerializationError(f"invalid stored passer feature map: {exc!r}") from None
        if mean.shape != (out.n_features,) or comp.ndim != 2 or comp.shape[0] != out.n_features:
            raise SerializationError(f"stored feature map has inconsistent shapes {mean.shape}, "
                                     f"{comp.shape} for W = {w}, M' = {out.frame_width}")
        return out


class FeatureStream:
    """Causal online features of one observation stream (a ring buffer of past frames).

    ``push(m)`` takes one frame ``m`` (M,) and returns the stacked feature ``p_n`` (W M,)
    exactly as :func:`stack_window` would for the stream so far. A frame with any
    non-finite entry is *not* matched: in the history it is replaced by the last finite
    frame (zero-order hold, so the window keeps its time spacing) and ``push`` returns
    ``None``. Frames before the first finite one are dropped.

    Parameters
    ----------
    n_markers_dims : int
        M.
    window, delta : int
        W and delta.
    where : str
        Name used in error messages.
    """

    def __init__(self, n_markers_dims: int, window: int = 5, delta: int = 2,
                 where: str = "observation") -> None:
        self.window, self.delta = _check_window(window, delta)
        self.n_markers_dims = int(n_markers_dims)
        self.where = where
        self._span = (self.window - 1) * self.delta + 1
        self._buf = np.zeros((self._span, self.n_markers_dims))
        lag = np.arange(self.window) * self.delta
        self._rows = [(pos - lag) % self._span for pos in range(self._span)]
        self.reset()

    def reset(self) -> None:
        """Forget the history (the next finite frame starts a new window)."""
        self._pos = -1
        self._last: np.ndarray | None = None

    def check(self, observation: ArrayLike) -> np.ndarray:
        """The observation as a float vector (M,); ``ParameterError`` if its size is wrong."""
        m = np.asarray(observation, dtype=float).reshape(-1)
        if m.size != self.n_markers_dims:
            raise ParameterError(
                f"{self.where}: an observation must have {self.n_markers_dims} values (the "
                f"passer marker coordinates the database was built on), got {m.size} "
                f"(shape {np.shape(observation)})")
        return m

    def push(self, observation: ArrayLike) -> np.ndarray | None:
        """Add one frame; return its stacked feature, or ``None`` for a non-finite frame."""
        m = self.check(observation)
        finite = bool(np.isfinite(m).all())
        if not finite:
            if self._last is None:
                return None
            m = self._last
        if self._pos < 0:
            self._buf[:] = m
            self._pos = 0
        else:
            self._pos = (self._pos + 1) % self._span
            self._buf[self._pos] = m
        self._last = self._buf[self._pos]
        return self._buf[self._rows[self._pos]].ravel() if finite else None

    @classmethod
    def for_map(cls, fmap: FeatureMap, where: str = "observation") -> FeatureStream:
        """A stream of augmented frames (M',) with the window of ``fmap``."""
        return cls(fmap.frame_width, fmap.window, fmap.delta, where)


def _check_relative(relative: Sequence[Sequence[int]], n_markers_dims: int
                    ) -> tuple[tuple[int, int], ...]:
    out = []
    for pair in relative:
        try:
            a, b = (int(v) for v in pair)
        except (TypeError, ValueError):
            raise ParameterError(f"relative markers must be pairs (a, b) of marker indices, "
                                 f"got {pair!r}") from None
        n = n_markers_dims // 3
        if not (0 <= a < n and 0 <= b < n) or a == b or n_markers_dims % 3:
            raise ParameterError(f"relative pair {pair!r}: markers must be distinct indices in "
                                 f"0 .. {n - 1} of 3-D markers (M = {n_markers_dims})")
        out.append((a, b))
    return tuple(out)
