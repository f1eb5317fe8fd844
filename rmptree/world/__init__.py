"""Obstacles and their signed distances: ``World([Sphere(...), Box(...), ...]).signed_distance(points)``.

Shapes (positions in m, world frame): ``Sphere(center, radius)``, ``Box(center, size, rotation=None)`` (full
side lengths), ``Capsule(a, b, radius)``, ``Cylinder(center, radius, height, rotation=None)`` (axis its own
z, flat caps), ``Plane(point, normal)`` (the half-space behind it) and ``Mesh(mesh_or_path, pose=None)``.
The analytic shapes' distances are exact; a mesh's comes from python-fcl, with the inside decided by
trimesh for a watertight mesh and the convex hull used for any other (see :mod:`rmptree.world.mesh`).

Every obstacle takes ``name=``, ``velocity=``, ``angular_velocity=`` and ``trajectory=`` (t → (position or
pose, velocity[, angular velocity])), and can be moved between steps by setting ``pose``, ``position``,
``rotation``, its velocities or its shape parameters. A new kind of obstacle subclasses :class:`Obstacle`
(its docstring lists what to write). ``obstacle.snapshot()`` reads one's state without reaching into it.

A kind is declared once, in its class: its distance (a compiled formula, ``kernel_row``, or its own
vectorised ``distance``) serves the World's queries, the tree's obstacle pairs and the planner alike, and its
solid (``solid()``, or a ``collision_mesh()``) the contact check, MuJoCo, MoveIt files and the drawings.

Modules: ``world`` (the World: membership, names, motion), ``packing`` (the obstacles packed by kind, kept
up to date), ``queries`` (the dense and sparse point queries), ``pairs`` (the robot's sphere-pair query and
its Verlet list), ``obstacle`` (the base class and its snapshot), ``shapes`` and ``mesh`` (the kinds),
``primitives`` and ``rounded`` (the compiled formulas), ``solid`` (what a kind is as a solid), ``checks``
(input checks), ``_numeric``.
"""

from .errors import ObstacleError, TrajectoryError, UnknownObstacleError, WorldError
from .mesh import Mesh
from .obstacle import Obstacle, ObstacleSnapshot
from .pairs import SKIN, SpherePairQuery, SpherePairs
from .queries import Proximity, SignedDistance
from .shapes import AnalyticShape, Box, Capsule, Cylinder, Plane, Sphere
from .solid import Solid
from .world import World

__all__ = [
    "World",
    "Obstacle",
    "ObstacleSnapshot",
    "AnalyticShape",
    "Solid",
    "Sphere",
    "Box",
    "Capsule",
    "Cylinder",
    "Plane",
    "Mesh",
    "SignedDistance",
    "Proximity",
    "SpherePairQuery",
    "SpherePairs",
    "SKIN",
    "WorldError",
    "ObstacleError",
    "TrajectoryError",
    "UnknownObstacleError",
]
