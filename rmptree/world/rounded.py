"""Spheres, boxes and capsules as one family on the hot path: rounded boxes, evaluated by one kernel.

A rounded box is the set of points within r of a box of half sizes h (its core): a sphere is a point
rounded by its radius (h = 0), a box has r = 0, a capsule is its segment, h = (0, 0, L), rounded by its
radius. In the obstacle's frame, q = Rᵀ(x − p), a = |q| − h, o = max(a, 0):

    d = ‖o‖ + min(maxᵢ aᵢ, 0) − r
    n = R (sign(q) ⊙ o)/‖o‖            outside the core (‖o‖ > 0)
    n = R sign(q_f) e_f                 inside it, f = argmax aᵢ (the lowest index on a tie)
    vᵀ(∇n)v = (Σ_{oᵢ>0} vᵢ² − (n·v)²)/‖o‖ outside the core (v local), 0 inside

Rounding shifts d and leaves the normal field, and so its curvature, unchanged; each shape's own formulas
(:mod:`rmptree.world.shapes`) give the same values, and a test checks that they do. Evaluating the three kinds as one
costs a World one kernel call instead of one per kind (each ~10-20 µs of numpy calls on a few dozen pairs).

The kernel works component-major: a pair's vectors are columns, (3, M), so every elementwise operation is
one contiguous loop over all pairs and a 3-vector sum is a reduction over the first axis. (Row-major
(M, 3) arrays make numpy run M loops of 3 elements per operation; this layout is ~20 % faster on ~70 pairs.)
"""

from __future__ import annotations

import numpy as np

from ._numeric import reduce_min, reduce_sum

WIDTH = 16  # a packed column: p (3), R (9, row-major), h (3), r (1)
_ZERO = np.zeros(())  # a 0-d array operand: numpy skips the conversion of a Python scalar (~0.15 µs a call)


def row(p: np.ndarray, R: np.ndarray, half: np.ndarray, radius: float) -> np.ndarray:
    """One obstacle's packed parameters (16,), a column of the kernel's table."""
    return np.concatenate([p, R.reshape(-1), half, [radius]])


def terms(xv: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """The block (7, M) [d [m], n (3), vᵀ(∇n)v, ḋ = n·v [m/s], d̈ = n·a + vᵀ(∇n)v [m/s²]] of points moving
    relative to rounded boxes, pair by pair: ``xv`` (3, 3, M) the points' positions, velocities and
    accelerations [m, m/s, m/s²] (overwritten), ``cols`` (16, M) the boxes' packed parameters (:func:`row`),
    both component-major. (The boxes' own acceleration is left out of d̈.)"""
    block = np.empty((7, xv.shape[2]))
    xv[0] -= cols[0:3]
    R = cols[3:12].reshape(3, 3, -1)  # R[c, r, m]: the pair's rotation, row c, column r
    q, vl = reduce_sum(xv[:2, :, None] * R, axis=1)  # Rᵀ(x − p) and Rᵀv in one product
    a = np.abs(q)
    a -= cols[12:15]
    o = np.maximum(a, _ZERO)
    out = np.sqrt(reduce_sum(o * o, axis=0))
    outside = reduce_min(out) > 0.0  # every point outside its core: the common case, no masks
    if outside:
        g = o / out
    else:
        inside = out <= 0.0
        g = o / np.where(inside, 1.0, out)
        ai = a[:, inside]
        first = (ai[0] >= ai[1]) & (ai[0] >= ai[2])
        face = np.where(first, 0, np.where(ai[1] >= ai[2], 1, 2))
        gi = np.zeros(ai.shape)
        gi[face, np.arange(len(face))] = 1.0
        g[:, inside] = gi
    np.copysign(g, q, out=g)  # sign(qᵢ) from its sign bit: q = ±0 picks a side
    nv = reduce_sum(g * vl, axis=0, out=block[5])  # n·v, in either frame
    past = np.sign(o)  # 1 past face i, else 0
    past *= vl
    past *= vl
    curvature = reduce_sum(past, axis=0, out=block[4])
    curvature -= nv * nv
    reduce_sum(R * g, axis=1, out=block[1:4])
    if outside:
        curvature /= out
        np.subtract(out, cols[15], out=block[0])
    else:
        block[4] = np.where(inside, 0.0, curvature / np.where(inside, 1.0, out))
        block[0] = out + np.minimum(np.maximum(np.maximum(a[0], a[1]), a[2]), 0.0) - cols[15]
    acc = xv[2]
    acc *= block[1:4]
    reduce_sum(acc, axis=0, out=block[6])
    block[6] += block[4]
    return block
