"""The hot path's pair terms for every primitive kind: rounded boxes (spheres, boxes, capsules), cylinders and
planes, compiled, one column of a 16-row table per obstacle with a code for its kind.

The table's rows: p (3), R (9, row-major), then the kind's shape: a rounded box's half sizes h (3) and
rounding r (:func:`rmptree.world.rounded.row`); a cylinder's radius and half height (0); a plane nothing (its
normal is R's z). Each kind's formulas are those of its class in :mod:`rmptree.world.shapes` (tests compare
them); :func:`pair` dispatches on the code. ``rmptree.world.pairs``' kernel evaluates the candidate pairs
through it, and the compiled plan its candidates of all three kinds in one loop.
"""

from __future__ import annotations

import math

import numpy as np
from numba import types

from .._jit import In1, In2, f8, i8, kernel
from .rounded import local
from .rounded import pair as rounded_pair

ROUNDED, CYLINDER, PLANE = 0, 1, 2
_TINY = 1e-100  # below this a direction is undefined (as in rmptree.world.shapes)


def table(kind_name: str, params: dict) -> np.ndarray | None:
    """The 16-row table (16, M) of M obstacles of a packed kind (``params``: its columns, as
    ``PackedKind.columns`` holds them), or None for a kind without a compiled formula."""
    if kind_name not in ("cylinder", "plane"):
        return None
    M = len(params["position"])
    out = np.zeros((16, M))
    out[0:3] = params["position"].T
    if kind_name == "cylinder":
        out[3:12] = params["rotation"].reshape(M, 9).T
        out[12], out[13] = params["radius"], params["half_height"]
    else:  # a plane: only its normal, R's z
        normal = params["normal"]
        out[[5, 8, 11]] = normal.T
    return np.ascontiguousarray(out)


def code(kind_name: str | None) -> int:
    """The kernel's code of a kind (None: the rounded boxes)."""
    return {None: ROUNDED, "cylinder": CYLINDER, "plane": PLANE}[kind_name]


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
