"""The errors of ``rmptree.world``: bad obstacles, bad trajectories, unknown obstacle names.

Kept here until they move to :mod:`rmptree.errors`; every one derives from :class:`RmpTreeError`.
"""

from __future__ import annotations

from ..errors import RmpTreeError


class WorldError(RmpTreeError, ValueError):
    """A world or an obstacle that cannot be used; the message names the obstacle and what was wrong."""


class ObstacleError(WorldError):
    """An obstacle parameter out of range: a zero or negative size, a non-finite or non-rigid pose, a zero
    normal, an empty mesh or one whose convex hull is flat, a mesh file that does not load."""


class TrajectoryError(WorldError):
    """An obstacle's ``trajectory(t)`` raised, or returned something that is not a valid pose and velocity.

    The obstacle keeps its last valid pose and velocity.
    """


class UnknownObstacleError(WorldError, KeyError):
    """An obstacle name (or index) the world does not have; the message lists the names it has."""

    def __str__(self) -> str:  # KeyError would print the message with quotes
        return str(self.args[0]) if self.args else ""
