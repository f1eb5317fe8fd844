"""One tree at many states in one call (``Tree.resolve_many``): the compiled plan's kernel over a batch axis,
the states split over the cores (a kernel call per thread, the GIL released), each with its own kinematic state
(:mod:`rmptree.compiled.kinematics`), its own obstacle pairs (every sphere against every obstacle's bounding
sphere, obstacle by obstacle as the world's query orders them), the metric solve (Cholesky, when the root's
own leaves certify the conditioning as ``rmptree.solve`` does) and the limit-aware projection
(:mod:`rmptree.boxqp`).

A state the kernel leaves to Python (a metric whose conditioning it cannot certify, a joint whose limit box
is empty, a projection past its iteration cap) is marked, and ``resolve_many`` resolves it with
``Tree.resolve``: the answers are the same as B calls of ``resolve`` (to rounding).
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .._jit import In1, In2, Ints, Out2, Out3, OutInts, contiguous, i8, inputs, kernel
from ..boxqp import cholesky_solve, solve_box_qp
from ..feasible import step_box
from ..maps.kinematics import point_columns
from ..solve import TINY
from .kernel import evaluate
from .kinematics import robot_state

Tables = inputs(2, i8)
PYTHON = 1  # a state's status: left to Tree.resolve


@kernel(
    contiguous(
        i8(
            Tables,
            Tables,
            Tables,
            In1,
            Ints,
            Ints,
            In2,
            In2,
            In2,
            In2,
            In2,
            Ints,
            In2,
            In1,
            In2,
            Ints,
            In2,
            In1,
            In1,
            In2,
            In1,
            In1,
            In1,
            In1,
            Out2,
            Out2,
            Out3,
            Out2,
            Out2,
            OutInts,
            i8,
            i8,
        )
    )
)
def evaluate_many(
    steps,
    leaves,
    nodes,
    fp,
    ip,
    ends,
    Q,
    QD,
    frames,
    support,
    offsets,
    joints,
    masks,
    radii,
    cols,
    kinds,
    centres,
    reach,
    numbers,
    edge,
    accel,
    c,
    v,
    box,
    qdd,
    unconstrained,
    metric,
    force,
    sides,
    status,
    start,
    stop,
):
    """Every state b in [start, stop) of Q, QD (B, n): its metric and force, M⁺f, and (``box`` (1/h, h)
    non-empty) the feasible acceleration with each joint's bound side, or ``status[b] = PYTHON``. ``numbers``
    = (influence of the obstacle pairs, rcond); the spheres (``offsets``, ``joints``, ``masks``, ``radii``)
    and the obstacles (``cols`` (16, F) and ``kinds`` (F,) as ``rmptree.world.primitives`` has them,
    bounding ``centres`` (F, 3), ``reach`` (F,)) serve the obstacle node."""
    B, n = Q.shape
    nj, dof = support.shape
    N, F = joints.shape[0], cols.shape[1]
    influence, rcond = numbers[0], numbers[1]
    x_end, j_end, m_end = ends[0], ends[1], ends[2]
    P = N * F  # the most pairs a state can have
    # the buffers once, then the states one after another
    T, J, dJ = np.empty((nj, 4, 4)), np.empty((6, dof)), np.empty((6, dof))
    sums, BcV, K = np.empty((nj, 12)), np.empty((nj, 6, 4)), np.empty((4, 3, dof))
    Jc, Y = np.empty((3, N, dof)), np.empty((3, 3, N))
    cand, slot = np.empty(P, dtype=np.int64), np.empty(P, dtype=np.int64)
    params, pair_radii, codes = np.empty((16, P)), np.empty(P), np.empty(P, dtype=np.int64)
    keep, dims = np.empty(P, dtype=np.int64), np.empty(nodes.shape[0], dtype=np.int64)
    xs, xds, As, acc_f = (
        np.empty(x_end + P),
        np.empty(x_end + P),
        np.empty(x_end + P),
        np.empty(x_end + P),
    )
    Js, acc_M = np.empty(j_end + P * dof), np.empty(m_end + P)
    x, raw, lower, upper, y, side = (
        np.empty(n),
        np.empty((2, n)),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
    )
    for b in range(start, stop):
        q, qd = Q[b], QD[b]
        robot_state(q, qd, frames, support, T, J, dJ, sums, BcV, K)
        count = 0
        if N > 0 and F > 0:
            point_columns(T, K, BcV, offsets, joints, masks, Jc, Y)
            for o in range(F):  # obstacle-major, as the world's query orders the pairs
                for i in range(N):
                    d0, d1, d2 = (
                        Y[0, 0, i] - centres[o, 0],
                        Y[0, 1, i] - centres[o, 1],
                        Y[0, 2, i] - centres[o, 2],
                    )
                    bound = reach[o] + influence + radii[i]
                    if d0 * d0 + d1 * d1 + d2 * d2 < bound * bound:
                        cand[count], slot[count] = i, o
                        count += 1
        for m in range(count):
            for r in range(16):
                params[r, m] = cols[r, slot[m]]
            codes[m] = kinds[slot[m]]
            pair_radii[m] = radii[cand[m]]
        floor = evaluate(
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
            cand[:count],
            np.ascontiguousarray(params[:, :count]),
            codes[:count],
            pair_radii[:count],
            np.zeros((3, 0)),
            keep[:count],
            dims,
            xs,
            xds,
            As,
            Js,
            acc_M,
            acc_f,
        )
        M = acc_M[: n * n].reshape(n, n)
        f = acc_f[:n]
        largest = 0.0
        for r in range(n):
            force[b, r] = f[r]
            largest = max(largest, M[r, r])
            for k in range(n):
                metric[b, r, k] = M[r, k]
        certified = floor > TINY and floor > rcond * math.sqrt(n) * n * largest
        if not (certified and cholesky_solve(M, f, x)):
            status[b] = PYTHON
            continue
        status[b] = 0
        for r in range(n):
            unconstrained[b, r], qdd[b, r], sides[b, r] = x[r], x[r], 0.0
        if box.shape[0] == 0 or step_box(q, qd, x, edge, accel, c, v, box[0], raw):
            continue
        for r in range(n):
            lower[r], upper[r] = -raw[1, r], raw[0, r]
            if lower[r] > upper[r]:  # an empty box: brake (rmptree.feasible's rule), within ±a
                a = accel[r]
                brake = -a if upper[r] < -a else (a if lower[r] > a else -qd[r] / box[1])
                lower[r] = upper[r] = min(max(brake, -a), a)
        if solve_box_qp(M, x, lower, upper, y, side) < 0:
            status[b] = PYTHON
            continue
        for r in range(n):
            qdd[b, r], sides[b, r] = y[r], side[r]
    return B


def resolve_many(tree, Q, QD, limits=None, dt=None):
    """``Tree.resolve_many``: see there."""
    from ..errors import NonFiniteError, ShapeError
    from ..results import ResolvedMany

    Q, QD = _states(tree, Q, "Q"), _states(tree, QD, "QD")
    if QD.shape != Q.shape:
        raise ShapeError(
            f"resolve_many: Q {Q.shape} and QD {QD.shape} must have the same shape (B, {tree.dim})"
        )
    bad = np.flatnonzero(~(np.isfinite(Q).all(axis=1) & np.isfinite(QD).all(axis=1)))
    if bad.size:
        raise NonFiniteError(
            f"resolve_many: state {int(bad[0])} is not finite: q={Q[bad[0]]}, qd={QD[bad[0]]}"
        )
    B, n = Q.shape
    limits = tree.limits if limits is None else limits
    limits = None if limits is False else limits
    out = ResolvedMany(
        Q,
        QD,
        np.empty((B, n, n)),
        np.empty((B, n)),
        np.empty((B, n)),
        np.empty((B, n)),
        np.zeros((B, n)),
        np.ones(B, dtype=bool),
    )
    status = np.ones(B, dtype=np.int64)
    args = _kernel_arguments(tree, limits, dt)
    if args is not None:
        run_split(
            *args[:6],
            Q,
            QD,
            *args[6:],
            out.qdd,
            out.unconstrained_qdd,
            out.metric,
            out.force,
            out.sides,
            status,
        )
    for b in np.flatnonzero(status == PYTHON).tolist():
        res = tree.resolve(Q[b], QD[b], limits=False if limits is None else limits, dt=dt)
        out.metric[b], out.force[b], out.qdd[b], out.unconstrained_qdd[b] = (
            res.metric,
            res.force,
            res.qdd,
            res.unconstrained_qdd,
        )
        out.sides[b] = 0.0
        for bound in res.active:
            out.sides[b, bound.index] = 1.0 if bound.side == "upper" else -1.0
    out.python = status == PYTHON
    return out


def run_split(*args) -> None:
    """:func:`evaluate_many` on every state, the states split into one span per core, each span a kernel call
    on its own thread (kernels release the GIL)."""
    B = args[6].shape[0]
    spans = min(B, _workers())
    if spans == 1:
        evaluate_many(*args, 0, B)
        return
    bounds = [B * k // spans for k in range(spans + 1)]
    list(_pool().map(lambda k: evaluate_many(*args, bounds[k], bounds[k + 1]), range(spans)))


_POOL: list = []


def _workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _pool():
    if not _POOL:
        _POOL.append(ThreadPoolExecutor(max_workers=_workers(), thread_name_prefix="rmptree-many"))
    return _POOL[0]


def obstacle_tables(packing):
    """(cols (16, K), codes (K,)) of every packed obstacle in slot order (``rmptree.world.primitives``), or
    None when some obstacle has no compiled formula."""
    if packing.compiled_end < packing.count:
        return None
    return packing.compiled_columns.copy(), packing.compiled_codes.copy()


def _states(tree, X, name: str) -> np.ndarray:
    from ..errors import ShapeError

    try:
        X = np.ascontiguousarray(X, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"resolve_many: {name} must be an array of numbers (B, {tree.dim}): {exc}") from exc
    if X.ndim != 2 or X.shape[1] != tree.dim or X.shape[0] == 0:
        raise ShapeError(f"resolve_many: {name} must have shape (B, {tree.dim}) with B ≥ 1, got {X.shape}")
    return X


_NONE2, _NONE1, _NO_INTS = np.zeros((0, 0)), np.zeros(0), np.zeros(0, dtype=np.int64)


def _kernel_arguments(tree, limits, dt):
    """The batch kernel's arguments but the states and outputs, or None when the tree (or its world) is not
    one it takes: then every state goes through ``Tree.resolve``."""
    from ..joints import joint_table

    if tree.max_acceleration is not None:
        return None
    cp = tree.compiled_plan()
    if not cp or not cp.pack():
        return None
    robot = cp.robot
    if robot is not None:
        frames = cp.joint_frames(joint_table)
        if frames is None:
            return None
        support = robot.support
    else:
        frames, support = np.zeros((1, 18)), np.zeros((1, 0))
    offsets, joints, masks, radii = np.zeros((0, 4)), _NO_INTS, np.zeros((0, support.shape[1])), _NONE1
    cols, kinds, centres, reach, influence = np.zeros((16, 0)), _NO_INTS, np.zeros((0, 3)), _NONE1, 0.0
    if cp.obstacles is not None:
        omap = cp.obstacles[1]
        packing = omap.world.packed()
        tables = obstacle_tables(packing)
        if packing.moving or tables is None:
            return None  # moving obstacles, or meshes and kinds of the user's: Tree.resolve state by state
        offsets, masks = omap.spheres.table()
        joints, radii = omap.spheres.joints.astype(np.int64), omap.radii
        cols, kinds = tables
        centres = np.ascontiguousarray(packing.bounding_center[: packing.count])
        reach, influence = np.ascontiguousarray(packing.bounding_radius[: packing.count]), omap.influence
    edge, accel, c, v, box = _NONE2, _NONE1, _NONE1, _NONE1, _NONE1
    if limits is not None:
        step = tree.limits_box(limits, tree.limits_dt if dt is None else dt)
        edge, accel, c, v = step.edge, step.a2[0].copy(), step.c[0].copy(), step.v2[0].copy()
        box = np.array([float(step.inv_h), step.h])  # 1/h, h
    ends = np.array(cp.ends, dtype=np.int64)
    numbers = np.array([influence, tree.rcond])
    return (
        cp.steps,
        cp.leaves,
        cp.nodes,
        cp.fp,
        cp.ip,
        ends,
        frames,
        support,
        offsets,
        joints,
        masks,
        radii,
        cols,
        kinds,
        centres,
        reach,
        numbers,
        np.ascontiguousarray(edge),
        accel,
        c,
        v,
        box,
    )
