"""Reading a MoveIt planning scene (moveit_msgs/PlanningScene as YAML, or the same as a dict) into a World.

Each collision object's shapes are placed at T_planning_shape = T_planning_header · T_object · T_object_shape:
``header.frame_id`` resolved through the scene's fixed frames (:mod:`.frames`), T_object the object's
``pose`` (MoveIt ≥ 1.1 / ROS 2; the identity when absent, as in older MoveIt, whose shape poses are given in
the header frame), T_object_shape each ``primitive_poses[i]`` / ``mesh_poses[i]``.

Shapes (shape_msgs/SolidPrimitive ``type``, as the number or its name, with its ``dimensions``):

    BOX = 1       [x, y, z] full side lengths [m]  → Box(center, size, rotation)
    SPHERE = 2    [radius]                         → Sphere(center, radius)
    CYLINDER = 3  [height, radius], axis z         → Cylinder(center, radius, height, rotation)
    CONE = 4      refused: no exact counterpart (a mesh of it would be an approximation)
    PRISM = 5     refused (ROS 2 only, not read yet)
    shape_msgs/Mesh  vertices [{x, y, z}] or [[x, y, z]], triangles [{vertex_indices: [i, j, k]}] or [[i, j, k]]
                  → Mesh(trimesh, pose)

``planes`` are refused (MoveIt's plane is an infinitely thin two-sided plane; rmptree's Plane is a
half-space), and so is a non-empty octomap.

**Names.** An object's first shape is named by its ``id``, the next ones ``id/1``, ``id/2``, ... (primitives
first, then meshes, MoveIt's order); ``PlanningScene.objects`` maps each id to its obstacles' names. One
exception, so that :func:`~rmptree.interop.moveit.save_scene` round-trips capsules: an object made of exactly
a cylinder and two spheres of its radius centred on its caps is that capsule, and is read as one
``Capsule(a, b, radius)`` named by the id.

**Operations** (``operation``: 0/ADD, the default, 1/REMOVE, 2/APPEND, 3/MOVE, as the number or its name)
apply in file order: ADD adds or replaces the object, APPEND adds shapes to it (placed where the message puts
them), REMOVE removes it (an empty id removes every object), MOVE with a ``pose`` moves the object and its
shapes with it (MOVE without one, the form of MoveIt < 1.1, is refused).

Not read, and listed on ``PlanningScene.ignored`` with the reason: the allowed collision matrix, link padding
and scale, object colours, and objects attached to the robot (those with a :class:`MoveItWarning`).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from ...world import World
from ...world.errors import WorldError
from .._yaml import Ignored
from .errors import MoveItWarning, UnsupportedShapeError
from .fields import (
    Where,
    as_list,
    as_mapping,
    as_name,
    as_numbers,
    frame_id,
    get,
    pose,
    read_yaml,
)
from .frames import Frames
from .shapes import Shape, capsule_of, make_obstacle, shapes_of

OPERATIONS = {0: "add", 1: "remove", 2: "append", 3: "move"}  # moveit_msgs/CollisionObject
_UNREAD = {  # top-level keys of a PlanningScene that carry no obstacle geometry
    "allowed_collision_matrix": "which links may touch: rmptree's contact check is robot-against-world and "
    "judges every pair",
    "link_padding": "rmptree pads nothing: its avoidance keeps its own distance",
    "link_scale": "rmptree scales no link",
    "object_colors": "colours are not geometry",
    "is_diff": "the objects are read in order all the same",
}
_KNOWN = {"name", "robot_state", "robot_model_name", "fixed_frame_transforms", "world", *_UNREAD}


@dataclass(frozen=True, eq=False)
class PlanningScene:
    """A planning scene as read: ``world`` (obstacles named by object id, see the module docstring),
    ``objects`` {object id: (obstacle names, ...)}, ``name``, ``planning_frame`` (the World's frame; "" when
    the scene does not name it), ``robot_model`` (``robot_model_name``), ``robot_state`` {joint name: position
    [rad or m]} (the scene's ``robot_state.joint_state``), ``ignored`` (what was not read, and why) and
    ``source`` (the file, or ``<planning scene>``)."""

    world: World
    objects: Mapping[str, tuple[str, ...]]
    name: str = ""
    planning_frame: str = ""
    robot_model: str = ""
    robot_state: Mapping[str, float] = field(default_factory=dict)
    ignored: tuple[Ignored, ...] = ()
    source: str = ""

    def __repr__(self) -> str:
        return (
            f"PlanningScene({self.name!r}, {len(self.objects)} objects, {len(self.world)} obstacles, "
            f"frame={self.planning_frame!r}, source={self.source!r})"
        )


@dataclass
class _Object:
    """An object as the operations leave it: its frame T_planning_object (4, 4) and its shapes in it."""

    T_planning_object: np.ndarray
    shapes: list[Shape]


def load_scene(source, *, frames=None) -> World:
    """The World of a planning scene (a path, YAML text or a dict): see :func:`read_scene`."""
    return read_scene(source, frames=frames).world


def read_scene(source, *, frames=None) -> PlanningScene:
    """Read a planning scene: a YAML file path, YAML text, or the dict of a moveit_msgs/PlanningScene.

    ``frames`` {name: T_planning_frame (4, 4)} adds frames the scene does not define (e.g. robot links that
    objects' headers name). Raises :class:`MoveItError` naming the file, the object and the field for any
    malformed input, :class:`UnsupportedShapeError` for a cone, prism, plane or octomap."""
    doc, label = read_yaml(source, "planning scene")
    top = Where(label)
    scene_frames = Frames.of_scene(
        get(doc, "fixed_frame_transforms", top, None), top / "fixed_frame_transforms", frames
    )
    robot_state, attached = _robot_state(get(doc, "robot_state", top, None), top / "robot_state")
    ignored = _not_read(doc, attached, label)
    world_doc = as_mapping(get(doc, "world", top, {}), top / "world")
    _refuse_octomap(world_doc, top / "world")
    objects: dict[str, _Object] = {}
    collision = top / "world" / "collision_objects"
    for i, message in enumerate(as_list(get(world_doc, "collision_objects", top / "world", []), collision)):
        _apply(objects, as_mapping(message, collision / i), collision / i, scene_frames)
    obstacles, names = _obstacles(objects)
    try:
        world = World(obstacles)
    except WorldError as exc:  # two objects whose names collide ("a/1" and the second shape of "a")
        raise top.error(f"cannot make the World: {exc}") from exc
    return PlanningScene(
        world=world,
        objects=MappingProxyType(names),
        name=as_name(get(doc, "name", top, ""), top / "name", allow_empty=True),
        planning_frame=scene_frames.planning,
        robot_model=as_name(
            get(doc, "robot_model_name", top, ""), top / "robot_model_name", allow_empty=True
        ),
        robot_state=MappingProxyType(robot_state),
        ignored=tuple(ignored),
        source=label,
    )


def _not_read(doc: dict, attached: list[str], label: str) -> list[Ignored]:
    """What the scene holds that is not read, with why; a warning for unknown keys and attached objects."""
    ignored = [Ignored(key, reason) for key, reason in _UNREAD.items() if key in doc]
    unknown = [key for key in doc if key not in _KNOWN]
    ignored += [Ignored(key, "unknown key of moveit_msgs/PlanningScene") for key in unknown]
    what = [f"unknown key(s) {unknown}"] if unknown else []
    if attached:
        ignored.append(
            Ignored("robot_state.attached_collision_objects", f"attached to the robot: {attached}")
        )
        what.append(f"objects attached to the robot {attached} (they move with it; a World's do not)")
    if what:
        warnings.warn(
            f"{label}: not read: {'; '.join(what)} (listed on .ignored)", MoveItWarning, stacklevel=3
        )
    return ignored


# --- robot state and octomap ------------------------------------------------------------------------------


def joint_positions(joint_state, where: Where) -> dict[str, float]:
    """{name: position} of a sensor_msgs/JointState (``name`` and ``position``, the same length)."""
    joint_state = as_mapping(joint_state, where)
    names = [
        as_name(n, where / "name" / i)
        for i, n in enumerate(as_list(get(joint_state, "name", where), where / "name"))
    ]
    positions = as_numbers(get(joint_state, "position", where), where / "position")
    if len(names) != len(positions):
        raise (where / "position").error(f"{len(positions)} positions for {len(names)} joint names")
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise (where / "name" / i).error(f"the joint {n!r} is listed twice")
    return dict(zip(names, positions))


def _robot_state(state, where: Where) -> tuple[dict[str, float], list[str]]:
    if state is None:
        return {}, []
    state = as_mapping(state, where)
    joints = get(state, "joint_state", where, None)
    positions = {} if joints is None else joint_positions(joints, where / "joint_state")
    attached = as_list(
        get(state, "attached_collision_objects", where, None) or [], where / "attached_collision_objects"
    )
    ids = []
    for i, a in enumerate(attached):
        w = where / "attached_collision_objects" / i
        obj = as_mapping(get(as_mapping(a, w), "object", w), w / "object")
        ids.append(str(obj.get("id", f"#{i}")))
    return positions, ids


def _refuse_octomap(world_doc: dict, where: Where) -> None:
    octomap = world_doc.get("octomap")
    inner = octomap.get("octomap") if isinstance(octomap, dict) else None
    if isinstance(inner, dict) and inner.get("data"):
        raise (where / "octomap").error(
            "an octomap (occupied voxels) is not read: rmptree's World has no voxel obstacle; export the "
            "occupied cells as boxes",
            UnsupportedShapeError,
        )


# --- collision objects ------------------------------------------------------------------------------------


def _operation(message: dict, where: Where) -> str:
    value = get(message, "operation", where, 0)
    if isinstance(value, str) and value.lower() in OPERATIONS.values():
        return value.lower()
    if not isinstance(value, bool) and isinstance(value, int) and value in OPERATIONS:
        return OPERATIONS[value]
    known = ", ".join(f"{k} {v.upper()}" for k, v in OPERATIONS.items())
    raise (where / "operation").error(f"unknown operation {value!r}; known: {known}")


def _apply(objects: dict[str, _Object], message: dict, where: Where, frames: Frames) -> None:
    """Apply one moveit_msgs/CollisionObject to ``objects`` (by id, in file order)."""
    op = _operation(message, where)
    oid = as_name(get(message, "id", where), where / "id", allow_empty=(op == "remove"))
    where = where.owned_by(f"collision object {oid!r}")
    if op == "remove":
        if not oid:
            objects.clear()
        elif objects.pop(oid, None) is None:
            raise where.error(f"REMOVE of an object that is not in the scene (objects: {list(objects)})")
        return
    T_frame = frames.resolve(frame_id(message, where), where / "header" / "frame_id")
    has_pose = message.get("pose") is not None
    T_object = T_frame @ pose(message["pose"], where / "pose") if has_pose else T_frame
    if op == "move":
        if oid not in objects:
            raise where.error(f"MOVE of an object that is not in the scene (objects: {list(objects)})")
        if not has_pose:
            raise (where / "pose").error(
                "MOVE needs the object's new pose (MoveIt ≥ 1.1); moving shapes one by one (older MoveIt) is not read"
            )
        objects[oid].T_planning_object = T_object
        return
    shapes = shapes_of(message, where)
    if op == "add" or oid not in objects:
        if not shapes:
            raise where.error("the object has no shapes (no primitives and no meshes)")
        objects[oid] = _Object(T_object, shapes)
        return
    existing = objects[oid]  # APPEND: the new shapes stay where this message puts them
    to_existing = np.linalg.inv(existing.T_planning_object) @ T_object
    for shape in shapes:
        shape.T_object_shape = to_existing @ shape.T_object_shape
    existing.shapes.extend(shapes)


# --- obstacles --------------------------------------------------------------------------------------------


def _obstacles(objects: dict[str, _Object]) -> tuple[list, dict[str, tuple[str, ...]]]:
    obstacles, names = [], {}
    for oid, obj in objects.items():
        capsule = capsule_of(oid, obj.T_planning_object, obj.shapes)
        if capsule is not None:
            obstacles.append(capsule)
            names[oid] = (oid,)
            continue
        made = [
            make_obstacle(
                shape, obj.T_planning_object @ shape.T_object_shape, oid if k == 0 else f"{oid}/{k}"
            )
            for k, shape in enumerate(obj.shapes)
        ]
        obstacles += made
        names[oid] = tuple(o.name for o in made)
    return obstacles, names
