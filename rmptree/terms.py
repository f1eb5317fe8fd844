"""Metric terms: a metric and a force in one node's space, and how they travel up an edge of the tree.

What a leaf gives and what a node sums is a pair (M, f): the metric M (m × m, symmetric PSD) and the force f
(m,) (in the first-order pass, the gradient ∇ψ in place of f). A term has one of two forms, whichever costs
least:

- :class:`Dense`: M is an m × m matrix;
- :class:`Diagonal`: M is diagonal and kept as its diagonal (m,) (an elementwise leaf on many distances,
  a posture target, a velocity cap): it is pulled back as Jᵀ(d·J) without forming the m × m matrix.

The pullback through an edge x_child = φ(x) with Jacobian J and curvature term J̇ẋ is (seed Eq. 10-11 and
RMPflow's pullback):

    M_parent = JᵀMJ,    f_parent = Jᵀ(f − M J̇ẋ)       (first order: ∇ψ_parent = Jᵀ∇ψ)

An :class:`Edge` says what J is: the identity (the term goes up unchanged), rows of ±1 at one column each
(:class:`SignedRows`: a diagonal goes up as sums per column, still diagonal), or a general Jacobian. Terms add
with :meth:`Term.add`: a diagonal into a matrix goes on its diagonal; two diagonals stay diagonal.

A term ``owned`` by the evaluation (its arrays were made for it, not handed over by a leaf or a map, which may
keep them) is added to in place, so a node's sum allocates at most once.
"""

from __future__ import annotations

import numpy as np

from ._jit import In1, In2, Out1, Out2, f8, i8, kernel


def add_to_diagonal(A: np.ndarray, d: np.ndarray) -> None:
    """A += diag(d) in place, for a square A (n, n) and d (n,)."""
    A.reshape(-1)[:: A.shape[0] + 1] += d


def diagonal_matrix(d: np.ndarray) -> np.ndarray:
    """The square matrix diag(d) (np.diag's Python wrapper costs 3x this)."""
    n = d.shape[0]
    M = np.zeros((n, n))
    M.reshape(-1)[:: n + 1] = d
    return M


class Term:
    """(M, f) in one node's space; ``owned``: the arrays belong to this evaluation (safe to add into)."""

    __slots__ = ("metric", "force", "owned")

    def __init__(self, metric: np.ndarray, force: np.ndarray, owned: bool = False):
        self.metric, self.force, self.owned = metric, force, owned

    def matrix(self) -> np.ndarray:
        """M as an m × m matrix."""
        raise NotImplementedError

    def pull(self, J: np.ndarray, curvature: np.ndarray | None) -> Term:
        """(JᵀMJ, Jᵀ(f − M·curvature)) through a Jacobian J (m, n); ``curvature`` J̇ẋ, or None (a linear map,
        or the first-order pass)."""
        raise NotImplementedError

    def pull_rows(self, rows: SignedRows, J: np.ndarray) -> Term:
        """The pullback through ±1 rows (``rows``; J is the same Jacobian as a matrix)."""
        return self.pull(J, None)

    def add(self, other: Term) -> Term:
        """self + other: in place into whichever side is owned, else a new owned term."""
        raise NotImplementedError

    def _add_alike(self, other: Term) -> Term:
        """self + other of the same form (their metrics add elementwise)."""
        if self.owned:
            self.metric += other.metric
            self.force += other.force
            return self
        if other.owned:
            other.metric += self.metric
            other.force += self.force
            return other
        return type(self)(self.metric + other.metric, self.force + other.force, True)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(m={self.force.shape[0]}{', owned' if self.owned else ''})"


class Dense(Term):
    """M an m × m matrix."""

    __slots__ = ()

    def matrix(self) -> np.ndarray:
        return self.metric

    def pull(self, J, curvature):
        n = J.shape[1]
        M, f = np.empty((n, n)), np.empty(n)
        pull_dense(J, self.metric, self.force, _NONE if curvature is None else curvature, M, f)
        return Dense(M, f, True)

    def add(self, other):
        if type(other) is Dense:
            return self._add_alike(other)
        if self.owned:  # a diagonal onto this matrix
            M = self.metric
            M.reshape(-1)[:: M.shape[0] + 1] += other.metric
            self.force += other.force
            return self
        if other.owned:
            other.force += self.force
            force = other.force
        else:
            force = self.force + other.force
        M = self.metric.copy()
        add_to_diagonal(M, other.metric)
        return Dense(M, force, True)


class Diagonal(Term):
    """M diagonal, kept as its diagonal d (m,)."""

    __slots__ = ()

    def matrix(self) -> np.ndarray:
        return diagonal_matrix(self.metric)

    def pull(self, J, curvature):
        n = J.shape[1]
        M, f = np.empty((n, n)), np.empty(n)  # Jᵀ(d·J): never the m × m matrix
        pull_diagonal(J, self.metric, self.force, _NONE if curvature is None else curvature, M, f)
        return Dense(M, f, True)

    def pull_rows(self, rows, J):
        # Row k has ±1 at column c_k: JᵀdJ = diag(Σ_{k: c_k = j} d_k), Jᵀf = Σ_{k: c_k = j} ±f_k, still diagonal.
        d, f = self.metric, self.force
        if rows.halves:  # [I; −I]: the first n rows add, the last n subtract
            n = rows.n
            return Diagonal(d[:n] + d[n:], f[:n] - f[n:], True)
        metric = np.bincount(rows.columns, weights=d, minlength=rows.n)
        return Diagonal(metric, np.bincount(rows.columns, weights=rows.signs * f, minlength=rows.n), True)

    def add(self, other):
        if type(other) is Diagonal:
            return self._add_alike(other)
        return other.add(self)  # a matrix plus this diagonal


_NONE = np.zeros(0)  # no curvature term (a linear map, or the first-order pass)


@kernel(i8(In2, In2, In1, In1, Out2, Out1), fast=True)
def pull_dense(J, M, f, curvature, out_M, out_f):
    """out_M = JᵀMJ, out_f = Jᵀ(f − M·J̇ẋ) for J (m, n), M (m, m) symmetric, ``curvature`` J̇ẋ (m,) or (0,):
    none. Returns n."""
    m, n = J.shape
    g = np.empty(m)
    MJ = np.empty((m, n))
    for a in range(m):
        g[a] = f[a]
        if curvature.shape[0]:
            for b in range(m):
                g[a] -= M[a, b] * curvature[b]
        for k in range(n):
            acc = 0.0
            for b in range(m):
                acc += M[a, b] * J[b, k]
            MJ[a, k] = acc
    for k in range(n):
        acc = 0.0
        for a in range(m):
            acc += J[a, k] * g[a]
        out_f[k] = acc
        for c in range(k, n):
            acc = 0.0
            for a in range(m):
                acc += J[a, k] * MJ[a, c]
            out_M[k, c] = acc
            out_M[c, k] = acc
    return n


@kernel(f8(In1, In1), inline=True)
def dot4(x, y):
    """Σ xᵢyᵢ with four partial sums (independent chains the processor overlaps; a single running sum waits
    on each add, and the compiler may not reorder it)."""
    m = x.shape[0]
    s0 = s1 = s2 = s3 = 0.0
    a = 0
    while a + 4 <= m:
        s0 += x[a] * y[a]
        s1 += x[a + 1] * y[a + 1]
        s2 += x[a + 2] * y[a + 2]
        s3 += x[a + 3] * y[a + 3]
        a += 4
    while a < m:
        s0 += x[a] * y[a]
        a += 1
    return (s0 + s1) + (s2 + s3)


@kernel(i8(In2, In1, In1, In1, Out2, Out1), fast=True)
def pull_diagonal(J, d, f, curvature, out_M, out_f):
    """out_M = Jᵀ diag(d) J, out_f = Jᵀ(f − d ⊙ J̇ẋ) for J (m, n), ``curvature`` J̇ẋ (m,) or (0,): none.
    Many rows (a node of obstacle pairs) go column by column: each entry a dot product over the rows
    (:func:`dot4`). Returns n."""
    m, n = J.shape
    curving = curvature.shape[0] > 0
    if m > 32:
        Jt, Wt = np.empty((n, m)), np.empty((n, m))  # Jᵀ and (dJ)ᵀ, rows contiguous
        g = np.empty(m)
        for a in range(m):
            g[a] = f[a] - d[a] * curvature[a] if curving else f[a]
            for k in range(n):
                Jt[k, a] = J[a, k]
                Wt[k, a] = d[a] * J[a, k]
        for k in range(n):
            out_f[k] = dot4(Jt[k], g)
            for c in range(k, n):
                out_M[k, c] = out_M[c, k] = dot4(Wt[k], Jt[c])
        return n
    for k in range(n):
        out_f[k] = 0.0
        for c in range(k, n):
            out_M[k, c] = 0.0
    for a in range(m):
        da = d[a]
        ga = f[a] - da * curvature[a] if curving else f[a]
        for k in range(n):
            jk = J[a, k]
            out_f[k] += jk * ga
            djk = da * jk
            for c in range(k, n):
                out_M[k, c] += djk * J[a, c]
    for k in range(n):
        for c in range(k + 1, n):
            out_M[c, k] = out_M[k, c]
    return n


class Edge:
    """How a map's Jacobian acts in the pullback; made once per node by the plan (:func:`edge_of`)."""

    __slots__ = ()

    def pull(self, term: Term, J: np.ndarray, curvature: np.ndarray | None) -> Term:
        raise NotImplementedError


class IdentityEdge(Edge):
    """J = I (Identity, Affine(I, b)): the term goes up unchanged (such a map is linear: no curvature)."""

    __slots__ = ()

    def pull(self, term, J, curvature):
        return term


class JacobianEdge(Edge):
    """A general Jacobian; ``linear`` maps (J̇ẋ ≡ 0) skip the curvature term."""

    __slots__ = ("linear",)

    def __init__(self, linear: bool):
        self.linear = linear

    def pull(self, term, J, curvature):
        return term.pull(J, None if self.linear else curvature)


class SignedRows(Edge):
    """A linear map whose Jacobian rows are each ±1 at one column (a selection, joint-limit gaps):
    ``columns`` (m,), ``signs`` (m,) on a parent of dimension ``n``; ``halves`` when the rows are exactly
    [I; −I]."""

    __slots__ = ("columns", "signs", "n", "halves")

    def __init__(self, columns: np.ndarray, signs: np.ndarray, n: int):
        self.columns, self.signs, self.n = columns, signs, n
        self.halves = (
            len(columns) == 2 * n
            and np.array_equal(columns, np.tile(np.arange(n), 2))
            and np.array_equal(signs, np.repeat([1, -1], n))
        )

    def pull(self, term, J, curvature):
        return term.pull_rows(self, J)


IDENTITY = IdentityEdge()


def edge_of(map_, parent_dim: int) -> Edge:
    """The edge for a map on a parent of dimension ``parent_dim``, from the map's declared fast paths."""
    if map_.identity_jacobian:
        return IDENTITY
    if map_.is_linear and map_.signed_rows is not None:
        return SignedRows(*map_.signed_rows, parent_dim)
    return JacobianEdge(map_.is_linear)
