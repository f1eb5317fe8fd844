"""The exceptions rmptree raises. Every one derives from :class:`RmpTreeError`.

Each error is raised where the bad input enters (a map added to a node, a state passed to a solver, a leaf's
output), and its message names the node or leaf and what was wrong.
"""

from __future__ import annotations


class RmpTreeError(Exception):
    """Base of every error rmptree raises."""


class ShapeError(RmpTreeError, ValueError):
    """An array, a map or a state has the wrong shape for where it is used."""


class NonFiniteError(RmpTreeError, ValueError):
    """A NaN or an infinity was given or produced (a state, a map's output, a leaf's metric or force)."""


class MetricError(RmpTreeError, ValueError):
    """A metric that is not symmetric positive semi-definite."""


class RankError(RmpTreeError, ValueError):
    """A matrix formula that needs full rank was given a rank-deficient matrix."""


class SingularMetricError(RmpTreeError, ArithmeticError):
    """The root metric is singular and the solver was asked not to fall back to a pseudoinverse."""


class MapCheckError(RmpTreeError, AssertionError):
    """A map's Jacobian or J̇ẋ disagrees with finite differences (raised by ``MapCheck.raise_if_failed``)."""


class NoPotentialError(RmpTreeError, NotImplementedError):
    """A leaf without a potential was asked for one (the first-order solver needs ψ or ∇ψ)."""


class ParameterError(RmpTreeError, ValueError):
    """A leaf's or map's parameter is out of its valid range (a negative gain, a zero radius, ...)."""


class RobotError(RmpTreeError, ValueError):
    """A robot that cannot be built: a URDF that does not parse, a missing mesh, an unknown joint to lock,
    an unknown catalogue name, a joint type rmptree does not support."""


class UnknownFrameError(RobotError, KeyError):
    """A frame (or link, or joint) name the robot does not have; the message lists the closest names."""

    def __str__(self) -> str:  # KeyError would print the message with quotes
        return str(self.args[0]) if self.args else ""


class UnknownNameError(RmpTreeError, KeyError):
    """A node or leaf name a tree does not have (``tree.leaves_by_name["goal"]``); the message lists the names
    it has, closest first."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class SphereFileError(RobotError):
    """A collision-sphere file that does not parse or does not match its robot."""


class LimitError(RmpTreeError, ValueError):
    """A state outside the robot's joint limits where it must not be (e.g. the start of a rollout)."""


class NotSupportedError(RmpTreeError, NotImplementedError):
    """A feature that is not offered (e.g. the contact check of an obstacle kind without a ``collision_mesh()``)."""


class ConfigError(RmpTreeError, ValueError):
    """A configuration file (e.g. an Isaac Sim / Lula YAML) that does not parse or has a key of the wrong type."""


class UnreachableTargetWarning(UserWarning):
    """A reach target farther from the arm's first joint than its links can stretch (``Robot.reach_radius``):
    the tree will pull towards it and stop short. A warning, not an error: the motion is still well defined."""
