"""Sibling fusion: k isomorphic sibling subtrees evaluated as one, with a leading batch axis.

A formation's 45 pair nodes, or 50 collision spheres each with the same leaf, are the same subtree k times
with different parameters. Evaluated one by one, each costs a dozen small numpy calls; stacked, the whole
group costs about as much as one. The tree stays as the user declared it: fusion is a plan detail, results
are identical (a test compares fused and unfused evaluation), and every member's state is still inspectable.

Two subtrees are isomorphic when their maps and leaves have equal ``batch_key()``s (same class and shapes;
leaves also equal parameters) and their children are isomorphic in order. Maps and leaves opt in by
implementing ``batch_key()`` and a classmethod ``batched(items)`` that returns an object with
``evaluate(X, Xd)`` (maps: Y (k,m), J (k,m,n), J̇ẋ (k,m); leaves: M (k,m,m), F (k,m)) and, for leaves,
``evaluate_first_order(X)``.
"""

from __future__ import annotations

import numpy as np


def signature(node, alive):
    """A hashable description of the subtree under ``node``, or None when some part cannot be batched."""
    key = node.map.batch_key()
    if key is None:
        return None
    leaf_keys = []
    for leaf in node.leaves:
        k = leaf.batch_key()
        if k is None:
            return None
        leaf_keys.append(k)
    child_keys = []
    for child in node.children:
        if not alive(child):
            continue
        s = signature(child, alive)
        if s is None:
            return None
        child_keys.append(s)
    return (key, tuple(leaf_keys), tuple(child_keys))


class BatchNode:
    """k isomorphic nodes (one per member subtree), evaluated together."""

    def __init__(self, members, index_of, leaf_pos_of, alive, counter=None):
        # Each batch node has a slot in the evaluation record's store: results belong to the evaluation,
        # not to the plan, which later evaluations share.
        counter = counter if counter is not None else [0]
        self.slot = counter[0]
        counter[0] += 1
        self.members = members
        self.index = [index_of[id(n)] for n in members]
        first = members[0]
        self.map = type(first.map).batched([n.map for n in members])
        self.identity = first.map.identity_jacobian
        self.linear = first.map.is_linear
        self.leaves = [
            type(leaf).batched([n.leaves[j] for n in members]) for j, leaf in enumerate(first.leaves)
        ]
        # Where each member's j-th leaf sits in the plan's leaf list, to hand results back for inspection.
        self.leaf_pos = [[leaf_pos_of[(id(n), j)] for n in members] for j in range(len(first.leaves))]
        kids = [c for c in range(len(first.children)) if alive(first.children[c])]
        self.children = [
            BatchNode([n.children[c] for n in members], index_of, leaf_pos_of, alive, counter) for c in kids
        ]
        self.size = counter[0] - self.slot  # batch nodes in this group, this one included
        self.k = len(members)

    def nodes(self):
        yield self
        for child in self.children:
            yield from child.nodes()

    def run(self, X, Xd, order, store):
        """Pushforward from the parents' states X, Xd (k, n), then pull back: the per-member (M, f) in the
        parents' spaces, shapes (k, n, n) and (k, n). Keeps every intermediate in ``store``."""
        Y, J, A = self.map.evaluate(X, Xd)
        Yd = Xd if self.identity else np.matmul(J, Xd[:, :, None])[:, :, 0]
        M, F = self._gather(Y, Yd, J, A, order, store)
        if self.identity:
            return M, F
        Jt = J.transpose(0, 2, 1)
        return np.matmul(np.matmul(Jt, M), J), np.matmul(Jt, F[:, :, None])[:, :, 0]

    def run_top(self, x, xd, order, store):
        """As ``run`` for a group whose members share one parent state (x, ẋ): returns Σₖ of the pulled-back
        metrics and forces, summed by one matrix product [J₁ᵀM₁ … JₖᵀMₖ][J₁; …; Jₖ]."""
        k = self.k
        X = np.broadcast_to(x, (k, x.shape[0]))
        Xd = np.broadcast_to(xd, (k, xd.shape[0]))
        Y, J, A = self.map.evaluate(X, Xd)
        Yd = Xd if self.identity else np.matmul(J, xd)
        M, F = self._gather(Y, Yd, J, A, order, store)
        if self.identity:
            return M.sum(axis=0), F.sum(axis=0)
        m, n = J.shape[1], J.shape[2]
        J_flat = J.reshape(k * m, n)
        MJ = np.matmul(M, J).reshape(k * m, n)
        return J_flat.T @ MJ, J_flat.T @ F.reshape(k * m)

    def _gather(self, Y, Yd, J, A, order, store):
        """This level's leaves plus its children's pullbacks, in this level's space, with the curvature term
        folded into the force (second order): F − M·J̇ẋ."""
        leaf_out = []
        store[self.slot] = (Y, Yd, J, A, leaf_out)
        M = F = None
        for leaf in self.leaves:
            Ml, Fl = leaf.evaluate(Y, Yd) if order == 2 else leaf.evaluate_first_order(Y)
            leaf_out.append((Ml, Fl))
            M, F = (Ml, Fl) if M is None else (M + Ml, F + Fl)
        for child in self.children:
            Mc, Fc = child.run(Y, Yd, order, store)
            M, F = (Mc, Fc) if M is None else (M + Mc, F + Fc)
        if order == 2 and not self.linear and not self.identity:
            F = F - np.matmul(M, A[:, :, None])[:, :, 0]
        return M, F

    def scatter(self, push, outputs, store):
        """Hand each member's state (into the :class:`~rmptree.passes.Pushforward` ``push``) and leaf results
        (into ``outputs``) back, as if evaluated one by one (for inspection)."""
        for b in self.nodes():
            Y, Yd, J, A, leaf_out = store[b.slot]
            for j, i in enumerate(b.index):
                push.xs[i], push.xds[i], push.Js[i], push.curvatures[i] = Y[j], Yd[j], J[j], A[j]
            for (Ml, Fl), positions in zip(leaf_out, b.leaf_pos):
                for j, pos in enumerate(positions):
                    outputs[pos] = (Ml[j], Fl[j])
