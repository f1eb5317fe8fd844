"""Obstacles and their signed distances: ``World([Sphere(...), Box(...), ...]).signed_distance(points)``.

Shapes (positions in m, world frame): ``Sphere(center, radius)``, ``Box(center, size, rotation=None)`` (full
side lengths), ``Capsule(a, b, radius)``, ``Cylinder(center, radius, height, rotation=None)`` (axis its own
z, flat caps), ``Plane(point, normal)`` (the half-space behind it) and ``Mesh(mesh_or_path, pose=None)``.
The analytic shapes' distances are exact; a mesh's comes from python-fcl, with the inside decided by
trimesh for a watertight mesh and the convex hull used for any other (see :mod:`rmptree.world.mesh`).

Every obstacle takes ``name=``, ``velocity=``, ``angular_velocity=`` and ``trajectory=`` (t → (position or
pose, velocity[, angular velocity])), and can be moved between steps by setting ``pose``, ``position``,
``rotation``, its velocities or its shape parameters.
"""

from .errors import ObstacleError, TrajectoryError, UnknownObstacleError, WorldError
from .mesh import Mesh
from .obstacle import Obstacle
from .shapes import Box, Capsule, Cylinder, Plane, Sphere
from .world import Proximity, SignedDistance, World

__all__ = [
    "World",
    "Obstacle",
    "Sphere",
    "Box",
    "Capsule",
    "Cylinder",
    "Plane",
    "Mesh",
    "SignedDistance",
    "Proximity",
    "WorldError",
    "ObstacleError",
    "TrajectoryError",
    "UnknownObstacleError",
]
