"""Global guidance: a reach tree that follows a collision-free path planned by OMPL (:mod:`rmptree.plan`).

- :class:`GuidedReachTree` (:mod:`.tree`): ``presets.reach(..., plan=True)``'s tree, the reach tree with
  one more branch, ``path: PathError → PathAttractor``, and its pose target and posture leaves gated until
  the path's end; it plans, follows, replans and falls back to the reactive tree (the module docstring).
- :class:`GuidanceSettings` and :class:`Guidance` (:mod:`.settings`): how it is told to plan
  (``reach(..., plan_options={...})``) and what it did (``tree.guidance``).
- :class:`PathError`, :class:`PathAttractor`, :class:`Gated`, :func:`blend` (:mod:`.follow`): the path's
  map and leaf, the gate on the pose leaves, and the gate's blend.

The path map and leaves live here, with the tree that moves them, rather than in ``rmptree.maps`` and
``rmptree.leaves``: the map is a planned path's (a :class:`~rmptree.plan.ConfigurationPath`), and the
maps and leaves every tree is built of import nothing of the planner. The drawing of a guided tree's plan
is the recorder's (:mod:`rmptree.record.guidance`, reading ``tree.guidance``): the
:class:`~rmptree.record.Recorder` draws every tree and imports nothing of the planner either. The guided
tree's obstacle map, :class:`~rmptree.maps.ReleasedDistances`, is a map like the others (it needs no path).
"""

from .follow import LOOKAHEAD, Gated, PathAttractor, PathError, blend
from .settings import Guidance, GuidanceSettings
from .tree import GATED_LEAVES, PATH_WEIGHTS, GuidedReachTree

__all__ = [
    "GuidedReachTree",
    "GuidanceSettings",
    "Guidance",
    "PathError",
    "PathAttractor",
    "Gated",
    "blend",
    "LOOKAHEAD",
    "PATH_WEIGHTS",
    "GATED_LEAVES",
]
