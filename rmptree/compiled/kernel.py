"""One evaluation of a compiled tree: both passes in one kernel call (see ``rmptree.compiled``).

The tables (made by :mod:`rmptree.compiled.program`):

- ``steps`` (S, 7) int: kind (``rmptree.layout.MapKind``), parent node, node, dim, parent dim, the offset of
  its directory in ``ip``, linear (1: J̇ẋ ≡ 0), in pushforward order (parents first)
- ``leaves`` (L, 3) int: kind (``rmptree.layout.LeafKind``), node, the offset of its directory in ``ip``
- ``nodes`` (N, 4) int: offsets of the node's x (also of ẋ, J̇ẋ and its force sum), of its J (dim × parent
  dim, row-major), of its metric sum, and its form (1: a diagonal, 2: a matrix; the root is a matrix)

A term's directory ``at`` holds where each of its parameters starts and ends in ``fp`` (its ints in ``ip``):
the kernel reads them by the layout's field indices, declared beside each formula (``GOAL.gain``; see
``rmptree.layout``). Each map and leaf is evaluated by its own compiled formula, the one its Python class
calls.
"""

from __future__ import annotations

import numpy as np

from .._jit import In1, In2, In3, Ints, Out1, OutInts, contiguous, f8, i8, inputs, kernel
from ..layout import LeafKind, MapKind
from ..leaves.arm import AXIS_TARGET, CAP, POSTURE, axis_pull, robust_pull, velocity_cap
from ..leaves.barrier import BARRIER
from ..leaves.barrier import evaluate as barrier
from ..leaves.rmpflow import COLLISION, DAMPER, GOAL, attract, collision_avoidance, damper
from ..maps.distance import DISTANCE, distances
from ..maps.generic import AFFINE, affine
from ..maps.kinematics import AXIS, POINTS, frame_axis, point_columns
from ..maps.obstacles import OBSTACLES
from ..maps.self_collision import SELF, sphere_pairs
from ..terms import pull_dense, pull_diagonal
from ..world.pairs import near_pairs

# The layouts' field indices, constants in the kernel.
G, P, B, C, D, CO, AT = (x.index for x in (GOAL, POSTURE, BARRIER, CAP, DAMPER, COLLISION, AXIS_TARGET))
PT, AF, OB, DI, SE, AX = (x.index for x in (POINTS, AFFINE, OBSTACLES, DISTANCE, SELF, AXIS))
DIAGONAL, MATRIX = 1, 2
Tables = inputs(2, i8)


@kernel(f8(In1, Ints, i8, i8), inline=True)
def value(fp, ip, at, k):
    """The float parameter ``k`` (a layout's field index) of the term whose directory is at ``ip[at:]``."""
    return fp[ip[at + k]]


@kernel(In1(In1, Ints, i8, i8), inline=True)
def part(table, ip, at, k):
    """The values of parameter ``k`` of the term whose directory is at ``ip[at:]``, in ``table`` (``fp``, or
    ``ip`` for its ints)."""
    return table[ip[at + k] : ip[at + k + 1]]


@kernel(i8(In1, In1, i8, i8, i8, Out1), inline=True)
def rate(Js, xd, jo, dim, pdim, yd):
    """ẏ = J ẋ into ``yd`` (J the dim × pdim rows of ``Js`` from ``jo``): a node's velocity, for the maps that do
    not give it themselves. Returns dim."""
    for r in range(dim):
        v = 0.0
        for c in range(pdim):
            v += Js[jo + r * pdim + c] * xd[c]
        yd[r] = v
    return dim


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
    ``rmptree.world.primitives`` has them, ``radii``, ``vo``), keeping the pairs within reach in ``keep``.
    Returns λ, a lower bound of λ_min(M) from the root's own leaves (0 without one); ``dims`` gets each node's
    dimension."""
    n = q.shape[0]
    for k in range(n):
        xs[k], xds[k] = q[k], qd[k]
    dims[0] = n
    acc_M[:] = 0.0
    acc_f[:] = 0.0
    for s in range(steps.shape[0]):
        kind, p, i, dim, pdim, at = (
            steps[s, 0],
            steps[s, 1],
            steps[s, 2],
            steps[s, 3],
            steps[s, 4],
            steps[s, 5],
        )
        xo, jo, pxo = nodes[i, 0], nodes[i, 1], nodes[p, 0]
        x, xd = xs[pxo : pxo + pdim], xds[pxo : pxo + pdim]
        if kind == MapKind.AFFINE:
            A = part(fp, ip, at, AF.A)
            affine(A.reshape(dim, pdim), part(fp, ip, at, AF.b), x, xs[xo : xo + dim])
            for r in range(dim * pdim):  # J = A, J̇ẋ = 0
                Js[jo + r] = A[r]
            for r in range(dim):
                As[xo + r] = 0.0
            rate(Js, xd, jo, dim, pdim, xds[xo : xo + dim])
        elif kind == MapKind.IDENTITY:
            for r in range(dim):
                xs[xo + r], xds[xo + r], As[xo + r] = x[r], xd[r], 0.0
                for c in range(pdim):
                    Js[jo + r * pdim + c] = 1.0 if r == c else 0.0
        elif kind == MapKind.POINTS:
            joints = part(ip, ip, at, PT.joints)
            count = joints.shape[0]
            J3, Y3 = np.empty((3, count, pdim)), np.empty((3, 3, count))
            anchors = part(fp, ip, at, PT.anchors).reshape(count, 4)
            point_columns(T, K, BcV, anchors, joints, part(fp, ip, at, PT.masks).reshape(count, pdim), J3, Y3)
            for m in range(count):  # component-major columns to the node's rows (x, y, z of each point)
                for c in range(3):
                    r = 3 * m + c
                    xs[xo + r], xds[xo + r], As[xo + r] = Y3[0, c, m], Y3[1, c, m], Y3[2, c, m]
                    for k in range(pdim):
                        Js[jo + r * pdim + k] = J3[c, m, k]
        elif kind == MapKind.OBSTACLES:
            M = cand.shape[0]
            block = np.empty((7, M))
            rows = Js[jo : jo + M * pdim].reshape(M, pdim)
            influence = value(fp, ip, at, OB.influence)
            dim = near_pairs(Y, Jc, cand, cols, codes, radii, influence, vo, keep, block, rows)
            for r in range(dim):
                xs[xo + r], xds[xo + r], As[xo + r] = block[0, r], block[5, r], block[6, r]
        elif kind == MapKind.SELF:  # sphere pairs of the robot itself: N spheres, M candidates
            joints, pairs = part(ip, ip, at, SE.joints), part(ip, ip, at, SE.pairs)
            rsum = part(fp, ip, at, SE.rsum)
            count, M = joints.shape[0], rsum.shape[0]
            J3, Y3 = np.empty((3, count, pdim)), np.empty((3, 3, count))
            anchors = part(fp, ip, at, SE.anchors).reshape(count, 4)
            point_columns(T, K, BcV, anchors, joints, part(fp, ip, at, SE.masks).reshape(count, pdim), J3, Y3)
            found = np.empty(M, dtype=np.int64)
            dim = sphere_pairs(
                J3,
                Y3,
                xd,
                pairs[:M],
                pairs[M:],
                rsum,
                value(fp, ip, at, SE.influence),
                found,
                xs[xo : xo + M],
                Js[jo : jo + M * pdim].reshape(M, pdim),
                As[xo : xo + M],
                xds[xo : xo + M],
            )
        elif kind == MapKind.AXIS:
            frame_axis(
                T,
                K,
                BcV,
                ip[ip[at + AX.joint]],
                part(fp, ip, at, AX.axis),
                part(fp, ip, at, AX.mask),
                xs[xo : xo + 3],
                Js[jo : jo + 3 * pdim].reshape(3, pdim),
                As[xo : xo + 3],
            )
            rate(Js, xd, jo, 3, pdim, xds[xo : xo + 3])
        elif kind == MapKind.DISTANCE:
            distances(
                x.reshape(1, pdim),
                xd.reshape(1, pdim),
                part(fp, ip, at, DI.center).reshape(1, pdim),
                part(fp, ip, at, DI.radius),
                xs[xo : xo + 1],
                Js[jo : jo + pdim].reshape(1, 1, pdim),
                As[xo : xo + 1],
            )
            rate(Js, xd, jo, 1, pdim, xds[xo : xo + 1])
        dims[i] = dim
    floor, own = np.inf, False
    for e in range(leaves.shape[0]):
        kind, i, at = leaves[e, 0], leaves[e, 1], leaves[e, 2]
        dim, xo, mo, form = dims[i], nodes[i, 0], nodes[i, 2], nodes[i, 3]
        if dim == 0:
            continue
        x, xd = xs[xo : xo + dim], xds[xo : xo + dim]
        m, f = np.empty(dim), np.empty(dim)
        if kind == LeafKind.GOAL:
            w = np.empty(1)
            attract(
                x.reshape(1, dim),
                xd.reshape(1, dim),
                False,
                value(fp, ip, at, G.w_u),
                value(fp, ip, at, G.w_l),
                value(fp, ip, at, G.sigma),
                value(fp, ip, at, G.alpha),
                value(fp, ip, at, G.eta),
                value(fp, ip, at, G.gain),
                value(fp, ip, at, G.tol),
                w,
                f.reshape(1, dim),
            )
            m[:] = w[0]
        elif kind == LeafKind.POSTURE:
            weight, gain, damping = (
                value(fp, ip, at, P.weight),
                value(fp, ip, at, P.gain),
                value(fp, ip, at, P.damping),
            )
            robust_pull(
                x, xd, part(fp, ip, at, P.target), False, weight, gain, damping, value(fp, ip, at, P.theta), f
            )
            m[:] = weight
        elif kind == LeafKind.BARRIER:
            barrier(
                x,
                xd,
                part(fp, ip, at, B.length_scale),
                value(fp, ip, at, B.soften),
                value(fp, ip, at, B.weight),
                value(fp, ip, at, B.cutoff),
                value(fp, ip, at, B.epsilon),
                value(fp, ip, at, B.gain),
                value(fp, ip, at, B.damping),
                value(fp, ip, at, B.brake),
                value(fp, ip, at, B.lookahead),
                m,
                f,
            )
        elif kind == LeafKind.CAP:
            vmax, onset = part(fp, ip, at, C.max_velocity), value(fp, ip, at, C.onset)
            if not velocity_cap(
                xd, vmax, onset, value(fp, ip, at, C.weight), value(fp, ip, at, C.gain), m, f
            ):
                continue  # silent below its onset
        elif kind == LeafKind.DAMPER:
            damper(xd, value(fp, ip, at, D.w), value(fp, ip, at, D.eta), m, f)
        elif kind == LeafKind.AXIS_TARGET:
            weight, target = value(fp, ip, at, AT.weight), part(fp, ip, at, AT.target)
            axis_pull(x, xd, target, weight, value(fp, ip, at, AT.gain), value(fp, ip, at, AT.damping), m, f)
        elif kind == LeafKind.COLLISION:
            epsilon, alpha, eta = (
                value(fp, ip, at, CO.epsilon),
                value(fp, ip, at, CO.alpha),
                value(fp, ip, at, CO.eta),
            )
            collision_avoidance(x, xd, epsilon, alpha, eta, m, f)
        for r in range(dim):
            acc_M[mo + (r * dim + r if form == MATRIX else r)] += m[r]
            acc_f[xo + r] += f[r]
        if i == 0:
            own = True
    if own:  # the root's own diagonal leaves bound λ_min (every other term is a PSD pullback)
        for r in range(n):
            floor = min(floor, acc_M[nodes[0, 2] + r * n + r])
    for s in range(steps.shape[0] - 1, -1, -1):
        p, i, pdim, linear = steps[s, 1], steps[s, 2], steps[s, 4], steps[s, 6]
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
