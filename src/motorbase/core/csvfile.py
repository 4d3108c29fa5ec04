"""The one CSV rule of motorbase, shared by every reader of sampled data.

Used by :meth:`motorbase.Trajectory.from_csv`, :func:`motorbase.datasets.importers.read_csv`
(``time_column="auto"``) and the streams of ``motorbase recognize``:

1. One sample per row, cells separated by ``,`` (``read_csv`` takes another ``delimiter``);
   blank lines are skipped.
2. The first row is a header when any of its cells is not a number.
3. Time (s) is the column whose header is ``t``, ``time``, ``times``, ``timestamp`` or
   ``time_s`` (case-insensitive); without a header, or without such a column, time is the
   **first column**. A file without a time column is read with ``read_csv(time_column=None,
   dt=...)`` or stored as NPZ.
4. Every row has as many cells as the first; every cell is a finite number (readers of
   recognition streams accept empty cells and ``nan`` as missing values).

Errors name the file, the line and the column, and are raised as the caller's exception type
(``TrajectoryError`` for ``Trajectory.from_csv``, ``DatasetError`` for the importers).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MotorbaseError, SerializationError
from .validation import as_path

__all__ = ["TIME_NAMES", "CsvTable", "read_csv_table", "time_column_index"]

TIME_NAMES = ("t", "time", "times", "timestamp", "time_s")


@dataclass(frozen=True)
class CsvTable:
    """A numeric CSV table: ``data`` shape (rows, columns), ``names`` of the columns (the
    header, else ``"0", "1", ...``), ``header`` (None without one), ``lines`` the 1-based line
    number of each data row in the file, and ``time_index`` the time column of rule 3."""

    data: np.ndarray
    names: list[str]
    header: list[str] | None
    lines: list[int]
    time_index: int


def time_column_index(header: list[str] | None) -> int:
    """Rule 3: the column named like time, else the first column (index 0)."""
    if header is not None:
        for i, name in enumerate(header):
            if name.strip().lower() in TIME_NAMES:
                return i
    return 0


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def read_csv_table(path: str | Path, *, delimiter: str = ",", missing: bool = False,
                   error: type[MotorbaseError] = SerializationError) -> CsvTable:
    """Read ``path`` by the rule of this module.

    Parameters
    ----------
    delimiter : str
        Cell separator.
    missing : bool
        Accept empty cells and ``nan`` as missing values (NaN in ``data``); ``inf`` is never
        accepted.
    error : MotorbaseError subclass
        Exception type raised for unreadable or malformed content.
    """
    path = Path(as_path(path))
    if path.is_dir():
        raise error(f"{path}: is a folder, not a CSV file")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"{path}: cannot read CSV: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a CSV file (binary content, not UTF-8 text)") from None
    try:
        rows = [(i + 1, r) for i, r in enumerate(csv.reader(text.splitlines(),
                                                             delimiter=delimiter))
                if r and any(c.strip() for c in r)]
    except csv.Error as exc:
        raise error(f"{path}: not a readable CSV file ({exc})") from None
    header = None
    if rows and not all(_is_number(c) or (missing and not c.strip()) for c in rows[0][1]):
        header, rows = [c.strip() for c in rows[0][1]], rows[1:]
    if not rows:
        raise error(f"{path}: the CSV holds no data rows")
    width = len(rows[0][1])
    for line, r in rows:
        if len(r) != width:
            raise error(f"{path}: line {line} has {len(r)} columns, expected {width} like the "
                        "first data row")
    names = header if header is not None and len(header) == width else \
        [str(i) for i in range(width)]
    data = np.empty((len(rows), width))
    for k, (line, r) in enumerate(rows):
        for j, cell in enumerate(r):
            try:
                data[k, j] = float(cell) if (cell.strip() or not missing) else np.nan
            except ValueError:
                raise error(f"{path}: line {line}, column {names[j]!r}: {cell.strip()!r} is "
                            "not a number") from None
    bad = np.isinf(data) if missing else ~np.isfinite(data)
    if bad.any():
        k, j = (int(i) for i in np.argwhere(bad)[0])
        raise error(f"{path}: line {rows[k][0]}, column {names[j]!r} is not finite "
                    f"({data[k, j]:g}); every sample must be a finite number")
    return CsvTable(data, names, header, [line for line, _ in rows], time_column_index(header))
