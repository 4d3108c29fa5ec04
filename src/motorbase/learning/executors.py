"""One interface for running independent calls serially, in a process pool or on Dask.

:func:`map_ordered` is the only thing the rest of motorbase needs to know about executors:
it applies a picklable function to every item and returns the results **in item order**.
Accepted executors:

* ``None`` -- serial, in this process (the reference);
* a :class:`concurrent.futures.Executor` (``ProcessPoolExecutor``, ``ThreadPoolExecutor``)
  -- ``executor.map``;
* a ``dask.distributed.Client`` (anything with ``map`` and ``gather``) -- ``client.map``
  with ``pure=False`` then ``client.gather``.

The result never depends on the executor: each item is computed by the same function on
the same inputs, and the order is restored. (The motion database can use the same
adapter for its batch work.)
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from concurrent.futures import Executor
from typing import Any

from ..errors import ParameterError

__all__ = ["executor_name", "map_ordered"]


def executor_name(executor: Any) -> str:
    """``"serial"``, ``"futures"`` or ``"dask"`` (a :class:`ParameterError` otherwise)."""
    if executor is None:
        return "serial"
    if isinstance(executor, Executor):
        return "futures"
    if callable(getattr(executor, "map", None)) and callable(getattr(executor, "gather", None)):
        return "dask"
    raise ParameterError(
        f"executor must be None, a concurrent.futures Executor or a dask.distributed Client, "
        f"got {type(executor).__name__}")


def map_ordered(executor: Any, fn: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
    """``[fn(item) for item in items]``, run on ``executor`` (see the module docstring)."""
    kind = executor_name(executor)
    items = list(items)
    if kind == "serial":
        return [fn(item) for item in items]
    if kind == "futures":
        return list(executor.map(fn, items))
    futures = executor.map(fn, items, pure=False)
    return list(executor.gather(futures))
