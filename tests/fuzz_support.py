"""Helpers of the fuzz suite (tests/test_fuzz.py): entry points, bad values, outcome checks.

Entry points are derived from ``__all__`` of the public modules (``PUBLIC_MODULES``): every
callable there that is not an exception or warning class. How each one is fuzzed:

* all parameters have defaults -> **automatic**: each parameter in turn gets every bad value
  (the others keep their defaults). A new public class or function of this kind is fuzzed
  without anyone adding it anywhere.
* required parameters -> a **recipe** in ``tests/test_fuzz.py`` (``RECIPES``: builds valid
  arguments, then replaces one at a time with bad values), or an entry of ``EXCLUDED`` saying
  why it is not a callable on data. ``test_every_entry_point_is_fuzzed_or_excluded`` fails
  for a new public name that is neither, so it cannot be forgotten.

An outcome is clean when the call either raises a ``motorbase.errors.MotorbaseError`` or
returns something without NaN (arrays, floats, trajectories, dataclasses, sequences).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import os
import importlib
import inspect
import warnings
from pathlib import Path
from typing import Any, Callable

import numpy as np
from hypothesis import strategies as st

from motorbase import Trajectory
from motorbase.errors import MotorbaseError

PUBLIC_MODULES = ("motorbase", "motorbase.core", "motorbase.primitives", "motorbase.database",
                  "motorbase.datasets", "motorbase.datasets.importers", "motorbase.generalize",
                  "motorbase.coupling", "motorbase.agents", "motorbase.recognition",
                  "motorbase.sim", "motorbase.scenarios")


def entry_points() -> dict[str, Any]:
    """``{"module.QualName": callable}`` of every public callable (first module that lists it)."""
    found: dict[str, Any] = {}
    for module_name in PUBLIC_MODULES:
        module = importlib.import_module(module_name)
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.ismodule(obj) or not callable(obj):
                continue
            if inspect.isclass(obj) and (issubclass(obj, BaseException)
                                         or getattr(obj, "_is_protocol", False)):
                continue                              # exceptions, typing Protocols
            if getattr(obj, "__module__", "").startswith("collections"):
                continue                              # typing aliases (ProgressCallback)
            found.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
    return found


def all_defaults(obj: Any) -> bool:
    """True when every parameter of ``obj``'s signature has a default."""
    params = _params(obj)
    return params is not None and all(p.default is not p.empty for p in params)


def _params(obj: Any) -> list[inspect.Parameter] | None:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    return [p for p in sig.parameters.values()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def parameter_names(obj: Any) -> list[str]:
    return [p.name for p in _params(obj) or []]


# ------------------------------------------------------------------ bad values
FIXED_BAD: tuple[Any, ...] = (float("nan"), float("inf"), -float("inf"), -1.0, 0.0, 1e300,
                              -1e300, 1e-300, "garbage", "", [], (), True, {}, b"\xff\x00",
                              np.array([]), np.zeros((2, 2, 2)), np.full(3, np.nan),
                              np.array(["a", "b"]), object(), -7, 10**30)


def bad_scalars() -> st.SearchStrategy:
    return st.one_of(st.sampled_from(FIXED_BAD),
                     st.floats(allow_nan=True, allow_infinity=True),
                     st.integers(-10**6, 10**6))


def bad_arrays() -> st.SearchStrategy:
    """Arrays of wrong shape/dtype, with NaN/inf, empty, 1-sample, huge or tiny scale."""
    shapes = st.sampled_from([(0,), (1,), (1, 1), (2,), (5,), (5, 0), (7, 3), (3, 7), (1, 3),
                              (4, 2, 2)])
    values = st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1.0, -1.0, 1e300, 1e-300, 1e150])

    @st.composite
    def arrays(draw):
        shape = draw(shapes)
        arr = np.full(shape, draw(values))
        if arr.size and draw(st.booleans()):
            arr = arr * np.arange(arr.size).reshape(shape)     # not all equal
        if draw(st.booleans()):
            return arr.tolist()
        return arr
    return arrays()


def bad_trajectory_like() -> st.SearchStrategy:
    """Trajectories with extreme but finite values, constant, 2-sample or irregular ones."""
    @st.composite
    def trajs(draw):
        n = draw(st.sampled_from([2, 3, 5, 17, 101]))
        d = draw(st.sampled_from([1, 2, 3, 4, 7]))
        scale = draw(st.sampled_from([0.0, 1e-300, 1e-12, 1.0, 1e12, 1e150, 1e300]))
        t = np.cumsum(np.r_[0.0, draw(st.sampled_from([
            np.full(n - 1, 0.01), np.geomspace(1e-9, 1.0, n - 1), np.full(n - 1, 1e6)]))])
        y = scale * np.sin(np.outer(np.arange(n), np.arange(1, d + 1)) * 0.3)
        return Trajectory(t, y)
    return trajs()


# -------------------------------------------------------------- outcome checks
def has_nan(value: Any, depth: int = 0) -> bool:
    """NaN anywhere in a returned value (arrays, floats, trajectories, dataclasses, lists)."""
    if depth > 4:
        return False
    if isinstance(value, Trajectory):
        return any(has_nan(a, depth + 1) for a in (value.t, value.y, value.yd, value.ydd))
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "fc" and bool(np.isnan(value).any())
    if isinstance(value, (float, np.floating)):
        return bool(np.isnan(value))
    if isinstance(value, (list, tuple)):
        return any(has_nan(v, depth + 1) for v in value[:50])
    if isinstance(value, dict):
        return any(has_nan(v, depth + 1) for v in list(value.values())[:50])
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return any(has_nan(getattr(value, f.name), depth + 1)
                   for f in dataclasses.fields(value))
    return False



def check_call(fn: Callable[..., Any], *args: Any, nan_ok: bool = False, **kwargs: Any) -> Any:
    """Call ``fn``; a MotorbaseError is a clean refusal; anything else must be NaN-free.

    Returns the result (or None after a refusal). Any other exception propagates and fails the
    test with its traceback -- that is the finding.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            result = fn(*args, **kwargs)
        except MotorbaseError as exc:
            message = str(exc)
            assert "np.float64(" not in message and "np.int64(" not in message, message
            return None
    if not nan_ok:
        assert not has_nan(result), f"{getattr(fn, '__qualname__', fn)} returned NaN"
    return result


@contextlib.contextmanager
def working_directory(path: Path):
    """Run the block in ``path`` (relative file names of the recipes land there)."""
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def tree_digest(root: Path) -> dict[str, str]:
    """sha256 of every file under ``root`` (to show that no input file changed)."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


GARBAGE_SUFFIXES = (".npz", ".csv", ".json", ".c3d", ".bvh", ".bag", ".mcap", ".db3", ".db",
                    ".txt", "")


def garbage_files(folder: Path, payload: bytes) -> list[Path]:
    """One file per supported extension with ``payload``, a folder named like a file, a path
    through a regular file (unreadable: NotADirectoryError) and a missing path."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for suffix in GARBAGE_SUFFIXES:
        path = folder / f"garbage{suffix}"
        path.write_bytes(payload)
        paths.append(path)
    (folder / "adir.csv").mkdir(exist_ok=True)
    (folder / "adir.npz").mkdir(exist_ok=True)
    paths += [folder / "adir.csv", folder / "adir.npz", folder / "garbage.txt" / "x.csv",
              folder / "missing.npz"]
    return paths


PAYLOADS = (b"", b"\x00" * 64, bytes(range(256)), b"PK\x03\x04" + b"\x00" * 60,
            b"t,y\n0,1\n", b"t,y\n0,nan\n1,2\n", b"t,y\n1,1\n0,2\n", b"{}", b"[1, 2]",
            b'{"format": "motorbase.primitive", "version": 99}', b"\xef\xbb\xbft,y\n0,1\n1,1e400\n",
            b"HIERARCHY\nROOT x\n{\n", b"SQLite format 3\x00" + b"\x00" * 80)
