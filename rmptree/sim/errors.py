"""The errors of ``rmptree.sim``: a model that cannot be built, a simulation that cannot run, MuJoCo missing.

Every one derives from :class:`~rmptree.errors.RmpTreeError`.
"""

from __future__ import annotations

from ..errors import RmpTreeError

EXTRA = "sim"  # the optional dependency's extra: pip install 'rmptree[sim]'


class SimError(RmpTreeError, ValueError):
    """A MuJoCo model that cannot be built from a robot or a world (a robot without a URDF, a joint or an
    obstacle kind MuJoCo cannot represent, a mesh that does not load), or a simulation asked for what it
    cannot do (a tree whose root is not the robot's joints, a bad gain or rate); the message names what was
    wrong and where."""


class MissingSimulatorError(SimError, ImportError):
    """MuJoCo (the package ``mujoco``) is not installed; it is the optional extra ``sim``."""
