"""The lifted description of a learning loop: P built from impulse responses, and its check.

With ``e = r - P C`` (D2.2.1 spec sec. 5.3; Bristow, Tharayil, Alleyne 2006, IEEE Control
Systems 26(3), Sec. "Lifted-system representation") the matrix P (M m x M m, channel-major:
index ``c M + i``) maps coupling samples to error samples. :func:`lifted_matrix` builds it
numerically from impulse responses of the simulated loop; :class:`ConvergenceReport` holds
what :meth:`motorbase.coupling.ILC.check` finds: ``rho(T)``, ``||T||_2`` and the first Markov
parameters, ``T = Q E (I - L S P)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import svdvals
from scipy.sparse.linalg import ArpackNoConvergence, eigs, svds

from ..errors import ParameterError

__all__ = ["LiftedSystem", "ConvergenceReport", "lifted_matrix"]

_DENSE_EIG_LIMIT = 1200
_DENSE_SVD_LIMIT = 300


@dataclass
class LiftedSystem:
    """Linearised lifted plant ``e = e0 - P (C - C0)``; vectors are channel-major (c*M + i)."""

    P: np.ndarray
    e0: np.ndarray
    coupling0: np.ndarray
    method: str
    at: int | None = None

    def dc_gain(self, at: int | None = None) -> np.ndarray:
        """Summed impulse response (m, m) to a coupling impulse at sample ``at``.

        For a shift-invariant loop this is the steady-state gain from a constant coupling to
        the error (spec 5.3: ``1/beta_z`` for positions, ``k/beta_z`` for forces), so
        ``gain = 1 / dc_gain`` is the natural learning gain. Default ``at``: the Toeplitz
        impulse sample, else M // 4.
        """
        n_s = self.n_samples
        m = self.e0.shape[1]
        at = (self.at if self.at is not None else n_s // 4) if at is None else int(at)
        p4 = self.P.reshape(m, n_s, m, n_s)
        return p4[:, :, :, at].sum(axis=1)

    @property
    def n_samples(self) -> int:
        """Grid length M."""
        return self.e0.shape[0]

    def predict(self, coupling: ArrayLike) -> np.ndarray:
        """Error (M, m) the linear model predicts for ``coupling`` (M, m): ``e0 - P (C - C0)``."""
        c = np.asarray(coupling, dtype=float)
        return _unvec(_vec(self.e0) - self.P @ _vec(c - self.coupling0), self.e0.shape)

    @property
    def r(self) -> np.ndarray:
        """Error without coupling of the linear model, ``e0 + P C0``, shape (M, m)."""
        vec = _vec(self.e0) + self.P @ _vec(self.coupling0)
        return _unvec(vec, self.e0.shape)


def _vec(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=float).T.ravel()


def _unvec(v: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    return v.reshape(shape[1], shape[0]).T


@dataclass
class ConvergenceReport:
    """Result of the lifted-system check (see the module docstring)."""

    spectral_radius: float
    norm_bound: float
    n_samples: int
    n_channels: int
    method: str
    markov_range: tuple[float, float]
    gain_interval: tuple[float, float] | None = None
    triangular: bool = False
    radius_is_bound: bool = False

    @property
    def converges(self) -> bool:
        """``rho(T) < 1``."""
        return self.spectral_radius < 1.0

    @property
    def monotone(self) -> bool:
        """``||T||_2 < 1`` (monotone decrease of the coupling error is guaranteed)."""
        return self.norm_bound < 1.0

    def growth_bound(self, n_iterations: int) -> float:
        """Bound ``max(1, ||T||_2)^n`` on how much the coupling error can grow in ``n`` repetitions.

        ``rho(T) < 1`` only says ``T^j -> 0`` as ``j -> infinity``; for the highly non-normal
        T of ILC, ``||T^j||_2`` can first grow by orders of magnitude (Bristow, Tharayil &
        Alleyne 2006, Sec. "Transient growth"; Longman 2000). ``||T^j||_2 <= ||T||_2^j``.
        """
        return float(max(1.0, self.norm_bound) ** int(n_iterations))

    def __str__(self) -> str:
        verdict = ("converges monotonically" if self.monotone else
                   "converges asymptotically only (rho < 1 <= ||T||_2: the error may grow "
                   "before it decays)" if self.converges else "DIVERGES")
        rel = "<=" if self.radius_is_bound else "="
        text = (f"lifted ILC check ({self.method}, M={self.n_samples}, m={self.n_channels}): "
                f"rho(Q(I-LSP)) {rel} {self.spectral_radius:.6g}, ||Q(I-LSP)||_2 = "
                f"{self.norm_bound:.6g} -> {verdict}")
        if self.gain_interval is not None:
            text += (f"; scalar gains in ({self.gain_interval[0]:.4g}, "
                     f"{self.gain_interval[1]:.4g}) give rho < 1 (asymptotic convergence)")
        return text


def lifted_matrix(plant: Any, coupling: ArrayLike | None = None, delta: float = 1e-4,
                  method: str = "auto", at: int | None = None, chunk: int = 256) -> LiftedSystem:
    """Build the lifted matrix P numerically from impulse responses of the simulated loop.

    Parameters
    ----------
    plant : LearningPlant
    coupling : array-like, shape (M, m), optional
        Operating point ``C0`` (default zeros).
    delta : float
        Impulse height (coupling units); the plant is linearised by finite differences.
    method : {"auto", "full", "toeplitz"}
        "full": one impulse per sample and channel (M m + 1 runs, batched through
        ``plant.run_batch``; exact for time-varying loops such as contact switching).
        "toeplitz": one impulse per channel at sample ``at`` (m + 1 runs), P assumed shift
        invariant (exact for an LTI loop). "auto": "toeplitz" if ``plant.time_invariant`` or
        the plant has no ``run_batch``, else "full".
    at : int, optional
        Impulse sample for "toeplitz" (default M // 4).
    chunk : int
        Batch size for "full".

    Returns
    -------
    LiftedSystem
    """
    try:
        delta = float(delta)
    except (TypeError, ValueError):
        delta = float("nan")
    if not (np.isfinite(delta) and delta != 0.0):
        raise ParameterError(f"delta (the impulse height of the finite differences) must be a "
                             f"non-zero finite number, e.g. 1e-4, got {delta!r}")
    grid = np.asarray(plant.phase_grid, dtype=float)
    n_s, n_c = grid.size, int(plant.n_channels)
    c0 = np.zeros((n_s, n_c)) if coupling is None else np.asarray(coupling, dtype=float)
    if c0.shape != (n_s, n_c):
        raise ParameterError(f"coupling must have shape ({n_s}, {n_c}), got {c0.shape}")
    if method == "auto":
        batched = hasattr(plant, "run_batch")
        method = "toeplitz" if getattr(plant, "time_invariant", False) or not batched else "full"
    if not isinstance(method, str) or method not in ("full", "toeplitz"):
        raise ParameterError(f"method must be 'auto', 'full' or 'toeplitz', got {method!r}")
    base = plant.run(c0)
    if not base.completed or not np.all(np.isfinite(base.error)):
        raise ParameterError(f"the nominal run for the lifted check did not complete "
                             f"({base.reason or 'non-finite error'}); cannot build P")
    e0 = np.asarray(base.error, dtype=float)
    n = n_s * n_c
    big_p = np.zeros((n, n))
    if method == "full":
        if not hasattr(plant, "run_batch"):
            raise ParameterError("method='full' needs plant.run_batch(couplings (B, M, m))")
        for start in range(0, n, chunk):
            cols = np.arange(start, min(start + chunk, n))
            batch = np.repeat(c0[None], cols.size, axis=0)
            batch[np.arange(cols.size), cols % n_s, cols // n_s] += delta
            errors = np.asarray(plant.run_batch(batch), dtype=float)
            big_p[:, cols] = -(np.swapaxes(errors, 1, 2).reshape(cols.size, n).T
                               - _vec(e0)[:, None]) / delta
    else:
        at = n_s // 4 if at is None else int(at)
        if not 0 <= at < n_s:
            raise ParameterError(f"at must lie in 0..{n_s - 1}, got {at}")
        lags = np.subtract.outer(np.arange(n_s), np.arange(n_s))
        valid = (lags >= 0) & (lags < n_s - at)
        for ch in range(n_c):
            pulse = c0.copy()
            pulse[at, ch] += delta
            rep = plant.run(pulse)
            resp = -(np.asarray(rep.error, dtype=float) - e0) / delta      # (M, m)
            for out in range(n_c):
                h = resp[at:, out]
                block = np.where(valid, h[np.clip(lags, 0, n_s - at - 1)], 0.0)
                big_p[out * n_s:(out + 1) * n_s, ch * n_s:(ch + 1) * n_s] = block
    if not np.all(np.isfinite(big_p)):
        raise ParameterError(f"the finite differences with delta = {delta:g} gave non-finite "
                             "entries of P (an impulse response diverged or delta is too small); "
                             "use a moderate delta such as 1e-4")
    return LiftedSystem(big_p, e0, c0, method, at if method == "toeplitz" else None)


def _spectral_radius(mat: np.ndarray, triangular: bool) -> float:
    """Spectral radius: exact from the diagonal of a triangular matrix, else eigenvalues.

    (A dense eigen-solver is unreliable on the highly non-normal triangular matrices of
    ILC -- repeated diagonal entries -- so triangular ones are never passed to it.)
    """
    if triangular:
        return float(np.abs(np.diag(mat)).max())
    if mat.shape[0] <= _DENSE_EIG_LIMIT:
        return float(np.abs(np.linalg.eigvals(mat)).max())
    try:
        return float(np.abs(eigs(mat, k=1, which="LM", return_eigenvectors=False,
                                 maxiter=2000, tol=1e-8)).max())
    except ArpackNoConvergence:
        return float("nan")


def _two_norm(mat: np.ndarray) -> float:
    """Largest singular value (ARPACK for large matrices, dense otherwise)."""
    if mat.shape[0] > _DENSE_SVD_LIMIT:
        try:
            return float(svds(mat, k=1, return_singular_vectors=False, tol=1e-10)[0])
        except (ArpackNoConvergence, ValueError):
            pass
    return float(svdvals(mat)[0])
