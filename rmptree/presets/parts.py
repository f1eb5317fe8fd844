"""The parts of a reach tree and the :class:`Family` base: one builder per part.

A builder reads a :class:`ReachRequest` (what ``reach`` was asked for, checked) and returns the
:class:`Branch` es its part adds: the node maps from the root down and the leaf at the end. The builders
build objects only; :meth:`~rmptree.presets.ReachTree.add_branch` puts them in the tree.
"""

from __future__ import annotations

import abc
import inspect
from typing import ClassVar, NamedTuple

import numpy as np

from ..errors import ParameterError
from ..leaves import Leaf
from ..maps import Affine, Map
from ..robot import Robot
from ..world import World
from .grasp import Grasp

# The parts in the order reach builds them (and print(tree) lists them); each is a builder of Family.
PARTS = (
    "target",
    "orientation",
    "posture",
    "joint_limits",
    "velocity_cap",
    "damping",
    "obstacles",
    "grasp",
    "self_collision",
)

# m: how far apart two of the robot's own spheres may be for their pair to be active (reach(self_collision=
# True)); shorter than the obstacles' influence, as links pass close to each other in normal motion.
SELF_INFLUENCE = 0.1


class ReachRequest(NamedTuple):
    """What :func:`~rmptree.presets.reach` was asked for, checked: everything a family's builders read.

    - ``robot``, ``frame``: the arm, and its frame the target is for
    - ``position`` (3,) m: the goal position in the world
    - ``axes``: {frame axis ("x", "y", "z"): unit world direction (3,)}, the orientation goal; {} for none
    - ``posture`` (dof,) rad: the posture target, or None when the posture part is off
    - ``joint_limit_buffer``: rad, a scalar or (dof,), by which the limits are moved in; None: the family's
    - ``world``: the :class:`~rmptree.World` to avoid, or None
    - ``influence`` m: the obstacle-avoidance range (the family's default when the user gave none), or None
      without a world
    - ``params``: {part: {leaf argument: value}}, the user's overrides of the family's defaults ({} for none)
    - ``grasp``: the :class:`~rmptree.presets.grasp.Grasp` of ``reach(grasp=...)`` (the grasped obstacle, the
      hand's spheres, the worlds each obstacle node sees), or None
    """

    robot: Robot
    frame: str
    position: np.ndarray
    axes: dict[str, np.ndarray]
    posture: np.ndarray | None
    joint_limit_buffer: float | np.ndarray | None
    world: World | None
    influence: float | None
    params: dict[str, dict]
    grasp: Grasp | None = None
    release: bool = False

    def overrides(self, part: str) -> dict:
        """The user's {leaf argument: value} for ``part`` ({} when none)."""
        return self.params.get(part, {})


class Branch(NamedTuple):
    """What a builder adds to the tree: a chain of nodes from the root, and a leaf on the last of them.

    - ``leaf_name``: the leaf's name in the tree and in ``tree.leaves_by_name``
    - ``leaf``: the leaf
    - ``nodes``: ((node name, map), ...) from the root down, each node the child of the one before; () puts
      the leaf on the root. Every node is listed in ``tree.nodes_by_name``.
    - ``goal_maps``: the maps x ↦ x − p_goal (``Affine(I, −p_goal)``) among them that ``set_target`` moves
      with the position goal
    - ``aligns``: the frame axis ("x", "y", "z") the leaf aligns, for an orientation branch: its ``target`` is
      the world direction ``tree.orientation`` reports and ``set_target`` moves; None otherwise
    """

    leaf_name: str
    leaf: Leaf
    nodes: tuple[tuple[str, Map], ...] = ()
    goal_maps: tuple[Affine, ...] = ()
    aligns: str | None = None


class Family(abc.ABC):
    """A leaf family: the reach tree's parts built with one set of leaf forms, and that family's data.

    A subclass writes the nine builders (one per part of :data:`PARTS`, each returning its branches) and
    sets the data as class attributes:

    - ``name``: the ``reach(family=...)`` name, also ``tree.family``
    - ``defaults``: {part: {leaf argument: value}}, which ``reach(params=...)`` overrides
    - ``leaf_types``: {part: leaf class}, the class whose keyword arguments ``params[part]`` may set
    - ``max_step`` s: the longest explicit-Euler sub-step the family's leaves tolerate (``tree.max_step``)
    - ``obstacle_influence`` m: the default range of obstacle avoidance (``reach(influence=None)``)
    - ``grasp_influence`` m: the range of the grasp barrier (the ``grasp`` node's influence)
    - ``grasp_margin`` m: how far a hand sphere may overlap the grasped obstacle at the goal
      (``reach(grasp_margin=None)``)
    - ``grasp_approach`` m: the distance of the end-effector frame to its goal within which that margin is let
      go (:class:`~rmptree.maps.GraspDistances`)
    - ``max_acceleration`` rad/s²: the ‖q̈‖ cap of the tree's resolve (``tree.max_acceleration``), None for none
    - ``fixed_arguments``: the leaf arguments the builders set themselves, which ``params`` may not
    """

    name: ClassVar[str]
    defaults: ClassVar[dict[str, dict]]
    leaf_types: ClassVar[dict[str, type[Leaf]]]
    max_step: ClassVar[float]
    obstacle_influence: ClassVar[float]
    grasp_influence: ClassVar[float]
    grasp_margin: ClassVar[float]
    grasp_approach: ClassVar[float]
    max_acceleration: ClassVar[float | None] = None
    fixed_arguments: ClassVar[frozenset[str]] = frozenset({"target", "name"})

    # --- the data ----------------------------------------------------------------------------------------
    def arguments(self, part: str) -> tuple[str, ...]:
        """The leaf arguments ``params[part]`` may set: the keywords of ``leaf_types[part]``, less the fixed."""
        signature = inspect.signature(self.leaf_types[part])
        return tuple(name for name in signature.parameters if name not in self.fixed_arguments)

    def check_overrides(self, part: str, overrides: dict) -> None:
        """Raise ParameterError naming the arguments of ``overrides`` that ``part``'s leaf does not take."""
        accepted = self.arguments(part)
        unknown = [key for key in overrides if key not in accepted]
        if unknown:
            leaf = self.leaf_types[part].__name__
            raise ParameterError(
                f"reach: params[{part!r}] has argument(s) {unknown} that the {self.name} family's {leaf} "
                f"does not take; it takes {list(accepted)}"
            )

    def settings(self, part: str, request: ReachRequest) -> dict:
        """The leaf arguments for ``part``: the family's defaults, updated with the user's overrides."""
        return {**self.defaults.get(part, {}), **request.overrides(part)}

    def build(self, part: str, request: ReachRequest) -> tuple[Branch, ...]:
        """The branches ``part`` adds: its builder's result."""
        return getattr(self, part)(request)

    # --- the builders, one per part ------------------------------------------------------------------------
    @abc.abstractmethod
    def target(self, request: ReachRequest) -> tuple[Branch, ...]:
        """The position goal: nodes "ee" (the frame's position) → "target" (x − p_goal), leaf "target"."""

    @abc.abstractmethod
    def orientation(self, request: ReachRequest) -> tuple[Branch, ...]:
        """One branch per axis of ``request.axes``: node and leaf "axis_<axis>", ``aligns=<axis>``."""

    @abc.abstractmethod
    def posture(self, request: ReachRequest) -> tuple[Branch, ...]:
        """The posture leaf "posture" towards ``request.posture``."""

    @abc.abstractmethod
    def joint_limits(self, request: ReachRequest) -> tuple[Branch, ...]:
        """Node "joint_limits" (the gaps to the limits, moved in by the buffer) and its leaf."""

    @abc.abstractmethod
    def velocity_cap(self, request: ReachRequest) -> tuple[Branch, ...]:
        """The joint-speed cap leaf "velocity_cap"."""

    @abc.abstractmethod
    def damping(self, request: ReachRequest) -> tuple[Branch, ...]:
        """The joint damping leaf "damping"."""

    @abc.abstractmethod
    def obstacles(self, request: ReachRequest) -> tuple[Branch, ...]:
        """Node "obstacles" (sphere-obstacle distances within ``request.influence``) and its leaf; with a
        grasp, less the grasped obstacle, and node "obstacles_grasped" (the other spheres to it) with the
        same leaf (the nodes of :func:`~rmptree.presets.grasp.obstacle_nodes`)."""

    @abc.abstractmethod
    def grasp(self, request: ReachRequest) -> tuple[Branch, ...]:
        """Node "grasp" (the hand's spheres to the grasped obstacle within ``grasp_influence``, let go by
        ``grasp_margin`` within ``grasp_approach`` of the goal: a
        :class:`~rmptree.maps.GraspDistances`) and its short-range leaf (``reach(grasp=...)``)."""

    @abc.abstractmethod
    def self_collision(self, request: ReachRequest) -> tuple[Branch, ...]:
        """Node "self_collision" (the robot's own sphere pairs within SELF_INFLUENCE) and its leaf."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"
