"""The root solve: x = M⁻¹f for the root metric M, by Cholesky when M is safely positive definite, else by a
damped solve or the pseudoinverse (seed Section 3)."""

from __future__ import annotations

import math

import numpy as np

from . import linalg

try:  # LAPACK's dposv factors and solves in one call: 1 µs against 7 µs for numpy's cholesky + solve.
    from scipy.linalg.lapack import dpocon, dposv
except ImportError:  # pragma: no cover - scipy is a dependency; keep working without it
    dposv = None

TINY = 1e-100  # a metric scale below this (or above its inverse) is solved at scale 1


def solve_metric(
    M: np.ndarray, f: np.ndarray, rcond: float, damping: float, floor: float = 0.0
) -> tuple[np.ndarray, bool, str]:
    """x = M⁻¹f by Cholesky when M is safely positive definite, else the damped or pseudoinverse solve.

    "Safely" means that the reciprocal condition number rcond₁ = 1/(‖M‖₁‖M⁻¹‖₁) exceeds ``rcond``: a
    singular PSD metric often factors with round-off pivots, and solving with it would blow the result up.
    ‖M‖₁ ≤ a = n·max(diag M) for a PSD M. With ``floor`` λ ≤ λ_min(M) (a diagonal on the root under PSD
    pullbacks), ‖M⁻¹‖₁ ≤ √n/λ gives rcond₁ ≥ λ/(√n·a), which settles it without LAPACK's estimate (dpocon,
    from the Cholesky factor, ~4 µs in a control loop). Returns (x, singular, method).
    """
    if dposv is not None:
        c, x, info = dposv(M, f)
        if info == 0:
            anorm = M.shape[0] * max(M.diagonal().tolist())
            # (a floor below TINY is no certificate: numbers that small lose digits, see the rescale below)
            certified = floor > TINY and floor > rcond * math.sqrt(M.shape[0]) * anorm
            ok = certified or dpocon(c, anorm)[0] > rcond
        else:
            ok = False
    else:
        try:
            ok = np.linalg.cholesky(M).diagonal().min() ** 2 > rcond * M.diagonal().max()
            x = np.linalg.solve(M, f) if ok else None
        except np.linalg.LinAlgError:
            ok = False
    if ok:
        return x, False, "cholesky"
    if not (np.isfinite(M).all() and np.isfinite(f).all()):
        return np.full_like(f, np.nan), True, "pinv"  # the caller's diagnosis names the culprit
    scale = float(np.abs(M).max())
    if (
        0.0 < scale < TINY or scale > 1.0 / TINY
    ):  # M⁻¹f is scale-free: a tiny or huge metric, solved at scale 1
        M, f = M / scale, f / scale
    if damping > 0.0:
        return linalg.damped_solve(M, f, damping), True, "damped"
    return linalg.pinv(M, rcond) @ f, True, "pinv"
