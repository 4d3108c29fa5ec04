"""The SQLite schema of a :class:`~motorbase.database.MotionStore`, its version, value encodings.

A store is marked by ``PRAGMA application_id = APPLICATION_ID`` and carries its schema
version in ``PRAGMA user_version``; both live in the 100-byte file header, so they are
read before any table is touched. Arrays are stored as raw little-endian BLOBs with
their dtype and shape beside them -- never pickled.

Tables
------
``clips``          one row per clip: name, kind, dt [s], n_steps, n_dims, units, created
                   (ISO 8601 UTC), labels / query / meta (JSON text).
``frames``         the samples of a clip: ``t`` (T,), ``y``, ``yd``, ``ydd`` (T, D) float64.
``groups``         clips recorded together (e.g. the agents of a paired recording).
``group_members``  (group, clip, role); a role is unique within its group.
``indexes``        a built index (tree + graphs): name, created, JSON parameters.
``index_clips``    which clips an index was built from (a clip in use cannot be removed).
``index_arrays``   the index's arrays, split into chunks of at most ``CHUNK_BYTES``.
"""

from __future__ import annotations

import datetime as _dt
import json
from typing import Any

import numpy as np

from ..errors import ParameterError, SerializationError

__all__ = [
    "APPLICATION_ID",
    "ARRAY_DTYPES",
    "CHUNK_BYTES",
    "CREATE",
    "SCHEMA_VERSION",
    "SQLITE_MAGIC",
    "array_to_chunks",
    "check_marks",
    "chunks_to_array",
    "from_json",
    "to_json",
]

#: Version of the table layout written by this motorbase. A store with a larger
#: ``user_version`` was written by a newer motorbase and is refused on open.
SCHEMA_VERSION = 1

#: ``PRAGMA application_id`` of a motorbase store (ASCII "MOTB").
APPLICATION_ID = 0x4D4F5442

#: The first 16 bytes of every SQLite 3 database file.
SQLITE_MAGIC = b"SQLite format 3\x00"

#: Largest BLOB written in one row of ``index_arrays`` (SQLite's default limit is 1e9 bytes).
CHUNK_BYTES = 64 * 1024 * 1024

CREATE = """
CREATE TABLE store_meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE clips (
    id       INTEGER PRIMARY KEY AUTOINCREMENT,
    name     TEXT    NOT NULL,
    kind     TEXT    NOT NULL,
    dt       REAL,
    n_steps  INTEGER NOT NULL CHECK (n_steps >= 2),
    n_dims   INTEGER NOT NULL CHECK (n_dims >= 1),
    units    TEXT    NOT NULL DEFAULT '',
    created  TEXT    NOT NULL,
    labels   TEXT    NOT NULL DEFAULT '{}',
    query    TEXT,
    meta     TEXT    NOT NULL DEFAULT '{}'
);
CREATE INDEX clips_by_kind ON clips(kind);
CREATE TABLE frames (
    clip_id  INTEGER PRIMARY KEY REFERENCES clips(id) ON DELETE CASCADE,
    dtype    TEXT NOT NULL,
    t        BLOB NOT NULL,
    y        BLOB NOT NULL,
    yd       BLOB NOT NULL,
    ydd      BLOB NOT NULL
);
CREATE TABLE groups (
    id       INTEGER PRIMARY KEY AUTOINCREMENT,
    name     TEXT NOT NULL,
    created  TEXT NOT NULL,
    meta     TEXT NOT NULL DEFAULT '{}'
);
CREATE TABLE group_members (
    group_id INTEGER NOT NULL REFERENCES groups(id) ON DELETE CASCADE,
    clip_id  INTEGER NOT NULL REFERENCES clips(id) ON DELETE CASCADE,
    role     TEXT    NOT NULL,
    position INTEGER NOT NULL,
    PRIMARY KEY (group_id, clip_id),
    UNIQUE (group_id, role)
);
CREATE INDEX group_members_by_clip ON group_members(clip_id);
CREATE TABLE indexes (
    name     TEXT PRIMARY KEY,
    created  TEXT NOT NULL,
    params   TEXT NOT NULL
);
CREATE TABLE index_clips (
    index_name TEXT    NOT NULL REFERENCES indexes(name) ON DELETE CASCADE,
    clip_id    INTEGER NOT NULL REFERENCES clips(id),
    PRIMARY KEY (index_name, clip_id)
);
CREATE INDEX index_clips_by_clip ON index_clips(clip_id);
CREATE TABLE index_arrays (
    index_name TEXT    NOT NULL REFERENCES indexes(name) ON DELETE CASCADE,
    part       TEXT    NOT NULL,
    key        TEXT    NOT NULL,
    chunk      INTEGER NOT NULL,
    dtype      TEXT    NOT NULL,
    shape      TEXT    NOT NULL,
    data       BLOB    NOT NULL,
    PRIMARY KEY (index_name, part, key, chunk)
);
"""


# --------------------------------------------------------------- value encodings
#: dtypes an array BLOB may have (plain numbers only: nothing that could need pickle).
ARRAY_DTYPES = frozenset({"<f8", "<f4", "<i8", "<i4", "<i2", "|i1", "|u1", "|b1", "<u4", "<u8"})


def utc_now() -> str:
    """The current time as ISO 8601 UTC text, to the second."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def to_json(value: Any, what: str) -> str:
    """JSON text of ``value`` (numpy arrays and scalars become lists and numbers).

    Raises ``ParameterError`` naming ``what`` if the value is not JSON-serialisable or
    holds NaN/inf.
    """

    def default(obj: Any) -> Any:
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        if isinstance(obj, np.generic):
            return obj.item()
        raise TypeError(f"object of type {type(obj).__name__} is not JSON serialisable")

    try:
        return json.dumps(value, default=default, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            f"{what} must be JSON-serialisable (numbers, strings, lists, dicts; finite), "
            f"got {value!r}: {exc}"
        ) from None


def from_json(text: str | None, what: str) -> Any:
    """Parse JSON text stored in a column; ``SerializationError`` if it is corrupt."""
    if text is None:
        return None
    try:
        return json.loads(text)
    except (TypeError, ValueError) as exc:
        raise SerializationError(f"{what}: stored JSON is corrupt ({exc})") from None


def check_marks(where: str, app: int, version: int, what: str) -> None:
    """Refuse a database that is not a motorbase store or has a newer schema version.

    ``app`` and ``version`` are the application id and schema version read from the store
    (SQLite: file header; PostgreSQL: ``store_meta`` rows); ``what`` names the database kind.
    """
    if app != APPLICATION_ID:
        raise SerializationError(
            f"{where}: {what} but not a motorbase store "
            f"(application_id {app:#x}, expected {APPLICATION_ID:#x})"
        )
    if version > SCHEMA_VERSION:
        raise SerializationError(
            f"{where}: store schema version {version} is newer than this motorbase "
            f"reads (version {SCHEMA_VERSION}); upgrade motorbase to open it"
        )
    if version < 1:
        raise SerializationError(f"{where}: invalid store schema version {version}")


def array_to_chunks(arr: np.ndarray) -> tuple[str, list[int], list[bytes]]:
    """``(dtype, shape, chunks)`` of a C-contiguous little-endian copy of ``arr``."""
    arr = np.asarray(arr)
    dtype = arr.dtype.newbyteorder("<") if arr.dtype.byteorder == ">" else arr.dtype
    if dtype.str not in ARRAY_DTYPES:
        raise ParameterError(
            f"cannot store an array of dtype {arr.dtype}; allowed: {sorted(ARRAY_DTYPES)}"
        )
    data = np.ascontiguousarray(arr, dtype=dtype).tobytes()
    chunks = [data[i:i + CHUNK_BYTES] for i in range(0, len(data), CHUNK_BYTES)] or [b""]
    return dtype.str, list(arr.shape), chunks


def chunks_to_array(dtype: str, shape_json: str, chunks: list[bytes], what: str) -> np.ndarray:
    """Inverse of :func:`array_to_chunks`, checking dtype and byte count."""
    if dtype not in ARRAY_DTYPES:
        raise SerializationError(f"{what}: unsupported stored dtype {dtype!r}")
    shape = from_json(shape_json, what)
    if not isinstance(shape, list) or not all(isinstance(s, int) and s >= 0 for s in shape):
        raise SerializationError(f"{what}: invalid stored shape {shape_json!r}")
    data = b"".join(bytes(c) for c in chunks)
    expected = int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize
    if len(data) != expected:
        raise SerializationError(
            f"{what}: stored array has {len(data)} bytes, shape {shape} of {dtype} needs {expected}"
        )
    return np.frombuffer(data, dtype=dtype).reshape(shape).copy()
