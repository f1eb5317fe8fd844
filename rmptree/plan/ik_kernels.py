"""Inverse kinematics for many seeds at once, compiled: damped least squares on a frame's pose.

For each seed q, repeated until the pose is within the tolerances (or ``iterations`` run out):

    e = [p* − p(q);  w · ½ Σₐ aₐ(q) × tₐ]            (position [m]; orientation, for each axis a held)
    J = [J_v;  w · J_ω]                               (the frame's geometric Jacobian, world frame)
    Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e,  scaled to ‖Δq‖∞ ≤ ``max_step`` rad,  q ← clip(q + Δq, lower, upper)

with aₐ = R(q) eₐ the frame's axis a and tₐ its target (unit vectors). For a full pose (three axes) the
orientation error is the usual ½ Σ n × n* of a rotation, for one axis it turns that axis alone; w [m/rad]
weighs a radian against a metre. λ damps the step near singularities (Nakamura & Hanafusa's damped least
squares); the joint limits are kept by clipping, as TRAC-IK's KDL solver does. The kinematics are
:mod:`rmptree.joints`' (the joint table of revolute and prismatic joints), so a seed costs a few µs per
iteration.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..joints import joint_frames


@njit(cache=True)
def _chain(frames, joint):
    """The joints from ``joint`` up to the root (joint ``joint`` first; the universe left out)."""
    out = np.empty(frames.shape[0], dtype=np.int64)
    n = 0
    j = joint
    while j > 0:
        out[n] = j
        n += 1
        j = int(frames[j, 15])
    return out[:n]


@njit(cache=True)
def _solve6(A, b, x):
    """x ← A⁻¹ b for A (6, 6) symmetric positive definite (Cholesky, in place of A)."""
    n = 6
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        d = math.sqrt(max(s, 1e-300))
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):  # L y = b
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ x = y
        s = x[i]
        for k in range(i + 1, n):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]


@njit(cache=True)
def _pose(T, joint, offset, R, p):
    """R (3, 3), p (3,) ← the frame's pose: its joint's pose times ``offset`` (3, 4), the frame in the joint."""
    for r in range(3):
        for c in range(3):
            R[r, c] = (
                T[joint, r, 0] * offset[0, c] + T[joint, r, 1] * offset[1, c] + T[joint, r, 2] * offset[2, c]
            )
        p[r] = (
            T[joint, r, 0] * offset[0, 3]
            + T[joint, r, 1] * offset[1, 3]
            + T[joint, r, 2] * offset[2, 3]
            + T[joint, r, 3]
        )


@njit(cache=True)
def _error(R, p, goal, axes, weight, e):
    """e (6,) ← the pose error (module docstring); returns (position error [m], largest axis angle [rad])."""
    for r in range(3):
        e[r] = goal[r] - p[r]
        e[3 + r] = 0.0
    worst = 0.0
    for a in range(axes.shape[0]):
        k = int(axes[a, 0])
        c0, c1, c2 = R[0, k], R[1, k], R[2, k]
        t0, t1, t2 = axes[a, 1], axes[a, 2], axes[a, 3]
        e[3] += 0.5 * weight * (c1 * t2 - c2 * t1)
        e[4] += 0.5 * weight * (c2 * t0 - c0 * t2)
        e[5] += 0.5 * weight * (c0 * t1 - c1 * t0)
        worst = max(worst, math.acos(max(-1.0, min(1.0, c0 * t0 + c1 * t1 + c2 * t2))))
    return math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), worst


@njit(cache=True)
def solve(Q, frames, joint, offset, goal, axes, lower, upper, params, out, errors):
    """Damped least squares from each seed Q (B, dof) (module docstring): out (B, dof) ← the configurations
    reached, errors (B, 3) ← [position error m, largest axis angle rad, iterations]. ``offset`` (3, 4) the
    frame in its ``joint``'s frame, ``goal`` (3,) m, ``axes`` (A, 4) [axis index, target (3)], ``params``
    [tolerance m, angle tolerance rad, iterations, λ, max_step rad, w m/rad]."""
    tol, ang_tol, iterations, lam, max_step, weight = (
        params[0],
        params[1],
        int(params[2]),
        params[3],
        params[4],
        params[5],
    )
    B, dof = Q.shape
    chain = _chain(frames, joint)
    T = np.empty((frames.shape[0], 3, 4))
    R, p = np.empty((3, 3)), np.empty(3)
    J = np.zeros((6, dof))
    A, e, y = np.empty((6, 6)), np.empty(6), np.empty(6)
    q = np.empty(dof)
    for b in range(B):
        for k in range(dof):
            q[k] = min(max(Q[b, k], lower[k]), upper[k])
        it = 0
        while True:
            joint_frames(q, frames, T)
            _pose(T, joint, offset, R, p)
            err, ang = _error(R, p, goal, axes, weight, e)
            if (err <= tol and ang <= ang_tol) or it >= iterations:
                break
            it += 1
            for r in range(6):
                for k in range(dof):
                    J[r, k] = 0.0
            for c in range(chain.shape[0]):
                j = chain[c]
                kind, k = int(frames[j, 16]), int(frames[j, 17])
                if kind == 0:
                    continue
                a0, a1, a2 = frames[j, 12], frames[j, 13], frames[j, 14]
                u0 = T[j, 0, 0] * a0 + T[j, 0, 1] * a1 + T[j, 0, 2] * a2
                u1 = T[j, 1, 0] * a0 + T[j, 1, 1] * a1 + T[j, 1, 2] * a2
                u2 = T[j, 2, 0] * a0 + T[j, 2, 1] * a1 + T[j, 2, 2] * a2
                if kind == 1:  # revolute: [u × (p − p_j); w u]
                    d0, d1, d2 = p[0] - T[j, 0, 3], p[1] - T[j, 1, 3], p[2] - T[j, 2, 3]
                    J[0, k], J[1, k], J[2, k] = u1 * d2 - u2 * d1, u2 * d0 - u0 * d2, u0 * d1 - u1 * d0
                    if axes.shape[0]:
                        J[3, k], J[4, k], J[5, k] = weight * u0, weight * u1, weight * u2
                else:  # prismatic: [u; 0]
                    J[0, k], J[1, k], J[2, k] = u0, u1, u2
            for r in range(6):  # A = J Jᵀ + λ² I
                for c in range(r + 1):
                    s = 0.0
                    for k in range(dof):
                        s += J[r, k] * J[c, k]
                    A[r, c] = s
                    A[c, r] = s
                A[r, r] += lam * lam
            _solve6(A, e, y)
            biggest = 0.0
            for k in range(dof):
                s = 0.0
                for r in range(6):
                    s += J[r, k] * y[r]
                out[b, k] = s  # Δq, scaled below
                biggest = max(biggest, abs(s))
            scale = 1.0 if biggest <= max_step else max_step / biggest
            for k in range(dof):
                q[k] = min(max(q[k] + scale * out[b, k], lower[k]), upper[k])
        for k in range(dof):
            out[b, k] = q[k]
        errors[b, 0], errors[b, 1], errors[b, 2] = err, ang, it
