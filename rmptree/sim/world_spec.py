"""A :class:`~rmptree.World`'s obstacles as MuJoCo geoms: static ones fixed in the world, moving ones on mocap
bodies that follow the obstacles' poses.

Each obstacle becomes one geom named ``obstacle/<name>`` (poses in the world frame, m), from its solid
(``Obstacle.solid()``, :mod:`rmptree.world.solid`):

- a sphere a sphere (size r), a box a box (half sizes s/2, its rotation), a capsule a capsule (r and its half
  length L along its own z, centred on the segment's midpoint; a capsule of zero length a sphere), a
  cylinder a cylinder (r, half height h/2, along its own z), a plane an infinite MuJoCo plane (its own z the
  normal; MuJoCo collides a plane as the half-space behind it, as rmptree does), a mesh (a ``Mesh``, or any
  kind with a ``collision_mesh()``) a MuJoCo mesh made from the triangles in the obstacle's frame, which
  MuJoCo collides as their convex hull.
- An obstacle with a ``trajectory`` (or named in ``moving``) sits on a mocap body ``obstacle/<name>``: MuJoCo
  never moves it by physics, :meth:`WorldParts.sync` puts it where the obstacle is (after ``world.update(t)``)
  before each physics step. Its shape is the one it had when the model was built. Every other obstacle is a
  geom of the world body, fixed.
- Obstacles collide with the robot's geoms only (``contype`` 0, ``conaffinity`` 1), never with each other.
  MuJoCo does not collide two geoms fixed to the world, so a static obstacle never touches a link welded to
  the world (the robot's base); a mocap obstacle does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.solid import Solid, solid_of, unsupported
from .errors import SimError
from .robot_spec import pos_quat

OBSTACLE_RGBA = (0.85, 0.45, 0.2, 1.0)  # obstacle geoms' colour (r, g, b, a) in [0, 1]
PREFIX = "obstacle/"  # the names of obstacle geoms and mocap bodies: obstacle/<obstacle name>


@dataclass(frozen=True)
class WorldParts:
    """What :func:`add_world` put into the spec: ``geoms`` {geom name: obstacle name}, and ``moving`` the
    obstacles on mocap bodies as (obstacle, mocap body name) pairs; :meth:`bind` (after compiling) finds
    their mocap indices, :meth:`sync` moves them."""

    geoms: dict[str, str]
    moving: tuple[tuple[object, str], ...]

    def bind(self, model) -> tuple[int, ...]:
        """The mocap index of each moving obstacle in the compiled ``model``."""
        return tuple(int(model.body_mocapid[model.body(body).id]) for _, body in self.moving)

    def sync(self, mj, data, mocap_ids) -> None:
        """Put each moving obstacle's mocap body at the obstacle's pose: ``mocap_pos`` = its position (m),
        ``mocap_quat`` = its rotation as a unit quaternion (w, x, y, z)."""
        quat = np.zeros(4)
        for (obstacle, _), i in zip(self.moving, mocap_ids):
            data.mocap_pos[i] = obstacle.position
            mj.mju_mat2Quat(quat, np.ascontiguousarray(obstacle.rotation, dtype=float).ravel())
            data.mocap_quat[i] = quat


def _shape(mj, spec, obstacle, s: Solid, name: str) -> dict:
    """The MuJoCo geom arguments (type, size or mesh) of one obstacle's solid ``s``, in its own frame."""
    kind = mj.mjtGeom
    if s.type == "sphere" or (s.type == "capsule" and s.size[1] <= 0.0):
        return dict(type=kind.mjGEOM_SPHERE, size=[s.size[0], 0.0, 0.0])
    if s.type == "box":
        return dict(type=kind.mjGEOM_BOX, size=np.asarray(s.size, dtype=float) / 2.0)
    if s.type == "capsule":
        return dict(type=kind.mjGEOM_CAPSULE, size=[s.size[0], s.size[1] / 2.0, 0.0])
    if s.type == "cylinder":
        return dict(type=kind.mjGEOM_CYLINDER, size=[s.size[0], s.size[1] / 2.0, 0.0])
    if s.type == "plane":
        return dict(type=kind.mjGEOM_PLANE, size=[0.0, 0.0, 1.0])  # 0: infinite
    if s.type != "mesh":
        raise unsupported(obstacle, s, "rmptree.sim", SimError)
    mesh = s.mesh
    vertices = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces, dtype=np.int32)
    if len(faces) == 0 or not np.isfinite(vertices).all():
        raise SimError(f"rmptree.sim: obstacle {obstacle.name!r}: its collision mesh is empty or not finite")
    added = spec.add_mesh(name=name)
    added.uservert = vertices.ravel()
    added.userface = faces.ravel()
    return dict(type=kind.mjGEOM_MESH, meshname=name)


def add_world(mj, spec, world, moving=()) -> WorldParts:
    """Add every obstacle of ``world`` to ``spec`` (see the module docstring); ``moving``: names of obstacles
    to put on mocap bodies besides those with a trajectory (obstacles a user moves by hand between steps).
    SimError for an obstacle MuJoCo cannot represent or a name in ``moving`` the world does not have."""
    names = set(world.names)
    unknown = sorted(set(moving) - names)
    if unknown:
        raise SimError(f"rmptree.sim: moving={unknown}: no such obstacle; the world has {sorted(names)}")
    geoms: dict[str, str] = {}
    mocap = []
    for obstacle in world:
        name = PREFIX + obstacle.name
        s = solid_of(obstacle, "rmptree.sim", SimError)
        args = _shape(mj, spec, obstacle, s, name)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = obstacle.rotation, obstacle.position
        pos, quat = pos_quat(mj, T)
        if obstacle.trajectory is not None or obstacle.name in moving:
            if s.type == "plane":
                raise SimError(f"rmptree.sim: obstacle {obstacle.name!r}: a moving plane is not supported")
            body = spec.worldbody.add_body(name=name, mocap=True, pos=pos, quat=quat)
            geom = body.add_geom(name=name, **args)
            mocap.append((obstacle, name))
        else:
            geom = spec.worldbody.add_geom(name=name, pos=pos, quat=quat, **args)
        geom.contype, geom.conaffinity, geom.rgba = 0, 1, OBSTACLE_RGBA
        geoms[name] = obstacle.name
    return WorldParts(geoms, tuple(mocap))
