"""Pseudoinverses, fundamental-space projectors and metric solves.

The formulas follow Ratliff, "Multivariate Calculus II: the geometry of smooth maps" (2014), Section 3 and
its Table 1 (equation numbers below refer to that text). For ``A`` of shape ``(m, n)`` and rank ``r``, write
its SVD as

    A = [U∥ U⊥] [S 0; 0 0] [V∥ᵀ; V⊥ᵀ],   U∥: m×r, U⊥: m×(m−r), S: r×r, V∥: n×r, V⊥: n×(n−r).

Two families of functions:

* SVD-based (:func:`pinv`, the projectors, annihilators, bases and :func:`rank`): valid for any rank.
  Singular values ``σ ≤ rcond · σ_max`` count as zero, as in :func:`numpy.linalg.pinv`.
* Matrix formulas (:func:`left_pinv`, :func:`right_pinv`): the cheap closed forms (1) and (2), valid only
  for full-rank tall / wide matrices; they raise :class:`~rmptree.errors.RankError` otherwise.

:func:`solve_psd` is the per-control-step solve ``M x = f`` for a symmetric positive semi-definite metric
``M``, with a Cholesky fast path and a pseudoinverse or damped fallback when ``M`` is singular.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from rmptree.errors import NonFiniteError, ParameterError, RankError, ShapeError

__all__ = [
    "Solve",
    "column_projector",
    "column_space",
    "damped_solve",
    "left_annihilator",
    "left_null_space",
    "left_pinv",
    "null_space",
    "pinv",
    "rank",
    "right_annihilator",
    "right_pinv",
    "row_projector",
    "row_space",
    "solve_psd",
]

DEFAULT_RCOND = 1e-10

_cholesky = np.linalg.cholesky
_solve = np.linalg.solve
_LinAlgError = np.linalg.LinAlgError


# ----------------------------------------------------------------------------------------------------
# Input checks
# ----------------------------------------------------------------------------------------------------


def _finite(a: np.ndarray) -> bool:
    # Not math.isfinite(a.sum()): 0.3 µs cheaper, but huge finite entries overflow it with a RuntimeWarning.
    return bool(np.isfinite(a).all())


_F64 = np.dtype(np.float64)


def _real_array(a, name: str) -> np.ndarray:
    # Fast exit for the common case on the control path (identity test: cheaper than dtype equality).
    if type(a) is np.ndarray and a.dtype is _F64:
        return a
    arr = np.asarray(a)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must be a real numeric array, got dtype {arr.dtype}")
    return arr.astype(np.float64, copy=False)


def _matrix(a, name: str = "A") -> np.ndarray:
    """``a`` as a finite 2-D float64 array, or ShapeError / NonFiniteError naming ``name``."""
    arr = _real_array(a, name)
    if arr.ndim != 2:
        raise ShapeError(f"{name} must be a 2-D array, got shape {arr.shape}")
    if not _finite(arr):
        raise NonFiniteError(f"{name} of shape {arr.shape} contains NaN or infinity")
    return arr


def _check_rcond(rcond: float) -> None:
    # Written so that NaN fails too.
    if not 0.0 <= rcond < 1.0:
        raise ParameterError(f"rcond must be in [0, 1), got {rcond!r}")


# ----------------------------------------------------------------------------------------------------
# SVD-based: valid for any rank
# ----------------------------------------------------------------------------------------------------


# Below this a singular value's reciprocal overflows a double (1/σ = inf): it counts as zero, so that the
# pseudoinverse of a finite matrix stays finite (a metric of 1e-313 would otherwise give q̈ = inf·0 = NaN).
_SMALLEST_INVERTIBLE = 1.0 / np.finfo(float).max


def _svd_rank(s: np.ndarray, rcond: float) -> int:
    # s is sorted descending; the same cut as numpy.linalg.pinv (σ ≤ rcond·σ_max is dropped), and σ too small
    # to invert (< 1/DBL_MAX ≈ 5.6e-309) is dropped as well.
    return int(np.count_nonzero(s > max(rcond * s[0], _SMALLEST_INVERTIBLE))) if s.size else 0


def _svd(A, rcond: float, full_matrices: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    A = _matrix(A)
    _check_rcond(rcond)
    U, s, Vt = np.linalg.svd(A, full_matrices=full_matrices)
    return U, s, Vt, _svd_rank(s, rcond)


def rank(A, rcond: float = DEFAULT_RCOND) -> int:
    """Numerical rank ``r`` of ``A`` (m×n): the number of singular values ``σ > rcond · σ_max``."""
    _check_rcond(rcond)
    return _svd_rank(np.linalg.svd(_matrix(A), compute_uv=False), rcond)


def pinv(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Moore–Penrose pseudoinverse ``A† = V∥ S⁻¹ U∥ᵀ`` (n×m) of ``A`` (m×n), for any rank.

    The SVD form of Section 3 (Table 1's transform column, with the rank-r blocks so that it also holds for
    rank-deficient ``A``). Singular values ``≤ rcond · σ_max`` are treated as zero, which is what keeps it
    bounded near singularities, and so are those whose reciprocal overflows (σ < 1/DBL_MAX ≈ 5.6e-309), so
    the result is finite for every finite ``A``. Agrees with ``numpy.linalg.pinv(A, rcond)`` (which returns
    inf there).
    """
    U, s, Vt, r = _svd(A, rcond, full_matrices=False)
    # Scale the columns of V∥ by 1/σ rather than forming diag(1/σ): one broadcast, no r×r matrix.
    return (Vt[:r].T / s[:r]) @ U[:, :r].T


def column_space(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Orthonormal basis ``U∥`` (m×r, as columns) of the column space (range) of ``A`` (m×n)."""
    U, _, _, r = _svd(A, rcond, full_matrices=False)
    return U[:, :r].copy()


def left_null_space(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Orthonormal basis ``U⊥`` (m×(m−r), as columns) of the left null space ``{y : Aᵀy = 0}`` of ``A``."""
    # The full SVD is needed: U⊥ is not among the thin SVD's columns.
    U, _, _, r = _svd(A, rcond, full_matrices=True)
    return U[:, r:].copy()


def row_space(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Orthonormal basis ``V∥`` (n×r, as columns) of the row space of ``A`` (m×n)."""
    _, _, Vt, r = _svd(A, rcond, full_matrices=False)
    return Vt[:r].T.copy()


def null_space(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Orthonormal basis ``V⊥`` (n×(n−r), as columns) of the null space ``{x : Ax = 0}`` of ``A`` (m×n)."""
    _, _, Vt, r = _svd(A, rcond, full_matrices=True)
    return Vt[r:].T.copy()


def column_projector(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Orthogonal projector onto the column space, ``U∥U∥ᵀ`` (m×m), for ``A`` (m×n) of any rank.

    For full column rank this equals the matrix formula ``A(AᵀA)⁻¹Aᵀ = AA†`` of eq. (3) / Table 1; the SVD
    form used here also holds when ``A`` is rank-deficient.
    """
    U, _, _, r = _svd(A, rcond, full_matrices=False)
    Ur = U[:, :r]
    return Ur @ Ur.T


def row_projector(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Orthogonal projector onto the row space, ``V∥V∥ᵀ`` (n×n), for ``A`` (m×n) of any rank.

    For full row rank this equals ``Aᵀ(AAᵀ)⁻¹A = A†A`` (Table 1, stated after eq. (3)); the SVD form used
    here also holds when ``A`` is rank-deficient.
    """
    _, _, Vt, r = _svd(A, rcond, full_matrices=False)
    Vr = Vt[:r]
    return Vr.T @ Vr


def left_annihilator(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Projector onto the left null space, ``I − AA† = U⊥U⊥ᵀ`` (m×m), eq. (4), for ``A`` (m×n) of any rank.

    It annihilates the column-space component of a vector: ``left_annihilator(A) @ A ≈ 0``.
    """
    # I − U∥U∥ᵀ equals U⊥U⊥ᵀ (footnote 4: I = U∥U∥ᵀ + U⊥U⊥ᵀ) and needs only the thin SVD.
    P = column_projector(A, rcond)
    return np.eye(P.shape[0]) - P


def right_annihilator(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Projector onto the null space, ``I − A†A = V⊥V⊥ᵀ`` (n×n), eq. (5), for ``A`` (m×n) of any rank.

    It annihilates the row-space component of a vector: ``A @ right_annihilator(A) ≈ 0``. This is the
    null-space projector of the seed's Section 2.2 update ``x ← x − ε V⊥V⊥ᵀ ∇ψ``.
    """
    # I − V∥V∥ᵀ equals V⊥V⊥ᵀ and needs only the thin SVD.
    P = row_projector(A, rcond)
    return np.eye(P.shape[0]) - P


# ----------------------------------------------------------------------------------------------------
# Matrix formulas: full rank only
# ----------------------------------------------------------------------------------------------------


def _pivot_ratio(G: np.ndarray) -> float:
    """Smallest squared Cholesky pivot of the PSD matrix ``G`` relative to ``max(diag G)``; 0 if it fails."""
    try:
        L = _cholesky(G)
    except _LinAlgError:
        return 0.0
    dmax = G.diagonal().max()
    if not dmax > 0.0:
        return 0.0
    return float(L.diagonal().min() ** 2 / dmax)


def _rank_error(func: str, A: np.ndarray, need: str, gram: str, ratio: float, rcond: float) -> RankError:
    m, n = A.shape
    r = rank(A)
    required = n if need == "column" else m
    msg = (
        f"{func} needs a full {need}-rank matrix, but A of shape ({m}, {n}) has rank {r}"
        if r < required
        # SVD says full rank but the Gram matrix (whose condition number is cond(A)²) is too ill-conditioned.
        else f"{func} needs a well-conditioned full {need}-rank matrix; A of shape ({m}, {n}) has rank {r} "
        f"but is nearly rank-deficient"
    )
    return RankError(
        f"{msg} (smallest Cholesky pivot of {gram} is {ratio:.3g} × max diag, threshold rcond={rcond:g}); "
        f"use rmptree.linalg.pinv for rank-deficient matrices"
    )


def left_pinv(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Left pseudoinverse ``(AᵀA)⁻¹Aᵀ = V S⁻¹ U∥ᵀ`` (n×m) of a tall, full-column-rank ``A`` (m×n, m ≥ n).

    Eq. (1) / Table 1. Cheaper than an SVD when n is small: one n×n Gram matrix and one solve. It satisfies
    ``left_pinv(A) @ A = I_n``.

    Raises :class:`~rmptree.errors.RankError` (message with the shape and the rank) when ``m < n`` or when
    ``AᵀA`` is not numerically positive definite: its Cholesky factorisation fails or its smallest squared
    pivot is ``≤ rcond · max(diag AᵀA)``. Forming ``AᵀA`` squares the condition number of ``A``, so the
    formula is only trustworthy well inside full rank; use :func:`pinv` otherwise.
    """
    A = _matrix(A)
    _check_rcond(rcond)
    m, n = A.shape
    if m < n:
        raise RankError(
            f"left_pinv needs a tall matrix (m >= n) of full column rank, but A of shape ({m}, {n}) has "
            f"rank {rank(A)} < n = {n}; use right_pinv or pinv"
        )
    if n == 0:
        return np.zeros((0, m))
    G = A.T @ A
    ratio = _pivot_ratio(G)
    if not ratio > rcond:
        raise _rank_error("left_pinv", A, "column", "AᵀA", ratio, rcond)
    return _solve(G, A.T)


def right_pinv(A, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Right pseudoinverse ``Aᵀ(AAᵀ)⁻¹ = V∥ S⁻¹ Uᵀ`` (n×m) of a wide, full-row-rank ``A`` (m×n, m ≤ n).

    Eq. (2) / Table 1. Cheaper than an SVD when m is small: one m×m Gram matrix and one solve. It satisfies
    ``A @ right_pinv(A) = I_m``.

    Raises :class:`~rmptree.errors.RankError` (message with the shape and the rank) when ``m > n`` or when
    ``AAᵀ`` is not numerically positive definite (same test as :func:`left_pinv`).
    """
    A = _matrix(A)
    _check_rcond(rcond)
    m, n = A.shape
    if m > n:
        raise RankError(
            f"right_pinv needs a wide matrix (m <= n) of full row rank, but A of shape ({m}, {n}) has "
            f"rank {rank(A)} < m = {m}; use left_pinv or pinv"
        )
    if m == 0:
        return np.zeros((n, 0))
    G = A @ A.T
    ratio = _pivot_ratio(G)
    if not ratio > rcond:
        raise _rank_error("right_pinv", A, "row", "AAᵀ", ratio, rcond)
    # Aᵀ G⁻¹ = (G⁻¹ A)ᵀ because G is symmetric: one solve with A as right-hand side, no explicit inverse.
    return _solve(G, A).T


# ----------------------------------------------------------------------------------------------------
# Metric solves
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class Solve:
    """Result of :func:`solve_psd`.

    ``x``: the solution, shaped like ``f``. ``singular``: the Cholesky fast path rejected ``M``.
    ``method``: ``"cholesky"`` (``M⁻¹f``), ``"pinv"`` (``M†f``) or ``"damped"`` (``(M + λI)⁻¹f``).
    ``eq=False`` because ``x`` is an array: equality would be ambiguous and hashing would fail.
    """

    x: np.ndarray
    singular: bool
    method: Literal["cholesky", "pinv", "damped"]


def _rhs(f, n: int) -> np.ndarray:
    f = _real_array(f, "f")
    if f.ndim not in (1, 2) or f.shape[0] != n:
        raise ShapeError(f"f must have shape ({n},) or ({n}, k) to match M ({n}×{n}); got {f.shape}")
    if not _finite(f):
        raise NonFiniteError(f"f of shape {f.shape} contains NaN or infinity")
    return f


def _square(M) -> np.ndarray:
    M = _matrix(M, "M")
    if M.shape[0] != M.shape[1]:
        raise ShapeError(f"M must be square, got shape {M.shape}")
    return M


def solve_psd(M, f, rcond: float = DEFAULT_RCOND, damping: float = 0.0) -> Solve:
    """Solve ``M x = f`` for a symmetric positive semi-definite metric ``M`` (n×n); ``f`` is (n,) or (n, k).

    * Fast path: ``L = cholesky(M)`` succeeds and ``min(diag L)² > rcond · max(diag M)`` →
      ``x = M⁻¹ f`` (``numpy.linalg.solve``), ``method="cholesky"``, ``singular=False``.
    * Otherwise ``singular=True`` and, if ``damping > 0``, ``x = (M + damping·I)⁻¹ f`` (``"damped"``),
      else ``x = M† f`` with ``M† = pinv(M, rcond)`` (``"pinv"``, Section 3's ``V∥S⁻¹U∥ᵀ``), the
      minimum-norm least-squares solution.

    The pivot test is cheap but one-sided: the smallest pivot bounds ``λ_min(M)`` from above, not below, so
    exactly singular metrics (round-off pivots) are caught, while a nearly singular one whose small
    eigenvector is not aligned with a coordinate can pass with a condition number up to about ``1/rcond²``
    (a 2×2 metric of condition 1e14 takes the fast path at ``rcond=1e-10``).

    ``M`` is assumed symmetric and is not checked for it (the check would cost as much as the fast path);
    Cholesky reads only its lower triangle. Called once per control step, so the fast path does no more than
    the two input checks, the factorisation, the pivot test and the solve.
    """
    M = _square(M)
    n = M.shape[0]
    f = _rhs(f, n)
    # Chained comparisons reject NaN as well as out-of-range values.
    if not (0.0 <= rcond < 1.0 and 0.0 <= damping < math.inf):
        raise ParameterError(f"need 0 <= rcond < 1 and finite damping >= 0; got {rcond=!r}, {damping=!r}")
    if n == 0:
        return Solve(f.copy(), False, "cholesky")
    try:
        L = _cholesky(M)
    except _LinAlgError:
        L = None
    # Success alone is not enough: a singular PSD metric often factors with a round-off-sized pivot, and
    # solving with it would blow x up. Relative to max(diag M), so scale-free. Python min/max over tolist()
    # are ~3x cheaper than ndarray.min/max at these sizes.
    if L is not None and min(L.diagonal().tolist()) ** 2 > rcond * max(M.diagonal().tolist()):
        return Solve(_solve(M, f), False, "cholesky")
    if damping > 0.0:
        return Solve(_solve(M + damping * np.eye(n), f), True, "damped")
    return Solve(pinv(M, rcond) @ f, True, "pinv")


def damped_solve(M, f, damping: float) -> np.ndarray:
    """Regularised solve ``x = (M + λI)⁻¹ f`` with ``λ = damping > 0``, ``M`` (n×n) PSD, ``f`` (n,) or (n, k).

    For a PSD ``M`` and ``λ > 0``, ``M + λI`` is positive definite, so this is defined even when ``M`` is
    singular; it trades a bias of order ``λ`` in the well-determined directions for a bounded solution
    (``‖x‖ ≤ ‖f‖/λ``) in the degenerate ones, unlike :func:`pinv`, which drops those directions abruptly.
    """
    M = _square(M)
    f = _rhs(f, M.shape[0])
    if not 0.0 < damping < math.inf:
        raise ParameterError(f"damping must be finite and > 0, got {damping!r}; use solve_psd to not damp")
    return _solve(M + damping * np.eye(M.shape[0]), f)
