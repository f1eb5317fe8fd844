"""rmptree: robot motion from trees of smooth maps (Riemannian Motion Policies).

A task tree's root is the configuration space; its edges are smooth maps (``rmptree.maps``), its nodes carry
leaves (``rmptree.leaves``) holding a metric and a policy. One pushforward/pullback pass gives the root metric
and the first-order natural-gradient step (``Tree.natural_gradient``) or the second-order RMPflow
acceleration (``Tree.resolve``). The hot path is compiled (numba, ``rmptree.compiled``): the first import
after installing compiles it (seconds, once), later imports read the cache.
"""

from . import compiled, errors, interop, leaves, linalg, maps, plan, presets, robots, surfaces, world
from ._version import __version__ as __version__
from .check import MapCheck, check_map
from .command_stage import Command, CommandStage
from .contact_check import Contact, ContactChecker, ContactReport
from .controller import Acceleration, Controller
from .errors import RmpTreeError
from .limits import Limits
from .record import Recorder
from .results import LeafTerm, NaturalGradient, Resolved
from .robot import Robot
from .rollout import Descent, Trajectory, descend, rollout
from .targets import TargetResult, TargetSequence
from .tree import Node, Tree, TreeError
from .world import World

__all__ = [
    "Tree",
    "Controller",
    "Acceleration",
    "Robot",
    "Recorder",
    "Node",
    "TreeError",
    "maps",
    "leaves",
    "linalg",
    "surfaces",
    "robots",
    "presets",
    "plan",
    "compiled",
    "world",
    "World",
    "interop",
    "errors",
    "RmpTreeError",
    "check_map",
    "MapCheck",
    "rollout",
    "descend",
    "Trajectory",
    "Limits",
    "CommandStage",
    "Command",
    "Descent",
    "ContactChecker",
    "ContactReport",
    "Contact",
    "Resolved",
    "NaturalGradient",
    "LeafTerm",
    "TargetSequence",
    "TargetResult",
]
