"""The two passes of one evaluation of a tree (seed Eq. 10-11), read top to bottom.

1. :func:`pushforward`: positions and velocities down every edge, parents first:

       x_child = φ(x),   ẋ_child = J ẋ,   and the curvature term J̇ẋ for the pullback.

   A robot's maps read its kinematic state at (q, q̇), made once per evaluation (one pinocchio call) and
   handed to each of them.

2. :func:`pullback`: every leaf's metric and force (or gradient) in its node's space, then up every edge,
   children first, each node summing its own leaves' and its children's terms:

       M_parent += Jᵀ M J,   f_parent += Jᵀ (f − M J̇ẋ)       (first order: ∇ψ_parent += Jᵀ ∇ψ)

   so that at the root A = Σᵢ Jᵢᵀ (Aᵢ + Σⱼ Jᵢⱼᵀ Bᵢⱼ Jᵢⱼ) Jᵢ + C (Eq. 11). The terms' forms (a matrix, a
   diagonal) and the edges' (the identity, ±1 rows, a Jacobian) are handled by ``rmptree.terms``.

Groups of isomorphic siblings (``rmptree.fusion``) go through both passes as one batch, between a node's
own leaves and its other children.
"""

from __future__ import annotations

import numpy as np

from .errors import NoPotentialError
from .leaves.base import Silent
from .order import Plan
from .terms import Dense, Diagonal, Term

_EMPTY = np.zeros(0)  # a leaf's metric (as a diagonal) and force on a node with no coordinates
_EMPTY.flags.writeable = False


class Pushforward:
    """Every node's state after the first pass, by plan index: ``xs`` x, ``xds`` ẋ, ``Js`` J, ``curvatures``
    J̇ẋ (None for the root and for nodes the pass skipped); ``kinematics``: the robots' kinematic states."""

    __slots__ = ("xs", "xds", "Js", "curvatures", "kinematics")

    def __init__(self, xs: list, xds: list, Js: list, curvatures: list, kinematics: list):
        self.xs, self.xds, self.Js, self.curvatures, self.kinematics = xs, xds, Js, curvatures, kinematics


class Pullback:
    """The second pass's results: ``root`` the root's :class:`~rmptree.terms.Term`, ``outputs`` each leaf's
    (M, f) as it returned them (plan order), ``floor`` a lower bound of λ_min(M) from the root's own diagonal
    leaves (0 without one), ``store`` the fused groups' intermediate results."""

    __slots__ = ("root", "outputs", "floor", "store")

    def __init__(self, root: Term | None, outputs: list, floor: float, store: list):
        self.root, self.outputs, self.floor, self.store = root, outputs, floor, store


def pushforward(plan: Plan, q: np.ndarray, qd: np.ndarray) -> Pushforward:
    """x, ẋ, J and J̇ẋ of every node from the root's (q, q̇), parents first."""
    n = len(plan.nodes)
    xs, xds, Js, curvatures = [None] * n, [None] * n, [None] * n, [None] * n
    xs[0], xds[0] = q, qd
    kinematics = [None] * len(plan.robots)
    for step in plan.steps:
        x, xd = xs[step.parent], xds[step.parent]
        slot = step.kinematics
        if slot is not None:  # a robot map: the robot's state at this input, made by its first map
            state = kinematics[slot]
            if state is None:
                state = kinematics[slot] = step.map.robot.kinematics(x, xd)
            y, J, a, yd = step.map.evaluate_from(state, x, xd)
        elif step.rate:  # the map gives ẏ itself (a moving world's ∂y/∂t in it, or from its own products)
            y, J, a, yd = step.map.evaluate_with_rate(x, xd)
        else:
            y, J, a = step.map.evaluate(x, xd)
            yd = xd if step.identity else J @ xd
        i = step.index
        xs[i], xds[i], Js[i], curvatures[i] = y, yd, J, a
    return Pushforward(xs, xds, Js, curvatures, kinematics)


def pullback(plan: Plan, push: Pushforward, order: int) -> Pullback:
    """Every leaf's terms, summed per node and pulled up to the root (``order`` 2: metrics and forces with
    the curvature terms; 1: metrics at rest and potential gradients)."""
    xs, xds = push.xs, push.xds
    sums: list[Term | None] = [None] * len(plan.nodes)
    outputs: list = [None] * len(plan.leaves)
    try:
        # 1. The leaves, each added to its node's sum.
        for pos, i, leaf in plan.own_leaves:
            x = xs[i]
            if i in plan.varying and x.shape[0] == 0:  # no active pairs: nothing to add
                outputs[pos] = (_EMPTY, _EMPTY)
                continue
            out = outputs[pos] = leaf.evaluate(x, xds[i]) if order == 2 else leaf.evaluate_first_order(x)
            if type(out) is Silent:  # zeros: nothing to add
                continue
            M, f = out
            term = Diagonal(M, f) if M.ndim == 1 else Dense(M, f)  # not owned: the leaf's arrays
            sums[i] = term if sums[i] is None else sums[i].add(term)
        # λ_min(M) ≥ min(diag) of the root's own diagonal leaves: every other term is a PSD pullback (the
        # solve's certificate of conditioning).
        own = sums[0]
        floor = min(own.metric.tolist()) if type(own) is Diagonal else 0.0
        # 2. The fused groups: their members' terms pulled back to the group's parent, as one sum.
        store = [None] * plan.batch_slots
        for p, group in plan.groups:
            term = Dense(*group.run_top(xs[p], xds[p], order, store), True)
            sums[p] = term if sums[p] is None else sums[p].add(term)
    except NoPotentialError as exc:
        raise NoPotentialError(f"{exc} (the first-order solver needs a potential on every leaf)") from exc
    # 3. Up the tree, children first: each node's sum through its edge into its parent's.
    Js, curvatures = push.Js, push.curvatures
    curving = order == 2
    for step in reversed(plan.steps):
        term = sums[step.index]
        if term is None:
            continue
        i, p = step.index, step.parent
        # J = I passes the term up as it is (the commonest edge, x − goal, spared a call)
        up = term if step.identity else step.edge.pull(term, Js[i], curvatures[i] if curving else None)
        sums[p] = up if sums[p] is None else sums[p].add(up)
    root = sums[0]
    if root is None and plan.leaves:  # every leaf silent (or on a node of no pairs) at this state
        n = plan.nodes[0].dim
        root = Diagonal(np.zeros(n), np.zeros(n), True)
    return Pullback(root, outputs, floor, store)
