"""The compiled distance formulas of the analytic obstacle kinds: one formula each, used by every consumer of
a distance (``World.signed_distance``, the tree's obstacle pairs, the planner's validity, the compiled
resolve).

An obstacle that has a compiled formula packs itself into one column of a 16-row table (``Obstacle.kernel_row``)
with the code of its formula: rows p (3), R (9, row-major), then the formula's shape: a rounded box's half
sizes h (3) and rounding r (:mod:`rmptree.world.rounded`: spheres, boxes, capsules, and any kind whose
``rounded_box()`` says it is one); a cylinder's radius and half height; a plane nothing (its normal is R's z).
:func:`pair` dispatches on the code; :func:`distances` and :func:`pair_block` evaluate it from Python over
many points at once (the dense table, gathered pairs, one obstacle's own parameters).
"""

from __future__ import annotations

import math

import numpy as np
from numba import types

from .._jit import In1, In2, Ints, Out2, Out3, f8, i8, kernel
from . import rounded
from .rounded import local
from .rounded import pair as rounded_pair

ROUNDED, CYLINDER, PLANE = 0, 1, 2  # the formulas' codes
WIDTH = rounded.WIDTH
_TINY = 1e-100  # below this a direction is undefined (as in rmptree.world.shapes)


@kernel(f8(f8, f8), inline=True)
def _over(num, den):
    """num/den, 0 where den is below _TINY."""
    return num / den if den > _TINY else 0.0


@kernel(types.UniTuple(f8, 7)(In1, In1, In1, In2, i8), inline=True)
def cylinder_pair(x, v, a, cols, m):
    """[d, n (3), vᵀ(∇n)v, ḋ, d̈] of a point (x, v, a) and cylinder m (``shapes.Cylinder``'s formulas):
    q = Rᵀ(x − p), ρ = ‖(q_x, q_y)‖, a_r = ρ − r, a_z = |q_z| − h/2, d = ‖max((a_r, a_z), 0)‖ + min(max(a_r, a_z), 0);
    the curvature (t·v)²/ρ beside the side, 0 past a cap, (‖v‖² − (n·v)² − (r/ρ)(t·v)²)/D off the rim."""
    q0, q1, q2, u0, u1, u2 = local(x, v, cols, m)
    radius, half = cols[12, m], cols[13, m]
    rho = math.hypot(q0, q1)
    ar, az = rho - radius, abs(q2) - half
    orr, oz = max(ar, 0.0), max(az, 0.0)
    out = math.hypot(orr, oz)
    d = out + min(max(ar, az), 0.0)
    if out <= 0.0:  # inside: the nearer of side and cap
        wr, wz = (1.0, 0.0) if ar >= az else (0.0, 1.0)
    else:
        wr, wz = orr / out, oz / out
    if rho < _TINY:
        g0, g1 = wr, 0.0
    else:
        g0, g1 = q0 * (wr / rho), q1 * (wr / rho)
    g2 = math.copysign(wz, q2)
    tv = _over(q0 * u1 - q1 * u0, rho)  # t·v, t = e_z × u
    curvature = _over(tv * tv, rho)
    if ar > 0.0 and az > 0.0:  # off the rim
        D = math.hypot(ar, az)
        nv = _over(ar * _over(q0 * u0 + q1 * u1, rho), D) + _over(az * math.copysign(1.0, q2) * u2, D)
        curvature = _over(u0 * u0 + u1 * u1 + u2 * u2 - nv * nv - _over(radius * tv * tv, rho), D)
    if (az > 0.0 and ar <= 0.0) or (ar <= 0.0 and az <= 0.0 and az > ar):  # past a cap, or nearer it
        curvature = 0.0
    n0 = cols[3, m] * g0 + cols[4, m] * g1 + cols[5, m] * g2
    n1 = cols[6, m] * g0 + cols[7, m] * g1 + cols[8, m] * g2
    n2 = cols[9, m] * g0 + cols[10, m] * g1 + cols[11, m] * g2
    rate = g0 * u0 + g1 * u1 + g2 * u2
    acc = a[0] * n0 + a[1] * n1 + a[2] * n2 + curvature
    return d, n0, n1, n2, curvature, rate, acc


@kernel(types.UniTuple(f8, 7)(In1, In1, In1, In2, i8, i8), inline=True)
def pair(x, v, a, cols, m, kind):
    """The pair terms of a point and obstacle m of kind ``kind`` (``ROUNDED``, ``CYLINDER``, ``PLANE``)."""
    if kind == CYLINDER:
        return cylinder_pair(x, v, a, cols, m)
    if kind == PLANE:  # d = (x − p)·n̂, the normal constant: no curvature
        n0, n1, n2 = cols[5, m], cols[8, m], cols[11, m]
        d = (x[0] - cols[0, m]) * n0 + (x[1] - cols[1, m]) * n1 + (x[2] - cols[2, m]) * n2
        rate = v[0] * n0 + v[1] * n1 + v[2] * n2
        return d, n0, n1, n2, 0.0, rate, a[0] * n0 + a[1] * n1 + a[2] * n2
    return rounded_pair(x, v, a, cols, m)


@kernel(f8(In1, In1, In2, i8, i8), inline=True)
def signed_distance(x, zero, cols, m, code):
    """d [m] of the point x (3,) to obstacle m of ``cols`` (16, ·) whose formula is ``code``: :func:`pair`'s
    first term, the point at rest (``zero``: (3,) zeros; the terms not used are compiled away)."""
    return pair(x, zero, zero, cols, m, code)[0]


@kernel(types.void(In2, In2, In2, Ints, Out2))
def pair_block(x, v, cols, codes, out):
    """out (5, M) ← [d, n (3), vᵀ(∇n)v] of points x (M, 3) [m] moving at v (M, 3) [m/s] relative to
    obstacles m of ``cols`` (16, M) with formulas ``codes`` (M,), pair by pair."""
    zero = np.zeros(3)
    for m in range(x.shape[0]):
        terms = pair(x[m], v[m], zero, cols, m, codes[m])
        for k in range(5):
            out[k, m] = terms[k]


@kernel(types.void(In2, In2, Ints, Out2, Out3))
def distances(x, cols, codes, d, n):
    """d (N, K) [m] and n (N, K, 3) ← every point x (N, 3) against every obstacle of ``cols`` (16, K)."""
    zero = np.zeros(3)
    for i in range(x.shape[0]):
        for k in range(cols.shape[1]):
            terms = pair(x[i], zero, zero, cols, k, codes[k])
            d[i, k], n[i, k, 0], n[i, k, 1], n[i, k, 2] = terms[0], terms[1], terms[2], terms[3]


def evaluate(x, table: np.ndarray, code: int, v=None):
    """(d (...) [m], n (..., 3)) of points x (..., 3) against obstacles of one formula packed as ``table``
    (..., 16) (leading axes that broadcast against x's: one obstacle's own row, gathered pairs, the dense
    block); with velocities v (..., 3) [m/s], also vᵀ(∇n)v (...) [1/s²]."""
    x = np.asarray(x, dtype=float)
    shape = np.broadcast_shapes(x.shape[:-1], table.shape[:-1], () if v is None else np.shape(v)[:-1])
    X = np.ascontiguousarray(np.broadcast_to(x, shape + (3,)).reshape(-1, 3))
    cols = np.ascontiguousarray(np.broadcast_to(table, shape + (WIDTH,)).reshape(-1, WIDTH).T)
    V = np.zeros(X.shape) if v is None else np.broadcast_to(np.asarray(v, dtype=float), X.shape)
    out = np.empty((5, len(X)))
    pair_block(X, np.ascontiguousarray(V), cols, np.full(len(X), code, dtype=np.int64), out)
    d, n = out[0].reshape(shape), np.ascontiguousarray(out[1:4].T).reshape(shape + (3,))
    return (d, n) if v is None else (d, n, out[4].reshape(shape))


def table(position, rotation, shape) -> np.ndarray:
    """The packed table (..., 16) of obstacles with positions (..., 3), rotations (..., 3, 3) and their
    formula's shape rows (..., 4) (fewer columns are padded with zeros)."""
    position, rotation, shape = (np.asarray(a, dtype=float) for a in (position, rotation, shape))
    lead = np.broadcast_shapes(position.shape[:-1], rotation.shape[:-2], shape.shape[:-1])
    out = np.zeros(lead + (WIDTH,))
    out[..., 0:3] = position
    out[..., 3:12] = rotation.reshape(rotation.shape[:-2] + (9,))
    out[..., 12 : 12 + shape.shape[-1]] = shape
    return out
