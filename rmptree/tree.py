"""The task tree: a root configuration space, maps as edges, leaves on nodes, and its two solvers.

One evaluation is a pushforward (positions and velocities down every edge) followed by a pullback (metrics
and forces, or gradients, up every edge), seed Eq. 10-11:

    A = Σᵢ Jᵢᵀ (Aᵢ + Σⱼ Jᵢⱼᵀ Bᵢⱼ Jᵢⱼ) Jᵢ + C

Every node sums its own leaves' terms and its children's pulled-back terms; each map is evaluated once.
"""

from __future__ import annotations

import math

import numpy as np

from . import linalg
from ._batch import BatchNode, signature
from .errors import NonFiniteError, NoPotentialError, RmpTreeError, ShapeError
from .leaves.base import Leaf, Silent
from .maps.base import Map
from .results import LeafTerm, NaturalGradient, Resolved

try:  # LAPACK's dposv factors and solves in one call: 1 µs against 7 µs for numpy's cholesky + solve.
    from scipy.linalg.lapack import dpocon as _dpocon
    from scipy.linalg.lapack import dposv as _dposv
except ImportError:  # pragma: no cover - scipy is a dependency; keep working without it
    _dposv = None


def _solve_metric(
    M: np.ndarray, f: np.ndarray, rcond: float, damping: float, floor: float = 0.0
) -> tuple[np.ndarray, bool, str]:
    """x = M⁻¹f by Cholesky when M is safely positive definite, else the damped or pseudoinverse solve.

    "Safely" means that the reciprocal condition number rcond₁ = 1/(‖M‖₁‖M⁻¹‖₁) exceeds ``rcond``: a
    singular PSD metric often factors with round-off pivots, and solving with it would blow the result up.
    ‖M‖₁ ≤ a = n·max(diag M) for a PSD M. With ``floor`` λ ≤ λ_min(M) (a diagonal on the root under PSD
    pullbacks), ‖M⁻¹‖₁ ≤ √n/λ gives rcond₁ ≥ λ/(√n·a), which settles it without LAPACK's estimate (dpocon,
    from the Cholesky factor, ~4 µs in a control loop). Returns (x, singular, method).
    """
    if _dposv is not None:
        c, x, info = _dposv(M, f)
        if info == 0:
            anorm = M.shape[0] * max(M.diagonal().tolist())
            certified = floor > 0.0 and floor > rcond * math.sqrt(M.shape[0]) * anorm
            ok = certified or _dpocon(c, anorm)[0] > rcond
        else:
            ok = False
    else:
        try:
            ok = np.linalg.cholesky(M).diagonal().min() ** 2 > rcond * M.diagonal().max()
            x = np.linalg.solve(M, f) if ok else None
        except np.linalg.LinAlgError:
            ok = False
    if ok:
        return x, False, "cholesky"
    if not (np.isfinite(M).all() and np.isfinite(f).all()):
        return np.full_like(f, np.nan), True, "pinv"  # the caller's diagnosis names the culprit
    scale = float(np.abs(M).max())
    if 0.0 < scale < 1e-100 or scale > 1e100:  # M⁻¹f is scale-free: a tiny or huge metric, solved at scale 1
        M, f = M / scale, f / scale
    if damping > 0.0:
        return linalg.damped_solve(M, f, damping), True, "damped"
    return linalg.pinv(M, rcond) @ f, True, "pinv"


_EMPTY = np.zeros(0)  # a leaf's metric (as a diagonal) and force on a node with no coordinates
_EMPTY.flags.writeable = False


def _space(dim: int | None) -> str:
    return "R^K (varies)" if dim is None else f"R^{dim}"


def _add(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A + B for metrics given as matrices or as diagonals (1-D), without densifying two diagonals."""
    if A.ndim == B.ndim:
        return A + B
    if A.ndim == 1:
        A, B = B, A
    out = A.copy()
    out.reshape(-1)[:: out.shape[0] + 1] += B
    return out


def _accumulate(Ms: list, fs: list, own: list, i: int, M: np.ndarray, f: np.ndarray, fresh: bool) -> None:
    """Ms[i] += M, fs[i] += f, for metrics given as matrices or diagonals; in place into whichever side is this
    evaluation's own array (``own[i]``, ``fresh``), so that a node's sum allocates at most once."""
    A = Ms[i]
    if own[i]:
        if A.ndim == M.ndim:
            A += M
        elif A.ndim == 2:
            A.reshape(-1)[:: A.shape[0] + 1] += M
        elif fresh:
            M.reshape(-1)[:: M.shape[0] + 1] += A
            Ms[i] = M
        else:
            Ms[i] = _add(A, M)
        fs[i] += f
        return
    if fresh:
        if A.ndim == M.ndim:
            M += A
        elif M.ndim == 2:
            M.reshape(-1)[:: M.shape[0] + 1] += A
        else:
            M = _add(A, M)
        f += fs[i]
        Ms[i], fs[i] = M, f
    else:
        Ms[i], fs[i] = _add(A, M), fs[i] + f
    own[i] = True


def _diag(d: np.ndarray) -> np.ndarray:
    """The square matrix of a diagonal (np.diag's Python wrapper costs 3x this)."""
    n = d.shape[0]
    M = np.zeros((n, n))
    M.reshape(-1)[:: n + 1] = d
    return M


def _sum(x: np.ndarray) -> float:
    """Σx, a NaN/inf detector (inf − inf is NaN too): Python's sum of a short list beats a numpy call."""
    return sum(x.tolist()) if x.shape[0] <= 64 else float(x.sum())


def _check_finite(x: np.ndarray, name: str) -> None:
    if not np.isfinite(x).all():
        raise NonFiniteError(f"the state given to the tree is not finite: {name}={x}")


class TreeError(RmpTreeError, TypeError):
    """Something that is neither a map nor a leaf was added to a node."""


class Node:
    """A space of the tree: the root Rⁿ, or the codomain Rᵐ of the map from its parent.

    ``node.add(map)`` returns the new child node; ``node.add(leaf)`` attaches the leaf and returns it.
    """

    __slots__ = ("tree", "parent", "map", "dim", "name", "children", "leaves", "_declared")

    def __init__(self, tree: Tree, parent: Node | None, map_: Map | None, dim: int, name: str):
        self.tree, self.parent, self.map, self.dim, self.name = tree, parent, map_, dim, name
        self.children: list[Node] = []
        self.leaves: list[Leaf] = []
        self._declared: list[
            Node | Leaf
        ] = []  # children and leaves in the order they were added, for printing

    def add(self, item, name: str | None = None):
        """Add a child map (returns the child node) or a leaf (returns the leaf)."""
        if isinstance(item, Map):
            if self.dim is None:
                raise TreeError(
                    f"cannot add {item!r} under node '{self.path}': its dimension varies per evaluation "
                    "(active pairs), so only elementwise leaves can sit on it"
                )
            try:
                dim = item.output_dim_for(self.dim)
            except ShapeError as exc:
                raise ShapeError(
                    f"cannot add {item!r} under node '{self.path}' (R^{self.dim}): {exc}"
                ) from exc
            child = Node(self.tree, self, item, None if dim is None else int(dim), name or item._label())
            self.children.append(child)
            self._declared.append(child)
            self.tree._changed()
            return child
        if isinstance(item, Leaf):
            if self.dim is None and item.dim is not None:
                raise ShapeError(
                    f"cannot add {item!r} to node '{self.path}': the node's dimension varies per evaluation, "
                    f"and the leaf needs exactly {item.dim}"
                )
            try:
                item.check_dim(self.dim)
            except ShapeError as exc:
                raise ShapeError(f"cannot add {item!r} to node '{self.path}' (R^{self.dim}): {exc}") from exc
            if name is not None:
                item.name = name
            self.leaves.append(item)
            self._declared.append(item)
            self.tree._changed()
            return item
        raise TreeError(
            f"node '{self.path}': can add a rmptree Map or Leaf, got {type(item).__name__} {item!r}"
        )

    @property
    def path(self) -> str:
        return self.tree._paths().get(id(self), self.name)

    def __repr__(self) -> str:
        return f"Node('{self.path}', {_space(self.dim)}, {len(self.children)} children, {len(self.leaves)} leaves)"


class _Plan:
    """The tree flattened for evaluation: nodes in pre-order (parents first) and their leaves."""

    def __init__(self, tree: Tree):
        self.nodes: list[Node] = []
        stack = [tree.root]
        while stack:
            node = stack.pop()
            self.nodes.append(node)
            stack.extend(reversed(node.children))
        index = {id(n): i for i, n in enumerate(self.nodes)}
        self.parent = [index[id(n.parent)] if n.parent is not None else -1 for n in self.nodes]
        self.maps = [n.map for n in self.nodes]
        # Maps whose Jacobian is the identity (Identity, Affine(I, b)) pass metrics and forces up unchanged.
        self.identity = [m is not None and m.identity_jacobian for m in self.maps]
        self.linear = [m is not None and m.is_linear for m in self.maps]
        # Maps that give their velocity ẏ = J ẋ (+ ∂y/∂t in a moving world) themselves: evaluate_with_rate.
        self.moving = [hasattr(m, "evaluate_with_rate") for m in self.maps]
        self.leaves = [(i, leaf) for i, n in enumerate(self.nodes) for leaf in n.leaves]
        # Nodes with no leaf anywhere below carry nothing up: skip them in both passes.
        alive = [bool(n.leaves) for n in self.nodes]
        for i in range(len(self.nodes) - 1, 0, -1):
            if alive[i]:
                alive[self.parent[i]] = True
        self.groups: list[tuple[int, BatchNode]] = []
        batched: set[int] = set()
        if tree.fuse:
            self._fuse(index, alive, batched)
        self.batch_slots = sum(g.size for _, g in self.groups)
        self.order = [i for i in range(1, len(self.nodes)) if alive[i] and i not in batched]
        self.own_leaves = [(pos, i, leaf) for pos, (i, leaf) in enumerate(self.leaves) if i not in batched]
        # The two passes' loops, unpacked: (node, parent, map, 0 | 1 identity | 2 moving) parents first, and
        # (node, parent, identity Jacobian, linear) children first.
        self.push = [
            (i, self.parent[i], self.maps[i], 2 if self.moving[i] else int(self.identity[i]))
            for i in self.order
        ]
        self.pull = [(i, self.parent[i], self.identity[i], self.linear[i]) for i in reversed(self.order)]
        # Linear maps whose Jacobian rows are ±1 at one column: (columns, signs, parent dimension, [I; −I]),
        # the last True when the rows are exactly [I; −I] (joint-limit gaps, every joint bounded both ways).
        self.signed = {}
        for i, m in enumerate(self.maps):
            if m is not None and m.is_linear and m.signed_rows is not None:
                n = self.nodes[self.parent[i]].dim
                self.signed[i] = (*m.signed_rows, n, _stacked_identities(*m.signed_rows, n))
        # Nodes of varying dimension (active pairs): at zero pairs their leaves are skipped.
        self.varying = {i for i, node in enumerate(self.nodes) if node.dim is None}
        self.paths = _unique_paths(tree.root)
        self.leaf_paths = []
        for i, leaf in self.leaves:
            base = self.paths[id(self.nodes[i])]
            self.leaf_paths.append(f"{base}/{leaf._label()}")
        self.leaf_paths = _dedupe(self.leaf_paths)
        self._path_index: dict[str, int] | None = None

    def path_index(self) -> dict[str, int]:
        """Node index by path (built at the first use)."""
        if self._path_index is None:
            self._path_index = {self.paths[id(n)]: i for i, n in enumerate(self.nodes)}
        return self._path_index

    def _fuse(self, index, alive, batched) -> None:
        """Group each node's isomorphic alive children (≥ 2 alike) into batches; see ``rmptree._batch``."""
        is_alive = lambda node: alive[index[id(node)]]  # noqa: E731
        leaf_pos, pos = {}, 0
        for n in self.nodes:
            for j in range(len(n.leaves)):
                leaf_pos[(id(n), j)] = pos
                pos += 1
        counter = [0]
        for node in self.nodes:
            if index[id(node)] in batched:
                continue
            alike: dict[object, list[Node]] = {}
            for child in node.children:
                if is_alive(child):
                    sig = signature(child, is_alive)
                    if sig is not None:
                        alike.setdefault(sig, []).append(child)
            for members in alike.values():
                if len(members) < 2:
                    continue
                group = BatchNode(members, index, leaf_pos, is_alive, counter)
                self.groups.append((index[id(node)], group))
                for b in group.nodes():
                    batched.update(b.index)


def _stacked_identities(cols: np.ndarray, signs: np.ndarray, n: int) -> bool:
    """Whether ±1 rows (column, sign) on a parent of dimension n are those of [I; −I]."""
    if len(cols) != 2 * n:
        return False
    return np.array_equal(cols, np.tile(np.arange(n), 2)) and np.array_equal(signs, np.repeat([1, -1], n))


def _dedupe(paths: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for p in paths:
        k = seen.get(p, 0)
        seen[p] = k + 1
        out.append(p if k == 0 else f"{p}#{k + 1}")
    return out


def _unique_paths(root: Node) -> dict[int, str]:
    paths = {id(root): root.name}
    stack = [root]
    while stack:
        node = stack.pop()
        names = _dedupe([c.name for c in node.children])
        for child, name in zip(node.children, names):
            paths[id(child)] = f"{paths[id(node)]}/{name}"
            stack.append(child)
    return paths


class Tree:
    """A task tree rooted at the configuration space Rⁿ.

    >>> tree = Tree(dim=2)
    >>> goal = tree.root.add(maps.Affine(np.eye(2), -g))      # x ↦ x − g
    >>> goal.add(leaves.GoalAttractor())
    >>> qdd = tree.resolve(q, qd).qdd

    ``rcond`` is the relative singular-value cut of the pseudoinverse used when the root metric is singular;
    with ``damping`` > 0 a damped solve (M + λI)⁻¹f is used instead. A leaf on the root is the seed's innate
    metric C. With ``fuse`` (the default) isomorphic sibling subtrees (many pairs, many spheres, each with the
    same kind of map and leaf) are evaluated as one batch; the results are the same, only faster.
    """

    def __init__(
        self, dim: int, *, name: str = "root", rcond: float = 1e-10, damping: float = 0.0, fuse: bool = True
    ):
        if not isinstance(dim, (int, np.integer)) or dim < 1:
            raise ShapeError(f"Tree(dim=...) must be a positive integer, got {dim!r}")
        self.dim = int(dim)
        self.root = Node(self, None, None, self.dim, name)
        self.rcond, self.damping = float(rcond), float(damping)
        self.fuse = bool(fuse)
        # ‖q̈‖ cap (rad/s² for a revolute root), None for none; resolve reports when it binds.
        self.max_acceleration: float | None = None
        self._plan: _Plan | None = None

    # --- structure --------------------------------------------------------------------------------------
    def _changed(self) -> None:
        self._plan = None

    def _compiled(self) -> _Plan:
        if self._plan is None:
            self._plan = _Plan(self)
        return self._plan

    def _paths(self) -> dict[int, str]:
        return self._compiled().paths

    def nodes(self) -> list[Node]:
        """All nodes, parents before children (the root first)."""
        return list(self._compiled().nodes)

    def leaves(self) -> dict[str, Leaf]:
        """All leaves by their path in the tree (``root/<node>/.../<leaf>``)."""
        plan = self._compiled()
        return {p: leaf for p, (_, leaf) in zip(plan.leaf_paths, plan.leaves)}

    def __str__(self) -> str:
        lines = [f"Tree(dim={self.dim})", f"{self.root.name}  R^{self.dim}"]

        def walk(node: Node, prefix: str) -> None:
            items = node._declared
            for k, item in enumerate(items):
                last = k == len(items) - 1
                branch, extend = ("└── ", "    ") if last else ("├── ", "│   ")
                if isinstance(item, Leaf):
                    lines.append(f"{prefix}{branch}{item!r}")
                else:
                    label = f"{item.name}: " if item.name != item.map._label() else ""
                    lines.append(f"{prefix}{branch}{label}{item.map!r} → {_space(item.dim)}")
                    walk(item, prefix + extend)

        walk(self.root, "")
        return "\n".join(lines)

    def __repr__(self) -> str:
        plan = self._compiled()
        return f"Tree(dim={self.dim}, nodes={len(plan.nodes)}, leaves={len(plan.leaves)})"

    # --- input ------------------------------------------------------------------------------------------
    def _state(self, value, name: str) -> np.ndarray:
        arr = value if type(value) is np.ndarray and value.dtype == np.float64 else np.asarray(value, float)
        if arr.shape != (self.dim,):
            raise ShapeError(f"{name}: expected shape ({self.dim},) for this tree's root, got {arr.shape}")
        return arr

    # --- second order -----------------------------------------------------------------------------------
    def resolve(self, q, qd) -> Resolved:
        """RMPflow's resolve at (q, q̇): M = Σ JᵀMᵢJ, f = Σ Jᵀ(fᵢ − MᵢJ̇ᵢq̇), q̈ = M⁺f."""
        q, qd = self._state(q, "q"), self._state(qd, "qd")
        if not math.isfinite(_sum(q) + _sum(qd)):  # one cheap test; the exact one only on failure
            _check_finite(q, "q"), _check_finite(qd, "qd")
        plan = self._compiled()
        rec = _Record(self, plan, q, qd, order=2)
        M, f = rec.root_metric, rec.root_force
        if M is None:
            raise RmpTreeError("the tree has no leaves: add at least one leaf before resolving")
        qdd, singular, method = _solve_metric(M, f, self.rcond, self.damping, rec.floor)
        if not math.isfinite(_sum(qdd)) and not np.isfinite(qdd).all():
            rec.diagnose()
        clamped = False
        if (
            self.max_acceleration is not None
        ):  # Lula's "max acceleration norm": scale q̈ down, keep its direction
            norm = math.sqrt(float(qdd @ qdd))
            if norm > self.max_acceleration:
                qdd, clamped = qdd * (self.max_acceleration / norm), True
        return Resolved(q, qd, M, f, qdd, singular, method, rec, clamped)

    # --- first order ------------------------------------------------------------------------------------
    def natural_gradient(self, q) -> NaturalGradient:
        """The natural gradient at q: A = Σ JᵀBᵢJ (+ C), g = Σ Jᵀ∇ψᵢ, direction = −A⁺g (seed Eq. 8, 11)."""
        q = self._state(q, "q")
        if not math.isfinite(_sum(q)):
            _check_finite(q, "q")
        plan = self._compiled()
        rec = _Record(self, plan, q, np.zeros(self.dim), order=1)
        A, g = rec.root_metric, rec.root_force
        if A is None:
            raise RmpTreeError("the tree has no leaves: add at least one leaf before solving")
        x, singular, method = _solve_metric(A, g, self.rcond, self.damping, rec.floor)
        direction = -x
        if not math.isfinite(_sum(direction)) and not np.isfinite(direction).all():
            rec.diagnose()
        return NaturalGradient(q, A, g, direction, singular, method, rec)

    def descend(self, q0, **kwargs):
        """First-order descent from q0; see :func:`rmptree.rollout.descend` for the options."""
        from .rollout import descend

        return descend(self, q0, **kwargs)


class _Record:
    """One evaluation: the pushforward and pullback, with everything kept for inspection and diagnosis."""

    __slots__ = (
        "tree",
        "plan",
        "xs",
        "xds",
        "Js",
        "jdx",
        "leaf_out",
        "root_metric",
        "root_force",
        "order",
        "_scattered",
        "store",
        "floor",
    )

    def __init__(self, tree: Tree, plan: _Plan, q: np.ndarray, qd: np.ndarray, order: int):
        self.tree, self.plan, self.order = tree, plan, order
        n = len(plan.nodes)
        xs, xds, Js, jdx = [None] * n, [None] * n, [None] * n, [None] * n
        xs[0], xds[0] = q, qd
        # Pushforward: x_child = φ(x), ẋ_child = J ẋ.
        for i, p, map_, kind in plan.push:
            if kind == 2:  # the map gives ẋ_child = J ẋ (+ ∂y/∂t) itself
                xs[i], Js[i], jdx[i], xds[i] = map_.evaluate_with_rate(xs[p], xds[p])
                continue
            xs[i], J, jdx[i] = map_.evaluate(xs[p], xds[p])
            Js[i] = J
            xds[i] = xds[p] if kind else J @ xds[p]
        self.xs, self.xds, self.Js, self.jdx = xs, xds, Js, jdx
        # Leaves, then pullback: M_parent += JᵀMJ, f_parent += Jᵀ(f − M J̇ẋ) (first order: += Jᵀ∇ψ).
        # Ms/fs: each node's sum so far, in its space; ``own[i]``: they are this evaluation's arrays (not a
        # leaf's or a map's), so further terms are added in place.
        Ms, fs, own = [None] * n, [None] * n, [False] * n
        out = [None] * len(plan.leaves)
        varying = plan.varying
        try:
            for pos, i, leaf in plan.own_leaves:
                if i in varying and xs[i].shape[0] == 0:  # no active pairs: nothing to add
                    out[pos] = (_EMPTY, _EMPTY)
                    continue
                terms = leaf.evaluate(xs[i], xds[i]) if order == 2 else leaf.evaluate_first_order(xs[i])
                out[pos] = terms
                if type(terms) is Silent:  # zeros: nothing to add
                    continue
                M, f = terms
                if Ms[i] is None:
                    Ms[i], fs[i] = M, f
                else:
                    _accumulate(Ms, fs, own, i, M, f, False)
            # λ_min(M) ≥ min(diag) of the root's own leaves when they are diagonal: every other term is a PSD
            # pullback (the solve's certificate of conditioning).
            M0 = Ms[0]
            self.floor = min(M0.tolist()) if M0 is not None and M0.ndim == 1 else 0.0
            store = self.store = [None] * plan.batch_slots
            for p, group in plan.groups:
                M, f = group.run_top(xs[p], xds[p], order, store)
                if Ms[p] is None:
                    Ms[p], fs[p] = M, f
                else:
                    _accumulate(Ms, fs, own, p, M, f, False)
        except NoPotentialError as exc:
            raise NoPotentialError(f"{exc} (the first-order solver needs a potential on every leaf)") from exc
        self.leaf_out = out
        self._scattered = not plan.groups
        curving = order == 2
        signed = plan.signed
        for i, p, identity, linear in plan.pull:
            M = Ms[i]
            if M is None:
                continue
            f = fs[i]
            if identity:
                pM, pf, fresh = M, f, own[i]
            elif M.ndim == 1 and i in signed:  # a diagonal through ±1 rows: sums per column, still diagonal
                cols, signs, n, halves = signed[i]
                if halves:
                    pM, pf, fresh = M[:n] + M[n:], f[:n] - f[n:], True
                else:
                    pM = np.bincount(cols, weights=M, minlength=n)
                    pf, fresh = np.bincount(cols, weights=signs * f, minlength=n), True
            elif M.ndim == 1:  # a diagonal metric (many distances): Jᵀ(d·J), never the m × m matrix
                if curving and not linear:
                    f = f - M * jdx[i]
                J = Js[i]
                Jt = J.T
                pM, pf, fresh = Jt @ (M[:, None] * J), Jt @ f, True
            elif M.shape[0] == 1:  # a scalar node (a distance, a gap): outer products in floats, 2x faster
                j, m = Js[i][0], float(M[0, 0])
                fi = float(f[0]) - m * float(jdx[i][0]) if curving and not linear else float(f[0])
                pM, pf, fresh = j[:, None] * (m * j), fi * j, True
            else:
                if curving and not linear:
                    f = f - M @ jdx[i]
                J = Js[i]
                Jt = J.T
                pM, pf, fresh = Jt @ (M @ J), Jt @ f, True
            A = Ms[p]
            if A is None:
                Ms[p], fs[p], own[p] = pM, pf, fresh
            elif own[p] and A.ndim == 2 == pM.ndim:  # the common case, inline: a matrix into a matrix
                A += pM
                fs[p] += pf
            else:
                _accumulate(Ms, fs, own, p, pM, pf, fresh)
        M0 = Ms[0]
        if M0 is None and plan.leaves:  # every leaf silent (or on a node of no pairs) at this state
            M0, fs[0] = np.zeros(tree.dim), np.zeros(tree.dim)
        self.root_metric = np.diag(M0) if M0 is not None and M0.ndim == 1 else M0
        self.root_force = fs[0]

    # --- inspection -------------------------------------------------------------------------------------
    def _scatter(self) -> None:
        if not self._scattered:
            for _, group in self.plan.groups:
                group.scatter(self, self.store)
            self._scattered = True

    def states(self, paths=None):
        self._scatter()
        if paths is not None:  # only these nodes: a recording's few anchors, without the whole dictionary
            index = self.plan.path_index()
            return {
                p: (self.xs[index[p]], self.xds[index[p]]) for p in paths if self.xs[index[p]] is not None
            }
        nodes, paths = self.plan.nodes, self.plan.paths
        return {
            paths[id(nodes[i])]: (self.xs[i], self.xds[i])
            for i in range(len(nodes))
            if self.xs[i] is not None
        }

    def _chain(self, i: int) -> list[int]:
        chain = []
        while i > 0:
            chain.append(i)
            i = self.plan.parent[i]
        return chain

    def leaf_terms(self, root: bool = True) -> list[LeafTerm]:
        self._scatter()
        terms = []
        for (i, leaf), path, (M, f) in zip(self.plan.leaves, self.plan.leaf_paths, self.leaf_out):
            M = _diag(M) if M.ndim == 1 else M
            rM = rf = None
            if root:  # pull this leaf alone back to the root through its chain
                rM, rf = M, f
                for k in self._chain(i):
                    if self.order == 2 and not self.plan.linear[k]:
                        rf = rf - rM @ self.jdx[k]
                    J = self.Js[k]
                    rM, rf = J.T @ rM @ J, J.T @ rf
            terms.append(LeafTerm(path, leaf, self.xs[i], self.xds[i], M, f, rM, rf))
        return terms

    def potential(self) -> float:
        self._scatter()
        return float(sum(leaf.potential(self.xs[i]) for i, leaf in self.plan.leaves))

    def diagnose(self) -> None:
        """Find where a NaN or infinity first appeared and raise NonFiniteError naming it."""
        self._scatter()
        plan, paths = self.plan, self.plan.paths
        if not (np.isfinite(self.xs[0]).all() and np.isfinite(self.xds[0]).all()):
            raise NonFiniteError(
                f"the state given to the tree is not finite: q={self.xs[0]}, qd={self.xds[0]}"
            )
        for i in range(1, len(plan.nodes)):
            if self.xs[i] is None:
                continue
            node = plan.nodes[i]
            for label, arr in (
                ("value", self.xs[i]),
                ("velocity", self.xds[i]),
                ("Jacobian", self.Js[i]),
                ("J̇ẋ", self.jdx[i]),
            ):
                if not np.isfinite(arr).all():
                    parent = plan.nodes[plan.parent[i]]
                    raise NonFiniteError(
                        f"map {node.map!r} at node '{paths[id(node)]}' produced a non-finite {label} "
                        f"at x={self.xs[plan.parent[i]]}, xd={self.xds[plan.parent[i]]} "
                        f"(parent '{paths[id(parent)]}')"
                    )
        for (i, leaf), path, (M, f) in zip(plan.leaves, plan.leaf_paths, self.leaf_out):
            if not (np.isfinite(M).all() and np.isfinite(f).all()):
                what = "metric" if not np.isfinite(M).all() else ("force" if self.order == 2 else "gradient")
                raise NonFiniteError(
                    f"leaf {leaf!r} at '{path}' produced a non-finite {what} at x={self.xs[i]}, "
                    f"xd={self.xds[i]}"
                )
        raise NonFiniteError(
            "the root metric solve produced a non-finite result although every map and leaf output is finite "
            f"(metric={self.root_metric}, force={self.root_force}); the metric may be badly scaled"
        )
