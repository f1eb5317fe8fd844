"""Writing a World as a MoveIt planning scene (moveit_msgs/PlanningScene YAML) that :func:`load_scene` reads back
as the same World (names, kinds, poses and sizes; floats written exactly).

Each obstacle becomes one collision object with its name as ``id``, its shapes' poses given in the header
frame and no object ``pose``, the form both older and newer MoveIt read alike, from its solid
(``Obstacle.solid()``):

    sphere    SPHERE [radius]
    box       BOX [x, y, z], its orientation
    cylinder  CYLINDER [height, radius], its orientation
    capsule   CYLINDER [2L, radius] between the ends and a SPHERE [radius] on each end: exactly the capsule's
              solid, read back as a Capsule (a zero-length capsule, a ball, is written as a SPHERE)
    mesh      a shape_msgs/Mesh of its triangles (a ``Mesh``'s own, the convex hull for a mesh that was not
              watertight, as the World uses; any other kind's ``collision_mesh()``) at its pose, read back
              as a Mesh
    plane     refused (UnsupportedShapeError): a half-space has no MoveIt shape, and a large box would be an
              approximation; so is a kind without a solid, by name

The scene is a snapshot: obstacles' velocities and trajectories are not part of a planning scene.
``style="ros"`` (the default) spells values as ROS message YAML does (``{x, y, z}``, ``{x, y, z, w}``,
primitive types as numbers), the form ``rostopic pub`` / ``ros2 topic pub`` and message parsers read;
``style="mbm"`` as robowflex and MotionBenchMaker do (``[x, y, z]``, ``[x, y, z, w]``, type names).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...world import World
from ...world.solid import solid_of, unsupported
from .errors import MoveItError, UnsupportedShapeError
from .fields import matrix_to_quaternion

STYLES = ("ros", "mbm")
_TYPE_NUMBERS = {"box": 1, "sphere": 2, "cylinder": 3}


def save_scene(
    world: World, path, *, name: str = "", frame: str = "world", style: str = "ros", robot_state=None
) -> Path:
    """Write ``world`` as a planning scene YAML file at ``path`` (see the module docstring) and return the path.

    ``frame``: the planning frame's name (every header names it; ``fixed_frame_transforms`` holds it at the
    identity, as MotionBenchMaker's scenes do); ``robot_state`` {joint name: position} fills
    ``robot_state.joint_state`` (left out when None)."""
    import yaml

    doc = scene_dict(world, name=name, frame=frame, style=style, robot_state=robot_state)
    path = Path(path)
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    text = yaml.dump(doc, Dumper=dumper, sort_keys=False, default_flow_style=None, width=120)
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise MoveItError(f"{path}: cannot write the planning scene: {exc}") from exc
    return path


def scene_dict(
    world: World, *, name: str = "", frame: str = "world", style: str = "ros", robot_state=None
) -> dict:
    """The planning scene of ``world`` as a dict of plain values (what :func:`save_scene` writes)."""
    if not isinstance(world, World):
        raise MoveItError(f"save_scene: expected an rmptree World, got {type(world).__name__}")
    if style not in STYLES:
        raise MoveItError(f"save_scene: style must be one of {STYLES}, got {style!r}")
    spell = _Spelling(style)
    doc: dict = {"name": str(name)}
    if robot_state is not None:
        names = list(robot_state)
        doc["robot_state"] = {
            "joint_state": {"name": names, "position": [float(robot_state[n]) for n in names]}
        }
    doc["fixed_frame_transforms"] = [
        {
            "child_frame_id": frame,
            "transform": {"translation": spell.point(np.zeros(3)), "rotation": spell.quaternion(np.eye(3))},
        }
    ]
    doc["world"] = {"collision_objects": [_object(o, frame, spell) for o in world]}
    if style == "ros":
        doc["is_diff"] = False
    return doc


class _Spelling:
    """How one style spells points, quaternions, poses, primitive types and triangles."""

    def __init__(self, style: str):
        self.ros = style == "ros"

    def point(self, p) -> dict | list:
        values = [float(v) for v in p]
        return dict(zip("xyz", values)) if self.ros else values

    def quaternion(self, R) -> dict | list:
        q = matrix_to_quaternion(R)
        return dict(zip("xyzw", q)) if self.ros else q

    def pose(self, p, R) -> dict:
        return {"position": self.point(p), "orientation": self.quaternion(R)}

    def primitive(self, kind: str, dims) -> dict:
        return {"type": _TYPE_NUMBERS[kind] if self.ros else kind, "dimensions": [float(d) for d in dims]}

    def triangle(self, face) -> dict | list:
        indices = [int(i) for i in face]
        return {"vertex_indices": indices} if self.ros else indices


def _object(o, frame: str, spell: _Spelling) -> dict:
    """One collision object for obstacle ``o``."""
    primitives, meshes = _shapes(o, spell)
    message: dict = {"id": o.name, "header": {"frame_id": frame}}
    if primitives:
        message["primitives"] = [p for p, _ in primitives]
        message["primitive_poses"] = [q for _, q in primitives]
    if meshes:
        message["meshes"] = [m for m, _ in meshes]
        message["mesh_poses"] = [q for _, q in meshes]
    if spell.ros:
        message["operation"] = 0  # ADD
    return message


def _shapes(o, spell: _Spelling) -> tuple[list, list]:
    """([(primitive, pose)], [(mesh, pose)]) of one obstacle, from its solid (``Obstacle.solid()``)."""
    s = solid_of(o, "save_scene", UnsupportedShapeError)
    p, R = o.position, o.rotation
    if s.type == "sphere":
        return [(spell.primitive("sphere", s.size), spell.pose(p, np.eye(3)))], []
    if s.type == "box":
        return [(spell.primitive("box", s.size), spell.pose(p, R))], []
    if s.type == "cylinder":
        radius, height = s.size
        return [(spell.primitive("cylinder", [height, radius]), spell.pose(p, R))], []
    if s.type == "capsule":
        r, length = s.size
        ball = spell.primitive("sphere", [r])
        a, b = p - (length / 2.0) * R[:, 2], p + (length / 2.0) * R[:, 2]
        if length == 0.0:  # a ball: a cylinder of height 0 is not a shape
            return [(ball, spell.pose(a, np.eye(3)))], []
        cylinder = (spell.primitive("cylinder", [length, r]), spell.pose(p, R))
        return [cylinder, (ball, spell.pose(a, np.eye(3))), (ball, spell.pose(b, np.eye(3)))], []
    if s.type != "mesh":
        why = "a half-space; MoveIt's plane is thin and two-sided, and a large box would be an approximation"
        raise unsupported(o, s, "save_scene", UnsupportedShapeError, why if s.type == "plane" else "")
    mesh = s.mesh
    written = {
        "vertices": [spell.point(v) for v in np.asarray(mesh.vertices, dtype=float)],
        "triangles": [spell.triangle(f) for f in np.asarray(mesh.faces)],
    }
    return [], [(written, spell.pose(o.position, R))]
