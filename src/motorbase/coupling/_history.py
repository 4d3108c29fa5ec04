"""``ILCHistory``: what :meth:`motorbase.coupling.ILC.learn` records per repetition.

Besides the RMS / peak errors it says which repetition was best, how the last compares with it,
whether the measured error decreased monotonically, and how far each measured error was from
the lifted model's prediction ``e0 - P (C_j - C0)`` (:meth:`LiftedSystem.predict`), relative to
the first repetition's error:

    mismatch_j = ||e_j - e0 + P (C_j - C0)||_F / ||e_0||_F

A linear, shift-invariant loop lifted by either method gives mismatches at rounding level; a
loop that switches contact or is nonlinear, lifted with the Toeplitz method, does not, and then
the check's verdict (``rho``, ``||T||_2``) is about a model, not about the plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lifted import ConvergenceReport

__all__ = ["MODEL_MISMATCH_TOL", "ILCHistory"]

#: ``ILC.learn`` warns when some ``mismatch_j`` exceeds this (10 % of the first error).
MODEL_MISMATCH_TOL = 0.1


@dataclass
class ILCHistory:
    """Per-repetition record of :meth:`ILC.learn` (NaN rows for stopped repetitions)."""

    rms: np.ndarray
    rms_channels: np.ndarray
    max_abs: np.ndarray
    completed: np.ndarray
    reasons: list[str]
    errors: list[np.ndarray]
    report: ConvergenceReport | None = None
    model_mismatch: np.ndarray | None = None

    @property
    def reduction(self) -> float:
        """``1 - rms_last / rms_first`` over completed repetitions."""
        good = self.rms[self.completed]
        return float(1.0 - good[-1] / good[0]) if good.size and good[0] > 0 else float("nan")

    @property
    def best_iteration(self) -> int:
        """Repetition (0-based) with the smallest RMS error among the completed ones (-1: none)."""
        good = np.where(self.completed, self.rms, np.inf)
        return int(np.argmin(good)) if np.isfinite(good).any() else -1

    @property
    def final_over_best(self) -> float:
        """``rms_last / rms_best`` over completed repetitions (1: the last is the best)."""
        good = self.rms[self.completed]
        return float(good[-1] / good.min()) if good.size and good.min() > 0 else float("nan")

    @property
    def monotone(self) -> bool:
        """Whether the measured RMS error never grew between completed repetitions."""
        good = self.rms[self.completed]
        return bool(np.all(np.diff(good) <= 1e-12 * max(good[0], 1e-300))) if good.size else True
