"""Planning for the tree: a collision-free path in configuration space from OMPL, and the goal configurations
it leads to; the tree that follows the path is :mod:`rmptree.guidance`'s. Optional: the planner needs the
extra ``plan`` (``pip install 'rmptree[plan]'``, that is OMPL's Python bindings, ``ompl>=2.0``); everything
else here is plain numpy.

Planning (:mod:`.ompl`, :mod:`.validity`, :mod:`.smoothing`, :mod:`.approach`):

- :func:`plan` ``(robot, world, start, goal, *, planner="RRTConnect", time_limit=1.0, margin=0.01, ...)``
  → :class:`PlanResult`: OMPL's planner over the joint box, states valid when every collision sphere keeps
  ``margin`` [m] off every obstacle (funnels at the ends decided on the meshes), motions checked in batches,
  then OMPL's vertex reduction, random shortcuts and Chaikin corner cutting. The straight segment, when it is
  free, is the path without OMPL (``status`` "direct"). No path in time is a result (``success`` False).
- :func:`planner_names`: OMPL's geometric planners by name (for ``plan(planner=...)``).
- :class:`StateValidity`, :class:`FunnelValidity`: the validity :func:`plan` uses, for a check of your own
  (``valid_many``, ``motion_valid``, ``path_valid``).

Goal configurations (:mod:`.ik`):

- :func:`goal_configurations` ``(tree, seeds, checker, ..., restarts=0)`` → [:class:`IKSolution`]:
  collision-free IK: the tree's own first-order descent from the seeds (:func:`seeds_for`), then
  ``restarts`` random seeds through a compiled damped least squares on the pose (:mod:`.ik_kernels`), judged
  by the spheres and then the meshes; :class:`NoIKSolutionError` with the seeds
  tried and the best attempt otherwise.

Following (:mod:`.path`; the map and leaves are :mod:`rmptree.guidance`'s, importable from here too, at their
first use: the guidance package imports this one):

- :class:`ConfigurationPath`: a polyline γ(s) in configuration space by arc length s (rad): ``point(s)``,
  ``project(q, lo, hi)``, ``resampled(step)``, ``samples(count)``.
- :class:`PathError`: the map y = q − γ(min(s + L, S)), J = I, from the configuration to a point a look-ahead
  L beyond the progress s, which ``advance(q)`` moves along the path (never back).
- :class:`PathAttractor`: the leaf on it, metric w·I, force −w·k·y/√(1 + ‖y‖²/θ²) − w·d·ẏ.
- :class:`Gated`: a leaf scaled by a gate g ∈ [0, 1]; :func:`blend` the gate that hands over to the pose
  target over the path's last stretch.

Errors (:mod:`.errors`, each an :class:`~rmptree.errors.RmpTreeError` and the matching built-in):
:class:`PlanningError` the base; :class:`OmplMissingError` (no OMPL: names the extra), :class:`TimeLimitError`
(a time limit ≤ 0), :class:`UnknownPlannerError` (lists OMPL's names), :class:`StartInCollisionError` /
:class:`GoalInCollisionError` (name the link and obstacle), :class:`NoIKSolutionError` (the best attempt's
errors and clearance).

The tree that plans and follows is :func:`rmptree.presets.reach` with ``plan=True``
(:class:`~rmptree.guidance.GuidedReachTree`).
"""

from . import ik_kernels  # noqa: F401  (the compiled solver, for a check of your own)
from .errors import (
    GoalInCollisionError,
    NoIKSolutionError,
    OmplMissingError,
    PlanningError,
    StartInCollisionError,
    StateInCollisionError,
    TimeLimitError,
    UnknownPlannerError,
)
from .ik import IKSolution, goal_configurations, seeds_for
from .ompl import DEFAULT_PLANNER, PlanResult, plan, planner_names
from .path import ConfigurationPath
from .validity import FunnelValidity, StateValidity

_FOLLOWING = ("PathError", "PathAttractor", "Gated", "blend")  # rmptree.guidance's, imported at first use

__all__ = [
    "plan",
    "planner_names",
    "PlanResult",
    "DEFAULT_PLANNER",
    "StateValidity",
    "FunnelValidity",
    "goal_configurations",
    "seeds_for",
    "IKSolution",
    "ConfigurationPath",
    "PathError",
    "PathAttractor",
    "Gated",
    "blend",
    "PlanningError",
    "OmplMissingError",
    "TimeLimitError",
    "UnknownPlannerError",
    "StateInCollisionError",
    "StartInCollisionError",
    "GoalInCollisionError",
    "NoIKSolutionError",
]


def __getattr__(name: str):
    if name in _FOLLOWING:
        from ..guidance import follow

        return getattr(follow, name)
    raise AttributeError(f"module 'rmptree.plan' has no attribute {name!r}")
