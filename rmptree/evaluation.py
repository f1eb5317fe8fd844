"""One evaluation of a tree, kept for inspection: every node's state, every leaf's output, and the diagnosis
of a NaN (which map or leaf produced it first)."""

from __future__ import annotations

import numpy as np

from .errors import NonFiniteError
from .order import Plan
from .passes import Pullback, Pushforward
from .results import LeafTerm
from .terms import diagonal_matrix


class Evaluation:
    """The two passes' results at one state: ``plan``, ``push`` (every node's x, ẋ, J, J̇ẋ), ``pull`` (the
    root's term and every leaf's output) and ``order`` (1 or 2).

    Fused groups (``rmptree.fusion``) keep their members' results stacked; :meth:`gather` hands them back
    per node, as if every node had been evaluated alone (the inspection methods call it).
    """

    __slots__ = ("plan", "push", "pull", "order", "_gathered")

    def __init__(self, plan: Plan, push: Pushforward, pull: Pullback, order: int):
        self.plan, self.push, self.pull, self.order = plan, push, pull, order
        self._gathered = not plan.groups

    @property
    def floor(self) -> float:
        """A lower bound of λ_min of the root metric from the root's own diagonal leaves (0: none)."""
        return self.pull.floor

    @property
    def outputs(self) -> list:
        """Every leaf's (M, f) as it returned them, in ``plan.leaves`` order (M 1-D when diagonal)."""
        self.gather()
        return self.pull.outputs

    def gather(self) -> None:
        """Hand the fused groups' stacked results back to the per-node and per-leaf lists (once)."""
        if not self._gathered:
            for _, group in self.plan.groups:
                group.scatter(self.push, self.pull.outputs, self.pull.store)
            self._gathered = True

    def states(self, paths=None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every evaluated node's (x, ẋ) by path, or only those of ``paths``."""
        self.gather()
        xs, xds = self.push.xs, self.push.xds
        if paths is not None:  # only these nodes: a recording's few anchors, without the whole dictionary
            index = self.plan.path_index()
            return {p: (xs[index[p]], xds[index[p]]) for p in paths if xs[index[p]] is not None}
        nodes, node_paths = self.plan.nodes, self.plan.paths
        return {node_paths[id(nodes[i])]: (xs[i], xds[i]) for i in range(len(nodes)) if xs[i] is not None}

    def leaf_terms(self, root: bool = True) -> list[LeafTerm]:
        """Each leaf's metric and force in its own space and, with ``root``, pulled back to the root alone
        through its chain (JᵀMJ and Jᵀ(f − MJ̇ẋ) edge by edge)."""
        self.gather()
        plan, push = self.plan, self.push
        terms = []
        for (i, leaf), path, (M, f) in zip(plan.leaves, plan.leaf_paths, self.pull.outputs):
            M = diagonal_matrix(M) if M.ndim == 1 else M
            rM = rf = None
            if root:
                rM, rf = M, f
                for k in plan.chain(i):
                    if self.order == 2 and not plan.nodes[k].map.is_linear:
                        rf = rf - rM @ push.curvatures[k]
                    J = push.Js[k]
                    rM, rf = J.T @ rM @ J, J.T @ rf
            terms.append(LeafTerm(path, leaf, push.xs[i], push.xds[i], M, f, rM, rf))
        return terms

    def potential(self) -> float:
        """ψ = Σ ψᵢ(xᵢ) over the leaves."""
        self.gather()
        return float(sum(leaf.potential(self.push.xs[i]) for i, leaf in self.plan.leaves))

    def diagnose(self) -> None:
        """Find where a NaN or infinity first appeared and raise NonFiniteError naming it."""
        self.gather()
        plan, push, paths = self.plan, self.push, self.plan.paths
        if not (np.isfinite(push.xs[0]).all() and np.isfinite(push.xds[0]).all()):
            raise NonFiniteError(
                f"the state given to the tree is not finite: q={push.xs[0]}, qd={push.xds[0]}"
            )
        for i in range(1, len(plan.nodes)):
            if push.xs[i] is None:
                continue
            node = plan.nodes[i]
            for label, arr in (
                ("value", push.xs[i]),
                ("velocity", push.xds[i]),
                ("Jacobian", push.Js[i]),
                ("J̇ẋ", push.curvatures[i]),
            ):
                if not np.isfinite(arr).all():
                    p = plan.parent[i]
                    raise NonFiniteError(
                        f"map {node.map!r} at node '{paths[id(node)]}' produced a non-finite {label} "
                        f"at x={push.xs[p]}, xd={push.xds[p]} (parent '{paths[id(plan.nodes[p])]}')"
                    )
        for (i, leaf), path, (M, f) in zip(plan.leaves, plan.leaf_paths, self.pull.outputs):
            if not (np.isfinite(M).all() and np.isfinite(f).all()):
                what = "metric" if not np.isfinite(M).all() else ("force" if self.order == 2 else "gradient")
                raise NonFiniteError(
                    f"leaf {leaf!r} at '{path}' produced a non-finite {what} at x={push.xs[i]}, "
                    f"xd={push.xds[i]}"
                )
        root = self.pull.root
        raise NonFiniteError(
            "the root metric solve produced a non-finite result although every map and leaf output is finite "
            f"(metric={root.matrix()}, force={root.force}); the metric may be badly scaled"
        )


class LazyEvaluation:
    """The :class:`Evaluation` of a compiled resolve (``rmptree.compiled``), made by the Python passes at its
    first use, at the same (q, q̇) (with the tree's parameters and world as they are then): a control loop
    that never looks at it never pays for it. Every attribute and method is the Evaluation's."""

    __slots__ = ("_tree", "_q", "_qd", "_made")

    def __init__(self, tree, q: np.ndarray, qd: np.ndarray):
        self._tree, self._q, self._qd, self._made = tree, q, qd, None

    def made(self) -> Evaluation:
        """The Evaluation (made now if it was not yet)."""
        if self._made is None:
            self._made = self._tree.evaluate(self._q, self._qd, order=2)
        return self._made

    def __getattr__(self, name):
        return getattr(self.made(), name)
