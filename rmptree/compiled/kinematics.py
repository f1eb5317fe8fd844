"""The robot's kinematic state computed in a kernel, for many states at once (``Tree.resolve_many``): the
joint poses by forward kinematics over the joint table of :mod:`rmptree.joints` (revolute and prismatic
joints), the world Jacobian J (6, dof) and its time variation J̇, then the state's stacked terms by
:func:`rmptree.robot.state_terms`, as ``Robot.kinematics`` has them from pinocchio (a test ties the two to
1e-12).

Joint j moves about (or along) its world axis u_j = R_j a_j through its origin p_j; with pinocchio's WORLD
convention (velocities of the point at the world origin) its column is [p_j × u_j; u_j] (revolute) or
[u_j; 0] (prismatic). With V_j = [v0; W] the spatial velocity of link j (the sum of its supporting columns
times q̇), a column S moves with its link, Ṡ = V_j × S: for a revolute joint [v0 × u + W × (p × u); W × u],
for a prismatic one [W × u; 0].
"""

from __future__ import annotations

import numpy as np

from .._jit import In1, In2, Out2, Out3, i8, kernel
from ..joints import joint_frames
from ..robot import state_terms


@kernel(i8(In1, In1, In2, In2, Out3, Out2, Out2, Out2, Out3, Out3))
def robot_state(q, qd, frames, support, T, J, dJ, sums, BcV, K):
    """Joint poses ``T`` (nj, 4, 4), J and J̇ (6, dof), and the stacked terms (``sums``, ``BcV``, ``K``) at
    (q, q̇) from the joint table ``frames`` (nj, 18) and the joints' ``support`` (nj, dof). Returns nj."""
    nj, dof = support.shape
    T3 = np.empty((nj, 3, 4))
    joint_frames(q, frames, T3)
    for j in range(nj):
        for r in range(3):
            for c in range(4):
                T[j, r, c] = T3[j, r, c]
        T[j, 3, 0], T[j, 3, 1], T[j, 3, 2], T[j, 3, 3] = 0.0, 0.0, 0.0, 1.0
    J[:, :] = 0.0
    dJ[:, :] = 0.0
    V = np.zeros((nj, 6))
    for j in range(1, nj):
        parent, kind, k = int(frames[j, 15]), int(frames[j, 16]), int(frames[j, 17])
        for c in range(6):
            V[j, c] = V[parent, c]
        if kind == 0:
            continue
        a0, a1, a2 = frames[j, 12], frames[j, 13], frames[j, 14]
        u0 = T[j, 0, 0] * a0 + T[j, 0, 1] * a1 + T[j, 0, 2] * a2
        u1 = T[j, 1, 0] * a0 + T[j, 1, 1] * a1 + T[j, 1, 2] * a2
        u2 = T[j, 2, 0] * a0 + T[j, 2, 1] * a1 + T[j, 2, 2] * a2
        if kind == 1:  # revolute: [p × u; u]
            p0, p1, p2 = T[j, 0, 3], T[j, 1, 3], T[j, 2, 3]
            J[0, k], J[1, k], J[2, k] = p1 * u2 - p2 * u1, p2 * u0 - p0 * u2, p0 * u1 - p1 * u0
            J[3, k], J[4, k], J[5, k] = u0, u1, u2
        else:  # prismatic: [u; 0]
            J[0, k], J[1, k], J[2, k] = u0, u1, u2
        for c in range(6):
            V[j, c] += J[c, k] * qd[k]
        v0, v1, v2, w0, w1, w2 = V[j, 0], V[j, 1], V[j, 2], V[j, 3], V[j, 4], V[j, 5]
        # Ṡ = V × S = [ω × s_v + v × s_ω; ω × s_ω] (the spatial cross product)
        s0, s1, s2, o0, o1, o2 = J[0, k], J[1, k], J[2, k], J[3, k], J[4, k], J[5, k]
        dJ[0, k] = w1 * s2 - w2 * s1 + v1 * o2 - v2 * o1
        dJ[1, k] = w2 * s0 - w0 * s2 + v2 * o0 - v0 * o2
        dJ[2, k] = w0 * s1 - w1 * s0 + v0 * o1 - v1 * o0
        dJ[3, k] = w1 * o2 - w2 * o1
        dJ[4, k] = w2 * o0 - w0 * o2
        dJ[5, k] = w0 * o1 - w1 * o0
    state_terms(J, dJ, support, qd, sums, BcV, K)
    return nj
