"""The dialect layer of :class:`~motorbase.database.MotionStore`: SQLite and PostgreSQL.

``MotionStore`` holds all the store logic and speaks one SQL (``?`` placeholders, the tables of
:mod:`._schema`); a backend opens the connection, creates or checks the schema, runs
statements, maps driver errors to :mod:`motorbase.errors`, and does the three things the two
servers do differently:

* **schema marks** -- SQLite keeps the application id and schema version in the file header
  (``PRAGMA application_id`` / ``user_version``); PostgreSQL in rows of ``store_meta``;
* **bulk inserts** -- SQLite ``executemany``; PostgreSQL ``COPY ... FROM STDIN (FORMAT BINARY)``
  for clips and frames, with the clip ids drawn from the identity sequence first;
* **change notices** -- PostgreSQL ``NOTIFY motorbase_clips`` in the clip's transaction
  (delivered on commit, ``LISTEN`` in :meth:`PostgresBackend.wait`); SQLite has no server to
  notify, so :meth:`SQLiteBackend.wait` polls.

Both keep one transaction per clip, explicit ``BEGIN``/``SAVEPOINT`` and the same frame bytes.
The PostgreSQL types follow the SQLite ones: INTEGER -> BIGINT, REAL -> DOUBLE PRECISION,
BLOB -> BYTEA, AUTOINCREMENT -> an identity column (ids are never reused on either).
"""

from __future__ import annotations

import contextlib
import re
import sqlite3
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ..errors import MissingExtraError, ParameterError, SerializationError
from . import _schema as sch

__all__ = ["Backend", "PostgresBackend", "SQLiteBackend", "is_url", "open_backend"]

#: Column order of a clip row and of a frame row (the bulk paths write in this order).
CLIP_COLUMNS = ("name", "kind", "dt", "n_steps", "n_dims", "units", "created", "labels",
                "query", "meta")
FRAME_COLUMNS = ("clip_id", "dtype", "t", "y", "yd", "ydd")
_CLIP_INSERT = (f"INSERT INTO clips ({', '.join(CLIP_COLUMNS)}) "
                f"VALUES ({', '.join('?' * len(CLIP_COLUMNS))})")
_FRAME_INSERT = f"INSERT INTO frames VALUES ({', '.join('?' * len(FRAME_COLUMNS))})"
NOTIFY_CHANNEL = "motorbase_clips"
_ONE_CLIP = (f"WITH c AS (INSERT INTO clips ({', '.join(CLIP_COLUMNS)}) VALUES "
             f"({', '.join(['%s'] * len(CLIP_COLUMNS))}) RETURNING id), "
             "f AS (INSERT INTO frames SELECT c.id, %s, %b, %b, %b, %b FROM c) "
             f"SELECT id, pg_notify('{NOTIFY_CHANNEL}', id::text) FROM c")
_URL_PREFIXES = ("postgresql://", "postgres://")


def is_url(location: Any) -> bool:
    """True for a PostgreSQL URL (``postgresql://`` or ``postgres://``)."""
    return isinstance(location, str) and location.startswith(_URL_PREFIXES)


class Backend:
    """What ``MotionStore`` needs from a database connection (one per store object)."""

    name = ""
    begin_sql = "BEGIN"
    #: True when ``insert_clips`` of one clip is a single statement (atomic on its own)
    single_clip_atomic = False
    path: str

    def execute(self, sql: str, args: Sequence[Any] = ()) -> Any:
        """Run one statement; return a cursor (``fetchall``, ``rowcount``)."""
        raise NotImplementedError

    def executemany(self, sql: str, rows: Sequence[Sequence[Any]]) -> None:
        """Run one statement for each row."""
        raise NotImplementedError

    @contextlib.contextmanager
    def errors(self, action: str) -> Iterator[None]:
        """Map driver errors inside the block to ``SerializationError`` naming ``action``."""
        raise NotImplementedError
        yield  # pragma: no cover

    @property
    def schema_version(self) -> int:
        """The schema version of the open store."""
        raise NotImplementedError

    def insert_clips(self, clips: Sequence[tuple], frames: Sequence[tuple]) -> list[int]:
        """Insert clip rows (``CLIP_COLUMNS``) and their frames (``FRAME_COLUMNS`` without the
        clip id); return the new ids. Runs inside the caller's transaction."""
        ids = []
        for row, blobs in zip(clips, frames):
            ids.append(int(self.execute(_CLIP_INSERT, row).lastrowid))
            self.execute(_FRAME_INSERT, (ids[-1], *blobs))
        return ids

    def insert_row(self, sql: str, args: Sequence[Any]) -> int:
        """Run an ``INSERT`` into a table with an ``id`` column; return the new id."""
        return int(self.execute(sql, args).lastrowid)

    def wait(self, timeout: float) -> None:
        """Return after ``timeout`` s or earlier, when another connection may have added clips."""
        time.sleep(min(timeout, 0.05))

    def close(self) -> None:
        raise NotImplementedError


# ---------------------------------------------------------------------------- SQLite
class SQLiteBackend(Backend):
    """An SQLite file in WAL mode (or ``":memory:"``), stdlib :mod:`sqlite3`."""

    name = "sqlite"
    begin_sql = "BEGIN IMMEDIATE"

    def __init__(self, path: str | Path, readonly: bool, timeout: float) -> None:
        self.path = str(path)
        memory = self.path == ":memory:"
        exists = not memory and Path(self.path).exists() and Path(self.path).stat().st_size > 0
        if readonly and not exists:
            raise ParameterError(f"{self.path}: no store to open read-only (file missing or empty)")
        if exists:
            self._check_header_bytes()
        uri = f"file:{Path(self.path).resolve()}?mode=ro" if readonly else self.path
        try:
            self.conn = sqlite3.connect(uri, uri=readonly, timeout=timeout, isolation_level=None)
        except sqlite3.Error as exc:
            raise SerializationError(f"{self.path}: cannot open the store: {exc}") from None
        try:
            if exists:
                self._check_existing()
            else:
                self._create(memory)
            self.conn.execute("PRAGMA foreign_keys = ON")
            if not readonly:
                self.conn.execute("PRAGMA synchronous = FULL")
        except BaseException:
            self.conn.close()
            raise

    def _check_header_bytes(self) -> None:
        try:
            with open(self.path, "rb") as fh:
                head = fh.read(len(sch.SQLITE_MAGIC))
        except OSError as exc:
            raise SerializationError(f"{self.path}: cannot read the store: "
                                     f"{exc.strerror or exc}") from None
        if head != sch.SQLITE_MAGIC:
            raise SerializationError(
                f"{self.path}: not a motorbase store (the file does not start with the SQLite "
                f"header; it is corrupted or another kind of file: first bytes {head[:8]!r})"
            )

    def _check_existing(self) -> None:
        try:
            app = self.conn.execute("PRAGMA application_id").fetchone()[0]
            version = self.conn.execute("PRAGMA user_version").fetchone()[0]
        except sqlite3.DatabaseError as exc:
            raise SerializationError(
                f"{self.path}: corrupted store, cannot read it: {exc}") from None
        sch.check_marks(self.path, app, version, "an SQLite database")

    def _create(self, memory: bool) -> None:
        if not memory:
            self.conn.execute("PRAGMA journal_mode = WAL")
        script = (f"BEGIN IMMEDIATE;{sch.CREATE}"
                  f"INSERT INTO store_meta VALUES ('created', '{sch.utc_now()}');"
                  f"PRAGMA application_id = {sch.APPLICATION_ID};"
                  f"PRAGMA user_version = {sch.SCHEMA_VERSION};COMMIT;")
        try:
            self.conn.executescript(script)
        except sqlite3.Error as exc:
            if self.conn.in_transaction:
                self.conn.execute("ROLLBACK")
            raise SerializationError(f"{self.path}: cannot create the store: {exc}") from None

    def execute(self, sql: str, args: Sequence[Any] = ()) -> Any:
        return self.conn.execute(sql, args)

    def executemany(self, sql: str, rows: Sequence[Sequence[Any]]) -> None:
        self.conn.executemany(sql, rows)

    @contextlib.contextmanager
    def errors(self, action: str) -> Iterator[None]:
        try:
            yield
        except sqlite3.OperationalError as exc:
            if "locked" in str(exc) or "busy" in str(exc):
                raise SerializationError(
                    f"{self.path}: {action}: the store is locked by another writer ({exc})"
                ) from None
            raise SerializationError(f"{self.path}: {action}: {exc}") from None
        except sqlite3.ProgrammingError as exc:
            if "closed" in str(exc):
                raise SerializationError(
                    f"{self.path}: {action}: the store is closed (used after its 'with' block "
                    "or close()); open it again with MotionStore(path)") from None
            raise SerializationError(f"{self.path}: {action}: {exc}") from None
        except sqlite3.DatabaseError as exc:
            raise SerializationError(f"{self.path}: {action}: corrupted store ({exc})") from None

    @property
    def schema_version(self) -> int:
        return int(self.conn.execute("PRAGMA user_version").fetchone()[0])

    def close(self) -> None:
        self.conn.close()


# ------------------------------------------------------------------------ PostgreSQL
def postgres_ddl(create: str = sch.CREATE) -> str:
    """The PostgreSQL form of the SQLite schema ``create`` (same tables, columns, keys)."""
    ddl = create.replace("INTEGER PRIMARY KEY AUTOINCREMENT",
                         "BIGINT GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY")
    for old, new in (("INTEGER", "BIGINT"), ("REAL", "DOUBLE PRECISION"), ("BLOB", "BYTEA")):
        ddl = re.sub(rf"\b{old}\b", new, ddl)
    # frames are float bytes that do not compress: keep them out of line, uncompressed
    storage = "".join(f"ALTER TABLE frames ALTER COLUMN {c} SET STORAGE EXTERNAL;"
                      for c in ("t", "y", "yd", "ydd"))
    return ddl + storage


def _redact(url: str) -> str:
    """The URL without its password, for messages."""
    return re.sub(r"(//[^:/@]+):[^@/]*@", r"\1:***@", url)


class PostgresBackend(Backend):
    """A PostgreSQL database (psycopg 3, extra ``motorbase[fleet]``), addressed by URL."""

    name = "postgresql"
    single_clip_atomic = True

    def __init__(self, url: str, readonly: bool, timeout: float) -> None:
        try:
            import psycopg
        except ModuleNotFoundError:
            raise MissingExtraError("psycopg", "fleet", "a PostgreSQL motion store") from None
        self._pg = psycopg
        self.path = _redact(url)
        self._sql: dict[str, str] = {}
        self._listening = False
        try:
            self.conn = psycopg.connect(url, autocommit=True, connect_timeout=max(1, int(timeout)))
        except psycopg.Error as exc:
            raise SerializationError(
                f"{self.path}: cannot connect to the PostgreSQL server ({exc}); is it running? "
                "'motorbase db serve-local DIR' starts a local one") from None
        try:
            with self.errors("open the store"):
                self.conn.execute(f"SET lock_timeout = {int(timeout * 1000)}")
                self._open(readonly)
        except BaseException:
            self.conn.close()
            raise

    def _open(self, readonly: bool) -> None:
        marks = self._marks()
        if marks is None:
            if readonly:
                raise ParameterError(f"{self.path}: no store to open read-only (no motorbase "
                                     "tables in this database)")
            self.execute("BEGIN")
            try:  # two processes creating the same store at once: the second waits, then checks
                self.execute("SELECT pg_advisory_xact_lock(?)", (sch.APPLICATION_ID,))
                if self._marks() is None:
                    if self.execute("SELECT to_regclass('clips')").fetchone()[0] is not None:
                        raise SerializationError(
                            f"{self.path}: a PostgreSQL database with a 'clips' table but not a "
                            "motorbase store; use an empty database")
                    self.conn.execute(postgres_ddl())
                    self.executemany("INSERT INTO store_meta VALUES (?, ?)", [
                        ("created", sch.utc_now()), ("application_id", str(sch.APPLICATION_ID)),
                        ("schema_version", str(sch.SCHEMA_VERSION))])
                self.execute("COMMIT")
            except BaseException:
                self.execute("ROLLBACK")
                raise
            marks = self._marks()
        sch.check_marks(self.path, *marks, "a PostgreSQL database")
        if readonly:
            self.execute("SET SESSION CHARACTERISTICS AS TRANSACTION READ ONLY")

    def _marks(self) -> tuple[int, int] | None:
        if self.execute("SELECT to_regclass('store_meta')").fetchone()[0] is None:
            return None
        rows = dict(self.execute("SELECT key, value FROM store_meta WHERE key IN "
                                 "('application_id', 'schema_version')").fetchall())
        try:
            return int(rows.get("application_id", -1)), int(rows.get("schema_version", -1))
        except ValueError:
            return -1, -1

    def _translate(self, sql: str) -> str:
        out = self._sql.get(sql)
        if out is None:
            out = self._sql[sql] = sql.replace("?", "%s")
        return out

    def execute(self, sql: str, args: Sequence[Any] = ()) -> Any:
        return self.conn.execute(self._translate(sql), tuple(args) or None)

    def executemany(self, sql: str, rows: Sequence[Sequence[Any]]) -> None:
        with self.conn.cursor() as cur:
            cur.executemany(self._translate(sql), rows)

    def insert_row(self, sql: str, args: Sequence[Any]) -> int:
        return int(self.execute(sql + " RETURNING id", args).fetchone()[0])

    def insert_clips(self, clips: Sequence[tuple], frames: Sequence[tuple]) -> list[int]:
        """``COPY ... (FORMAT BINARY)`` of the clip rows and frame rows, ids drawn first.

        One clip goes in one statement instead (one round trip): a data-modifying ``WITH``
        that inserts the clip, its frames (bytes sent as binary parameters) and notifies.
        """
        if not clips:
            return []
        if len(clips) == 1:
            dtype, *blobs = frames[0]
            row = self.conn.execute(_ONE_CLIP, (*clips[0], dtype, *blobs)).fetchone()
            return [int(row[0])]
        ids = [int(r[0]) for r in self.execute(
            "SELECT nextval(pg_get_serial_sequence('clips', 'id')) FROM generate_series(1, ?)",
            (len(clips),)).fetchall()]
        with self.conn.cursor() as cur:
            with cur.copy(f"COPY clips (id, {', '.join(CLIP_COLUMNS)}) FROM STDIN "
                          "(FORMAT BINARY)") as copy:
                copy.set_types(["int8", "text", "text", "float8", "int8", "int8", "text", "text",
                                "text", "text", "text"])
                for cid, row in zip(ids, clips):
                    copy.write_row((cid, *row))
            with cur.copy(f"COPY frames ({', '.join(FRAME_COLUMNS)}) FROM STDIN "
                          "(FORMAT BINARY)") as copy:
                copy.set_types(["int8", "text", "bytea", "bytea", "bytea", "bytea"])
                for cid, blobs in zip(ids, frames):
                    copy.write_row((cid, *blobs))
            last = ids[-1]
            cur.execute(f"NOTIFY {NOTIFY_CHANNEL}, '{last}'")
        return ids

    def wait(self, timeout: float) -> None:
        """Block until a ``NOTIFY motorbase_clips`` arrives (a clip was committed) or timeout."""
        if not self._listening:
            self.conn.execute(f"LISTEN {NOTIFY_CHANNEL}")
            self._listening = True
        for _ in self.conn.notifies(timeout=max(timeout, 0.0), stop_after=1):
            break

    @contextlib.contextmanager
    def errors(self, action: str) -> Iterator[None]:
        pg = self._pg
        try:
            yield
        except (pg.errors.LockNotAvailable, pg.errors.DeadlockDetected,
                pg.errors.SerializationFailure) as exc:
            raise SerializationError(
                f"{self.path}: {action}: the store is locked by another writer ({exc})") from None
        except pg.errors.ReadOnlySqlTransaction:
            raise ParameterError(f"{self.path}: the store is open read-only; cannot write") from None
        except pg.OperationalError as exc:
            raise SerializationError(
                f"{self.path}: {action}: lost the PostgreSQL server ({exc})") from None
        except pg.Error as exc:
            raise SerializationError(f"{self.path}: {action}: {exc}") from None

    @property
    def schema_version(self) -> int:
        marks = self._marks()
        return -1 if marks is None else marks[1]

    def close(self) -> None:
        self.conn.close()


def open_backend(location: str | Path, readonly: bool, timeout: float) -> Backend:
    """The backend for a location: a PostgreSQL URL, else an SQLite file (or ``":memory:"``)."""
    if is_url(location):
        return PostgresBackend(str(location), readonly, timeout)
    if isinstance(location, str) and "://" in location:
        raise ParameterError(f"{location!r}: unknown store URL; use a file path or "
                             "postgresql://user@host:port/database")
    return SQLiteBackend(location, readonly, timeout)
