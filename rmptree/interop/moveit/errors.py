"""The errors of the MoveIt import and export. Both derive from :class:`~rmptree.errors.ConfigError`."""

from __future__ import annotations

from ...errors import ConfigError


class MoveItError(ConfigError):
    """A planning scene or motion request that cannot be read (malformed YAML, a missing key, a value of the
    wrong type or range, an unknown frame or joint), or a World that cannot be written. The message names the
    file (``<planning scene>`` for a dict), the collision object or constraint, and the field, e.g.
    ``scene0001.yaml: collision object 'Can1': world.collision_objects[0].primitives[0].dimensions: a cylinder
    needs 2 values [height, radius], got 3``."""


class UnsupportedShapeError(MoveItError):
    """A shape with no exact counterpart on the other side: a MoveIt cone, prism, plane or octomap read into a
    World, or an rmptree ``Plane`` (a half-space) written as a planning scene. The message says why."""


class MoveItWarning(UserWarning):
    """A planning scene has parts rmptree does not read (objects attached to the robot, unknown keys); they
    are skipped and listed on the result's ``ignored``."""
