"""Where the database's per-clip work runs: in this process, or on a Dask cluster.

Work that grows with the database -- reading and decoding clips, their frame states --
goes through :func:`map_ordered`, whose ``executor`` is

* ``None``: a plain loop in this process (the reference);
* a ``dask.distributed.Client`` (extra ``motorbase[fleet]``): one task per item, results
  gathered **in submission order**, so every reduction after it sees the same arrays in the
  same order and the result does not depend on the executor (bit for bit);
* any :class:`concurrent.futures.Executor` (``executor.map``, also ordered).

:func:`dask_client` opens a client on a ``LocalCluster`` (processes, one thread each, bound
to 127.0.0.1, no dashboard, ``OPENBLAS_NUM_THREADS=1`` in the workers) or on a running
scheduler (``tcp://host:8786``; a cluster started by ``dask-ssh``, dask-jobqueue's
``SLURMCluster`` or the Dask Kubernetes operator, see ``docs/scale.md``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from ..errors import MissingExtraError, ParameterError

__all__ = ["dask_client", "is_dask_client", "map_ordered", "split_by_frames"]

T = TypeVar("T")
R = TypeVar("R")

#: Environment of local Dask workers: one BLAS thread each (the cores are the workers).
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def is_dask_client(executor: Any) -> bool:
    """True for a ``dask.distributed.Client`` (checked without importing dask)."""
    return type(executor).__module__.startswith("distributed") and hasattr(executor, "gather")


def map_ordered(executor: Any, fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
    """``[fn(x) for x in items]`` on ``executor`` (None, a Dask client, or an Executor)."""
    items = list(items)
    if executor is None:
        return [fn(x) for x in items]
    if is_dask_client(executor):
        futures = executor.map(fn, items, pure=False)
        return list(executor.gather(futures))
    if hasattr(executor, "map") and hasattr(executor, "submit"):
        return list(executor.map(fn, items))
    raise ParameterError(f"executor must be None, a dask.distributed.Client or a "
                         f"concurrent.futures.Executor, got {type(executor).__name__}")


def split_by_frames(ids: Sequence[int], lengths: Sequence[int], budget: int) -> list[list[int]]:
    """Consecutive groups of ``ids`` holding at most ``budget`` frames each (a clip longer
    than the budget forms a group of its own); order kept."""
    if int(budget) < 1:
        raise ParameterError(f"chunk_frames must be a positive number of frames, got {budget}")
    groups: list[list[int]] = []
    size = 0
    for cid, n in zip(ids, lengths):
        if groups and size + n <= budget:
            groups[-1].append(int(cid))
            size += n
        else:
            groups.append([int(cid)])
            size = n
    return groups


@contextlib.contextmanager
def dask_client(workers: int = 2, scheduler: str | None = None,
                threads_per_worker: int = 1) -> Iterator[Any]:
    """A ``dask.distributed.Client``: on ``scheduler`` if given, else on a new LocalCluster
    of ``workers`` processes (127.0.0.1, no dashboard); closed (and the cluster stopped)
    on exit."""
    try:
        from distributed import Client, LocalCluster
    except ModuleNotFoundError:
        raise MissingExtraError("distributed", "fleet", "builds on Dask") from None
    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    if int(workers) < 1:
        raise ParameterError(f"workers must be >= 1, got {workers}")
    with LocalCluster(n_workers=int(workers), threads_per_worker=int(threads_per_worker),
                      processes=True, dashboard_address=None, host="127.0.0.1",
                      env=dict(WORKER_ENV)) as cluster, Client(cluster) as client:
        yield client
