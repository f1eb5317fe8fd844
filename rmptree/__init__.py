"""rmptree: robot motion from trees of smooth maps (Riemannian Motion Policies).

A task tree's root is the configuration space; its edges are smooth maps (``rmptree.maps``), its nodes carry
leaves (``rmptree.leaves``) holding a metric and a policy. One pushforward/pullback pass gives the root metric
and the first-order natural-gradient step (``Tree.natural_gradient``) or the second-order RMPflow
acceleration (``Tree.resolve``).
"""

from . import errors, leaves, linalg, maps, surfaces
from .check import MapCheck, check_map
from .errors import RmpTreeError
from .results import LeafTerm, NaturalGradient, Resolved
from .rollout import Descent, Trajectory, descend, rollout
from .tree import Node, Tree, TreeError

__version__ = "0.1.0"

__all__ = [
    "Tree",
    "Node",
    "TreeError",
    "maps",
    "leaves",
    "linalg",
    "surfaces",
    "errors",
    "RmpTreeError",
    "check_map",
    "MapCheck",
    "rollout",
    "descend",
    "Trajectory",
    "Descent",
    "Resolved",
    "NaturalGradient",
    "LeafTerm",
]
