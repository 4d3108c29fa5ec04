"""The coupling-term protocol accepted by every primitive's ``rollout`` and ``runner().step``.

A coupling term modifies the transformation system while it runs (Ijspeert et al. 2013,
eq. 2.1, terms ``C_t``; Gams et al. 2014, T-RO 30(4), velocity- and acceleration-level
coupling)::

    tau * dz/dt = alpha (beta (g - y) - z) + f + c_a
    tau * dy/dt = z + c_v

``c_v`` (velocity level) has the units of ``z`` (position units); ``c_a`` (acceleration
level) the units of ``tau * dz/dt``. Both are held constant over one integration step.

A coupling is either

* ``None`` (no coupling),
* a pair ``(c_v, c_a)`` of arrays of shape ``(D,)`` (either may be ``None``), or
* an object implementing :class:`CouplingTerm`, called once per step with the current
  time, phase and state.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import ParameterError

__all__ = ["CouplingTerm", "resolve_coupling"]


@runtime_checkable
class CouplingTerm(Protocol):
    """Anything that returns velocity- and acceleration-level coupling for a state."""

    def __call__(
        self, t: float, phase: float, y: np.ndarray, yd: np.ndarray
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Return ``(c_v, c_a)``, each shape (D,) or ``None``, at time ``t`` (s) and ``phase``."""
        ...


def _as_term(value: Any, n_dims: int, name: str) -> np.ndarray | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n_dims,) and arr.shape != ():
        raise ParameterError(f"coupling {name} must have shape ({n_dims},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"coupling {name} contains non-finite values: {arr}")
    return np.broadcast_to(arr, (n_dims,))


def resolve_coupling(
    coupling: Any, t: float, phase: float, y: np.ndarray, yd: np.ndarray,
    n_dims: int | None = None,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Evaluate ``coupling`` (see module docstring) to ``(c_v, c_a)``.

    ``n_dims`` is the width of the coupling terms (default ``y.shape[-1]``; e.g. 3 for a
    quaternion state of width 4).
    """
    if coupling is None:
        return None, None
    if callable(coupling):
        result = coupling(t, phase, y, yd)
    else:
        result = coupling
    try:
        c_v, c_a = result
    except (TypeError, ValueError):
        raise ParameterError(
            "a coupling must be None, a pair (c_v, c_a) or a CouplingTerm returning one; "
            f"got {type(result).__name__}"
        ) from None
    n = y.shape[-1] if n_dims is None else int(n_dims)
    return _as_term(c_v, n, "c_v"), _as_term(c_a, n, "c_a")
