"""The shapes of a collision object: shape_msgs/SolidPrimitive and shape_msgs/Mesh read into :class:`Shape`
(in the object's frame), and a shape at its world pose made into an rmptree obstacle. See :mod:`.scene` for
the table of primitives and why cones, prisms and planes are refused."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...world import Box, Capsule, Cylinder, Mesh, Sphere
from ...world.errors import ObstacleError
from .errors import UnsupportedShapeError
from .fields import Where, as_index, as_list, as_mapping, as_numbers, get, pose, vector3

PRIMITIVE_TYPES = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone", 5: "prism"}  # shape_msgs/SolidPrimitive
DIMENSIONS = {
    "box": ("x", "y", "z"),
    "sphere": ("radius",),
    "cylinder": ("height", "radius"),
    "cone": ("height", "radius"),
}
_CAPSULE_TOL = 1e-9  # relative: how exactly a cylinder and two spheres must match to be read as a capsule


@dataclass
class Shape:
    """One shape of an object: ``kind`` (box, sphere, cylinder, mesh), ``dims`` (the primitive's dimensions,
    or a mesh's (vertices, faces)), T_object_shape (4, 4), and where it was read."""

    kind: str
    dims: tuple
    T_object_shape: np.ndarray
    where: Where


def _paired(message: dict, items: str, poses: str, where: Where) -> list[tuple[object, np.ndarray, Where]]:
    """(item, T_object_item, where) of ``items`` with their ``poses``, which must be as many."""
    listed = as_list(get(message, items, where, None) or [], where / items)
    placed = as_list(get(message, poses, where, None) or [], where / poses)
    if len(placed) != len(listed):
        raise (where / poses).error(f"{len(placed)} poses for {len(listed)} {items}: one pose per shape")
    return [
        (item, pose(p, where / poses / i), where / items / i)
        for i, (item, p) in enumerate(zip(listed, placed))
    ]


def shapes_of(message: dict, where: Where) -> list[Shape]:
    """The shapes of a moveit_msgs/CollisionObject message: its primitives, then its meshes (MoveIt's order)."""
    if message.get("planes"):
        raise (where / "planes").error(
            "MoveIt's plane is an infinitely thin two-sided plane; rmptree's Plane is a half-space and nothing "
            "else is exact: give a thin box instead",
            UnsupportedShapeError,
        )
    shapes = [_primitive(p, T, w) for p, T, w in _paired(message, "primitives", "primitive_poses", where)]
    shapes += [_mesh(m, T, w) for m, T, w in _paired(message, "meshes", "mesh_poses", where)]
    return shapes


def _primitive_kind(value, where: Where) -> str:
    if isinstance(value, str) and value.lower() in PRIMITIVE_TYPES.values():
        return value.lower()
    if not isinstance(value, bool) and isinstance(value, int) and value in PRIMITIVE_TYPES:
        return PRIMITIVE_TYPES[value]
    known = ", ".join(f"{k} {v.upper()}" for k, v in PRIMITIVE_TYPES.items())
    raise where.error(f"unknown primitive type {value!r}; known (shape_msgs/SolidPrimitive): {known}")


def _primitive(primitive, T: np.ndarray, where: Where) -> Shape:
    primitive = as_mapping(primitive, where)
    kind = _primitive_kind(get(primitive, "type", where), where / "type")
    if kind == "cone":
        raise (where / "type").error(
            "a cone has no exact counterpart among rmptree's obstacles (spheres, boxes, capsules, cylinders, "
            "half-spaces, triangle meshes: a mesh of a cone is an approximation); replace it in the scene by a "
            "cylinder or a mesh",
            UnsupportedShapeError,
        )
    if kind == "prism":
        raise (where / "type").error(
            "a PRISM (ROS 2) is not read yet; give it as a mesh", UnsupportedShapeError
        )
    names = DIMENSIONS[kind]
    dims = as_numbers(get(primitive, "dimensions", where), where / "dimensions")
    if len(dims) != len(names):
        raise (where / "dimensions").error(
            f"a {kind} needs {len(names)} values [{', '.join(names)}], got {len(dims)}"
        )
    for name, value in zip(names, dims):
        if not value > 0:
            raise (where / "dimensions").error(f"the {kind}'s {name} must be > 0 [m], got {value!r}")
    return Shape(kind, tuple(dims), T, where)


def _mesh(mesh, T: np.ndarray, where: Where) -> Shape:
    mesh = as_mapping(mesh, where)
    listed = as_list(get(mesh, "vertices", where), where / "vertices")
    vertices = np.array([vector3(v, where / "vertices" / i) for i, v in enumerate(listed)]).reshape(-1, 3)
    faces = []
    for i, t in enumerate(as_list(get(mesh, "triangles", where), where / "triangles")):
        w = where / "triangles" / i
        indices = as_list(get(t, "vertex_indices", w) if isinstance(t, dict) else t, w)
        if len(indices) != 3:
            raise w.error(f"a triangle needs 3 vertex indices, got {len(indices)}")
        face = [as_index(k, w / j) for j, k in enumerate(indices)]
        if min(face) < 0 or max(face) >= len(vertices):
            raise w.error(f"vertex index out of range: {face} for {len(vertices)} vertices")
        faces.append(face)
    if not faces:
        raise (where / "triangles").error("the mesh has no triangles")
    return Shape("mesh", (vertices, np.array(faces, dtype=np.int64)), T, where)


def make_obstacle(shape: Shape, T: np.ndarray, name: str):
    """The obstacle ``name`` of ``shape`` at T_planning_shape (4, 4); an ObstacleError (a size or pose the
    World refuses) becomes a MoveItError naming the shape's field."""
    R, p = T[:3, :3], T[:3, 3]
    try:
        if shape.kind == "box":
            return Box(p, shape.dims, rotation=R, name=name)
        if shape.kind == "sphere":
            return Sphere(p, shape.dims[0], name=name)
        if shape.kind == "cylinder":
            height, radius = shape.dims
            return Cylinder(p, radius, height, rotation=R, name=name)
        import trimesh  # 0.9 s to import: only for a scene with meshes

        vertices, faces = shape.dims
        return Mesh(trimesh.Trimesh(vertices=vertices, faces=faces, process=True), pose=T, name=name)
    except ObstacleError as exc:
        raise shape.where.error(str(exc)) from exc


def capsule_of(oid: str, T_planning_object: np.ndarray, shapes: list[Shape]):
    """The Capsule an object of exactly one cylinder and two spheres of its radius on its caps is, else None."""
    kinds = sorted(s.kind for s in shapes)
    if kinds != ["cylinder", "sphere", "sphere"]:
        return None
    cylinder = next(s for s in shapes if s.kind == "cylinder")
    spheres = [s for s in shapes if s.kind == "sphere"]
    height, radius = cylinder.dims
    T = T_planning_object @ cylinder.T_object_shape
    ends = [T[:3, 3] - 0.5 * height * T[:3, 2], T[:3, 3] + 0.5 * height * T[:3, 2]]
    centres = [(T_planning_object @ s.T_object_shape)[:3, 3] for s in spheres]
    scale = _CAPSULE_TOL * (1.0 + height + radius + float(np.abs(T[:3, 3]).max()))
    if any(abs(s.dims[0] - radius) > scale for s in spheres):
        return None
    on_caps = all(min(np.linalg.norm(c - e) for e in ends) <= scale for c in centres)
    apart = np.linalg.norm(centres[0] - centres[1]) >= height - 2 * scale
    if not (on_caps and apart):
        return None
    try:
        return Capsule(centres[0], centres[1], radius, name=oid)
    except ObstacleError as exc:
        raise cylinder.where.error(str(exc)) from exc
