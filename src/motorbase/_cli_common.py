"""Shared pieces of the command line: the optional imports, consoles, error handling, parsing.

Imported by :mod:`motorbase.cli` and :mod:`motorbase.cli_db` (the ``db`` sub-app). typer and
rich (extra ``motorbase[cli]``) are imported here once; without them importing the command
line raises :class:`~motorbase.errors.MissingExtraError`.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Iterator
from typing import Any

from .errors import MissingExtraError, MotorbaseError, ParameterError

try:
    import typer
    from rich.console import Console
    from rich.markup import escape
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
    )
    from rich.table import Table
except ModuleNotFoundError as _exc:  # pragma: no cover - exercised only without the extra
    raise MissingExtraError(_exc.name or "typer", "cli", "the motorbase command line") from None

__all__ = ["EXIT_ERROR", "console", "err_console", "typer", "escape", "Table", "Console",
           "Progress", "BarColumn", "MofNCompleteColumn", "SpinnerColumn", "TextColumn",
           "TimeElapsedColumn", "_cli_errors", "_vector", "_parse_params"]

EXIT_ERROR = 2
console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False)


# ------------------------------------------------------------------ helpers
@contextlib.contextmanager
def _cli_errors() -> Iterator[None]:
    """Turn motorbase and file-system errors into a red message and exit code 2."""
    try:
        yield
    except MotorbaseError as exc:
        err_console.print(f"[bold red]error:[/] {escape(str(exc))}", soft_wrap=True)
        raise typer.Exit(EXIT_ERROR) from None
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        err_console.print(f"[bold red]error:[/] {escape(exc.strerror or str(exc))}"
                          f"{escape(where)}", soft_wrap=True)
        raise typer.Exit(EXIT_ERROR) from None


def _vector(text: str | None, name: str) -> list[float] | None:
    """Parse ``"1,2.5,-3"`` into finite floats; an empty entry (``"1,,2"``) is an error."""
    if text is None:
        return None
    parts = text.replace(" ", "").split(",")
    if any(p == "" for p in parts):
        raise ParameterError(f"--{name} has an empty entry in {text!r}; give comma-separated "
                             "numbers like 1,2.5,-3")
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise ParameterError(f"--{name} must be comma-separated numbers like 1,2.5,-3; "
                             f"got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise ParameterError(f"--{name} must hold finite numbers, got {text!r}")
    return values


def _parse_params(items: list[str], option: str = "--param") -> dict[str, Any]:
    """``["scaling=pastor", "alpha_z=30"]`` -> dict; values parsed as JSON when they can be.

    ``option`` is the command-line option the items came from (named in errors)."""
    params: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ParameterError(f"{option} expects KEY=VALUE, got {item!r}")
        try:
            params[key] = json.loads(value)
        except (json.JSONDecodeError, RecursionError):
            params[key] = value
    return params
