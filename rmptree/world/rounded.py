"""Spheres, boxes and capsules as one family on the hot path: rounded boxes, evaluated by one kernel.

A rounded box is the set of points within r of a box of half sizes h (its core): a sphere is a point
rounded by its radius (h = 0), a box has r = 0, a capsule is its segment, h = (0, 0, L), rounded by its
radius. In the obstacle's frame, q = Rᵀ(x − p), a = |q| − h, o = max(a, 0):

    d = ‖o‖ + min(maxᵢ aᵢ, 0) − r
    n = R (sign(q) ⊙ o)/‖o‖            outside the core (‖o‖ > 0)
    n = R sign(q_f) e_f                 inside it, f = argmax aᵢ (the lowest index on a tie)
    vᵀ(∇n)v = (Σ_{oᵢ>0} vᵢ² − (n·v)²)/‖o‖ outside the core (v local), 0 inside

Rounding shifts d and leaves the normal field, and so its curvature, unchanged; each shape's own formulas
(``shapes.py``) give the same values, and a test checks that they do. Evaluating the three kinds as one
costs a World one kernel call instead of one per kind (each ~10-20 µs of numpy calls on a few dozen pairs).
"""

from __future__ import annotations

import numpy as np

from .shapes import _MIN, _dot, _matvec

WIDTH = 16  # a packed row: p (3), R (9, row-major), h (3), r (1)


def row(p: np.ndarray, R: np.ndarray, half: np.ndarray, radius: float) -> np.ndarray:
    """One obstacle's packed row (16,)."""
    return np.concatenate([p, R.reshape(-1), half, [radius]])


def terms(x: np.ndarray, rows: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d (M,) [m], n (M, 3), vᵀ(∇n)v (M,)) of points x (M, 3) moving at v (M, 3) relative to the rounded
    boxes of packed ``rows`` (M, 16), pair by pair."""
    M = len(x)
    R = rows[:, 3:12].reshape(M, 3, 3)
    local = np.empty((M, 2, 3))  # rows (x − p)ᵀ and vᵀ, both taken to the obstacle's frame in one product
    np.subtract(x, rows[:, 0:3], out=local[:, 0])
    local[:, 1] = v
    local = np.matmul(local, R)
    q, vl = local[:, 0], local[:, 1]
    a = np.abs(q) - rows[:, 12:15]
    o = np.maximum(a, 0.0)
    out = np.sqrt(_dot(o, o))
    if _MIN(out) > 0.0:  # every point outside its core: the common case, no masks
        inv = 1.0 / out
        g = np.copysign(o * inv[:, None], q)
        nv = _dot(g, vl)
        past = _dot(np.sign(o) * vl, vl)  # sign(oᵢ) is 1 past face i, else 0
        return out - rows[:, 15], _matvec(R, g), (past - nv * nv) * inv
    inside = out <= 0.0
    g = o / np.where(inside, 1.0, out)[:, None]
    ai = a[inside]
    first = (ai[:, 0] >= ai[:, 1]) & (ai[:, 0] >= ai[:, 2])
    face = np.where(first, 0, np.where(ai[:, 1] >= ai[:, 2], 1, 2))
    gi = np.zeros(ai.shape)
    gi[np.arange(len(face)), face] = 1.0
    g[inside] = gi
    g = np.copysign(g, q)  # sign(qᵢ) from its sign bit: q = ±0 picks a side
    nv = _dot(g, vl)
    past = _dot(np.sign(o) * vl, vl)
    curvature = np.where(inside, 0.0, (past - nv * nv) / np.where(inside, 1.0, out))
    d = out + np.minimum(np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2]), 0.0) - rows[:, 15]
    return d, _matvec(R, g), curvature
