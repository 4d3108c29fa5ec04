"""The work behind ``motorbase recognize --db STORE --stream FILE``: replay a recording.

:func:`recognize_command` opens a :class:`~motorbase.database.MotionStore`, takes its paired
recognition index (:func:`~motorbase.recognition.load_paired`; built from the store's
passer/receiver groups when there is none), replays the observations of ``stream`` frame by
frame through a :class:`~motorbase.recognition.Recognizer` and returns printable rows. The
stream is an ``.npz`` (array ``y``, ``observations`` or ``passer`` of shape (T, M), optional
``t``) or a ``.csv`` read by the one CSV rule of :mod:`motorbase.core.csvfile` (optional
header; time is the column named ``t``/``time``/..., else the first column; ``nan`` or empty
cells are missing values). Frames with missing values are reported as
skipped, never fatal.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.csvfile import read_csv_table
from ..core.validation import as_path
from ..errors import DatasetError, ParameterError

__all__ = ["RecognizeReport", "read_stream", "recognize_command"]

@dataclass(frozen=True)
class RecognizeReport:
    """``columns`` and one row per printed frame, plus a ``summary`` of the whole replay."""

    columns: tuple[str, ...]
    rows: list[tuple[Any, ...]]
    summary: dict[str, Any] = field(default_factory=dict)


def read_stream(path: str | Path) -> tuple[np.ndarray | None, np.ndarray]:
    """``(t or None, observations (T, M))`` of a stream file; NaN marks a missing value."""
    path = Path(as_path(path, "stream"))
    if not path.exists():
        raise DatasetError(f"{path}: no such stream file")
    if path.suffix.lower() == ".npz":
        try:
            with np.load(path, allow_pickle=False) as data:
                key = next((k for k in ("y", "observations", "passer") if k in data.files), None)
                if key is None:
                    raise DatasetError(f"{path}: an .npz stream needs an array 'y', "
                                       f"'observations' or 'passer' (T, M); it holds "
                                       f"{data.files}")
                y = np.asarray(data[key], dtype=float)
                t = np.asarray(data["t"], dtype=float) if "t" in data.files else None
        except DatasetError:
            raise
        except Exception as exc:    # BadZipFile, OSError, ValueError (pickled/object data) ...
            raise DatasetError(f"{path}: cannot read the NPZ stream "
                               f"({type(exc).__name__}: {exc})") from None
    elif path.suffix.lower() == ".csv":
        table = read_csv_table(path, missing=True, error=DatasetError)
        if table.data.shape[1] < 2:
            raise DatasetError(f"{path}: a CSV stream needs a time column and at least one "
                               "observation column (motorbase.core.csvfile)")
        t = table.data[:, table.time_index]
        y = np.delete(table.data, table.time_index, axis=1)
    else:
        raise DatasetError(f"{path}: a stream must be .npz or .csv, got {path.suffix!r}")
    if y.ndim != 2 or y.shape[0] < 1 or y.shape[1] < 1:
        raise DatasetError(f"{path}: observations must have shape (T, M), got {y.shape}")
    if np.isinf(y).any():
        raise DatasetError(f"{path}: the observations contain inf (NaN marks a missing value)")
    if t is not None:
        if t.shape != (y.shape[0],) or not np.all(np.isfinite(t)):
            raise DatasetError(f"{path}: the times must be {y.shape[0]} finite numbers, got "
                               f"shape {t.shape}")
        if t.size > 1 and np.any(np.diff(t) <= 0):
            i = int(np.argmax(np.diff(t) <= 0))
            raise DatasetError(f"{path}: time must increase; t[{i + 1}] = {t[i + 1]:g} s is "
                               f"not after t[{i}] = {t[i]:g} s")
    return t, y


def recognize_command(db: str | Path, stream: str | Path, *, index: str | None = None,
                      build: bool = False, every: int = 1, passer_role: str = "passer",
                      partner_role: str = "receiver",
                      **recognizer_options: Any) -> RecognizeReport:
    """Replay ``stream`` through the recognizer of store ``db``; rows every ``every`` frames.

    Parameters
    ----------
    db : path
        A motion store holding paired recordings (groups with ``passer_role`` and
        ``partner_role``).
    stream : path
        Observations of the passer (see the module docstring).
    index : str, optional
        Name of the paired index in the store. ``None`` (default): the index ``"handover"``
        if the store has it, else one built from the store's groups. A name the store does
        not hold raises ``ParameterError`` unless ``build`` is set.
    build : bool
        When the index is missing, build it and save it into the store under ``index``
        (default ``"handover"``); otherwise it is built in memory only and the store is
        opened read-only.
    every : int
        Print every ``every``-th frame (and every skipped frame).
    **recognizer_options
        Passed to :class:`~motorbase.recognition.Recognizer`.
    """
    from ..database import MotionStore
    from .paired import build_paired, load_paired, save_paired
    from .recognizer import Recognizer

    if int(every) < 1:
        raise ParameterError(f"every must be >= 1, got {every}")
    t, obs = read_stream(stream)
    if "://" not in str(db) and not Path(db).is_file():
        raise ParameterError(f"{db}: no motion store here; import paired recordings first "
                             "('motorbase db import')")
    named, index = index is not None, "handover" if index is None else index
    with MotionStore(db, readonly=not build) as store:
        if named and not build and index not in store.indexes():
            raise ParameterError(f"{db} has no index {index!r} (it has "
                                 f"{sorted(store.indexes()) or 'none'}); pass --build to build "
                                 "and save it, or leave --index out to build one in memory")
        if index in store.indexes():
            paired, source = load_paired(store, index), f"index {index!r}"
        else:
            paired = build_paired(store, passer_role=passer_role, partner_role=partner_role)
            source = "built from the store's groups"
            if build:
                save_paired(store, paired, index, passer_role=passer_role,
                            partner_role=partner_role)
                source += f", saved as index {index!r}"
    rec = Recognizer(paired, **recognizer_options)
    if t is None:
        t = paired.dt * np.arange(obs.shape[0])
    cfg = [paired.partner_columns[c] for c in paired.config_columns]
    label_keys = sorted(paired.labels)
    hand = [f"hand_{axis}_m" for axis in "xyz"[:len(paired.hand_columns)]]
    hand += [f"hand_{i}_m" for i in range(3, len(paired.hand_columns))]
    columns = ("frame", "t_s", "node", "log_lik", "progress", *label_keys, *hand, *cfg,
               "state", "update_us")
    rows, lat, started_at = [], [], None
    for i, row in enumerate(obs):
        start = time.perf_counter()
        m = rec.update(row)
        lat.append((time.perf_counter() - start) * 1e6)
        if m.started and started_at is None:
            started_at = float(t[i])
        if i % int(every) and not m.skipped:
            continue
        state = "skipped (NaN)" if m.skipped else ("holding rest" if m.holding else "following")
        rows.append((i, round(float(t[i]), 4), m.node, round(m.log_likelihood, 2),
                     round(m.progress, 3), *[m.labels.get(k, "") for k in label_keys],
                     *np.round(m.hand_position, 4).tolist(),
                     *np.round(m.hand_config, 4).tolist(), state, round(lat[-1], 1)))
    summary = {"frames": obs.shape[0], "skipped": sum(r[-2].startswith("skipped") for r in rows),
               "database": source, "database_frames": paired.n_frames,
               "working_level": rec.level, "started_at_s": started_at,
               "update_us_median": float(np.median(lat)), "update_us_p99":
               float(np.percentile(lat, 99))}
    return RecognizeReport(columns, rows, summary)
