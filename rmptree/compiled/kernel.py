"""One evaluation of a compiled tree: both passes in one kernel call (see ``rmptree.compiled``).

The tables (made by :mod:`rmptree.compiled.program`):

- ``steps`` (S, 8) int: kind, parent node, node, dim, parent dim, float-parameter offset, int-parameter
  offset, linear (1: J̇ẋ ≡ 0), in pushforward order (parents first)
- ``leaves`` (L, 3) int: kind, node, float-parameter offset
- ``nodes`` (N, 4) int: offsets of the node's x (also of ẋ, J̇ẋ and its force sum), of its J (dim × parent
  dim, row-major), of its metric sum, and its form (1: a diagonal, 2: a matrix; the root is a matrix)

Each map and leaf is evaluated by its own compiled formula, the one its Python class calls.
"""

from __future__ import annotations

import numpy as np

from .._jit import In1, In2, In3, Ints, Out1, OutInts, contiguous, f8, i8, inputs, kernel
from ..leaves.arm import robust_pull, velocity_cap
from ..leaves.barrier import evaluate as barrier
from ..leaves.rmpflow import attract, collision_avoidance
from ..maps.distance import distances
from ..maps.kinematics import point_columns
from ..maps.self_collision import sphere_pairs
from ..terms import pull_dense, pull_diagonal
from ..world.pairs import near_pairs

POINTS, AFFINE, OBSTACLES, DISTANCE, SELF, AXIS = 1, 2, 3, 4, 5, 6  # maps
GOAL, POSTURE, BARRIER, CAP, DAMPER, COLLISION, AXIS_TARGET = 1, 2, 3, 4, 5, 6, 7  # leaves
DIAGONAL, MATRIX = 1, 2
Tables = inputs(2, i8)


@kernel(  # every array C-contiguous: the buffers are the program's own, the inputs made so by the caller
    contiguous(
        f8(
            Tables,
            Tables,
            Tables,
            In1,
            Ints,
            In1,
            In1,
            In3,
            In3,
            In3,
            In3,
            In3,
            Ints,
            In2,
            Ints,
            In1,
            In2,
            OutInts,
            OutInts,
            Out1,
            Out1,
            Out1,
            Out1,
            Out1,
            Out1,
        )
    )
)
def evaluate(
    steps,
    leaves,
    nodes,
    fp,
    ip,
    q,
    qd,
    T,
    K,
    BcV,
    Jc,
    Y,
    cand,
    cols,
    codes,
    radii,
    vo,
    keep,
    dims,
    xs,
    xds,
    As,
    Js,
    acc_M,
    acc_f,
):
    """The two passes at (q, q̇): every node's x, ẋ, J, J̇ẋ into the buffers, every leaf's term summed per
    node, every node's sum pulled up to the root (its metric at ``acc_M[nodes[0, 2]:]`` (n, n), its force at
    ``acc_f[:n]``). Robot maps read the kinematic state (T, K, BcV) of ``Robot.kinematics``; the obstacle
    node the spheres' columns (Jc, Y) and the candidate pairs (``cand``, ``cols``, ``codes`` their kinds as
    ``rmptree.world.primitive_pairs`` has them, ``radii``, ``vo``), keeping the pairs within reach in ``keep``.
    Returns λ, a lower bound of λ_min(M) from the root's own leaves (0 without one); ``dims`` gets each node's
    dimension."""
    n = q.shape[0]
    for k in range(n):
        xs[k], xds[k] = q[k], qd[k]
    dims[0] = n
    acc_M[:] = 0.0
    acc_f[:] = 0.0
    for s in range(steps.shape[0]):
        kind, p, i, dim, pdim, po, io = (
            steps[s, 0],
            steps[s, 1],
            steps[s, 2],
            steps[s, 3],
            steps[s, 4],
            steps[s, 5],
            steps[s, 6],
        )
        xo, jo, pxo = nodes[i, 0], nodes[i, 1], nodes[p, 0]
        x, xd = xs[pxo : pxo + pdim], xds[pxo : pxo + pdim]
        if kind == AFFINE:
            for r in range(dim):
                y, v = fp[po + dim * pdim + r], 0.0
                for c in range(pdim):
                    a = fp[po + r * pdim + c]
                    y += a * x[c]
                    v += a * xd[c]
                    Js[jo + r * pdim + c] = a
                xs[xo + r], xds[xo + r], As[xo + r] = y, v, 0.0
        elif kind == POINTS:
            count = dim // 3
            J3, Y3 = np.empty((3, count, pdim)), np.empty((3, 3, count))
            offsets = fp[po : po + 4 * count].reshape(count, 4)
            mask = fp[po + 4 * count : po + 4 * count + count * pdim].reshape(count, pdim)
            point_columns(T, K, BcV, offsets, ip[io : io + count], mask, J3, Y3)
            for m in range(count):
                for c in range(3):
                    r = 3 * m + c
                    xs[xo + r], xds[xo + r], As[xo + r] = Y3[0, c, m], Y3[1, c, m], Y3[2, c, m]
                    for k in range(pdim):
                        Js[jo + r * pdim + k] = J3[c, m, k]
        elif kind == OBSTACLES:
            M = cand.shape[0]
            block = np.empty((7, M))
            rows = Js[jo : jo + M * pdim].reshape(M, pdim)
            dim = near_pairs(Y, Jc, cand, cols, codes, radii, fp[po], vo, keep, block, rows)
            for r in range(dim):
                xs[xo + r], xds[xo + r], As[xo + r] = block[0, r], block[5, r], block[6, r]
        elif kind == SELF:  # sphere pairs of the robot itself: N spheres, M candidates
            count, M = ip[io], ip[io + 1]
            J3, Y3 = np.empty((3, count, pdim)), np.empty((3, 3, count))
            offsets = fp[po : po + 4 * count].reshape(count, 4)
            mask = fp[po + 4 * count : po + 4 * count + count * pdim].reshape(count, pdim)
            point_columns(T, K, BcV, offsets, ip[io + 2 : io + 2 + count], mask, J3, Y3)
            rsum = fp[po + 4 * count + count * pdim : po + 4 * count + count * pdim + M]
            pairs = ip[io + 2 + count : io + 2 + count + 2 * M]
            found = np.empty(M, dtype=np.int64)
            dim = sphere_pairs(
                J3,
                Y3,
                xd,
                pairs[:M],
                pairs[M:],
                rsum,
                fp[po + 4 * count + count * pdim + M],
                found,
                xs[xo : xo + M],
                Js[jo : jo + M * pdim].reshape(M, pdim),
                As[xo : xo + M],
                xds[xo : xo + M],
            )
        elif kind == AXIS:  # a frame's axis a = R_j e: J[:, k] = (Ja[:, k] × a)·mask, J̇q̇ = B_j a, ẏ = J q̇
            j = ip[io]
            for r in range(3):
                xs[xo + r] = T[j, r, 0] * fp[po] + T[j, r, 1] * fp[po + 1] + T[j, r, 2] * fp[po + 2]
            for r in range(3):
                acc, v = 0.0, 0.0
                for c in range(3):
                    acc += BcV[j, r, c] * xs[xo + c]
                for k in range(pdim):
                    e = (xs[xo] * K[0, r, k] + xs[xo + 1] * K[1, r, k] + xs[xo + 2] * K[2, r, k]) * fp[
                        po + 3 + k
                    ]
                    Js[jo + r * pdim + k] = e
                    v += e * xd[k]
                As[xo + r], xds[xo + r] = acc, v
        elif kind == DISTANCE:
            J3 = Js[jo : jo + pdim].reshape(1, 1, pdim)
            distances(
                x.reshape(1, pdim),
                xd.reshape(1, pdim),
                fp[po : po + pdim].reshape(1, pdim),
                fp[po + pdim : po + pdim + 1],
                xs[xo : xo + 1],
                J3,
                As[xo : xo + 1],
            )
            v = 0.0
            for c in range(pdim):
                v += Js[jo + c] * xd[c]
            xds[xo] = v
        dims[i] = dim
    floor, own = np.inf, False
    for e in range(leaves.shape[0]):
        kind, i, po = leaves[e, 0], leaves[e, 1], leaves[e, 2]
        dim, xo, mo, form = dims[i], nodes[i, 0], nodes[i, 2], nodes[i, 3]
        if dim == 0:
            continue
        x, xd = xs[xo : xo + dim], xds[xo : xo + dim]
        m, f = np.empty(dim), np.empty(dim)
        if kind == GOAL:
            w = np.empty(1)
            attract(
                x.reshape(1, dim),
                xd.reshape(1, dim),
                False,
                fp[po],
                fp[po + 1],
                fp[po + 2],
                fp[po + 3],
                fp[po + 4],
                fp[po + 5],
                fp[po + 6],
                w,
                f.reshape(1, dim),
            )
            m[:] = w[0]
        elif kind == POSTURE:
            robust_pull(x, xd, fp[po + 4 : po + 4 + dim], False, fp[po + 1], fp[po + 2], fp[po + 3], f)
            m[:] = fp[po]
        elif kind == BARRIER:
            nell = int(fp[po + 9])
            barrier(
                x,
                xd,
                fp[po + 10 : po + 10 + nell],
                fp[po],
                fp[po + 1],
                fp[po + 2],
                fp[po + 3],
                fp[po + 4],
                fp[po + 5],
                fp[po + 6],
                fp[po + 7],
                m,
                f,
            )
        elif kind == CAP:
            if not velocity_cap(xd, fp[po + 2 : po + 2 + 2 * dim].reshape(2, dim), fp[po], fp[po + 1], m, f):
                continue  # silent below its onset
        elif kind == DAMPER:
            for r in range(dim):
                m[r], f[r] = fp[po], -(fp[po + 1] * fp[po]) * xd[r]
        elif kind == AXIS_TARGET:  # M = w·I, f = −wk(x − t) − wd·ẋ
            for r in range(dim):
                m[r], f[r] = fp[po], -fp[po + 1] * (x[r] - fp[po + 3 + r]) - fp[po + 2] * xd[r]
        else:  # COLLISION
            collision_avoidance(x, xd, fp[po], fp[po + 1], fp[po + 2], m, f)
        for r in range(dim):
            acc_M[mo + (r * dim + r if form == MATRIX else r)] += m[r]
            acc_f[xo + r] += f[r]
        if i == 0:
            own = True
    if own:  # the root's own diagonal leaves bound λ_min (every other term is a PSD pullback)
        for r in range(n):
            floor = min(floor, acc_M[nodes[0, 2] + r * n + r])
    for s in range(steps.shape[0] - 1, -1, -1):
        p, i, pdim, linear = steps[s, 1], steps[s, 2], steps[s, 4], steps[s, 7]
        dim, xo, jo, mo, form = dims[i], nodes[i, 0], nodes[i, 1], nodes[i, 2], nodes[i, 3]
        J = Js[jo : jo + dim * pdim].reshape(dim, pdim)
        curvature = As[xo : xo + (0 if linear else dim)]
        up_M, up_f = np.empty((pdim, pdim)), np.empty(pdim)
        if form == DIAGONAL:
            pull_diagonal(J, acc_M[mo : mo + dim], acc_f[xo : xo + dim], curvature, up_M, up_f)
        else:
            pull_dense(
                J, acc_M[mo : mo + dim * dim].reshape(dim, dim), acc_f[xo : xo + dim], curvature, up_M, up_f
            )
        pxo, pmo = nodes[p, 0], nodes[p, 2]
        for r in range(pdim):
            acc_f[pxo + r] += up_f[r]
            for c in range(pdim):
                acc_M[pmo + r * pdim + c] += up_M[r, c]
    return floor if own else 0.0
