"""Input checks shared by maps, leaves and the tree: turn user input into float arrays or raise our errors."""

from __future__ import annotations

import numpy as np

from .errors import NonFiniteError, ParameterError, ShapeError


def floats(value, name: str) -> np.ndarray:
    """``value`` as a float array of any shape, or ParameterError naming ``name`` (not a bare TypeError)."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ParameterError(f"{name}: expected numbers, got {value!r}") from exc


def vector(value, name: str, dim: int | None = None) -> np.ndarray:
    """``value`` as a finite 1-D float array (of length ``dim`` if given), else ShapeError/NonFiniteError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int beyond a float
        raise ShapeError(f"{name}: expected a vector of numbers, got {value!r}") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise ShapeError(f"{name}: expected a 1-D vector, got an array of shape {arr.shape}")
    if dim is not None and arr.shape[0] != dim:
        raise ShapeError(f"{name}: expected length {dim}, got length {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name}: contains NaN or infinity: {arr}")
    return arr


def root_state(value, name: str, dim: int) -> np.ndarray:
    """A tree's root state (q or q̇) as a float array of shape (dim,), else ShapeError naming ``name``; a float64
    array passes through uncopied (the caller copies what it will change). Finiteness is checked later, by
    the tree, at the cost of one sum."""
    arr = value if type(value) is np.ndarray and value.dtype == np.float64 else np.asarray(value, float)
    if arr.shape != (dim,):
        raise ShapeError(f"{name}: expected shape ({dim},) for this tree's root, got {arr.shape}")
    return arr


def matrix(value, name: str, shape: tuple[int | None, int | None] = (None, None)) -> np.ndarray:
    """``value`` as a finite 2-D float array; ``None`` entries of ``shape`` are free."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int beyond a float
        raise ShapeError(f"{name}: expected a matrix of numbers, got {value!r}") from exc
    if arr.ndim != 2:
        raise ShapeError(f"{name}: expected a 2-D matrix, got an array of shape {arr.shape}")
    for axis, want in enumerate(shape):
        if want is not None and arr.shape[axis] != want:
            raise ShapeError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name}: contains NaN or infinity")
    return arr


def positive(value, name: str, *, allow_zero: bool = False) -> float:
    """A finite positive (or non-negative) float parameter, else ParameterError."""
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int beyond a float
        raise ParameterError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} must be finite and {bound}, got {value!r}")
    return v


def gain_matrix(value, name: str, dim: int | None) -> tuple[np.ndarray | float, int | None]:
    """A scalar or a symmetric PSD matrix parameter (stiffness, metric, damping).

    Returns the parameter (a float for a scalar) and the dimension it fixes (None for a scalar).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ParameterError(f"{name} must be a number, a vector or a matrix, got {value!r}") from exc
    if arr.ndim == 0:
        return positive(arr, name, allow_zero=True), dim
    if arr.ndim == 1:
        arr = np.diag(arr)
    mat = matrix(arr, name)
    if mat.shape[0] != mat.shape[1]:
        raise ShapeError(f"{name}: expected a square matrix, got shape {mat.shape}")
    if dim is not None and mat.shape[0] != dim:
        raise ShapeError(f"{name}: expected a {dim}x{dim} matrix, got shape {mat.shape}")
    check_psd(mat, name)
    return mat, mat.shape[0]


def check_psd(mat: np.ndarray, name: str, tol: float = 1e-9) -> None:
    """Raise MetricError unless ``mat`` is symmetric positive semi-definite (relative tolerance ``tol``)."""
    from .errors import MetricError

    scale = max(1.0, float(np.max(np.abs(mat)))) if mat.size else 1.0
    if not np.allclose(mat, mat.T, rtol=0.0, atol=tol * scale):
        raise MetricError(
            f"{name}: metric is not symmetric (max |M - Mᵀ| = {np.max(np.abs(mat - mat.T)):.3g})"
        )
    lowest = float(np.linalg.eigvalsh(0.5 * (mat + mat.T))[0]) if mat.size else 0.0
    if lowest < -tol * scale:
        raise MetricError(f"{name}: metric is not positive semi-definite (smallest eigenvalue {lowest:.3g})")
