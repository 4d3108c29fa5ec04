"""Batch fitting: one movement primitive per stored clip, in this process or on a cluster.

:func:`fit_clips` reads the clips of a store in groups (``chunk_clips`` per task), fits a
primitive of one class to each (``DMP(n_basis=50)`` by default; any class registered in
:mod:`motorbase.primitives` with its hyper-parameters) and returns them in clip order. On an
executor (:func:`~motorbase.database.executors.map_ordered`: a Dask client, a
``concurrent.futures`` executor) every task opens the store itself and sends back the
primitives' JSON dictionaries (:meth:`Primitive.to_dict`), rebuilt here with
``from_dict`` -- an exact round trip, so the fits equal the serial ones bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ..errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from ..primitives import Primitive
    from .store import MotionStore

__all__ = ["fit_clips"]


def _primitive_class(name: str) -> type:
    from .. import primitives
    from ..primitives import Primitive

    cls = getattr(primitives, name, None)
    if not (isinstance(cls, type) and issubclass(cls, Primitive)):
        raise ParameterError(f"primitive must name a motorbase primitive class (e.g. 'DMP', "
                             f"'ModifiedDMP', 'RhythmicDMP'), got {name!r}")
    return cls


def _fit_group(job: tuple[str, list[int], str, dict[str, Any]]) -> list[dict[str, Any]]:
    """Task: open the store, fit one primitive per clip, return their dictionaries."""
    from .store import MotionStore

    location, ids, name, params = job
    cls = _primitive_class(name)
    with MotionStore(location, readonly=True) as store:
        return [cls(**params).fit(store.get_clip(c)).to_dict() for c in ids]


def fit_clips(store: MotionStore, clip_ids: Sequence[int] | None = None, *,
              primitive: str = "DMP", executor: Any = None, chunk_clips: int = 64,
              **params: Any) -> list[Primitive]:
    """Fit ``primitive(**params)`` to every clip (default: all clips); return them in order.

    Parameters
    ----------
    primitive : str, default ``"DMP"``
        Class name in :mod:`motorbase.primitives`.
    executor : None, dask.distributed.Client or concurrent.futures.Executor
        Where the fits run (``None``: here, the reference).
    chunk_clips : int, default 64
        Clips per task on an executor.
    **params
        Hyper-parameters of the primitive, e.g. ``n_basis=50``.
    """
    from .executors import map_ordered

    cls = _primitive_class(primitive)
    ids = [c.id for c in store.clips()] if clip_ids is None else [int(c) for c in clip_ids]
    if executor is None:
        return [cls(**params).fit(store.get_clip(c)) for c in ids]
    if int(chunk_clips) < 1:
        raise ParameterError(f"chunk_clips must be >= 1, got {chunk_clips}")
    if store._location is None:
        raise ParameterError("an in-memory store cannot be read by other processes; fit on an "
                             "SQLite file or a PostgreSQL URL")
    step = int(chunk_clips)
    jobs = [(store._location, ids[i:i + step], primitive, dict(params))
            for i in range(0, len(ids), step)]
    return [cls.from_dict(d) for group in map_ordered(executor, _fit_group, jobs) for d in group]
