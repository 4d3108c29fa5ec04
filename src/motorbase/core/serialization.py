"""Versioned JSON files for primitives and other models (never pickle).

Every file is an object ``{"format": ..., "version": int, ...}``. Writing is atomic: the
text goes to a temporary file in the same folder, is flushed to disk, then renamed over
the target, so an interrupted write never leaves a half-written file behind.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SerializationError
from .validation import as_path

__all__ = ["write_json_atomic", "read_json", "check_header", "array_from_json"]


def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_json_atomic(path: str | Path, data: dict[str, Any]) -> Path:
    """Write ``data`` as JSON to ``path`` atomically; return the path.

    Missing parent folders are created (as the command line does). The file gets the
    permissions of a normally created file (``0o666`` minus the umask), or keeps those of the
    file it replaces. Raises :class:`~motorbase.errors.SerializationError` naming ``path``
    when it is a folder or cannot be written; the temporary file never outlives the call.
    """
    path = Path(as_path(path))
    text = json.dumps(data, indent=1, allow_nan=False)
    if path.is_dir():
        raise SerializationError(f"{path}: is a folder; give the name of a file to write, "
                                 f"e.g. {path / 'out.json'}")
    try:
        mode = path.stat().st_mode & 0o7777 if path.exists() else 0o666 & ~_current_umask()
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp",
                                   dir=path.parent or ".")
    except OSError as exc:
        raise SerializationError(f"{path}: cannot write file: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise SerializationError(f"{path}: cannot write file: "
                                     f"{exc.strerror or exc}") from None
        raise
    return path


def read_json(path: str | Path) -> dict[str, Any]:
    """Read a JSON object from ``path`` with clear errors for missing or corrupt files."""
    path = Path(as_path(path))
    try:
        text = path.read_text(encoding="utf-8")
    except IsADirectoryError:
        raise SerializationError(f"{path}: is a folder, not a JSON file") from None
    except OSError as exc:
        raise SerializationError(f"{path}: cannot read file: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise SerializationError(f"{path}: not a JSON file (binary content, not UTF-8 text)"
                                 ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SerializationError(f"{path}: not valid JSON ({exc})") from None
    except RecursionError:
        raise SerializationError(f"{path}: JSON nested too deeply to be a motorbase file") from None
    if not isinstance(data, dict):
        raise SerializationError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def check_header(data: dict[str, Any], fmt: str, supported: int, where: str = "input") -> int:
    """Check ``data["format"] == fmt`` and ``data["version"] <= supported``; return the version."""
    if data.get("format") != fmt:
        raise SerializationError(
            f"{where}: expected format {fmt!r}, got {data.get('format')!r}"
        )
    version = data.get("version")
    if not isinstance(version, int) or version < 1:
        raise SerializationError(f"{where}: missing or invalid version {version!r}")
    if version > supported:
        raise SerializationError(
            f"{where}: file version {version} is newer than this motorbase supports "
            f"(version {supported}); upgrade motorbase to read it"
        )
    return version


def array_from_json(value: Any, name: str, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Float array from a JSON list, checking finiteness and (optionally) shape."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SerializationError(f"field {name!r} is not a numeric array") from None
    if not np.all(np.isfinite(arr)):
        raise SerializationError(f"field {name!r} contains non-finite values")
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            raise SerializationError(f"field {name!r} has shape {arr.shape}, expected {shape}")
    return arr
