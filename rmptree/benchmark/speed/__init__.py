"""``rmptree bench``: median timings of the hot path, printed as a table (a benchmark, never a test).

Times are the process's CPU time (``time.process_time``): on a shared machine the wall clock also counts the
time the scheduler gives other jobs (``--wall`` measures that instead).

Suites:
- ``record``: what recording a Panda rollout at the default display rate adds to its control loop.
- ``robot``: one ``Tree.resolve`` on the Panda with the ``presets.reach`` tree plus its ~50 collision spheres
  (no obstacles), with the breakdown: kinematics, sphere map, leaves, solve.
- ``world``: one ``Tree.resolve`` on the Panda with ``presets.reach(robot, target, world=...)`` (its ~50
  spheres against the world's obstacles, influence 0.3 m) for worlds of 10, 100 and 1000 random spheres and
  boxes, most far from the arm and a few within reach; then the growth with obstacles near the arm.
- ``speed``: the core, robot and world cases in one table with their spread, plus the time against the
  number of obstacles and of spheres (a JSON and a plot in examples/benchmarks/).
- ``core``: one ``Tree.resolve`` on (a) the RMPflow 2-D example (1 goal, 1 obstacle, 1 damper) and (b) a
  10-robot formation (a 20-D root, a 2-D node per robot with a GoalAttractor, one node per robot pair (45)
  with a CollisionAvoidance on ‖yᵢ − yⱼ‖/R − 1); the reference column is a numpy RMPflow's time on them.

The package, imports going down the list: :mod:`.command` (the entry point :func:`main`: options, the
table), :mod:`.speed` (the ``speed`` table, its JSON and plot), :mod:`.recording` (the ``record`` suite),
:mod:`.suites` (``core``, ``robot``, ``world``), :mod:`.breakdown` (one resolve timed part by part),
:mod:`.cases` (the trees, states and worlds timed), :mod:`.timing` (the
clock and :func:`median_us`).
"""

from .cases import formation, panda_reach_tree, panda_world_tree, point_example, random_world
from .command import main
from .timing import median_us

__all__ = [
    "main",
    "median_us",
    "point_example",
    "formation",
    "panda_reach_tree",
    "panda_world_tree",
    "random_world",
]
