"""Spheres, boxes and capsules as one family on the hot path: rounded boxes, evaluated by one kernel.

A rounded box is the set of points within r of a box of half sizes h (its core): a sphere is a point
rounded by its radius (h = 0), a box has r = 0, a capsule is its segment, h = (0, 0, L), rounded by its
radius. In the obstacle's frame, q = Rᵀ(x − p), a = |q| − h, o = max(a, 0):

    d = ‖o‖ + min(maxᵢ aᵢ, 0) − r
    n = R (sign(q) ⊙ o)/‖o‖            outside the core (‖o‖ > 0)
    n = R sign(q_f) e_f                 inside it, f = argmax aᵢ (the lowest index on a tie)
    vᵀ(∇n)v = (Σ_{oᵢ>0} vᵢ² − (n·v)²)/‖o‖ outside the core (v local), 0 inside

Rounding shifts d and leaves the normal field, and so its curvature, unchanged. This is the one formula of
spheres, boxes and capsules (and of any kind whose ``rounded_box()`` says it is a rounded box), wherever a
distance is asked for; tests check it against fcl, dense surface sampling and finite differences.

The formula is compiled (``rmptree._jit``): :func:`pair` for one point and one rounded box, dispatched to by
:func:`rmptree.world.primitives.pair` with the other compiled formulas.
"""

from __future__ import annotations

import math

import numpy as np
from numba import types

from .._jit import In1, In2, f8, i8, kernel

WIDTH = 16  # a packed column: p (3), R (9, row-major), h (3), r (1)


def row(p: np.ndarray, R: np.ndarray, half: np.ndarray, radius: float) -> np.ndarray:
    """One obstacle's packed parameters (16,), a column of the kernel's table."""
    return np.concatenate([p, R.reshape(-1), half, [radius]])


@kernel(types.UniTuple(f8, 6)(In1, In1, In2, i8), inline=True)
def local(x, v, cols, m):
    """(Rᵀ(x − p), Rᵀv) of a point x and velocity v (3,) in the frame of obstacle m of a 16-row table (p its rows
    0-2, R row-major its rows 3-11)."""
    q0 = q1 = q2 = u0 = u1 = u2 = 0.0
    for c in range(3):
        dx, vc = x[c] - cols[c, m], v[c]
        r0, r1, r2 = cols[3 + 3 * c, m], cols[4 + 3 * c, m], cols[5 + 3 * c, m]  # row c of R
        q0 += dx * r0
        q1 += dx * r1
        q2 += dx * r2
        u0 += vc * r0
        u1 += vc * r1
        u2 += vc * r2
    return q0, q1, q2, u0, u1, u2


@kernel(types.UniTuple(f8, 7)(In1, In1, In1, In2, i8), inline=True)
def pair(x, v, a, cols, m):
    """[d, n (3), vᵀ(∇n)v, ḋ, d̈] of a point at x (3,) [m] moving at v (relative to the box) [m/s] with
    acceleration a [m/s²] and rounded box m of ``cols`` (16, M) (:func:`row`); see the module docstring."""
    q0, q1, q2, u0, u1, u2 = local(x, v, cols, m)
    a0, a1, a2 = abs(q0) - cols[12, m], abs(q1) - cols[13, m], abs(q2) - cols[14, m]
    o0, o1, o2 = max(a0, 0.0), max(a1, 0.0), max(a2, 0.0)
    out = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
    if out > 0.0:
        g0, g1, g2 = o0 / out, o1 / out, o2 / out
    elif a0 >= a1 and a0 >= a2:  # inside the core: the nearest face, the lowest index on a tie
        g0, g1, g2 = 1.0, 0.0, 0.0
    elif a1 >= a2:
        g0, g1, g2 = 0.0, 1.0, 0.0
    else:
        g0, g1, g2 = 0.0, 0.0, 1.0
    g0, g1, g2 = math.copysign(g0, q0), math.copysign(g1, q1), math.copysign(g2, q2)  # q = ±0 picks a side
    nv = g0 * u0 + g1 * u1 + g2 * u2
    curvature = 0.0
    if out > 0.0:
        past = 0.0  # Σ over the faces passed (oᵢ > 0) of vᵢ²
        if o0 > 0.0:
            past += u0 * u0
        if o1 > 0.0:
            past += u1 * u1
        if o2 > 0.0:
            past += u2 * u2
        curvature = (past - nv * nv) / out
    n0 = cols[3, m] * g0 + cols[4, m] * g1 + cols[5, m] * g2
    n1 = cols[6, m] * g0 + cols[7, m] * g1 + cols[8, m] * g2
    n2 = cols[9, m] * g0 + cols[10, m] * g1 + cols[11, m] * g2
    d = out + min(max(max(a0, a1), a2), 0.0) - cols[15, m]
    acc = a[0] * n0 + a[1] * n1 + a[2] * n2 + curvature
    return d, n0, n1, n2, curvature, nv, acc
