"""The tree flattened for evaluation: its nodes in pre-order, each with its parent, map and edge, its leaves,
its paths, and the groups of isomorphic siblings evaluated as one batch (``rmptree.fusion``).

A plan is made at the first evaluation after the tree changed, and read by every evaluation until the next
change; it holds no results (those belong to an :class:`~rmptree.evaluation.Evaluation`).
"""

from __future__ import annotations

from .fusion import BatchNode, signature
from .maps.base import Map
from .terms import IDENTITY, Edge, edge_of


class Step:
    """One node of the pushforward: node ``index`` gets ``map`` of the state of node ``parent``.

    ``edge`` is how the map's Jacobian acts in the pullback; ``kinematics`` the slot of the robot's kinematic
    state the map reads (robot maps: one slot per robot and input node, computed once per evaluation), or
    None; ``rate`` whether the map gives its velocity itself (it overrides ``evaluate_with_rate``), else the
    pushforward takes ẏ = J ẋ (ẋ itself through the identity)."""

    __slots__ = ("index", "parent", "map", "edge", "kinematics", "rate", "identity")

    def __init__(self, index: int, parent: int, map_, edge: Edge, kinematics: int | None):
        self.index, self.parent, self.map, self.edge, self.kinematics = index, parent, map_, edge, kinematics
        self.rate = type(map_).evaluate_with_rate is not Map.evaluate_with_rate
        self.identity = edge is IDENTITY

    def __repr__(self) -> str:
        return f"Step({self.index} ← {self.parent}, {self.map!r}, {type(self.edge).__name__})"


class Plan:
    """The evaluation order of a tree.

    - ``nodes``: every node in pre-order (parents first; ``nodes[0]`` is the root), ``parent[i]`` its index
    - ``steps``: the pushforward, parents first, of the nodes with a leaf somewhere below them and outside a
      fusion group (the pullback walks them backwards)
    - ``leaves``: (node index, leaf) in the tree's order; ``own_leaves``: (position, node index, leaf) of the
      leaves outside fusion groups; ``leaf_paths``: each leaf's unique path
    - ``groups``: (parent index, :class:`~rmptree.fusion.BatchNode`); ``batch_slots``: their record slots
    - ``varying``: the nodes whose dimension varies per evaluation (active pairs)
    - ``robots``: the robot of each kinematic slot
    - ``has_potential``: whether some leaf has a potential (a first-order solve needs one)
    """

    def __init__(self, tree):
        self.nodes = []
        stack = [tree.root]
        while stack:
            node = stack.pop()
            self.nodes.append(node)
            stack.extend(reversed(node.children))
        index = {id(n): i for i, n in enumerate(self.nodes)}
        self.parent = [index[id(n.parent)] if n.parent is not None else -1 for n in self.nodes]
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
        self.own_leaves = [(pos, i, leaf) for pos, (i, leaf) in enumerate(self.leaves) if i not in batched]
        self.robots: list = []
        slots: dict[tuple[int, int], int] = {}
        self.steps: list[Step] = []
        for i in range(1, len(self.nodes)):
            if not alive[i] or i in batched:
                continue
            node, p = self.nodes[i], self.parent[i]
            slot = None
            if node.map.reads_kinematics:  # one kinematic state per robot and input node
                key = (id(node.map.robot), p)
                slot = slots.get(key)
                if slot is None:
                    slot = slots[key] = len(self.robots)
                    self.robots.append(node.map.robot)
            self.steps.append(Step(i, p, node.map, edge_of(node.map, self.nodes[p].dim), slot))
        self.varying = {i for i, node in enumerate(self.nodes) if node.dim is None}
        self.paths = unique_paths(tree.root)
        self.leaf_paths = dedupe(
            [f"{self.paths[id(self.nodes[i])]}/{leaf.label()}" for i, leaf in self.leaves]
        )
        self._path_index: dict[str, int] | None = None
        self.has_potential = any(
            leaf.has_potential for _, leaf in self.leaves
        )  # a first-order solve needs one

    def path_index(self) -> dict[str, int]:
        """Node index by path (built at the first use)."""
        if self._path_index is None:
            self._path_index = {self.paths[id(n)]: i for i, n in enumerate(self.nodes)}
        return self._path_index

    def chain(self, i: int) -> list[int]:
        """The node indices from node i up to (not including) the root."""
        chain = []
        while i > 0:
            chain.append(i)
            i = self.parent[i]
        return chain

    def _fuse(self, index, alive, batched) -> None:
        """Group each node's isomorphic alive children (≥ 2 alike) into batches; see ``rmptree.fusion``."""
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
            alike: dict[object, list] = {}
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


def dedupe(paths: list[str]) -> list[str]:
    """Paths made unique: a repeated path gets ``#2``, ``#3``, ..."""
    seen: dict[str, int] = {}
    out = []
    for p in paths:
        k = seen.get(p, 0)
        seen[p] = k + 1
        out.append(p if k == 0 else f"{p}#{k + 1}")
    return out


def unique_paths(root) -> dict[int, str]:
    """Every node's path (``root/<child>/...``) by id, siblings of one name told apart by :func:`dedupe`."""
    paths = {id(root): root.name}
    stack = [root]
    while stack:
        node = stack.pop()
        names = dedupe([c.name for c in node.children])
        for child, name in zip(node.children, names):
            paths[id(child)] = f"{paths[id(node)]}/{name}"
            stack.append(child)
    return paths
