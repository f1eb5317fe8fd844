"""The errors of :mod:`rmptree.plan`: each is an :class:`~rmptree.errors.RmpTreeError` and the matching
built-in, raised where the bad input enters, and says what to do about it."""

from __future__ import annotations

from ..errors import ParameterError, RmpTreeError


class PlanningError(RmpTreeError):
    """Base of the planning errors."""


class OmplMissingError(PlanningError, ImportError):
    """OMPL (the Python package ``ompl``) is not installed: ``pip install 'rmptree[plan]'``."""


class UnknownPlannerError(PlanningError, ValueError):
    """A planner name OMPL's Python bindings do not have; ``names`` lists the ones they do."""

    def __init__(self, message: str, names: tuple[str, ...] = ()):
        super().__init__(message)
        self.names = tuple(names)


class TimeLimitError(PlanningError, ParameterError):
    """A planning time limit that is not a positive number of seconds."""


class StateInCollisionError(PlanningError, ValueError):
    """A configuration the planner was given collides (its collision spheres, with the margin, overlap an
    obstacle): ``which`` ("start" or "goal"), ``link`` and ``obstacle`` name the deepest pair, ``clearance``
    [m] is that sphere's clearance (negative: overlapping; below the margin, in any case)."""

    def __init__(self, message: str, which: str, link: str, obstacle: str, clearance: float):
        super().__init__(message)
        self.which, self.link, self.obstacle, self.clearance = which, link, obstacle, clearance


class StartInCollisionError(StateInCollisionError):
    """The start configuration collides: planning is refused (the message names the link and obstacle)."""


class GoalInCollisionError(StateInCollisionError):
    """The goal configuration collides: planning is refused (the message names the link and obstacle)."""


class NoIKSolutionError(PlanningError, ValueError):
    """No collision-free configuration reaches the goal pose from any seed. ``best`` is the best attempt (the
    configuration (dof,) rad, or None), ``error`` its position error [m], ``angle`` its orientation error
    [rad] (None for a position goal), ``clearance`` its mesh clearance [m] (negative: in contact), with
    ``link`` and ``obstacle`` the closest pair."""

    def __init__(
        self, message: str, best=None, error=None, angle=None, clearance=None, link=None, obstacle=None
    ):
        super().__init__(message)
        self.best, self.error, self.angle = best, error, angle
        self.clearance, self.link, self.obstacle = clearance, link, obstacle
