"""``MotionStore``: the persistent motion database on an embedded SQLite file.

Clips (trajectories with name, kind, units, labels and task query), groups of clips
recorded together, and built indexes (tree + transition graphs + the parameters that
built them) live in one SQLite file (stdlib :mod:`sqlite3`, no server). The file runs in
WAL mode, so readers in other connections or processes keep reading the last committed
state while one writer works; every write is one transaction, so an interrupted import
(an exception, a killed process) leaves the store as it was. Nothing is pickled: arrays
are raw float64 BLOBs with their shape, everything else is JSON text. The schema is in
:mod:`motorbase.database._schema`.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.trajectory import Trajectory
from ..core.validation import as_float, as_path
from ..errors import ParameterError, SerializationError
from . import _schema as sch
from ._backends import open_backend
from ._indexes import IndexTables, StoredIndex

__all__ = ["DEFAULT_KIND", "ClipInfo", "GroupInfo", "MotionStore", "StoredIndex"]

DEFAULT_KIND = "demonstration"
_F8 = "<f8"


@dataclass(frozen=True)
class ClipInfo:
    """One row of the clip table (no samples). ``groups`` holds ``(group_id, role)`` pairs."""

    id: int
    name: str
    kind: str
    dt: float | None
    n_steps: int
    n_dims: int
    units: str
    created: str
    labels: Any
    query: Any
    groups: tuple[tuple[int, str], ...] = ()


@dataclass(frozen=True)
class GroupInfo:
    """Clips recorded together: ``members`` holds ``(clip_id, role)`` in insertion order."""

    id: int
    name: str
    created: str
    members: tuple[tuple[int, str], ...]


class MotionStore(IndexTables):
    """A motion database in one SQLite file.

    Parameters
    ----------
    path : str or Path, default ``"motorbase.db"``
        The file. It is created (with the current schema) if it does not exist or is empty.
    readonly : bool, default False
        Open without write access (the file must exist); writes raise ``ParameterError``.
    timeout : float, default 30.0
        Seconds to wait for another writer's lock before giving up.

    Notes
    -----
    One object holds one SQLite connection; use it from the thread that made it (open one
    store object per thread or process; any number may read while one writes).

    Raises
    ------
    SerializationError
        If the file is not an SQLite database (garbage or corrupted header), is an SQLite
        database that is not a motorbase store, or was written with a newer schema than
        this motorbase reads. Nothing is written to the file in these cases.

    Examples
    --------
    >>> store = MotionStore(":memory:")
    >>> import numpy as np; t = np.linspace(0, 1, 11)
    >>> cid = store.add_clip(Trajectory(t, np.c_[t, t**2]), "reach", query=[0.3, 0.1])
    >>> store.get_clip(cid).n_dims
    2
    """

    def __init__(self, path: str | Path = "motorbase.db", *, readonly: bool = False,
                 timeout: float = 30.0) -> None:
        as_path(path)
        if str(path) != ":memory:" and "://" not in str(path) and Path(path).is_dir():
            raise SerializationError(f"{path}: is a folder; give the store's file name, "
                                     f"e.g. {Path(path) / 'motorbase.db'}")
        if not isinstance(readonly, (bool, np.bool_)):
            raise ParameterError(f"readonly must be True or False, got {readonly!r:.60}")
        timeout = as_float(timeout, "timeout")
        if not 0.0 <= timeout < float("inf"):
            raise ParameterError(f"timeout must be a finite number of seconds >= 0, got {timeout}")
        self._db = open_backend(path, bool(readonly), float(timeout))
        self.path = self._db.path
        # where other processes (executor workers) open the same store; None for ":memory:"
        self._location = (None if str(path) == ":memory:" else
                          str(path) if self._db.name == "postgresql" else str(Path(path).resolve()))
        self.readonly = bool(readonly)
        self._depth = 0

    @property
    def backend(self) -> str:
        """``"sqlite"`` or ``"postgresql"``."""
        return self._db.name

    # ----------------------------------------------------------- housekeeping
    def close(self) -> None:
        """Close the connection (an open transaction is rolled back)."""
        self._db.close()

    def __enter__(self) -> MotionStore:  # noqa: PYI034 - typing.Self needs Python 3.11
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __len__(self) -> int:
        return self.count_clips()

    def __repr__(self) -> str:
        return f"MotionStore({self.path!r}, clips={self.count_clips()})"

    @property
    def schema_version(self) -> int:
        """The schema version of the open store."""
        with self._errors("read the schema version"):
            return self._db.schema_version

    def _errors(self, action: str) -> contextlib.AbstractContextManager[None]:
        return self._db.errors(action)

    def _exec(self, sql: str, args: Sequence[Any] = ()) -> Any:
        return self._db.execute(sql, args)

    def _rows(self, sql: str, args: Sequence[Any] = (), action: str = "read") -> list[tuple]:
        with self._errors(action):
            return self._db.execute(sql, args).fetchall()

    @contextlib.contextmanager
    def transaction(self) -> Iterator[MotionStore]:
        """Group writes into one transaction: all of them are committed, or none.

        Nested calls become savepoints. Any exception inside the block (or the process
        dying) rolls the block back, so the store is left as it was before it.

        Examples
        --------
        >>> store = MotionStore(":memory:")
        >>> with store.transaction():   # doctest: +SKIP
        ...     for traj in recordings:
        ...         store.add_clip(traj)
        """
        if self.readonly:
            raise ParameterError(f"{self.path}: the store is open read-only; cannot write")
        outer = self._depth == 0
        name = f"sp{self._depth}"
        with self._errors("begin a transaction"):
            self._exec(self._db.begin_sql if outer else f"SAVEPOINT {name}")
        self._depth += 1
        try:
            yield self
        except BaseException:
            self._depth -= 1
            with self._errors("roll back"):
                self._exec("ROLLBACK" if outer else f"ROLLBACK TO {name}")
                if not outer:
                    self._exec(f"RELEASE {name}")
            raise
        self._depth -= 1
        with self._errors("commit"):
            self._exec("COMMIT" if outer else f"RELEASE {name}")

    # ------------------------------------------------------------------ clips
    def add_clip(self, traj: Trajectory, name: str | None = None, *, kind: str = DEFAULT_KIND,
                 labels: Any = None, query: Any = None, units: str | None = None) -> int:
        """Store one trajectory; return its clip id.

        Parameters
        ----------
        traj : Trajectory
            Samples ``t`` (T,) s, ``y``, ``yd``, ``ydd`` (T, D); stored bit-exactly with its
            ``meta`` (which must be JSON-serialisable).
        name : str, optional
            Defaults to ``traj.meta["name"]``, else ``"clip"``.
        kind : str, default ``"demonstration"``
            Free category, e.g. ``"demonstration"`` or ``"synthesized"``.
        labels, query : JSON-serialisable, optional
            Task labels (e.g. ``{"series": 3}``) and task query (e.g. the object position
            ``[x, y, z]``) used later by generalisation.
        units : str, optional
            Units of ``y``; defaults to ``traj.meta["units"]`` or ``""``.
        """
        row, blobs = _clip_rows(traj, name, kind, labels, query, units)
        if self._depth == 0 and self._db.single_clip_atomic and not self.readonly:
            with self._errors(f"add clip {row[0]!r}"):   # one statement: its own transaction
                return self._db.insert_clips([row], [blobs])[0]
        with self.transaction(), self._errors(f"add clip {row[0]!r}"):
            return self._db.insert_clips([row], [blobs])[0]

    def add_clips(self, trajs: Iterable[Trajectory], names: Sequence[str] | None = None, *,
                  kind: str | Sequence[str] = DEFAULT_KIND, labels: Sequence[Any] | None = None,
                  queries: Sequence[Any] | None = None,
                  units: Sequence[str] | None = None) -> list[int]:
        """Store many trajectories in one transaction (all or none); return their ids.

        ``kind`` is one kind for all or one per clip; ``names``, ``labels``, ``queries`` and
        ``units`` hold one entry per clip (see :meth:`add_clip`). On PostgreSQL the rows go
        in with ``COPY ... (FORMAT BINARY)`` (one bulk write).
        """
        trajs = list(trajs)
        kinds = [kind] * len(trajs) if isinstance(kind, str) else list(kind)
        for what, seq in (("names", names), ("labels", labels), ("queries", queries),
                          ("kind", kinds), ("units", units)):
            if seq is not None and len(seq) != len(trajs):
                raise ParameterError(f"{what} has {len(seq)} entries for {len(trajs)} clips")
        rows = [_clip_rows(tr, None if names is None else names[i], kinds[i],
                           None if labels is None else labels[i],
                           None if queries is None else queries[i],
                           None if units is None else units[i])
                for i, tr in enumerate(trajs)]
        with self.transaction(), self._errors(f"add {len(rows)} clips"):
            return self._db.insert_clips([r for r, _ in rows], [b for _, b in rows])

    # ------------------------------------------------------------ change notices
    def revision(self) -> tuple[int, int]:
        """``(number of clips, largest clip id)``: changes whenever the set of clips changes.

        Clips are immutable and ids are never reused, so two equal revisions of one store
        mean the same set of clips (an added clip raises the largest id; a removal without
        an addition lowers the count). :func:`build_index` records the revision it read;
        :meth:`stale_indexes` compares it with the current one.
        """
        n, last = self._rows("SELECT COUNT(*), COALESCE(MAX(id), 0) FROM clips", (),
                             "read the revision")[0]
        return int(n), int(last)

    def clips_after(self, clip_id: int, kind: str | None = None) -> list[int]:
        """Ids of the clips added after ``clip_id`` (optionally of one ``kind``), ascending."""
        where, args = ("AND kind = ?", (int(clip_id), kind)) if kind else ("", (int(clip_id),))
        return [int(r[0]) for r in self._rows(
            f"SELECT id FROM clips WHERE id > ? {where} ORDER BY id", args, "list new clips")]

    def wait_for_clips(self, after: int, timeout: float = 10.0,
                       kind: str | None = None) -> list[int]:
        """Wait until clips with ids above ``after`` are committed; return them (maybe ``[]``).

        PostgreSQL: ``LISTEN motorbase_clips`` (every committed insert sends ``NOTIFY``);
        SQLite: polls every 50 ms. Returns ``[]`` after ``timeout`` s without new clips.
        """
        deadline = time.monotonic() + float(timeout)
        while True:
            new = self.clips_after(after, kind)
            left = deadline - time.monotonic()
            if new or left <= 0:
                return new
            with self._errors("wait for new clips"):
                self._db.wait(left)

    def clips(self, kind: str | None = None) -> list[ClipInfo]:
        """Every clip (optionally of one ``kind``), ordered by id."""
        return self._infos(*(("WHERE kind = ?", (kind,)) if kind is not None else ("", ())))

    def clip_info(self, clip_id: int) -> ClipInfo:
        """The :class:`ClipInfo` of one clip."""
        infos = self._infos("WHERE id = ?", (int(clip_id),))
        if not infos:
            raise ParameterError(self._unknown_clip(clip_id))
        return infos[0]

    def _infos(self, where: str, args: tuple) -> list[ClipInfo]:
        rows = self._rows("SELECT id, name, kind, dt, n_steps, n_dims, units, created, labels, "
                          f"query FROM clips {where} ORDER BY id", args, "list clips")
        members: dict[int, list[tuple[int, str]]] = {}
        for gid, cid, role in self._rows("SELECT group_id, clip_id, role FROM group_members "
                                         "ORDER BY group_id, position", (), "list groups"):
            members.setdefault(int(cid), []).append((int(gid), str(role)))
        return [ClipInfo(int(r[0]), r[1], r[2], r[3], int(r[4]), int(r[5]), r[6], r[7],
                         sch.from_json(r[8], f"clip {r[0]} labels"),
                         sch.from_json(r[9], f"clip {r[0]} query"),
                         tuple(members.get(int(r[0]), ()))) for r in rows]

    def _unknown_clip(self, clip_id: Any) -> str:
        n = self.count_clips()
        return f"{self.path}: no clip with id {clip_id!r} (the store holds {n} clips)"

    def get_clip(self, clip_id: int) -> Trajectory:
        """The stored trajectory, bit-exact, with its original ``meta``."""
        rows = self._rows("SELECT c.n_steps, c.n_dims, c.meta, f.dtype, f.t, f.y, f.yd, f.ydd "
                          "FROM clips c JOIN frames f ON f.clip_id = c.id WHERE c.id = ?",
                          (int(clip_id),), f"read clip {clip_id}")
        if not rows:
            raise ParameterError(self._unknown_clip(clip_id))
        n, d, meta, dtype, *blobs = rows[0]
        where = f"{self.path}: clip {clip_id}"
        if dtype != _F8:
            raise SerializationError(f"{where}: unsupported sample dtype {dtype!r}")
        arrays = [sch.chunks_to_array(_F8, f"[{n}]" if i == 0 else f"[{n}, {d}]", [b], where)
                  for i, b in enumerate(blobs)]
        return Trajectory(*arrays, meta=sch.from_json(meta, where))

    def get_clips(self, clip_ids: Iterable[int]) -> list[Trajectory]:
        """Several trajectories, in the order of ``clip_ids``."""
        return [self.get_clip(c) for c in clip_ids]

    def remove(self, clip_id: int, *, force: bool = False) -> None:
        """Delete a clip (its samples and group memberships go with it).

        A clip used by a saved index is refused unless ``force=True``, which also deletes
        those indexes (they would no longer match the store).
        """
        with self.transaction(), self._errors(f"remove clip {clip_id}"):
            if not self._rows("SELECT 1 FROM clips WHERE id = ?", (int(clip_id),)):
                raise ParameterError(self._unknown_clip(clip_id))
            users = [r[0] for r in self._rows(
                "SELECT index_name FROM index_clips WHERE clip_id = ?", (int(clip_id),))]
            if users and not force:
                raise ParameterError(
                    f"{self.path}: clip {clip_id} is used by index(es) {users}; remove them "
                    "first or pass force=True to delete them with the clip")
            for name in users:
                self._exec("DELETE FROM indexes WHERE name = ?", (name,))
            self._exec("DELETE FROM clips WHERE id = ?", (int(clip_id),))

    def count_clips(self, kind: str | None = None) -> int:
        """Number of clips (optionally of one ``kind``)."""
        where, args = ("WHERE kind = ?", (kind,)) if kind is not None else ("", ())
        return int(self._rows(f"SELECT COUNT(*) FROM clips {where}", args, "count clips")[0][0])

    def count_frames(self, kind: str | None = None) -> int:
        """Total number of samples over all clips (optionally of one ``kind``)."""
        where, args = ("WHERE kind = ?", (kind,)) if kind is not None else ("", ())
        rows = self._rows(f"SELECT COALESCE(SUM(n_steps), 0) FROM clips {where}", args,
                          "count frames")
        return int(rows[0][0])

    # ----------------------------------------------------------------- groups
    def add_group(self, clip_ids: Sequence[int], roles: Sequence[str] | None = None, *,
                  name: str = "") -> int:
        """Mark clips as recorded together (e.g. the two agents of a handover); return its id.

        The clips must be in sync: the same number of samples at the same times (relative
        tolerance 1e-9). ``roles`` (default ``"agent0"``, ``"agent1"`` ...) are unique.
        """
        ids = [int(c) for c in clip_ids]
        roles = [f"agent{i}" for i in range(len(ids))] if roles is None else [str(r) for r in roles]
        if len(ids) < 2 or len(set(ids)) != len(ids):
            raise ParameterError(f"a group needs at least 2 distinct clips, got {ids}")
        if len(roles) != len(ids) or len(set(roles)) != len(roles):
            raise ParameterError(f"need {len(ids)} distinct roles, got {roles}")
        with self.transaction(), self._errors("add group"):
            times = [self.get_clip(c).t for c in ids]
            for cid, t in zip(ids[1:], times[1:]):
                if t.shape != times[0].shape or not np.allclose(t, times[0], rtol=1e-9, atol=0):
                    raise ParameterError(
                        f"clips {ids[0]} and {cid} are not in sync ({times[0].shape[0]} vs "
                        f"{t.shape[0]} samples, or different times); resample them onto one "
                        "time base before grouping")
            gid = self._db.insert_row("INSERT INTO groups (name, created) VALUES (?, ?)",
                                      (str(name), sch.utc_now()))
            self._db.executemany("INSERT INTO group_members VALUES (?,?,?,?)",
                                   [(gid, c, r, i) for i, (c, r) in enumerate(zip(ids, roles))])
        return gid

    def add_recording(self, trajs: Sequence[Trajectory], roles: Sequence[str] | None = None, *,
                      name: str = "", kind: str = DEFAULT_KIND, labels: Any = None,
                      query: Any = None) -> tuple[int, list[int]]:
        """Store the synchronised clips of one recording and their group in one transaction.

        Returns ``(group_id, clip_ids)``; clip ``i`` is named ``f"{name}/{roles[i]}"``.
        """
        roles = [f"agent{i}" for i in range(len(trajs))] if roles is None else list(roles)
        with self.transaction():
            ids = [self.add_clip(tr, f"{name}/{r}" if name else None, kind=kind, labels=labels,
                                 query=query) for tr, r in zip(trajs, roles)]
            return self.add_group(ids, roles, name=name), ids

    def groups(self) -> list[GroupInfo]:
        """Every group with its members, ordered by id."""
        members: dict[int, list[tuple[int, str]]] = {}
        for gid, cid, role in self._rows("SELECT group_id, clip_id, role FROM group_members "
                                         "ORDER BY group_id, position", (), "list groups"):
            members.setdefault(int(gid), []).append((int(cid), str(role)))
        return [GroupInfo(int(g), n, c, tuple(members.get(int(g), ())))
                for g, n, c in self._rows("SELECT id, name, created FROM groups ORDER BY id")]


def _clip_rows(traj: Trajectory, name: str | None, kind: str, labels: Any, query: Any,
               units: str | None) -> tuple[tuple, tuple]:
    """The clip row (``_backends.CLIP_COLUMNS``) and frame bytes (dtype, t, y, yd, ydd)."""
    if not isinstance(traj, Trajectory):
        raise ParameterError(
            f"add_clip needs a motorbase Trajectory, got {type(traj).__name__}")
    meta = traj.meta
    name = str(name if name is not None else meta.get("name", "clip"))
    units = str(units if units is not None else meta.get("units", ""))
    if not isinstance(kind, str) or not kind:
        raise ParameterError(f"kind must be a non-empty string, got {kind!r}")
    row = (name, kind, traj.dt, traj.n_steps, traj.n_dims, units, sch.utc_now(),
           sch.to_json({} if labels is None else labels, f"labels of clip {name!r}"),
           None if query is None else sch.to_json(query, f"query of clip {name!r}"),
           sch.to_json(meta, f"meta of clip {name!r}"))
    blobs = (_F8, *(np.ascontiguousarray(a, dtype=_F8).tobytes()
                    for a in (traj.t, traj.y, traj.yd, traj.ydd)))
    return row, blobs
