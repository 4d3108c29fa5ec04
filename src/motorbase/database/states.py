"""Frame states of a motion database: positions + velocities, scaled per block.

Every sample ("frame") of every clip becomes a state ``s = [x; xdot]`` (Deniša & Ude 2015,
§2.1 of the spec: positions and velocities of the robot trajectory). Position and velocity
have different units, so each block is z-scored before clustering [DES]:
``s_scaled = (s - mu) / sigma`` with ``mu`` the per-dimension mean and ``sigma`` one number
per block (``scaling="block"``: the root mean variance of the block, keeping Euclidean
geometry inside the block) or one per dimension (``scaling="dim"``). The fitted
:class:`StateScaler` is stored with the index so new states map into the same space.

:func:`frame_states` builds the states of a list of trajectories, :func:`build_index`
builds, and saves, the tree and graphs of the clips of a store.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..core.limits import (DEFAULT_FACTOR, DEFAULT_MARGIN, Limits, combine_statistics,
                           demonstration_statistics)
from ..core.trajectory import Trajectory
from ..errors import ParameterError, SerializationError, TrajectoryError
from .tree import SUGGESTED_MIXED_SPREAD

if TYPE_CHECKING:  # pragma: no cover
    from .store import MotionStore, StoredIndex

__all__ = ["SCALINGS", "FrameStates", "StateScaler", "build_index", "demo_limits",
           "frame_states", "store_frame_states"]

SCALINGS = ("block", "dim")
_DT_RTOL = 1e-6


@dataclass(frozen=True)
class StateScaler:
    """Affine map of raw states ``[x; xdot]`` to the scaled space the tree is built in.

    ``scaled = (raw - mean) / scale``, element-wise; ``scale`` already holds the
    ``1 / velocity_weight`` factor of the velocity block.

    Attributes
    ----------
    mean, scale : ndarray, shape (2 * n_position,)
        Per-dimension offset (units of the raw state) and divisor (> 0).
    n_position : int
        Number of position dimensions ``D``; the state has ``2 D``.
    scaling : str
        ``"block"`` or ``"dim"`` (how ``scale`` was fitted).
    velocity_weight : float
        Extra weight on the velocity block after z-scoring.
    """

    mean: np.ndarray
    scale: np.ndarray
    n_position: int
    scaling: str = "block"
    velocity_weight: float = 1.0

    @classmethod
    def fit(cls, raw: ArrayLike, n_position: int, scaling: str = "block",
            velocity_weight: float = 1.0) -> StateScaler:
        """Fit the z-score per block (or per dimension) to raw states of shape (N, 2 D).

        Block scaling: ``sigma_b = sqrt(mean_{d in b} var_d)`` for the position block and the
        velocity block; a block (or dimension) without spread gets ``sigma = 1``.
        """
        raw = np.asarray(raw, dtype=float)
        if not isinstance(scaling, str) or scaling not in SCALINGS:
            raise ParameterError(f"scaling must be one of {SCALINGS}, got {scaling!r}")
        if raw.ndim != 2 or raw.shape[1] != 2 * n_position or raw.shape[0] < 1:
            raise ParameterError(
                f"raw states must have shape (N, {2 * n_position}), got {raw.shape}")
        if not (np.isfinite(velocity_weight) and velocity_weight > 0):
            raise ParameterError(f"velocity_weight must be positive, got {velocity_weight!r}")
        mean = raw.mean(axis=0)
        var = raw.var(axis=0)
        if scaling == "dim":
            scale = np.sqrt(var)
        else:
            blocks = [np.sqrt(var[:n_position].mean()), np.sqrt(var[n_position:].mean())]
            scale = np.repeat(blocks, n_position)
        scale = np.where(scale > 1e-12 * max(1.0, float(np.abs(mean).max())), scale, 1.0)
        scale[n_position:] /= velocity_weight
        return cls(mean, scale, int(n_position), scaling, float(velocity_weight))

    @property
    def n_state(self) -> int:
        """State dimension ``2 D``."""
        return 2 * self.n_position

    def transform(self, raw: ArrayLike) -> np.ndarray:
        """Scaled states of raw states, shape (N, 2 D) or (2 D,)."""
        raw = np.asarray(raw, dtype=float)
        if raw.shape[-1] != self.n_state:
            raise ParameterError(f"states must have {self.n_state} columns, got shape {raw.shape}")
        return (raw - self.mean) / self.scale

    def inverse_transform(self, scaled: ArrayLike) -> np.ndarray:
        """Raw states of scaled states (inverse of :meth:`transform`)."""
        scaled = np.asarray(scaled, dtype=float)
        if scaled.shape[-1] != self.n_state:
            raise ParameterError(f"states must have {self.n_state} columns, got {scaled.shape}")
        return scaled * self.scale + self.mean

    def state_of(self, position: ArrayLike, velocity: ArrayLike | None = None) -> np.ndarray:
        """Scaled state of one position (and velocity, default zero), shape (2 D,)."""
        x = np.asarray(position, dtype=float).reshape(-1)
        v = np.zeros_like(x) if velocity is None else np.asarray(velocity, dtype=float).reshape(-1)
        if x.shape != (self.n_position,) or v.shape != (self.n_position,):
            raise ParameterError(f"position and velocity must have {self.n_position} entries, "
                                 f"got {x.shape} and {v.shape}")
        return self.transform(np.concatenate([x, v]))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"mean": self.mean.tolist(), "scale": self.scale.tolist(),
                "n_position": self.n_position, "scaling": self.scaling,
                "velocity_weight": self.velocity_weight}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> StateScaler:
        """Inverse of :meth:`to_dict` (``SerializationError`` on inconsistent data)."""
        try:
            n = int(data["n_position"])
            mean = np.asarray(data["mean"], dtype=float)
            scale = np.asarray(data["scale"], dtype=float)
            out = cls(mean, scale, n, str(data["scaling"]), float(data["velocity_weight"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise SerializationError(f"invalid stored state scaler: {exc!r}") from None
        if mean.shape != (2 * n,) or scale.shape != (2 * n,) or not np.all(scale > 0):
            raise SerializationError(f"stored state scaler has inconsistent shapes {mean.shape}, "
                                     f"{scale.shape} for n_position = {n}")
        return out


@dataclass(frozen=True)
class FrameStates:
    """The frames of a set of clips, ready for :meth:`MotionTree.build`.

    Attributes
    ----------
    states : ndarray, shape (N, 2 D)
        Scaled states ``scaler.transform([y, yd])``, clips one after another.
    positions : ndarray, shape (N, D)
        Raw positions (units of the clips), for node representatives.
    clip_ids : ndarray of int64, shape (N,)
        Clip id of each frame.
    frame_index : ndarray of int64, shape (N,)
        Sample number of each frame within its clip (0, 1, ...).
    scaler : StateScaler
    dt : float
        The common sampling step of the clips, s.
    """

    states: np.ndarray
    positions: np.ndarray
    clip_ids: np.ndarray
    frame_index: np.ndarray
    scaler: StateScaler
    dt: float

    @property
    def n_frames(self) -> int:
        """Number of frames N."""
        return int(self.states.shape[0])


def _common_dt(dts: Sequence[float | None], ids: Sequence[int]) -> float:
    for cid, dt in zip(ids, dts):
        if dt is None:
            raise TrajectoryError(f"clip {cid} is not uniformly sampled; pass dt=... to resample")
    ref = dts[0]
    for cid, dt in zip(ids, dts):
        if abs(dt - ref) > _DT_RTOL * ref:
            raise TrajectoryError(
                f"clips have different sampling steps (clip {ids[0]}: {ref:g} s, clip {cid}: "
                f"{dt:g} s); pass dt=... to resample them onto one step")
    return float(ref)


def _raw_block(trajs: Sequence[Trajectory], ids: Sequence[int], dt: float | None,
               first: tuple[int, int] | None = None, statistics: bool = False) -> tuple:
    """Raw states ``[y, yd]`` (n, 2 D) of consecutive clips, their lengths and steps (and,
    with ``statistics``, their :func:`~motorbase.core.limits.demonstration_statistics` and
    ``units`` for the index's limits).

    ``first`` = (id, D) of the first clip of the whole selection, for the dimension check.
    """
    ref_id, ref_d = first if first is not None else (ids[0], trajs[0].n_dims)
    for cid, tr in zip(ids, trajs):
        if not isinstance(tr, Trajectory):
            raise ParameterError(f"clip {cid} is a {type(tr).__name__}, not a Trajectory")
        if tr.n_dims != ref_d:
            raise TrajectoryError(
                f"clips of different dimension cannot share one index: clip {ref_id} has "
                f"D = {ref_d}, clip {cid} has D = {tr.n_dims}")
    if dt is not None:
        trajs = [tr.resample(dt) for tr in trajs]
    raw = np.concatenate([np.hstack([tr.y, tr.yd]) for tr in trajs])
    out = (raw, [tr.n_steps for tr in trajs], [tr.dt for tr in trajs])
    if statistics:
        out += (demonstration_statistics(trajs), {str(tr.meta.get("units", "")) for tr in trajs})
    return out


def _frames_from_raw(raw: np.ndarray, lengths: Sequence[int], ids: Sequence[int], dts: Sequence,
                     scaler: StateScaler | None, scaling: str,
                     velocity_weight: float) -> FrameStates:
    step = _common_dt(dts, ids)
    n_pos = raw.shape[1] // 2
    if scaler is None:
        scaler = StateScaler.fit(raw, n_pos, scaling, velocity_weight)
    elif scaler.n_position != n_pos:
        raise ParameterError(f"scaler is for D = {scaler.n_position}, clips have D = {n_pos}")
    return FrameStates(
        states=scaler.transform(raw), positions=raw[:, :n_pos].copy(),
        clip_ids=np.repeat(np.asarray(ids, dtype=np.int64), lengths),
        frame_index=np.concatenate([np.arange(n, dtype=np.int64) for n in lengths]),
        scaler=scaler, dt=step)


def frame_states(trajs: Sequence[Trajectory], clip_ids: Sequence[int] | None = None, *,
                 dt: float | None = None, scaler: StateScaler | None = None,
                 scaling: str = "block", velocity_weight: float = 1.0) -> FrameStates:
    """Stack the frames of several clips into scaled states ``[x; xdot]``.

    Parameters
    ----------
    trajs : sequence of Trajectory
        The clips; all must have the same number of dimensions ``D``.
    clip_ids : sequence of int, optional
        An id per clip (default ``0 .. K-1``).
    dt : float, optional
        Resample every clip to this step (s) first (``Trajectory.resample``). Without it
        the clips must already share one uniform step.
    scaler : StateScaler, optional
        Use this scaling instead of fitting one (e.g. to add clips to an existing space).
    scaling, velocity_weight
        Passed to :meth:`StateScaler.fit`.

    Raises
    ------
    ParameterError
        No clips, or clip ids not distinct / of the wrong count.
    TrajectoryError
        Clips of different dimension (naming the first offending clip), or different steps.
    """
    trajs = list(trajs)
    if not trajs:
        raise ParameterError("no clips to build frame states from (the selection is empty)")
    ids = list(range(len(trajs))) if clip_ids is None else [int(c) for c in clip_ids]
    if len(ids) != len(trajs) or len(set(ids)) != len(ids):
        raise ParameterError(f"need {len(trajs)} distinct clip ids, got {ids}")
    raw, lengths, dts = _raw_block(trajs, ids, dt)
    return _frames_from_raw(raw, lengths, ids, dts, scaler, scaling, velocity_weight)


def _read_block(job: tuple[str, list[int], float | None, tuple[int, int]]
                ) -> tuple[np.ndarray, list[int], list]:
    """Task of a chunked or distributed build: open the store, read clips, raw states."""
    from .store import MotionStore

    location, ids, dt, first = job[:4]
    statistics = bool(job[4]) if len(job) > 4 else False
    with MotionStore(location, readonly=True) as store:
        return _raw_block(store.get_clips(ids), ids, dt, first, statistics)


def store_frame_states(store: MotionStore, ids: Sequence[int], *, dt: float | None = None,
                       scaling: str = "block", velocity_weight: float = 1.0,
                       executor: Any = None, chunk_frames: int | None = None,
                       statistics: bool = False) -> Any:
    """:func:`frame_states` of stored clips, read in chunks, optionally on an executor.

    With ``statistics=True`` returns ``(frames, stats, units)``: the clips'
    :func:`~motorbase.core.limits.demonstration_statistics` (at ``dt``), gathered in the same
    chunked read and combined exactly (minima / maxima), and their set of unit strings.

    ``chunk_frames`` (default: one chunk in this process; 250,000 frames a task on an
    executor) bounds the clips read at once: a chunk's trajectories (t, y, yd, ydd: about
    ``8 (3 D + 1)`` bytes a frame) are turned into raw states ``[y, yd]`` and dropped before
    the next is read, so the read buffers stay below ``chunk_frames * 8 (3 D + 1)`` bytes
    whatever the store's size; the states of all frames (``8 * 2 D`` bytes each, plus the
    positions) are what remains. Chunks are concatenated in clip order, so the result is
    bit for bit the one of ``frame_states(store.get_clips(ids), ids)``, on any executor.
    """
    from .executors import map_ordered, split_by_frames

    ids = [int(c) for c in ids]
    if executor is None and chunk_frames is None:
        block = _raw_block(store.get_clips(ids), ids, dt, None, statistics)
        raw, lengths, dts = block[:3]
        blocks = [block]
    else:
        infos = {c.id: c for c in store.clips()}
        missing = [c for c in ids if c not in infos]
        if missing:
            raise ParameterError(store._unknown_clip(missing[0]))
        lengths = [infos[c].n_steps for c in ids]
        budget = 250_000 if chunk_frames is None else int(chunk_frames)
        location = store._location if executor is not None else None
        first = (ids[0], infos[ids[0]].n_dims)
        jobs = [(location, group, dt, first, statistics)
                for group in split_by_frames(ids, lengths, budget)]
        if executor is None:  # chunked in this process: read through the open connection
            blocks = [_raw_block(store.get_clips(g), g, dt, first, statistics)
                      for _, g, _, _, _ in jobs]
        else:
            if location is None:
                raise ParameterError("an in-memory store cannot be read by other processes; "
                                     "build on an SQLite file or a PostgreSQL URL")
            blocks = map_ordered(executor, _read_block, jobs)
        raw = np.concatenate([b[0] for b in blocks]) if len(blocks) > 1 else blocks[0][0]
        lengths = [n for b in blocks for n in b[1]]
        dts = [d for b in blocks for d in b[2]]
    frames = _frames_from_raw(raw, lengths, ids, dts, None, scaling, velocity_weight)
    if not statistics:
        return frames
    stats = combine_statistics([b[3] for b in blocks])
    units = set().union(*(b[4] for b in blocks))
    return frames, stats, units


def demo_limits(trajs: Sequence[Trajectory], dt: float | None = None,
                factor: float = DEFAULT_FACTOR, margin: float = DEFAULT_MARGIN) -> Limits:
    """:meth:`Limits.from_demonstrations` of the clips as an index sees them (resampled to
    ``dt`` if given): bounding box + ``margin`` x its size, peak derivatives x ``factor``."""
    trajs = list(trajs)
    if dt is not None:
        trajs = [tr.resample(dt) for tr in trajs]
    units = {str(tr.meta.get("units", "")) for tr in trajs}
    return Limits.from_demonstrations(trajs, factor=factor, margin=margin,
                                      units=units.pop() if len(units) == 1 else "")


def build_index(store: MotionStore, name: str = "default", *,
                clip_ids: Sequence[int] | None = None, kind: str | None = None,
                dt: float | None = None, scaling: str = "block", velocity_weight: float = 1.0,
                self_transitions: bool = True, mixed_spread: float | None = SUGGESTED_MIXED_SPREAD,
                limit_factor: float = DEFAULT_FACTOR, limit_margin: float = DEFAULT_MARGIN,
                executor: Any = None, chunk_frames: int | None = None,
                **tree_params: Any) -> StoredIndex:
    """Build the tree and transition graphs of a store's clips and save them as ``name``.

    Clips are ``clip_ids`` or every clip of ``kind`` (default: all clips). States follow
    :func:`frame_states`; ``tree_params`` go to :meth:`MotionTree.build` (``split``,
    ``epsilon``, ``min_frames``, ``max_depth``, ``regularization``, ``kmeans_iter``).
    ``mixed_spread`` (default ``SUGGESTED_MIXED_SPREAD`` = 0.05; ``None``: the spec's
    stopping rule) also splits small leaves whose clips lie apart, see
    :meth:`MotionTree.build`: a search database's deepest levels then follow the clips
    instead of averaging them (discovery scenario, deepest level: demonstrations
    reproduced to 1.8 % RMSE instead of 16 %; on the 10^5-frame benchmark, joins wider than
    1.5x their partial-path points: 1 of 40 queries instead of 2).
    Building reads only; the save is one transaction. Returns the saved index.

    Limits: the index stores ``Limits.from_demonstrations`` of its clips (at ``dt``)
    in ``params["limits"]``: the clips' bounding box widened by ``limit_margin`` (default
    10 %) of its size on each side, and their peak per-dimension velocity, acceleration,
    jerk and peak speed times ``limit_factor`` (default 1.5), gathered in the same chunked
    read as the states. :func:`~motorbase.database.synthesize` applies them unless told
    otherwise.

    ``executor`` (``None``: this process; a ``dask.distributed.Client``; a
    ``concurrent.futures.Executor``) and ``chunk_frames`` decide where and in how large
    pieces the clips are read and turned into states (:func:`store_frame_states`) and
    where the tree's subtrees below ``top_levels`` (default 3) are grown
    (:meth:`MotionTree.build`); the index is the same bit for bit. The top levels and the
    graphs are built in this process.

    Raises
    ------
    ParameterError
        The store (or the selection) holds no clips.
    TrajectoryError
        Clips of different dimension or sampling step (pass ``dt``).
    """
    from .graphs import TransitionGraphs
    from .tree import MotionTree

    revision = store.revision()  # before reading: clips committed meanwhile make it stale
    ids = [c.id for c in store.clips(kind)] if clip_ids is None else [int(c) for c in clip_ids]
    if not ids:
        what = f"clips of kind {kind!r}" if kind is not None else "clips"
        raise ParameterError(f"{store.path}: the store holds no {what}; import some first")
    frames, stats, units = store_frame_states(store, ids, dt=dt, scaling=scaling,
                                              velocity_weight=velocity_weight,
                                              executor=executor, chunk_frames=chunk_frames,
                                              statistics=True)
    limits = Limits.from_statistics(stats, limit_factor, limit_margin,
                                    units.pop() if len(units) == 1 else "")
    tree = MotionTree.build(frames.states, clip_ids=frames.clip_ids,
                            frame_index=frames.frame_index, positions=frames.positions,
                            mixed_spread=mixed_spread, executor=executor, **tree_params)
    graphs = TransitionGraphs.build(tree, self_transitions=self_transitions)
    params = {"dt": frames.dt, "kind": kind, "scaling": scaling,
              "velocity_weight": velocity_weight, "revision": list(revision),
              "limits": limits.to_dict(), "limit_factor": limit_factor,
              "limit_margin": limit_margin}
    store.save_index(name, tree, graphs, params, frames.scaler)
    return store.load_index(name)
