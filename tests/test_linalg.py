"""Tests for rmptree.linalg against numpy's SVD and the identities of Ratliff (2014), Section 3 / Table 1."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rmptree import linalg
from rmptree.errors import NonFiniteError, ParameterError, RankError, RmpTreeError, ShapeError

ATOL = 1e-9


def random_matrix(m: int, n: int, r: int, seed: int = 0) -> np.ndarray:
    """An m×n matrix of rank exactly r (product of thin Gaussian factors; r = min(m, n) is full rank)."""
    rng = np.random.default_rng(seed)
    return rng.standard_normal((m, r)) @ rng.standard_normal((r, n))


FULL = [(5, 3), (3, 5), (4, 4), (1, 4), (4, 1), (6, 2)]
DEFICIENT = [(5, 3, 2), (3, 5, 2), (4, 4, 2), (6, 6, 1), (7, 4, 3), (2, 6, 1), (4, 5, 0)]
ALL = [(m, n, min(m, n)) for m, n in FULL] + DEFICIENT
IDS = [f"{m}x{n}_r{r}" for m, n, r in ALL]


def svd_blocks(A: np.ndarray, r: int):
    """U∥, U⊥, V∥, V⊥ from numpy's full SVD, the reference for every test."""
    U, _, Vt = np.linalg.svd(A, full_matrices=True)
    return U[:, :r], U[:, r:], Vt[:r].T, Vt[r:].T


@pytest.fixture(params=ALL, ids=IDS)
def case(request):
    m, n, r = request.param
    return random_matrix(m, n, r, seed=10 * m + n + r), r


# ------------------------------------------------------------------------------------------------------------
# SVD-based functions, any rank
# ------------------------------------------------------------------------------------------------------------


def test_rank(case):
    A, r = case
    assert linalg.rank(A) == r
    assert linalg.rank(A) == np.linalg.matrix_rank(A)


def test_pinv_matches_numpy_and_penrose_conditions(case):
    A, _ = case
    X = linalg.pinv(A)
    assert X.shape == A.T.shape
    np.testing.assert_allclose(X, np.linalg.pinv(A, rcond=1e-10), atol=ATOL)
    # The four Penrose conditions characterise A† uniquely.
    np.testing.assert_allclose(A @ X @ A, A, atol=ATOL)
    np.testing.assert_allclose(X @ A @ X, X, atol=ATOL)
    np.testing.assert_allclose((A @ X).T, A @ X, atol=ATOL)
    np.testing.assert_allclose((X @ A).T, X @ A, atol=ATOL)


def test_projectors_match_svd_blocks(case):
    A, r = case
    Upar, Uperp, Vpar, Vperp = svd_blocks(A, r)
    np.testing.assert_allclose(linalg.column_projector(A), Upar @ Upar.T, atol=ATOL)
    np.testing.assert_allclose(linalg.row_projector(A), Vpar @ Vpar.T, atol=ATOL)
    np.testing.assert_allclose(linalg.left_annihilator(A), Uperp @ Uperp.T, atol=ATOL)
    np.testing.assert_allclose(linalg.right_annihilator(A), Vperp @ Vperp.T, atol=ATOL)
    # Table 1's definitions through the pseudoinverse: AA† and A†A.
    Ap = np.linalg.pinv(A)
    np.testing.assert_allclose(linalg.column_projector(A), A @ Ap, atol=ATOL)
    np.testing.assert_allclose(linalg.row_projector(A), Ap @ A, atol=ATOL)


def test_projector_identities(case):
    A, r = case
    m, n = A.shape
    for P, Q, dim in [
        (linalg.column_projector(A), linalg.left_annihilator(A), m),
        (linalg.row_projector(A), linalg.right_annihilator(A), n),
    ]:
        assert P.shape == Q.shape == (dim, dim)
        for X in (P, Q):
            np.testing.assert_allclose(X @ X, X, atol=ATOL)  # idempotent
            np.testing.assert_allclose(X.T, X, atol=ATOL)  # orthogonal projector
        np.testing.assert_allclose(P + Q, np.eye(dim), atol=ATOL)
        np.testing.assert_allclose(P @ Q, np.zeros((dim, dim)), atol=ATOL)
        assert np.trace(P) == pytest.approx(r, abs=1e-9)
        assert np.trace(Q) == pytest.approx(dim - r, abs=1e-9)
    # Annihilators kill A from the side they act on; projectors leave A unchanged.
    np.testing.assert_allclose(linalg.left_annihilator(A) @ A, np.zeros_like(A), atol=ATOL)
    np.testing.assert_allclose(A @ linalg.right_annihilator(A), np.zeros_like(A), atol=ATOL)
    np.testing.assert_allclose(linalg.column_projector(A) @ A, A, atol=ATOL)
    np.testing.assert_allclose(A @ linalg.row_projector(A), A, atol=ATOL)


def test_bases(case):
    A, r = case
    m, n = A.shape
    N, R = linalg.null_space(A), linalg.row_space(A)
    C, Ln = linalg.column_space(A), linalg.left_null_space(A)
    assert N.shape == (n, n - r)
    assert R.shape == (n, r)
    assert C.shape == (m, r)
    assert Ln.shape == (m, m - r)
    # Row space ⊕ null space and column space ⊕ left null space are orthonormal bases of Rⁿ and Rᵐ.
    np.testing.assert_allclose(np.hstack([R, N]).T @ np.hstack([R, N]), np.eye(n), atol=ATOL)
    np.testing.assert_allclose(np.hstack([C, Ln]).T @ np.hstack([C, Ln]), np.eye(m), atol=ATOL)
    np.testing.assert_allclose(A @ N, np.zeros((m, n - r)), atol=ATOL)
    np.testing.assert_allclose(Ln.T @ A, np.zeros((m - r, n)), atol=ATOL)
    # Each basis spans the space its projector projects onto.
    np.testing.assert_allclose(R @ R.T, linalg.row_projector(A), atol=ATOL)
    np.testing.assert_allclose(N @ N.T, linalg.right_annihilator(A), atol=ATOL)
    np.testing.assert_allclose(C @ C.T, linalg.column_projector(A), atol=ATOL)
    np.testing.assert_allclose(Ln @ Ln.T, linalg.left_annihilator(A), atol=ATOL)


def test_rcond_cut_matches_numpy():
    rng = np.random.default_rng(3)
    U, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    V, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    A = U[:, :3] @ np.diag([2.0, 1.0, 1e-11]) @ V.T
    assert linalg.rank(A) == 2
    assert linalg.rank(A, rcond=1e-13) == 3
    assert linalg.null_space(A).shape == (3, 1)
    assert linalg.null_space(A, rcond=1e-13).shape == (3, 0)
    np.testing.assert_allclose(linalg.pinv(A), np.linalg.pinv(A, rcond=1e-10), atol=ATOL)
    # Keeping σ = 1e-11 makes the pseudoinverse ~1e11 large: the cut is what keeps pinv bounded.
    assert np.abs(linalg.pinv(A)).max() < 10.0
    assert np.abs(linalg.pinv(A, rcond=1e-13)).max() > 1e10


def test_zero_matrix():
    Z = np.zeros((3, 2))
    assert linalg.rank(Z) == 0
    np.testing.assert_array_equal(linalg.pinv(Z), np.zeros((2, 3)))
    np.testing.assert_array_equal(linalg.column_projector(Z), np.zeros((3, 3)))
    np.testing.assert_array_equal(linalg.right_annihilator(Z), np.eye(2))
    assert linalg.null_space(Z).shape == (2, 2)
    assert linalg.row_space(Z).shape == (2, 0)


def test_accepts_lists_and_integers_and_huge_finite_values():
    np.testing.assert_allclose(linalg.pinv([[1, 2], [3, 4]]), np.linalg.inv([[1.0, 2.0], [3.0, 4.0]]))
    assert linalg.pinv(np.eye(2, dtype=np.float32)).dtype == np.float64
    # The entries' sum overflows to inf, yet every entry is finite: must not be reported as non-finite.
    assert linalg.rank(np.diag([1e308, 1e308])) == 2


@settings(max_examples=60, deadline=None)
@given(
    m=st.integers(1, 7),
    n=st.integers(1, 7),
    rank_frac=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_random_shapes(m, n, rank_frac, seed):
    r = round(rank_frac * min(m, n))
    A = random_matrix(m, n, r, seed)
    assert linalg.rank(A) == r
    np.testing.assert_allclose(linalg.pinv(A), np.linalg.pinv(A, rcond=1e-10), atol=1e-7)
    np.testing.assert_allclose(linalg.row_projector(A) + linalg.right_annihilator(A), np.eye(n), atol=1e-9)
    np.testing.assert_allclose(A @ linalg.null_space(A), np.zeros((m, n - r)), atol=1e-8)
    np.testing.assert_allclose(linalg.left_null_space(A).T @ A, np.zeros((m - r, n)), atol=1e-8)


# ------------------------------------------------------------------------------------------------------------
# Matrix formulas (1), (2): full rank only
# ------------------------------------------------------------------------------------------------------------

TALL = [(m, n) for m, n in FULL if m >= n]
WIDE = [(m, n) for m, n in FULL if m <= n]


@pytest.mark.parametrize("shape", TALL)
def test_left_pinv_full_rank(shape):
    A = random_matrix(*shape, min(shape), seed=1)
    X = linalg.left_pinv(A)
    np.testing.assert_allclose(X, np.linalg.pinv(A), atol=ATOL)
    np.testing.assert_allclose(X, linalg.pinv(A), atol=ATOL)
    np.testing.assert_allclose(X, np.linalg.inv(A.T @ A) @ A.T, atol=ATOL)  # eq. (1) literally
    np.testing.assert_allclose(X @ A, np.eye(shape[1]), atol=ATOL)
    # Eq. (3) and (4): the column-space projector and left annihilator from the matrix formula.
    np.testing.assert_allclose(linalg.column_projector(A), A @ X, atol=ATOL)
    np.testing.assert_allclose(linalg.left_annihilator(A), np.eye(shape[0]) - A @ X, atol=ATOL)


@pytest.mark.parametrize("shape", WIDE)
def test_right_pinv_full_rank(shape):
    A = random_matrix(*shape, min(shape), seed=2)
    X = linalg.right_pinv(A)
    np.testing.assert_allclose(X, np.linalg.pinv(A), atol=ATOL)
    np.testing.assert_allclose(X, linalg.pinv(A), atol=ATOL)
    np.testing.assert_allclose(X, A.T @ np.linalg.inv(A @ A.T), atol=ATOL)  # eq. (2) literally
    np.testing.assert_allclose(A @ X, np.eye(shape[0]), atol=ATOL)
    # Table 1 row-space projector and eq. (5) right annihilator from the matrix formula.
    np.testing.assert_allclose(linalg.row_projector(A), X @ A, atol=ATOL)
    np.testing.assert_allclose(linalg.right_annihilator(A), np.eye(shape[1]) - X @ A, atol=ATOL)


@pytest.mark.parametrize(("m", "n", "r"), [(5, 3, 2), (4, 4, 3), (6, 2, 1), (3, 3, 0)])
def test_left_pinv_rank_deficient_raises(m, n, r):
    A = random_matrix(m, n, r, seed=4)
    with pytest.raises(RankError, match=rf"shape \({m}, {n}\) has rank {r}\b"):
        linalg.left_pinv(A)


@pytest.mark.parametrize(("m", "n", "r"), [(3, 5, 2), (4, 4, 3), (2, 6, 1), (3, 3, 0)])
def test_right_pinv_rank_deficient_raises(m, n, r):
    A = random_matrix(m, n, r, seed=5)
    with pytest.raises(RankError, match=rf"shape \({m}, {n}\) has rank {r}\b"):
        linalg.right_pinv(A)


def test_pinv_formulas_reject_the_wrong_orientation():
    with pytest.raises(RankError, match=r"shape \(3, 5\) has rank 3 < n = 5"):
        linalg.left_pinv(random_matrix(3, 5, 3))
    with pytest.raises(RankError, match=r"shape \(5, 3\) has rank 3 < m = 5"):
        linalg.right_pinv(random_matrix(5, 3, 3))


def test_pinv_formulas_reject_nearly_singular():
    # σ ratio 1e-9: SVD rank 3 (above rcond 1e-10) but AᵀA has condition 1e18, beyond double precision.
    rng = np.random.default_rng(6)
    U, _ = np.linalg.qr(rng.standard_normal((5, 3)))
    V, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    A = U @ np.diag([1.0, 0.5, 1e-9]) @ V.T
    assert linalg.rank(A) == 3
    with pytest.raises(RankError, match=r"nearly rank-deficient"):
        linalg.left_pinv(A)
    with pytest.raises(RankError, match=r"nearly rank-deficient"):
        linalg.right_pinv(A.T)


def test_rank_error_is_a_value_error():
    assert issubclass(RankError, ValueError)
    assert issubclass(RankError, RmpTreeError)
    with pytest.raises(ValueError):
        linalg.left_pinv(np.zeros((3, 2)))


# ------------------------------------------------------------------------------------------------------------
# solve_psd, damped_solve
# ------------------------------------------------------------------------------------------------------------


def psd(n: int, r: int, seed: int = 0) -> np.ndarray:
    """An n×n symmetric PSD matrix of rank r."""
    B = np.random.default_rng(seed).standard_normal((n, r))
    return B @ B.T


@pytest.mark.parametrize("n", [1, 2, 7, 20])
@pytest.mark.parametrize("k", [None, 3])
def test_solve_psd_positive_definite(n, k):
    M = psd(n, n, seed=n) + 0.1 * np.eye(n)
    rng = np.random.default_rng(n + 1)
    f = rng.standard_normal(n if k is None else (n, k))
    res = linalg.solve_psd(M, f)
    assert res.method == "cholesky"
    assert res.singular is False
    assert res.x.shape == f.shape
    np.testing.assert_allclose(res.x, np.linalg.solve(M, f), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(M @ res.x, f, atol=1e-9)


def test_solve_psd_fast_path_does_not_use_the_svd(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("the Cholesky fast path must not fall back to pinv")

    monkeypatch.setattr(linalg, "pinv", boom)
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    res = linalg.solve_psd(M, np.array([1.0, -1.0]), damping=0.3)
    # Damping applies only to singular metrics: a PD metric is solved exactly.
    assert res.method == "cholesky"
    np.testing.assert_allclose(res.x, np.linalg.solve(M, [1.0, -1.0]))


@pytest.mark.parametrize(("n", "r"), [(2, 1), (4, 2), (7, 5), (20, 3), (3, 0)])
@pytest.mark.parametrize("k", [None, 2])
def test_solve_psd_singular(n, r, k):
    M = psd(n, r, seed=n + r)
    f = np.random.default_rng(0).standard_normal(n if k is None else (n, k))
    res = linalg.solve_psd(M, f)
    assert res.singular is True
    assert res.method == "pinv"
    assert res.x.shape == f.shape
    np.testing.assert_allclose(res.x, np.linalg.pinv(M, rcond=1e-10) @ f, atol=1e-9)
    # The pseudoinverse solution is the minimum-norm one: it has no null-space component.
    np.testing.assert_allclose(linalg.null_space(M).T @ res.x, 0.0, atol=1e-9)

    lam = 0.25
    damped = linalg.solve_psd(M, f, damping=lam)
    assert damped.singular is True
    assert damped.method == "damped"
    np.testing.assert_allclose(damped.x, np.linalg.inv(M + lam * np.eye(n)) @ f, atol=1e-9)
    np.testing.assert_allclose(damped.x, linalg.damped_solve(M, f, lam), atol=1e-12)


def test_solve_psd_nearly_singular_metric_that_cholesky_accepts():
    # Eigenvalues 1 and 1e-13 (rotated by 0.3 rad): np.linalg.cholesky succeeds, but the second pivot,
    # det(M)/M₁₁ ≈ 1.1e-13, is below rcond·max(diag M).
    c, s = np.cos(0.3), np.sin(0.3)
    Q = np.array([[c, -s], [s, c]])
    M = Q @ np.diag([1.0, 1e-13]) @ Q.T
    M = (M + M.T) / 2
    np.linalg.cholesky(M)  # the premise: the factorisation alone would not flag M
    f = np.array([1.0, 2.0])
    res = linalg.solve_psd(M, f)
    assert res.singular is True
    assert res.method == "pinv"
    np.testing.assert_allclose(res.x, np.linalg.pinv(M, rcond=1e-10) @ f, atol=1e-9)
    assert np.linalg.norm(res.x) < 10.0  # whereas M⁻¹f is of order 1e13
    # With a looser rcond the same metric counts as positive definite.
    assert linalg.solve_psd(M, f, rcond=1e-15).method == "cholesky"


def test_solve_psd_is_scale_free():
    M = np.diag([1.0, 1e-6])
    for scale in (1e-12, 1.0, 1e12):
        assert linalg.solve_psd(scale * M, np.ones(2)).method == "cholesky"
        assert linalg.solve_psd(scale * np.diag([1.0, 1e-12]), np.ones(2)).method == "pinv"


def test_solve_result_is_frozen():
    res = linalg.solve_psd(np.eye(2), np.ones(2))
    assert isinstance(res, linalg.Solve)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.method = "pinv"


def test_damped_solve():
    M = psd(5, 2, seed=9)
    f = np.arange(5.0)
    for lam in (1e-3, 1.0, 10.0):
        x = linalg.damped_solve(M, f, lam)
        np.testing.assert_allclose((M + lam * np.eye(5)) @ x, f, atol=1e-9)
        assert np.linalg.norm(x) <= np.linalg.norm(f) / lam + 1e-9
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ParameterError):
            linalg.damped_solve(M, f, bad)


# ------------------------------------------------------------------------------------------------------------
# Input validation
# ------------------------------------------------------------------------------------------------------------

MATRIX_FUNCS = [
    linalg.pinv,
    linalg.left_pinv,
    linalg.right_pinv,
    linalg.rank,
    linalg.column_projector,
    linalg.row_projector,
    linalg.left_annihilator,
    linalg.right_annihilator,
    linalg.null_space,
    linalg.row_space,
    linalg.column_space,
    linalg.left_null_space,
]


@pytest.mark.parametrize("func", MATRIX_FUNCS, ids=lambda f: f.__name__)
def test_matrix_functions_validate_input(func):
    with pytest.raises(ShapeError, match=r"2-D"):
        func(np.ones(3))
    with pytest.raises(ShapeError, match=r"2-D"):
        func(np.ones((2, 2, 2)))
    for bad in (np.nan, np.inf, -np.inf):
        A = np.eye(3)
        A[1, 2] = bad
        with pytest.raises(NonFiniteError):
            func(A)
    with pytest.raises(TypeError):
        func(np.eye(2) * 1j)


@pytest.mark.parametrize("func", [linalg.pinv, linalg.rank, linalg.null_space, linalg.column_projector])
def test_rcond_validated(func):
    for bad in (-1e-3, 1.0, float("nan")):
        with pytest.raises(ParameterError):
            func(np.eye(2), rcond=bad)


def test_solve_psd_validates_input():
    with pytest.raises(ShapeError, match="square"):
        linalg.solve_psd(np.ones((2, 3)), np.ones(2))
    with pytest.raises(ShapeError, match="2-D"):
        linalg.solve_psd(np.ones(4), np.ones(2))
    with pytest.raises(ShapeError, match=r"\(3,\) or \(3, k\)"):
        linalg.solve_psd(np.eye(3), np.ones(2))
    with pytest.raises(ShapeError):
        linalg.solve_psd(np.eye(3), np.ones((3, 1, 1)))
    with pytest.raises(NonFiniteError, match="M"):
        linalg.solve_psd(np.diag([1.0, np.nan]), np.ones(2))
    with pytest.raises(NonFiniteError, match="f"):
        linalg.solve_psd(np.eye(2), np.array([1.0, np.inf]))
    with pytest.raises(ParameterError):
        linalg.solve_psd(np.eye(2), np.ones(2), damping=-1.0)
    with pytest.raises(ParameterError):
        linalg.solve_psd(np.eye(2), np.ones(2), rcond=float("nan"))
    with pytest.raises(ShapeError):
        linalg.damped_solve(np.eye(2), np.ones(3), 1.0)
