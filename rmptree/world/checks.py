"""The checks every obstacle and the World apply where a value enters, and the repr form of those values.

Each check turns user input into a float array (or float) or raises the library's own error naming the
field: :class:`~rmptree.world.errors.ObstacleError` for an obstacle's parameters, ShapeError or
NonFiniteError (:mod:`rmptree.errors`) for query points.
"""

from __future__ import annotations

import numpy as np

from ..errors import NonFiniteError, ShapeError
from .errors import ObstacleError

LIMIT = 1e100  # [m], [m/s]: larger coordinates and sizes are refused, as their squares would overflow
_ROTATION_TOL = 1e-6  # max |RᵀR − I| accepted; anything closer is re-orthonormalised


def vec3(value, what: str) -> np.ndarray:
    """``value`` as a finite float array of shape (3,), else ObstacleError."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ObstacleError(f"{what}: expected 3 numbers, got {value!r}") from exc
    if arr.shape != (3,):
        raise ObstacleError(f"{what}: expected shape (3,), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ObstacleError(f"{what}: contains NaN or infinity: {arr}")
    if np.abs(arr).max() > LIMIT:
        raise ObstacleError(f"{what}: beyond ±{LIMIT:g}: {arr}")
    return arr


def positive(value, what: str) -> float:
    """A finite length > 0 [m], else ObstacleError."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ObstacleError(f"{what}: expected a number, got {value!r}") from exc
    if not (0.0 < v <= LIMIT):
        raise ObstacleError(f"{what}: must be > 0 and at most {LIMIT:g} (finite), got {value!r}")
    return v


def finite_matrix(value, what: str, shape: tuple[int, int], kind: str) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (``kind`` names it in the error), else ObstacleError."""
    try:
        A = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ObstacleError(f"{what}: expected {kind}, got {value!r}") from exc
    if A.shape != shape:
        raise ObstacleError(f"{what}: expected {kind}, got shape {A.shape}")
    if not np.isfinite(A).all():
        raise ObstacleError(f"{what}: contains NaN or infinity")
    return A


def rotation(value, what: str) -> np.ndarray:
    """A rotation matrix (3, 3): finite, orthonormal to 1e-6 and det +1 (re-orthonormalised exactly)."""
    if value is None:
        return np.eye(3)
    R = finite_matrix(value, what, (3, 3), "a 3x3 rotation matrix")
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > _ROTATION_TOL or np.linalg.det(R) < 0:
        raise ObstacleError(
            f"{what}: not a rotation (max |RᵀR − I| = {err:.3g}, det = {np.linalg.det(R):.3g})"
        )
    if err > 1e-13:  # the distance formulas assume an exact rotation
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
    return R


def pose(value, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(p (3,), R (3, 3)) from a 4x4 homogeneous transform T_world_obstacle (last row [0 0 0 1])."""
    T = finite_matrix(value, what, (4, 4), "a 4x4 transform")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], rtol=0.0, atol=1e-9):
        raise ObstacleError(f"{what}: the last row must be [0 0 0 1], got {T[3]}")
    return T[:3, 3].copy(), rotation(T[:3, :3], what)


def as_points(points) -> np.ndarray:
    """Points as a float array (N, 3) (a single point (3,) becomes (1, 3)), finite and within ±1e100 m; else
    ShapeError or NonFiniteError."""
    try:
        x = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"points: expected an (N, 3) array of numbers, got {points!r}") from exc
    if x.shape == (3,):
        x = x[None]
    if x.ndim != 2 or x.shape[1] != 3:
        raise ShapeError(f"points: expected shape (N, 3), got {x.shape}")
    if x.size and not np.abs(x).max() <= LIMIT:  # one reduction: also False for NaN
        if not np.isfinite(x).all():
            raise NonFiniteError("points: contain NaN or infinity")
        raise ShapeError(f"points: coordinates beyond ±{LIMIT:g} m")
    return x


def fmt(values) -> str:
    """Numbers for a repr: ``[0.5, 0, 0.3]`` (6 significant digits)."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0:
        return f"{float(arr):.6g}"
    return "[" + ", ".join(fmt(v) for v in arr) + "]"
