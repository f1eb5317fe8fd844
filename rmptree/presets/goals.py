"""A reach goal as the user writes it (a 3-vector, a 4x4 pose, an axis, a rotation), checked and split into a
position and the frame axes to align."""

from __future__ import annotations

import numpy as np

from .._validate import matrix, vector
from ..errors import ShapeError

AXES = ("x", "y", "z")  # the frame axes an orientation goal can name


def rotation(value, name: str) -> np.ndarray:
    """A 3x3 rotation from a 3x3 rotation or a 4x4 pose, else ShapeError naming ``name``."""
    R = matrix(value, name)
    if R.shape == (4, 4):
        R = R[:3, :3]
    if R.shape != (3, 3):
        raise ShapeError(
            f"{name}: expected a 3-vector axis, a 3x3 rotation or a 4x4 pose, got shape {R.shape}"
        )
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ShapeError(f"{name}: not a rotation matrix (RᵀR ≠ I or det R < 0)")
    return R


def split_target(target, orientation):
    """(position (3,) m, orientation or None) from a 3-vector or a 4x4 pose target; a pose's rotation is the
    orientation unless ``orientation`` is given."""
    arr = np.asarray(target, dtype=float)
    if arr.shape == (4, 4):
        T = arr
        return vector(T[:3, 3], "reach target position", 3), (
            T[:3, :3] if orientation is None else orientation
        )
    return vector(target, "reach target", 3), orientation


# Named world directions an orientation goal may give for the frame's axis (reach(..., orientation="down")).
DIRECTIONS = {
    "down": (0.0, 0.0, -1.0),
    "up": (0.0, 0.0, 1.0),
    "forward": (1.0, 0.0, 0.0),
    "backward": (-1.0, 0.0, 0.0),
    "left": (0.0, 1.0, 0.0),
    "right": (0.0, -1.0, 0.0),
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


def orientation_targets(orientation, axis: str) -> dict[str, np.ndarray] | None:
    """{frame axis name: unit world target axis} for a 3-vector (the frame's ``axis``), a named world
    direction (:data:`DIRECTIONS`: "down" is −z, "forward" +x, "left" +y, ...) or a rotation (its z and x
    axes: two axes fix a rotation); None for None."""
    if orientation is None:
        return None
    if isinstance(orientation, str):
        if orientation.lower() not in DIRECTIONS:
            raise ShapeError(
                f"orientation: unknown direction {orientation!r}; give one of {', '.join(DIRECTIONS)}, a world "
                "axis (3,) for the frame's axis, or a rotation (3, 3)"
            )
        return {axis: np.array(DIRECTIONS[orientation.lower()])}
    arr = np.asarray(orientation, dtype=float)
    if arr.ndim == 1:
        v = vector(arr, "orientation", 3)
        if np.linalg.norm(v) < 1e-12:
            raise ShapeError("orientation: the target axis must not be zero")
        return {axis: v / np.linalg.norm(v)}
    R = rotation(arr, "orientation")
    return {"z": R[:, 2].copy(), "x": R[:, 0].copy()}
