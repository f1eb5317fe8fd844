"""ReachTree: the tree :func:`~rmptree.presets.reach` builds, a Tree with the handles a user needs (move the
goal, read the errors, find a part by name)."""

from __future__ import annotations

import math
import warnings

import numpy as np

from .. import leaves, maps
from .._validate import positive, vector
from ..errors import ParameterError, UnknownNameError, UnreachableTargetWarning
from ..robot import Robot, closest
from ..tree import Node, Tree
from .goals import orientation_targets, rotation, split_target
from .parts import Branch, Family


def _subtree(node: Node) -> list[Node]:
    """``node`` and every node under it."""
    out, stack = [], [node]
    while stack:
        n = stack.pop()
        out.append(n)
        stack.extend(n.children)
    return out


class Names(dict):
    """A dict of a tree's nodes or leaves by name whose missing key raises
    :class:`~rmptree.errors.UnknownNameError` listing the names it has, closest first."""

    def __init__(self, what: str, plural: str, items=()):
        super().__init__(items)
        self.what, self.plural = what, plural

    def __missing__(self, name):
        have = ", ".join(closest(str(name), self))
        raise UnknownNameError(f"this tree has no {self.what} named {name!r}; its {self.plural}: {have}")


class ReachTree(Tree):
    """The standard arm tree of :func:`reach`, a :class:`~rmptree.Tree` with the handles a user needs.

    - ``robot``, ``family`` (the family's name), ``frame`` (the end-effector frame the target is for)
    - ``world`` (the World avoided, or None) and ``grasp`` (the name of the obstacle grasped, or None)
    - ``target`` (3,) the goal position (m, world); ``orientation``: None, {frame axis: world axis}
    - ``set_target(position, orientation=None)``: move the goal (position a 3-vector or a 4x4 pose)
    - ``set_posture(q)``: move the posture target
    - ``remove(name)`` and ``replace(name, leaf)``: take a part out, or put another leaf in its place
    - ``nodes_by_name`` ("root", "ee", "target", "axis_z", "axis_x", "joint_limits") and ``leaves_by_name``
      ("target", "axis_z", "axis_x", "posture", "joint_limits", "velocity_cap", "damping"), for the parts built
    - ``errors(q)``: (position error m, orientation error rad or None), the distances to the goal
    - ``reachable``: False when the target lies beyond ``robot.reach_radius`` (an UnreachableTargetWarning
      said so when it was set)
    - ``max_step`` (s): the longest integration sub-step the family's leaves tolerate, and
      ``substeps_for(dt)``: the ``rollout`` sub-steps that keep under it at a step of ``dt``

    Built empty, with the goal ``position`` (3,) m; ``add_branch`` adds each part a family's builder returns.
    """

    def __init__(self, robot: Robot, family: Family, frame: str, position):
        super().__init__(robot.dof, name="root")
        self.robot, self.family, self.frame = robot, family.name, frame
        self.max_step = family.max_step
        self.max_acceleration = family.max_acceleration
        self.nodes_by_name: dict[str, Node] = Names("node", "nodes", {"root": self.root})
        self.leaves_by_name: dict[str, leaves.Leaf] = Names("leaf", "leaves")
        self._goal_maps: list[maps.Affine] = []  # every Affine(I, −p_goal) that must follow the position
        self._axis_leaves: dict[str, leaves.Leaf] = {}  # {frame axis: the leaf aligning it}
        self._axes: dict[str, np.ndarray] = {}
        self.world = None  # the World the tree avoids (reach(world=...)), for rollouts' contact checks
        self.grasp: str | None = None  # the name of the obstacle the hand may close around (reach(grasp=...))
        self._reach: tuple[np.ndarray, float] | None = None
        self._target = vector(position, "reach target", 3)
        self._check_reach(stacklevel=4)  # the warning points at the user's reach(...) call

    def remove(self, name: str) -> None:
        """Remove the part ``name``: the node of ``nodes_by_name`` with everything under it (its leaves too),
        else the leaf of ``leaves_by_name``, e.g. ``tree.remove("posture")``. UnknownNameError lists the
        leaves' names when neither has it."""
        if name not in self.nodes_by_name:
            leaf = self.leaves_by_name[name]
            self._node_of(leaf).remove(leaf)
            del self.leaves_by_name[name]
            return
        node = self.nodes_by_name[name]
        if node is self.root:
            raise ParameterError("ReachTree.remove: the root cannot be removed")
        below = _subtree(node)
        nodes, gone = {id(n) for n in below}, {id(leaf) for n in below for leaf in n.leaves}
        node.parent.remove(node)
        for key in [k for k, n in self.nodes_by_name.items() if id(n) in nodes]:
            del self.nodes_by_name[key]
        for key in [k for k, leaf in self.leaves_by_name.items() if id(leaf) in gone]:
            del self.leaves_by_name[key]

    def replace(self, name: str, leaf: leaves.Leaf) -> leaves.Leaf:
        """Put ``leaf`` in place of the leaf ``name`` (same node, same name), e.g.
        ``tree.replace("target", leaves.GoalAttractor(gain=20))``; returns it."""
        old = self.leaves_by_name[name]
        self._node_of(old).replace(old, leaf)
        leaf.name = old.name
        self.leaves_by_name[name] = leaf
        self._axis_leaves = {k: (leaf if v is old else v) for k, v in self._axis_leaves.items()}
        return leaf

    def _node_of(self, leaf) -> Node:
        return next(n for n in _subtree(self.root) if any(x is leaf for x in n.leaves))

    def add_branch(self, branch: Branch) -> Node:
        """Add a builder's branch: its nodes from the root down, its leaf on the last; returns that node."""
        for name in (name for name, _ in branch.nodes):
            if name in self.nodes_by_name:
                raise ParameterError(f"ReachTree: a branch adds a second node named {name!r}")
        if branch.leaf_name in self.leaves_by_name:
            raise ParameterError(f"ReachTree: a branch adds a second leaf named {branch.leaf_name!r}")
        node = self.root
        for name, node_map in branch.nodes:
            node = self.nodes_by_name[name] = node.add(node_map, name)
        node.add(branch.leaf, name=branch.leaf_name)
        self.leaves_by_name[branch.leaf_name] = branch.leaf
        self._goal_maps.extend(branch.goal_maps)
        if branch.aligns is not None:
            self._axis_leaves[branch.aligns] = branch.leaf
            self._axes[branch.aligns] = branch.leaf.target.copy()
        return node

    # --- the goal -------------------------------------------------------------------------------------
    @property
    def target(self) -> np.ndarray:
        """The goal position (3,), m, in the world."""
        return self._target.copy()

    @property
    def orientation(self) -> dict[str, np.ndarray] | None:
        """The orientation goal as {frame axis ("z", "x", ...): world target axis}, or None."""
        return {k: v.copy() for k, v in self._axes.items()} or None

    def set_target(self, position, orientation=None) -> None:
        """Move the goal: ``position`` (3,) m, or a 4x4 pose; ``orientation`` a 3-vector (the new direction of
        a one-axis tree's axis) or a 3x3 rotation / 4x4 pose. A pose's rotation is the orientation unless
        ``orientation`` is given, and is ignored by a tree built without orientation; an explicit
        ``orientation`` needs a tree built with one (``reach(..., orientation=...)``)."""
        implicit = orientation is None and np.shape(position) == (4, 4)
        p, orientation = split_target(position, orientation)
        new = {}
        if orientation is not None and not (implicit and not self._axes):
            if not self._axes:
                raise ParameterError(
                    "set_target: this tree has no orientation target; build it with reach(..., orientation=...)"
                )
            if np.ndim(orientation) == 1:
                if len(self._axes) != 1:
                    raise ParameterError(
                        "set_target: this tree aligns a full rotation; give a 3x3 rotation or a 4x4 pose"
                    )
                new = orientation_targets(orientation, next(iter(self._axes)))
            else:
                R = rotation(orientation, "orientation")
                new = {name: R[:, "xyz".index(name)].copy() for name in self._axes}
        # Everything is checked: now move the goal.
        for m in self._goal_maps:
            m.b = -p
        self._target = p
        self._check_reach()
        for name, axis in new.items():
            self._axis_leaves[name].target = axis
            self._axes[name] = axis

    def _check_reach(self, stacklevel: int = 3) -> None:
        """Set ``reachable`` and warn (UnreachableTargetWarning) when the target is beyond the arm's reach;
        ``stacklevel`` 3 points the warning at the caller of the method that called this one."""
        if self._reach is None:  # once per tree: the robot's geometry does not change
            self._reach = self.robot.reach_radius(self.frame)
        centre, radius = self._reach
        distance = float(np.linalg.norm(self._target - centre))
        self.reachable = distance <= radius
        if not self.reachable:
            warnings.warn(
                UnreachableTargetWarning(
                    f"reach target {np.round(self._target, 3).tolist()} is {distance:.3f} m from {self.robot.name}'s "
                    f"first joint, beyond its reach of {radius:.3f} m: the arm will stop short"
                ),
                stacklevel=stacklevel,
            )

    def substeps_for(self, dt: float) -> int:
        """The number of ``rollout`` sub-steps per step of ``dt`` seconds that keeps each under ``max_step``."""
        return max(1, math.ceil(positive(dt, "substeps_for dt") / self.max_step - 1e-9))

    def set_posture(self, q) -> None:
        """Move the posture target (dof,), rad."""
        leaf = self.leaves_by_name.get("posture")
        if leaf is None:
            raise ParameterError("set_posture: this tree was built with posture=False")
        leaf.target = vector(q, "posture", self.robot.dof)

    def errors(self, q) -> tuple[float, float | None]:
        """(‖p(q) − p_goal‖ in m, the largest angle in rad between a frame axis and its target, or None)."""
        T = self.robot.frame_pose(self.frame, q)
        pos = float(np.linalg.norm(T[:3, 3] - self._target))
        if not self._axes:
            return pos, None
        angles = [
            float(np.arccos(np.clip(T[:3, "xyz".index(k)] @ t, -1.0, 1.0))) for k, t in self._axes.items()
        ]
        return pos, max(angles)

    # --- printing -------------------------------------------------------------------------------------
    def _summary(self) -> str:
        goal = ", ".join(f"{v:.3f}" for v in self._target)
        axes = "" if not self._axes else f", orientation={'+'.join(self._axes)}"
        return f"ReachTree({self.robot.name}, family='{self.family}', frame='{self.frame}', target=[{goal}]{axes})"

    def __str__(self) -> str:
        body = super().__str__().split("\n", 1)[1]  # drop Tree's own header line
        return f"{self._summary()}\n{body}"

    def __repr__(self) -> str:
        return self._summary()
