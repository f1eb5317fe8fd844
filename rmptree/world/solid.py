"""What an obstacle is as a solid, for the consumers of solids: the contact check (python-fcl), MuJoCo, MoveIt
scene files and the drawings (Rerun, the benchmark's pictures).

Each kind says it once, in :meth:`Obstacle.solid <rmptree.world.Obstacle.solid>`, as a
:class:`Solid` of the few solid types those consumers share; each consumer translates the types it takes
and refuses, with its own error naming the obstacle's kind, the ones it cannot (a MoveIt file has no
half-space). A kind of your own that writes only ``collision_mesh()`` is a mesh to all of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ObstacleError

# The solid types and how many sizes each takes, in the obstacle's own frame [m]:
SIZES = {
    "sphere": 1,  # (radius,), centred on the origin
    "box": 3,  # (sx, sy, sz) full side lengths, centred, along the axes
    "capsule": 2,  # (radius, length): the segment from −length/2 to length/2 on z, rounded by radius
    "cylinder": 2,  # (radius, height): axis z, centred, flat caps
    "plane": 0,  # the half-space z ≤ 0: z is the outward normal
    "mesh": 0,  # ``mesh``, a trimesh.Trimesh (its solid if watertight, else its convex hull)
}


@dataclass(frozen=True)
class Solid:
    """One solid in its obstacle's frame: ``type`` one of :data:`SIZES`' keys, ``size`` its sizes [m]
    (capsule and cylinder: radius first), ``mesh`` the triangles of a "mesh"."""

    type: str
    size: tuple[float, ...] = ()
    mesh: object = None

    def __post_init__(self):
        if self.type not in SIZES:
            raise ObstacleError(f"Solid: type must be one of {sorted(SIZES)}, got {self.type!r}")
        size = tuple(float(s) for s in self.size)
        if len(size) != SIZES[self.type] or not all(math.isfinite(s) and s >= 0.0 for s in size):
            raise ObstacleError(
                f"Solid({self.type!r}): expected {SIZES[self.type]} finite sizes ≥ 0 m, got {self.size!r}"
            )
        if (self.mesh is None) == (self.type == "mesh"):
            raise ObstacleError(f"Solid({self.type!r}): a mesh is given exactly when the type is 'mesh'")
        object.__setattr__(self, "size", size)


def solid_of(obstacle, consumer: str, error: type[Exception]) -> Solid:
    """``obstacle.solid()``, or ``error`` naming the consumer, the obstacle and what its kind lacks."""
    s = obstacle.solid()
    if s is None:
        raise error(
            f"{consumer}: obstacle {obstacle.name!r} is a {type(obstacle).__name__} (kind {obstacle.kind!r}), "
            "which has no solid to give: write its solid() or collision_mesh()"
        )
    return s


def unsupported(obstacle, s: Solid, consumer: str, error: type[Exception], why: str = "") -> Exception:
    """The error for a consumer that cannot take ``g``, a solid of ``obstacle``'s."""
    return error(
        f"{consumer}: obstacle {obstacle.name!r} is a {type(obstacle).__name__} (kind {obstacle.kind!r}) whose "
        f"solid is a {s.type!r}, which it cannot represent{': ' + why if why else ''}"
    )
