"""Drawing helpers without rerun: planar points lifted to 3-D, the log scale of metrics and forces, ellipses,
quaternions of rotation matrices (one or batched) and the leaves' colours."""

from __future__ import annotations

import numpy as np

from ..errors import ShapeError

# One colour per leaf, cycled (Tableau 10): a leaf keeps its colour across steps and entities.
PALETTE = np.array(
    [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ],
    dtype=np.uint8,
)


def lift3(points) -> np.ndarray:
    """Points of shape (N, 2) or (N, 3) (or one point) as (N, 3): planar points go to the z = 0 plane."""
    P = np.atleast_2d(np.asarray(points, dtype=float))
    if P.shape[-1] == 2:
        P = np.concatenate([P, np.zeros((P.shape[0], 1))], axis=1)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ShapeError(f"expected points of shape (N, 2) or (N, 3), got {np.shape(points)}")
    return P


def compress(values) -> np.ndarray:
    """log(1 + v) for v ≥ 0: the length scale used to draw metrics and forces, which span many decades
    (CollisionAvoidance's metric reaches 1e5 next to an obstacle while a damper's is 0.1)."""
    return np.log1p(np.maximum(np.asarray(values, dtype=float), 0.0))


def ellipse_points(center, metric, scale: float = 0.1, segments: int = 48) -> np.ndarray:
    """The outline (segments + 1, 2) of the ellipse drawing a 2×2 PSD ``metric`` at ``center``.

    With M = V diag(λ) Vᵀ, the semi-axis along eigenvector vᵢ has length scale·log(1 + λᵢ): the longer the
    axis, the more the metric weighs motion in that direction. A rank-1 metric draws as a segment.
    """
    M = np.asarray(metric, dtype=float)
    if M.shape != (2, 2):
        raise ShapeError(f"ellipse_points needs a 2x2 metric, got shape {M.shape}")
    lam, V = np.linalg.eigh(0.5 * (M + M.T))
    a = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    unit = np.stack([np.cos(a), np.sin(a)], axis=1)
    return np.asarray(center, dtype=float) + (unit * (scale * compress(lam))) @ V.T


def quaternion_xyzw(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method, stable for every R)."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i], q[j], q[k] = 0.25 * s, (R[j, i] + R[i, j]) / s, (R[k, i] + R[i, k]) / s
    return np.asarray(q) / np.linalg.norm(q)


def quaternions_xyzw(R) -> np.ndarray:
    """Unit quaternions (n, 4) (x, y, z, w) of rotation matrices (n, 3, 3): Shepperd's method, batched (each
    row takes the branch of its largest of trace and diagonal, as :func:`quaternion_xyzw` does)."""
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    branch = np.argmax(np.stack([m00 + m11 + m22, m00, m11, m22], axis=1), axis=1)
    big = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], 1)
    s = 2.0 * np.sqrt(np.maximum(big[np.arange(len(R)), branch], 1e-300))
    d21, d02, d10 = R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]
    s01, s02, s12 = R[:, 0, 1] + R[:, 1, 0], R[:, 0, 2] + R[:, 2, 0], R[:, 1, 2] + R[:, 2, 1]
    candidates = np.stack(
        [
            np.stack([d21 / s, d02 / s, d10 / s, s / 4], axis=1),  # w largest
            np.stack([s / 4, s01 / s, s02 / s, d21 / s], axis=1),  # x largest
            np.stack([s01 / s, s / 4, s12 / s, d02 / s], axis=1),  # y largest
            np.stack([s02 / s, s12 / s, s / 4, d10 / s], axis=1),  # z largest
        ]
    )
    q = candidates[branch, np.arange(len(R))]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def ellipsoid_fields(metrics, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Half sizes (n, 3) and quaternions (n, 4) of the ellipsoids drawing PSD metrics (n, 3, 3): semi-axes
    scale·log(1 + λᵢ) along the eigenvectors (at least 0.1 mm, so a flat ellipsoid still shows)."""
    M = np.asarray(metrics, dtype=float).reshape(-1, 3, 3)
    lam, V = np.linalg.eigh(0.5 * (M + np.swapaxes(M, 1, 2)))
    V[np.linalg.det(V) < 0, :, 0] *= -1.0  # a rotation, not a reflection
    return np.maximum(scale * compress(lam), 1e-4), quaternions_xyzw(V)
