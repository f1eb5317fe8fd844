"""The limit-aware resolve's QP, solved exactly by a compiled primal active-set method:

    x = argmin ½(x − x*)ᵀ M (x − x*)  subject to  l ≤ x ≤ u       (M symmetric positive definite, n small)

(Nocedal & Wright, *Numerical Optimization*, Alg. 16.3, specialised to bounds). From x = clip(x*, l, u), the
bounds it clipped at form the working set W; each iteration minimises over the free coordinates F with W
held, M_FF p_F = −g_F (g = M(x − x*), by :func:`cholesky_solve`, at most n × n), steps as far along p as the box allows
(adding the bound it meets to W), and at a minimiser of the subspace reads the multipliers: a coordinate on
its upper bound needs gᵢ ≤ 0, on its lower one gᵢ ≥ 0; the one violating most leaves W. For a strictly
convex QP this ends in finitely many iterations at the unique minimiser (the KKT conditions hold exactly, up
to rounding); a coordinate with l = u stays fixed. For 7 joints it takes 1-3 iterations, a fraction of a call
of DAQP, which remains the fallback (should the iteration cap be reached) and the tests' reference.
"""

from __future__ import annotations

import math

import numpy as np
from numba import types

from ._jit import In1, In2, Out1, i8, kernel
from .errors import ShapeError

TOLERANCE = 1e-12  # relative: a multiplier counts as violated beyond this times the gradient's scale


@kernel(types.boolean(In2, In1, Out1), inline=True)
def cholesky_solve(M, f, x):
    """x = M⁻¹f by Cholesky, M symmetric (n, n) (False, x unwritten, if M is not positive definite)."""
    n = f.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            t = M[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    for i in range(n):
        t = f[i]
        for k in range(i):
            t -= L[i, k] * x[k]
        x[i] = t / L[i, i]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, n):
            t -= L[k, i] * x[k]
        x[i] = t / L[i, i]
    return True


@kernel(i8(In2, In1, In1, In1, Out1, Out1))
def solve_box_qp(M, star, lower, upper, x, sides):
    """The minimiser into ``x`` (n,) and each coordinate's bound into ``sides`` (n,): +1 on its upper bound,
    −1 on its lower, 0 free; returns the iterations taken, or −1 if the cap (10n + 10) was reached."""
    n = star.shape[0]
    scale = 0.0
    for i in range(n):
        fixed = lower[i] >= upper[i]
        if star[i] > upper[i] or (fixed and star[i] >= upper[i]):
            x[i], sides[i] = upper[i], 1.0
        elif star[i] < lower[i] or fixed:
            x[i], sides[i] = lower[i], -1.0
        else:
            x[i], sides[i] = star[i], 0.0
        for j in range(n):
            scale = max(scale, abs(M[i, j]))
    g = np.empty(n)
    free = np.empty(n, dtype=np.int64)
    minimiser = False  # x minimises over the free coordinates (after a full step)
    for it in range(10 * n + 10):
        size = 0.0
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += M[i, j] * (x[j] - star[j])
            g[i] = acc
            size = max(size, abs(x[i]) + abs(star[i]))
        if minimiser:
            worst, release = TOLERANCE * scale * (size + 1e-300), -1
            for i in range(n):
                if sides[i] != 0.0 and lower[i] < upper[i] and sides[i] * g[i] > worst:
                    worst, release = sides[i] * g[i], i
            if release < 0:
                return it
            sides[release] = 0.0
        k = 0
        for i in range(n):
            if sides[i] == 0.0:
                free[k] = i
                k += 1
        if k == 0:  # every coordinate on a bound: a minimiser over no free coordinates
            minimiser = True
            continue
        A, b, p = np.empty((k, k)), np.empty(k), np.empty(k)
        for a in range(k):
            b[a] = -g[free[a]]
            for c in range(k):
                A[a, c] = M[free[a], free[c]]
        if not cholesky_solve(A, b, p):  # M_FF of a positive definite M: only round-off can refuse it
            return -1
        alpha, block = 1.0, -1
        for a in range(k):
            i = free[a]
            if p[a] > 0.0 and x[i] + p[a] > upper[i]:
                t = (upper[i] - x[i]) / p[a]
                if t < alpha:
                    alpha, block = t, a
            elif p[a] < 0.0 and x[i] + p[a] < lower[i]:
                t = (lower[i] - x[i]) / p[a]
                if t < alpha:
                    alpha, block = t, a
        for a in range(k):
            x[free[a]] += alpha * p[a]
        if block >= 0:  # the bound met joins the working set
            i = free[block]
            if p[block] > 0.0:
                x[i], sides[i] = upper[i], 1.0
            else:
                x[i], sides[i] = lower[i], -1.0
        minimiser = block < 0
    return -1


def box_qp(M: np.ndarray, star: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    """(x, sides, iterations) of :func:`solve_box_qp` for float arrays M (n, n), x*, l, u (n,) (shapes
    checked here: the kernel does not check bounds); iterations −1: not converged within the cap."""
    n = star.shape[0]
    if M.shape != (n, n) or lower.shape != (n,) or upper.shape != (n,):
        raise ShapeError(
            f"box_qp: M {M.shape}, x* {star.shape}, l {lower.shape}, u {upper.shape} do not agree"
        )
    x, sides = np.empty(n), np.empty(n)
    return x, sides, solve_box_qp(M, star, lower, upper, x, sides)
