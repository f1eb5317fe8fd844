"""The joint table of a chain of revolute and prismatic joints, and its forward kinematics compiled: the
kinematics that the compiled resolve (``rmptree.compiled``) and the planner's validity kernels
(``rmptree.plan.validity_kernels``) share, below both.

``frames`` (J, 18) per joint, float64 (the indices it holds are read as ints): the placement's rows 0-2 (12,
row-major 3 × 4), the unit axis (3), the parent joint, the kind (0 fixed/universe, 1 revolute, 2 prismatic),
the index of its q. A test ties the kinematics to pinocchio (1e-12).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_KIND_CODES = {"universe": 0, "revolute": 1, "prismatic": 2}


def joint_motion(joint) -> tuple[str, np.ndarray]:
    """("revolute" or "prismatic", unit axis (3,)) of a 1-DOF pinocchio joint, from its motion subspace S =
    [v; ω] at q = 0 (revolute about ω through the joint origin, or prismatic along v)."""
    data = joint.createData()
    joint.calc(data, np.zeros(1))
    S = np.array(data.S).reshape(6)
    if np.linalg.norm(S[3:]) > 1e-12:
        return "revolute", S[3:] / np.linalg.norm(S[3:])
    return "prismatic", S[:3] / np.linalg.norm(S[:3])


@njit(cache=True)
def joint_frames(q, frames, T):
    """T (J, 3, 4): each joint's pose in the world at the configuration q (dof,), T_j = T_parent · M_j ·
    X_j(q_j) (M_j the placement, X_j a rotation about the axis (Rodrigues) or a translation along it)."""
    for r in range(3):
        for c in range(4):
            T[0, r, c] = 1.0 if r == c else 0.0
    for j in range(1, frames.shape[0]):
        kind = int(frames[j, 16])
        # X = [[x00 x01 x02 x03], ...]: the joint's own motion
        x00, x01, x02, x10, x11, x12, x20, x21, x22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        x03, x13, x23 = 0.0, 0.0, 0.0
        if kind == 1:
            x = q[int(frames[j, 17])]
            s, c1 = math.sin(x), 1.0 - math.cos(x)
            kx, ky, kz = frames[j, 12], frames[j, 13], frames[j, 14]
            # R = I + s K + (1 − cos) K², K the axis' skew matrix, K² = k kᵀ − I
            x00 = 1.0 + c1 * (kx * kx - 1.0)
            x01 = -s * kz + c1 * kx * ky
            x02 = s * ky + c1 * kx * kz
            x10 = s * kz + c1 * kx * ky
            x11 = 1.0 + c1 * (ky * ky - 1.0)
            x12 = -s * kx + c1 * ky * kz
            x20 = -s * ky + c1 * kx * kz
            x21 = s * kx + c1 * ky * kz
            x22 = 1.0 + c1 * (kz * kz - 1.0)
        elif kind == 2:
            x = q[int(frames[j, 17])]
            x03, x13, x23 = x * frames[j, 12], x * frames[j, 13], x * frames[j, 14]
        # B = M_j · X (the placement's rows 0-2 in columns 0-11)
        b00 = frames[j, 0] * x00 + frames[j, 1] * x10 + frames[j, 2] * x20
        b01 = frames[j, 0] * x01 + frames[j, 1] * x11 + frames[j, 2] * x21
        b02 = frames[j, 0] * x02 + frames[j, 1] * x12 + frames[j, 2] * x22
        b03 = frames[j, 0] * x03 + frames[j, 1] * x13 + frames[j, 2] * x23 + frames[j, 3]
        b10 = frames[j, 4] * x00 + frames[j, 5] * x10 + frames[j, 6] * x20
        b11 = frames[j, 4] * x01 + frames[j, 5] * x11 + frames[j, 6] * x21
        b12 = frames[j, 4] * x02 + frames[j, 5] * x12 + frames[j, 6] * x22
        b13 = frames[j, 4] * x03 + frames[j, 5] * x13 + frames[j, 6] * x23 + frames[j, 7]
        b20 = frames[j, 8] * x00 + frames[j, 9] * x10 + frames[j, 10] * x20
        b21 = frames[j, 8] * x01 + frames[j, 9] * x11 + frames[j, 10] * x21
        b22 = frames[j, 8] * x02 + frames[j, 9] * x12 + frames[j, 10] * x22
        b23 = frames[j, 8] * x03 + frames[j, 9] * x13 + frames[j, 10] * x23 + frames[j, 11]
        p = int(frames[j, 15])
        for r in range(3):  # T_j = T_parent · B
            t0, t1, t2, t3 = T[p, r, 0], T[p, r, 1], T[p, r, 2], T[p, r, 3]
            T[j, r, 0] = t0 * b00 + t1 * b10 + t2 * b20
            T[j, r, 1] = t0 * b01 + t1 * b11 + t2 * b21
            T[j, r, 2] = t0 * b02 + t1 * b12 + t2 * b22
            T[j, r, 3] = t0 * b03 + t1 * b13 + t2 * b23 + t3


@njit(cache=True, inline="always")
def point(T, j, ox, oy, oz, out, i):
    """out[i] = T_j · (ox, oy, oz, 1)."""
    out[i, 0] = T[j, 0, 0] * ox + T[j, 0, 1] * oy + T[j, 0, 2] * oz + T[j, 0, 3]
    out[i, 1] = T[j, 1, 0] * ox + T[j, 1, 1] * oy + T[j, 1, 2] * oz + T[j, 1, 3]
    out[i, 2] = T[j, 2, 0] * ox + T[j, 2, 1] * oy + T[j, 2, 2] * oz + T[j, 2, 3]


def frames_table(placements, axes, parents, kinds, index) -> np.ndarray:
    """The joint table ``frames`` (J, 18) (see the module docstring) from each joint's placement (4x4), unit
    axis, parent, kind ("universe", "revolute" or "prismatic") and q index."""
    frames = np.zeros((len(placements), 18))
    for j in range(len(placements)):
        frames[j, :12] = placements[j][:3, :4].reshape(-1)
        frames[j, 12:15] = axes[j]
        frames[j, 15:] = (max(parents[j], 0), _KIND_CODES[kinds[j]], max(index[j], 0))
    return frames


def joint_table(robot):
    """The robot's joint table (nj, 18), or None when some joint is not a revolute or prismatic joint of one
    coordinate (then its kinematic state comes from pinocchio, ``Robot.kinematics``)."""
    model = robot.model
    if model.nq != model.nv:
        return None
    kinds, axes = ["universe"], [np.zeros(3)]
    try:
        for j in range(1, model.njoints):
            kind, axis = joint_motion(model.joints[j])
            kinds.append(kind)
            axes.append(axis)
    except Exception:  # a joint of another kind: its motion subspace is not one column
        return None
    placements = [np.array(model.jointPlacements[j].homogeneous) for j in range(model.njoints)]
    parents = [int(model.parents[j]) for j in range(model.njoints)]
    index = [int(model.joints[j].idx_q) for j in range(model.njoints)]
    return np.ascontiguousarray(frames_table(placements, axes, parents, kinds, index))
