"""The ``core``, ``robot`` and ``world`` suites: the median time of one ``Tree.resolve`` per case, as table
rows ``(label, median µs, reference µs, target µs)`` (NaN where a case has no reference or no target).

- ``core``: (a) the RMPflow 2-D example (1 goal, 1 obstacle, 1 damper) and (b) a 10-robot formation (a
  20-D root, a 2-D node per robot with a GoalAttractor, one node per robot pair (45) with a
  CollisionAvoidance on ‖yᵢ − yⱼ‖/R − 1); the reference is a numpy RMPflow's time on the same trees.
- ``robot``: the Panda ``presets.reach`` tree plus its ~50 collision spheres (no obstacles), through the
  compiled plan (``rmptree.compiled``) and through the Python passes, with the kinematics and the solve.
- ``world``: the Panda reach tree avoiding worlds of 10, 100 and 1000 random spheres and boxes (influence
  0.3 m), most far from the arm and a few within reach; then the growth with obstacles near the arm; then
  ``Tree.resolve_many`` at 1000 states (wall time per state: its kernel runs on every core).
"""

from __future__ import annotations

from ... import maps
from .breakdown import resolve_breakdown
from .cases import (
    active_pairs,
    formation,
    panda_reach_tree,
    panda_sphere_world_tree,
    panda_world_tree,
    point_example,
    resolve_step,
)
from .timing import median_us

Row = tuple[str, float, float, float]  # (label, median µs, reference µs, target µs)
NAN = float("nan")


def bench_core() -> list[Row]:
    """One resolve of the 2-D example and of the 10-robot formation, against the reference numpy RMPflow."""
    rows = []
    for label, build, reference, target in (
        ("(a) 2-D example: 1 goal, 1 obstacle, damper", point_example, 113.0, 11.0),
        ("(b) 10-robot formation: 20-D, 10 goals, 45 pairs", formation, 4300.0, 400.0),
    ):
        tree, q, qd = build()
        rows.append((label, median_us(lambda t=tree, q=q, qd=qd: t.resolve(q, qd)), reference, target))
    return rows


def bench_robot() -> list[Row]:
    """One resolve on the Panda reach tree with ~50 spheres, compiled and on the Python passes, and two of
    its parts."""
    tree, robot, q, qd = panda_reach_tree()
    spheres = next(n.map for n in tree.nodes() if isinstance(n.map, maps.LinkSpheres))
    total = median_us(resolve_step(tree, robot, q, qd))
    python = median_us(resolve_step(python_passes(tree), robot, q, qd))
    part = resolve_breakdown(tree, robot, q, qd, spheres)
    label = f"Panda reach tree + {len(spheres.radii)} spheres"
    return [
        (f"{label}: resolve", total, NAN, 40.0),
        ("  the same on the Python passes (compiled=False)", python, NAN, NAN),
        ("  kinematics (pinocchio + shared state)", part["kinematics"], NAN, NAN),
        ("  metric solve", part["solve"], NAN, NAN),
    ]


def python_passes(tree):
    """``tree`` set to resolve through the Python passes (its own object: the bench builds one per case)."""
    tree.compiled = False
    return tree


# (label, obstacles, of which near the arm, target µs) of the world suite's rows after the reference
WORLD_CASES = (
    ("(a)", 10, 3, 50.0),
    ("(b)", 100, 3, 300.0),
    ("(c)", 1000, 3, 60.0),
    ("", 100, 0, NAN),
    ("", 100, 10, NAN),
    ("", 100, 30, NAN),
    ("", 1000, 30, NAN),
    ("", 1000, 100, 150.0),
)
MANY = 1000  # states of the resolve_many row
# Geometric fabrics (tud-amr fabrics 0.10) exported to C and compiled, same Panda and goal, N spheres as
# obstacles: µs per step on the project's 2-core machine, the reference column of the rows below (the setup
# and fabrics' interpreted times: docs/benchmarks.md, "Against geometric fabrics").
FABRICS_COMPILED = {1: 14.0, 5: 65.0, 10: 142.0, 20: 249.0}


def bench_world() -> list[Row]:
    """One resolve on the Panda reach tree avoiding 10, 100, 1000 obstacles (3 near the arm), then with more
    obstacles near the arm; each label gives the active (sphere, obstacle) pairs."""
    reference = median_us(resolve_step(*panda_world_tree(None, 0)))
    rows = [("Panda reach tree, no world (reference)", reference, NAN, NAN)]
    for label, n, near, target in WORLD_CASES:
        tree, robot, q, qd = panda_world_tree(n, near, seed=n + near)
        name = f"{n} obstacles, {near} near: {active_pairs(tree, q, qd)} pairs"
        timed = median_us(resolve_step(tree, robot, q, qd))
        rows.append((f"{label} {name}" if label else f"  {name}", timed, NAN, target))
        if label == "(a)":
            python = median_us(resolve_step(python_passes(tree), robot, q, qd))
            rows.append(("    the same on the Python passes (compiled=False)", python, NAN, NAN))
    for n, reference in FABRICS_COMPILED.items():
        tree, robot, q, qd = panda_sphere_world_tree(n)
        label = f"  fabrics setup: {n} sphere{'s' if n > 1 else ''} near the arm, {active_pairs(tree, q, qd)} pairs"
        rows.append((label, median_us(resolve_step(tree, robot, q, qd)), reference, NAN))
    rows.append(
        (
            f"resolve_many, {MANY} states, 10 obstacles: per state (wall, {cores()} cores)",
            many_us(),
            NAN,
            10.0,
        )
    )
    return rows


def cores() -> int:
    import numba

    return numba.get_num_threads()


def many_us() -> float:
    """µs of wall time per state of one ``resolve_many`` at :data:`MANY` seeded states of case (a)'s world:
    the median of 7 calls."""
    import time

    import numpy as np

    tree, robot, q, qd = panda_world_tree(10, 3, seed=13)
    rng = np.random.default_rng(0)
    Q = np.clip(q + 0.3 * rng.normal(size=(MANY, robot.dof)), robot.lower, robot.upper)
    QD = 0.3 * rng.normal(size=(MANY, robot.dof))
    tree.resolve_many(Q, QD)
    times = []
    for _ in range(7):
        start = time.perf_counter()
        tree.resolve_many(Q, QD)
        times.append(time.perf_counter() - start)
    return sorted(times)[3] / MANY * 1e6
