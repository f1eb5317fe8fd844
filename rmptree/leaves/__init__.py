"""Leaves: a metric and a policy on a node of the task tree.

Two arm families: the RMPflow leaves (``GoalAttractor`` and ``arm``'s ``PostureTarget``,
``JointLimitAvoidance``, ``VelocityCap``, ``AxisTarget``; geometric) and the Isaac Sim / Lula-style set
``leaves.lula`` (acceleration policies with the Franka defaults).
"""

from . import lula
from .arm import AxisTarget, JointLimitAvoidance, PostureTarget, VelocityCap
from .avoidance import ObstacleAvoidance
from .base import Leaf, Silent, silent
from .generic import Function, Quadratic
from .rmpflow import CollisionAvoidance, Damper, GoalAttractor

__all__ = [
    "Leaf",
    "Silent",
    "silent",
    "GoalAttractor",
    "CollisionAvoidance",
    "Damper",
    "Quadratic",
    "Function",
    "PostureTarget",
    "JointLimitAvoidance",
    "VelocityCap",
    "AxisTarget",
    "ObstacleAvoidance",
    "lula",
]
