"""Leaves: a metric and a policy on a node of the task tree."""

from .base import Leaf
from .generic import Function, Quadratic
from .rmpflow import CollisionAvoidance, Damper, GoalAttractor

__all__ = ["Leaf", "GoalAttractor", "CollisionAvoidance", "Damper", "Quadratic", "Function"]
