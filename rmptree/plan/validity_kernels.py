"""Compiled kernels (numba) of the planning validity: the collision spheres' forward kinematics over many
configurations, their signed distances to the World's obstacles that have a compiled formula (spheres, boxes,
capsules, cylinders, planes, any rounded box: :mod:`rmptree.world.primitives`, the formulas the tree uses),
and a whole motion's check in one call.

They compute what :class:`~rmptree.plan.validity.StateValidity` computes in numpy, state by state and
sphere by sphere, with early outs: the spheres go in groups (one per link, each with a bounding sphere of
radius R), a group is skipped for an obstacle when its bounding sphere is beyond the obstacle's by margin +
reach or when the obstacle's signed distance from its centre is ≥ R + margin + reach (a signed distance is
1-Lipschitz), a sphere likewise by the bounding spheres; a group's centres are computed only when some
obstacle is that near; and a state stops at its first sphere that breaks the margin when only its validity
is asked. A motion (:func:`motion`) is the coarse pass and then the states of the intervals its clearances
leave open, as :meth:`~rmptree.plan.validity.StateValidity.motion_valid`, in one call that stops at the first
state refused outside the funnels. Tests tie the kinematics to pinocchio (1e-12) and every answer to the
numpy path's.

numba is a dependency of rmptree (its hot path is compiled too, ``rmptree._jit``); should this module fail to
import, the validity stays on its numpy path, as it does for worlds with other kinds of obstacles (meshes,
kinds of the user's without a compiled formula). These kernels are compiled at their first call and cached
on disk (``cache=True``, in ``__pycache__`` or numba's user cache folder).

Layouts (float64; the indices they hold are read as ints):

- ``frames`` (J, 18) per joint: the placement's rows 0-2 (12, row-major 3 × 4), the unit axis (3), the
  parent joint, the kind (0 fixed/universe, 1 revolute, 2 prismatic), the index of its q
- ``spheres`` (N, 5): the centre in its joint's frame (3), the radius, the joint
- ``groups`` (G, 7): the group's bounding sphere (its centre in the joint's frame (3), radius R), the joint,
  the group's first sphere and its end (the spheres are ordered by group)
- ``joint_rows`` (3, dof): the levers Rⱼ (:attr:`~rmptree.plan.validity.SphereKinematics.levers`), the lower
  and the upper limits; ``params`` (3,): the margin, the resolution, the funnel [m]
- ``obstacles`` (K, WIDTH): the formula's code, the obstacle's packed column (16: p, R row-major, its
  formula's shape; ``Obstacle.kernel_row``), its bounding centre (3) and bounding radius
- ``endpoints`` (E, dof): the funnels' ends (E = 0: none); ``out`` int64 (2, capacity): the states refused
  by the spheres within a funnel, and its endpoint, for the caller to decide
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..joints import frames_table, joint_frames, point
from ..world.primitives import signed_distance

WIDTH = 21
BLOCKED, OVERFLOW = 1, 2  # motion's answers besides 0 (free, or left to the funnels)


@njit(cache=True)
def centres_many(Q, frames, spheres):
    """(B, N, 3): the sphere centres at the configurations Q (B, dof), in the kernels' sphere order."""
    B, N = Q.shape[0], spheres.shape[0]
    out = np.empty((B, N, 3))
    T = np.empty((frames.shape[0], 3, 4))
    for b in range(B):
        joint_frames(Q[b], frames, T)
        for i in range(N):
            point(T, int(spheres[i, 4]), spheres[i, 0], spheres[i, 1], spheres[i, 2], out[b], i)
    return out


@njit(cache=True)
def state_slack(T, C, spheres, groups, obstacles, margin, reach, first):
    """The smallest slack sd(c) − r − margin [m] of the spheres over the pairs with slack < reach (inf when
    there is none), T (J, 3, 4) the joint poses (:func:`joint_frames`), C (N, 3) scratch for the centres;
    with ``first``, the first slack < 0 found instead (only its sign counts). See the module docstring for
    the early outs."""
    best = math.inf
    K = obstacles.shape[0]
    cols = obstacles[:, 1:17].T  # the formulas' table (16, K)
    x, zero = np.empty(3), np.zeros(3)
    for g in range(groups.shape[0]):
        j = int(groups[g, 4])
        gx = T[j, 0, 0] * groups[g, 0] + T[j, 0, 1] * groups[g, 1] + T[j, 0, 2] * groups[g, 2] + T[j, 0, 3]
        gy = T[j, 1, 0] * groups[g, 0] + T[j, 1, 1] * groups[g, 1] + T[j, 1, 2] * groups[g, 2] + T[j, 1, 3]
        gz = T[j, 2, 0] * groups[g, 0] + T[j, 2, 1] * groups[g, 1] + T[j, 2, 2] * groups[g, 2] + T[j, 2, 3]
        group_far = groups[g, 3] + margin + reach
        first_sphere, end = int(groups[g, 5]), int(groups[g, 6])
        placed = False
        for k in range(K):
            bx, by, bz = gx - obstacles[k, 17], gy - obstacles[k, 18], gz - obstacles[k, 19]
            lim = obstacles[k, 20] + group_far
            if bx * bx + by * by + bz * bz >= lim * lim:
                continue  # every sphere of the group has slack ≥ reach
            x[0], x[1], x[2] = gx, gy, gz
            if signed_distance(x, zero, cols, k, int(obstacles[k, 0])) >= group_far:
                continue  # sd is 1-Lipschitz: sd(cᵢ) − rᵢ ≥ sd(g) − (R − rᵢ) − rᵢ, slack ≥ reach
            if not placed:
                for i in range(first_sphere, end):
                    point(T, j, spheres[i, 0], spheres[i, 1], spheres[i, 2], C, i)
                placed = True
            for i in range(first_sphere, end):
                r = spheres[i, 3]
                bx, by, bz = (
                    C[i, 0] - obstacles[k, 17],
                    C[i, 1] - obstacles[k, 18],
                    C[i, 2] - obstacles[k, 19],
                )
                lim = obstacles[k, 20] + r + margin + reach
                if bx * bx + by * by + bz * bz >= lim * lim:
                    continue  # ‖c − b‖ ≥ ρ + r + margin + reach: slack ≥ reach
                s = signed_distance(C[i], zero, cols, k, int(obstacles[k, 0])) - r - margin
                if s < reach and s < best:
                    best = s
                    if first and s < 0.0:
                        return s
    return best


@njit(cache=True)
def within_limits(q, joint_rows):
    for j in range(q.shape[0]):
        if not (q[j] >= joint_rows[1, j] - 1e-12 and q[j] <= joint_rows[2, j] + 1e-12):
            return False
    return True


@njit(cache=True)
def nearest_funnel(q, endpoints, joint_rows, funnel):
    """The endpoint (a row of ``endpoints`` (E, dof)) of least sphere travel Σⱼ Rⱼ|qⱼ − eⱼ| from q when that
    travel is below ``funnel``, else −1: a state the spheres refuse there is for the funnels to decide."""
    best, which = math.inf, -1
    for e in range(endpoints.shape[0]):
        travel = 0.0
        for j in range(q.shape[0]):
            travel += abs(q[j] - endpoints[e, j]) * joint_rows[0, j]
        if travel < best:
            best, which = travel, e
    return which if best < funnel else -1


@njit(cache=True)
def valid_states(Q, joint_rows, params, frames, spheres, groups, obstacles, endpoints, ok, out):
    """ok (B,) ← within the joint limits and every sphere's slack ≥ 0, at the configurations Q (B, dof).
    Returns M: the states refused by the spheres alone within the funnel of an endpoint, for the caller to
    decide, are out[0, :M], their endpoints out[1, :M] (out (2, ≥ B))."""
    margin, funnel = params[0], params[2]
    nd = 0
    T = np.empty((frames.shape[0], 3, 4))
    C = np.empty((spheres.shape[0], 3))
    for b in range(Q.shape[0]):
        if not within_limits(Q[b], joint_rows):
            ok[b] = False
            continue
        joint_frames(Q[b], frames, T)
        ok[b] = not (state_slack(T, C, spheres, groups, obstacles, margin, 0.0, True) < 0.0)
        if not ok[b] and endpoints.shape[0]:
            e = nearest_funnel(Q[b], endpoints, joint_rows, funnel)
            if e >= 0:
                out[0, nd], out[1, nd] = b, e
                nd += 1
    return nd


@njit(cache=True)
def clearances(Q, params, frames, spheres, groups, obstacles, reach, out):
    """out (B,) ← each state's smallest sphere clearance sd − r [m] over the pairs within ``reach`` beyond the
    margin (inf where there is none), at the configurations Q (B, dof)."""
    margin = params[0]
    T = np.empty((frames.shape[0], 3, 4))
    C = np.empty((spheres.shape[0], 3))
    for b in range(Q.shape[0]):
        joint_frames(Q[b], frames, T)
        out[b] = state_slack(T, C, spheres, groups, obstacles, margin, reach, False) + margin


@njit(cache=True)
def motion(a, b, coarse, joint_rows, params, frames, spheres, groups, obstacles, endpoints, out, info):
    """The check of the segment a → b (:meth:`StateValidity.motion_valid`) at the states a + (k/n)(b − a),
    k = 0 … n, n = max(1, ⌈Σⱼ Rⱼ|bⱼ − aⱼ| / resolution⌉). Returns BLOCKED when a state it looks at is invalid
    outside every funnel (or outside the limits), OVERFLOW when ``out`` is too short for the states left to
    the funnels, else 0: then the motion is valid when the funnels accept each state k = out[0, m] (refused by
    the spheres within the funnel of endpoint out[1, m]), m < M, the coarse ones first. ``info`` (3,) ← n,
    M, the states looked at. The last state is looked at first (a planner's new state, the one most often
    blocked), then the other coarse ones from a."""
    margin, resolution, funnel = params[0], params[1], params[2]
    dof = a.shape[0]
    sweep = 0.0
    for j in range(dof):
        sweep += joint_rows[0, j] * abs(b[j] - a[j])
    n = max(1, int(math.ceil(sweep / resolution - 1e-12)))
    info[0], info[1], info[2] = n, 0, 0
    T = np.empty((frames.shape[0], 3, 4))
    C = np.empty((spheres.shape[0], 3))
    q = np.empty(dof)
    step = 1.0 / n
    m = n // coarse + 2 if n % coarse else n // coarse + 1  # the coarse states: every coarse-th, and the last
    c = np.empty(m)
    capacity = out.shape[1]
    nd = 0
    count = 0
    reach = coarse * resolution
    for h in range(m):
        i = m - 1 if h == 0 else h - 1  # the last first
        k = n if i == m - 1 else i * coarse
        t = 1.0 if k == n else k * step
        for j in range(dof):
            q[j] = a[j] + t * (b[j] - a[j])
        joint_frames(q, frames, T)
        c[i] = state_slack(T, C, spheres, groups, obstacles, margin, reach, False) + margin
        count += 1
        if not (c[i] >= margin):  # refused: a funnel may take it
            e = nearest_funnel(q, endpoints, joint_rows, funnel) if within_limits(q, joint_rows) else -1
            if e < 0 or nd == capacity:
                info[2] = count
                return BLOCKED if e < 0 else OVERFLOW
            out[0, nd], out[1, nd] = k, e
            nd += 1
    guarantee = margin - 0.5 * resolution
    for i in range(m - 1):
        k0 = i * coarse
        k1 = n if i + 1 == m - 1 else (i + 1) * coarse
        if k1 - k0 < 2:
            continue
        t0 = k0 * step
        t1 = 1.0 if k1 == n else k1 * step
        span = 0.0
        for j in range(dof):
            span += joint_rows[0, j] * abs((a[j] + t1 * (b[j] - a[j])) - (a[j] + t0 * (b[j] - a[j])))
        if c[i] + c[i + 1] >= span + 2.0 * guarantee:
            continue  # open: every state inside keeps clearance ≥ the guarantee
        for k in range(k0 + 1, k1):
            count += 1
            t = k * step
            for j in range(dof):
                q[j] = a[j] + t * (b[j] - a[j])
            if not within_limits(q, joint_rows):
                info[2] = count
                return BLOCKED
            joint_frames(q, frames, T)
            if state_slack(T, C, spheres, groups, obstacles, margin, 0.0, True) < 0.0:
                e = nearest_funnel(q, endpoints, joint_rows, funnel)
                if e < 0 or nd == capacity:
                    info[2] = count
                    return BLOCKED if e < 0 else OVERFLOW
                out[0, nd], out[1, nd] = k, e
                nd += 1
    info[1], info[2] = nd, count
    return 0


def kinematics(spheres):
    """(frames, spheres, groups) of a :class:`~rmptree.plan.validity.SphereKinematics` in the kernels' layout
    (see the module docstring), and ``order`` (N,): the spheres' own indices in the kernels' order (by group,
    a group a link)."""
    frames = frames_table(spheres.placements, spheres.axes, spheres.parents, spheres.kinds, spheres.index)
    keys = [(int(j), link) for j, link in zip(spheres.joints, spheres.links)]
    firsts: dict = {}
    for i, key in enumerate(keys):
        firsts.setdefault(key, i)
    order = np.array(sorted(range(len(keys)), key=lambda i: (firsts[keys[i]], i)), dtype=np.int64)
    offsets, radii = spheres.offsets[order], spheres.radii[order]
    table = np.hstack([offsets, radii[:, None], np.asarray(spheres.joints, dtype=float)[order, None]])
    groups = []
    i = 0
    while i < len(order):
        key = keys[order[i]]
        e = i
        while e < len(order) and keys[order[e]] == key:
            e += 1
        centre = offsets[i:e].mean(axis=0)  # a bounding sphere of the group's spheres, in the joint's frame
        reach = float(np.max(np.linalg.norm(offsets[i:e] - centre, axis=1) + radii[i:e]))
        groups.append((*centre, reach * (1.0 + 1e-12) + 1e-12, key[0], i, e))
        i = e
    groups = np.array(groups, dtype=float).reshape(-1, 7)
    return (np.ascontiguousarray(frames), np.ascontiguousarray(table), np.ascontiguousarray(groups)), order


def obstacle_table(world):
    """The world's obstacles as the kernels' table (K, WIDTH), world order: each one's formula code, its packed
    column (``Obstacle.kernel_row``) and its bounding sphere; None when one has no compiled formula (a mesh,
    a kind of the user's that is not a rounded box)."""
    rows = np.zeros((len(world), WIDTH))
    for k, o in enumerate(world):
        packed = o.kernel_row()
        if packed is None:
            return None
        rows[k, 0], rows[k, 1:17] = packed
        rows[k, 17:20] = o.bounding_center
        rows[k, 20] = o.bounding_radius
    return rows
