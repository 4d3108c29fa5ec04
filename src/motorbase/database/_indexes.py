"""Saved indexes of a :class:`~motorbase.database.MotionStore`: tree + graphs + parameters.

:class:`IndexTables` is the part of ``MotionStore`` that writes and reads the tables
``indexes``, ``index_clips`` and ``index_arrays`` (see :mod:`._schema`). Arrays are stored
one per row (split into chunks of at most ``CHUNK_BYTES``) as raw little-endian bytes with
dtype and shape; parameters as JSON. Nothing is pickled.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError, SerializationError
from . import _schema as sch
from .graphs import TransitionGraphs
from .states import StateScaler
from .tree import MotionTree

__all__ = ["IndexTables", "StoredIndex"]


@dataclass(frozen=True)
class StoredIndex:
    """A built index read back from a store by :meth:`MotionStore.load_index`."""

    name: str
    tree: MotionTree
    graphs: TransitionGraphs
    scaler: StateScaler | None
    params: dict[str, Any]
    created: str
    clip_ids: tuple[int, ...] = field(default=())


class IndexTables:
    """Index persistence; mixed into ``MotionStore`` (uses its connection and helpers)."""

    path: str
    _db: Any  # the store's backend (motorbase.database._backends.Backend)

    def save_index(self, name: str, tree: MotionTree, graphs: TransitionGraphs,
                   params: Mapping[str, Any] | None = None,
                   scaler: StateScaler | None = None, *,
                   protect: Iterable[int] = ()) -> None:
        """Store a built index under ``name`` (replacing one of that name), in one transaction.

        ``params`` (JSON) should say how it was built (split, epsilon, dt ...); the tree's
        and graphs' own parameters and the ``scaler`` are stored beside them. The clips of
        the tree's frames, and the clips in ``protect`` (others the index reads when loaded,
        e.g. the partner clips of a paired database), can then not be removed from the store
        without ``force`` (:meth:`MotionStore.remove`). ``StoredIndex.clip_ids`` stays the
        tree's clips.
        """
        if not isinstance(tree, MotionTree) or not isinstance(graphs, TransitionGraphs):
            raise ParameterError("save_index needs a MotionTree and a TransitionGraphs")
        if graphs.n_levels != tree.n_levels:
            raise ParameterError(f"graphs have {graphs.n_levels} levels, tree {tree.n_levels}")
        clip_ids = sorted(int(c) for c in np.unique(tree.frame_clip))
        try:
            extra = {int(c) for c in protect}
        except (TypeError, ValueError):
            raise ParameterError(f"protect must be clip ids (integers), got {protect!r}") from None
        guarded = sorted(set(clip_ids) | extra)
        meta = {"params": dict(params or {}), "tree": tree.params, "graphs": graphs.params,
                "scaler": None if scaler is None else scaler.to_dict()}
        text = sch.to_json(meta, f"parameters of index {name!r}")
        parts = [("tree", tree.to_arrays()), ("graphs", graphs.to_arrays())]
        with self.transaction(), self._errors(f"save index {name!r}"):
            known = {r[0] for r in self._rows("SELECT id FROM clips")}
            missing = [c for c in guarded if c not in known]
            if missing:
                raise ParameterError(
                    f"index {name!r} refers to clip ids {missing[:5]} that are not in this store; "
                    "build it from this store's clips")
            self._db.execute("DELETE FROM indexes WHERE name = ?", (name,))
            self._db.execute("INSERT INTO indexes VALUES (?,?,?)", (name, sch.utc_now(), text))
            self._db.executemany("INSERT INTO index_clips VALUES (?,?)",
                                   [(name, c) for c in guarded])
            for part, arrays in parts:
                for key, arr in arrays.items():
                    dtype, shape, chunks = sch.array_to_chunks(arr)
                    self._db.executemany(
                        "INSERT INTO index_arrays VALUES (?,?,?,?,?,?,?)",
                        [(name, part, key, i, dtype, sch.to_json(shape, "shape"), c)
                         for i, c in enumerate(chunks)])

    def indexes(self) -> list[str]:
        """Names of the saved indexes."""
        return [r[0] for r in self._rows("SELECT name FROM indexes ORDER BY name")]

    def load_index(self, name: str = "default") -> StoredIndex:
        """Read back an index saved by :meth:`save_index`."""
        rows = self._rows("SELECT created, params FROM indexes WHERE name = ?", (name,),
                          f"load index {name!r}")
        if not rows:
            raise ParameterError(
                f"{self.path}: no index named {name!r}; saved indexes: {self.indexes()}")
        created, text = rows[0]
        where = f"{self.path}: index {name!r}"
        meta = sch.from_json(text, where)
        parts: dict[str, dict[str, list]] = {"tree": {}, "graphs": {}}
        for part, key, dtype, shape, data in self._rows(
                "SELECT part, key, dtype, shape, data FROM index_arrays WHERE index_name = ? "
                "ORDER BY part, key, chunk", (name,), f"load index {name!r}"):
            entry = parts.setdefault(part, {}).setdefault(key, [dtype, shape, []])
            entry[2].append(data)
        arrays = {p: {k: sch.chunks_to_array(d, s, c, f"{where} array {p}/{k}")
                      for k, (d, s, c) in v.items()} for p, v in parts.items()}
        try:
            tree = MotionTree.from_arrays(arrays["tree"], meta["tree"])
            graphs = TransitionGraphs.from_arrays(arrays["graphs"], meta["graphs"])
            scaler = None if meta["scaler"] is None else StateScaler.from_dict(meta["scaler"])
        except (KeyError, TypeError) as exc:
            raise SerializationError(f"{where}: incomplete stored index ({exc!r})") from None
        clip_ids = tuple(int(c) for c in np.unique(tree.frame_clip))
        return StoredIndex(name, tree, graphs, scaler, meta["params"], created, clip_ids)

    def stale_indexes(self) -> list[str]:
        """Names of the saved indexes built from an older set of clips than the store holds.

        An index records the store's :meth:`~MotionStore.revision` when
        :func:`~motorbase.database.build_index` read its clips (``params["revision"]``); it is
        stale once clips were added or removed since. Indexes saved without a revision are
        not listed. Rebuild a stale index with ``build_index(store, name, ...)``.
        """
        current = list(self.revision())  # type: ignore[attr-defined]
        out = []
        for name, text in self._rows("SELECT name, params FROM indexes ORDER BY name"):
            built = sch.from_json(text, f"{self.path}: index {name!r}")["params"].get("revision")
            if built is not None and list(built) != current:
                out.append(name)
        return out

    def remove_index(self, name: str) -> None:
        """Delete a saved index."""
        with self.transaction(), self._errors(f"remove index {name!r}"):
            if self._db.execute("DELETE FROM indexes WHERE name = ?", (name,)).rowcount == 0:
                raise ParameterError(f"{self.path}: no index named {name!r}")
