"""Reading a MoveIt motion request (moveit_msgs/MotionPlanRequest as YAML, or the same as a dict) for a robot.

What is read (everything else, planner settings included, is not needed to pose the problem):

    group_name: panda_arm
    start_state:
      joint_state: {name: [panda_joint1, ...], position: [...]}   # any order; extra joints are reported
    goal_constraints:                                             # alternatives; one is read (goal_index)
      - joint_constraints:                                        # → goal, a configuration
          - {joint_name: panda_joint1, position: 0.45}
        position_constraints:                                     # → goal_position of link_name's origin
          - link_name: panda_hand
            header: {frame_id: world}
            target_point_offset: {x: 0, y: 0, z: 0}               # in the link frame
            constraint_region: {primitive_poses: [{position: ..., orientation: ...}], primitives: [...]}
        orientation_constraints:                                  # → goal_orientation of link_name
          - {link_name: panda_hand, header: {frame_id: world}, orientation: {x: 0, y: 0, z: 0, w: 1}}

The position target is the centre of the constraint region (its first pose); its shape (the tolerance) is
not read. A ``target_point_offset`` is taken off with the goal orientation, so ``goal_position`` is always
the link frame's origin; without an orientation constraint the offset must be zero. With both constraints,
``goal_pose`` is T_planning_link (4, 4).

Frames a constraint's header may name: "" and "world" (the planning frame, the World's frame), the robot's
frames that no joint moves (its base link: at the robot's ``base_pose``), and those given as ``frames=``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from ...errors import RobotError
from .fields import (
    Where,
    as_list,
    as_mapping,
    as_name,
    as_number,
    frame_id,
    get,
    pose,
    quaternion,
    read_yaml,
    vector3,
)
from .frames import Frames
from .scene import joint_positions


@dataclass(frozen=True, eq=False)
class MotionRequest:
    """A motion request for one robot. Configurations are in ``joint_names`` order (the robot's), [rad or m].

    - ``start`` (dof,): the start state's positions of the robot's joints;
    - ``goal`` (dof,) or None: the goal configuration of the joint constraints;
    - ``goal_position`` (3,) [m], ``goal_orientation`` (3, 3), ``goal_pose`` (4, 4) or None: the goal of
      ``goal_link``'s frame in the planning frame, from position / orientation constraints (``goal_pose``
      when both are given);
    - ``extra_joints`` {name: position}: start-state joints the robot does not have (e.g. locked fingers);
    - ``group`` (``group_name``), ``goal_count`` (how many alternative goal_constraints the request has;
      ``goal_index`` was read), ``source`` (the file, or ``<motion plan request>``).
    """

    start: np.ndarray
    joint_names: tuple[str, ...]
    goal: np.ndarray | None = None
    goal_position: np.ndarray | None = None
    goal_orientation: np.ndarray | None = None
    goal_pose: np.ndarray | None = None
    goal_link: str | None = None
    extra_joints: Mapping[str, float] = field(default_factory=dict)
    group: str = ""
    goal_count: int = 0
    goal_index: int = 0
    source: str = ""

    def __repr__(self) -> str:
        goals = [g for g in ("goal", "goal_position", "goal_orientation") if getattr(self, g) is not None]
        return (
            f"MotionRequest(group={self.group!r}, dof={len(self.start)}, goals={goals}, "
            f"goal_link={self.goal_link!r}, extra_joints={list(self.extra_joints)}, source={self.source!r})"
        )


def load_request(source, robot, *, frames=None, goal_index: int = 0) -> MotionRequest:
    """Read a motion request (a YAML file path, YAML text, or a dict) for ``robot`` (a :class:`~rmptree.Robot`).

    ``goal_index`` picks one of the request's alternative ``goal_constraints``; ``frames`` {name:
    T_planning_frame (4, 4)} adds frames for the constraints' headers. Raises :class:`MoveItError` naming the
    file and the field: a start state without one of the robot's joints, a goal constraint on a joint the
    robot lacks (listing its joints), a goal that leaves some of its joints free, an unknown frame or link."""
    doc, label = read_yaml(source, "motion plan request")
    top = Where(label)
    names = tuple(robot.joint_names)
    start_where = top / "start_state" / "joint_state"
    start_state = as_mapping(get(doc, "start_state", top), top / "start_state")
    given = joint_positions(get(start_state, "joint_state", top / "start_state"), start_where)
    missing = [n for n in names if n not in given]
    if missing:
        raise start_where.error(
            f"the start state has no position for the robot's joint(s) {missing}; it names {list(given)}"
        )
    start = _frozen(np.array([given[n] for n in names]))
    extra = {n: v for n, v in given.items() if n not in names}
    goals = as_list(get(doc, "goal_constraints", top, None) or [], top / "goal_constraints")
    fields = {}
    if goals:
        if not 0 <= goal_index < len(goals):
            raise (top / "goal_constraints").error(
                f"goal_index {goal_index} out of range: {len(goals)} goals"
            )
        w = top / "goal_constraints" / goal_index
        fields = _goal(as_mapping(goals[goal_index], w), w, robot, _FrameResolver(robot, frames, w))
    group = as_name(get(doc, "group_name", top, ""), top / "group_name", allow_empty=True)
    return MotionRequest(
        start=start,
        joint_names=names,
        extra_joints=MappingProxyType(extra),
        group=group,
        goal_count=len(goals),
        goal_index=goal_index,
        source=label,
        **fields,
    )


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class _FrameResolver:
    """The frames a constraint may name: see the module docstring. The robot's fixed frames are found only
    when a header names one."""

    def __init__(self, robot, frames, where: Where):
        self.robot, self.extra, self.where = robot, dict(frames or {}), where
        self.frames: Frames | None = None

    def resolve(self, name: str, where: Where) -> np.ndarray:
        if self.frames is None:
            fixed = {}
            for frame in self.robot.model.frames:  # frames on the universe joint: no joint moves them
                if frame.parentJoint == 0 and frame.name != "universe" and frame.name not in self.extra:
                    fixed[frame.name] = self.robot.frame_pose(frame.name, self.robot.q0)
            self.frames = Frames.of_scene(None, self.where, {"world": np.eye(4), **fixed, **self.extra})
        return self.frames.resolve(name, where)


def _goal(goal: dict, where: Where, robot, frames: _FrameResolver) -> dict:
    out: dict = {}
    joints = as_list(get(goal, "joint_constraints", where, None) or [], where / "joint_constraints")
    if joints:
        out["goal"] = _joint_goal(joints, where / "joint_constraints", robot)
    positions = as_list(get(goal, "position_constraints", where, None) or [], where / "position_constraints")
    orientations = as_list(
        get(goal, "orientation_constraints", where, None) or [], where / "orientation_constraints"
    )
    for listed, key in ((positions, "position_constraints"), (orientations, "orientation_constraints")):
        if len(listed) > 1:
            raise (where / key).error(f"{len(listed)} constraints: rmptree reads one goal frame")
    if not (positions or orientations):
        return out
    link, R, point, offset = None, None, None, np.zeros(3)
    if orientations:
        w = where / "orientation_constraints" / 0
        c = as_mapping(orientations[0], w)
        link = _link(c, w, robot)
        T = frames.resolve(frame_id(c, w), w / "header" / "frame_id")
        R = T[:3, :3] @ quaternion(get(c, "orientation", w), w / "orientation")
    if positions:
        w = where / "position_constraints" / 0
        c = as_mapping(positions[0], w)
        position_link = _link(c, w, robot)
        if link is not None and position_link != link:
            raise (w / "link_name").error(
                f"the position constraint is on {position_link!r}, the orientation constraint on {link!r}: "
                "rmptree reads one goal frame"
            )
        link = position_link
        offset = vector3(get(c, "target_point_offset", w, [0.0, 0.0, 0.0]), w / "target_point_offset")
        T = frames.resolve(frame_id(c, w), w / "header" / "frame_id")
        point = (T @ _region_pose(get(c, "constraint_region", w), w / "constraint_region"))[:3, 3]
        if R is None and np.any(offset):
            raise (w / "target_point_offset").error(
                f"a non-zero offset {offset.tolist()} without an orientation constraint leaves the link's origin "
                "undetermined"
            )
    out["goal_link"] = link
    if R is not None:
        out["goal_orientation"] = _frozen(R)
    if point is not None:
        origin = point - (R @ offset if R is not None else 0.0)
        out["goal_position"] = _frozen(origin)
    if R is not None and point is not None:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, origin
        out["goal_pose"] = _frozen(T)
    return out


def _joint_goal(joints: list, where: Where, robot) -> np.ndarray:
    names = list(robot.joint_names)
    goal: dict[str, float] = {}
    for i, c in enumerate(joints):
        w = where / i
        c = as_mapping(c, w)
        name = as_name(get(c, "joint_name", w), w / "joint_name")
        if name not in names:
            raise (w / "joint_name").error(
                f"the robot {robot.name!r} has no joint {name!r} (locked or absent); its joints: {names}"
            )
        if name in goal:
            raise (w / "joint_name").error(f"the joint {name!r} is constrained twice")
        goal[name] = as_number(get(c, "position", w), w / "position")
    free = [n for n in names if n not in goal]
    if free:
        raise where.error(
            f"the goal leaves the robot's joint(s) {free} free: a goal configuration needs them all"
        )
    return _frozen(np.array([goal[n] for n in names]))


def _link(constraint: dict, where: Where, robot) -> str:
    link = as_name(get(constraint, "link_name", where), where / "link_name")
    try:
        robot.frame_id(link)
    except RobotError as exc:  # UnknownFrameError: its message lists the closest names
        raise (where / "link_name").error(str(exc)) from exc
    return link


def _region_pose(region, where: Where) -> np.ndarray:
    """T of a moveit_msgs/BoundingVolume's first primitive (or mesh) pose: the region's centre."""
    region = as_mapping(region, where)
    for key in ("primitive_poses", "mesh_poses"):
        poses = as_list(get(region, key, where, None) or [], where / key)
        if poses:
            return pose(poses[0], where / key / 0)
    raise where.error("the constraint region has no primitive_poses or mesh_poses: no target point")
