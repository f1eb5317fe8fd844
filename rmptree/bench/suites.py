"""The ``core``, ``robot`` and ``world`` suites: the median time of one ``Tree.resolve`` per case, as table
rows ``(label, median µs, reference µs, target µs)`` (NaN where a case has no reference or no target).

- ``core``: (a) the RMPflow 2-D example (1 goal, 1 obstacle, 1 damper) and (b) a 10-robot formation (a
  20-D root, a 2-D node per robot with a GoalAttractor, one node per robot pair (45) with a
  CollisionAvoidance on ‖yᵢ − yⱼ‖/R − 1). The reference numpy RMPflow takes 113 µs and 4.3 ms.
- ``robot``: the Panda ``presets.reach`` tree plus its ~50 collision spheres (no obstacles), with the
  breakdown: kinematics, sphere map, leaves, solve.
- ``world``: the Panda reach tree avoiding worlds of 10, 100 and 1000 random spheres and boxes (influence
  0.3 m), most far from the arm and a few within reach; then the growth with obstacles near the arm.
"""

from __future__ import annotations

from .. import maps
from .breakdown import resolve_breakdown
from .cases import active_pairs, formation, panda_reach_tree, panda_world_tree, point_example, resolve_step
from .timing import median_us

Row = tuple[str, float, float, float]  # (label, median µs, reference µs, target µs)
NAN = float("nan")


def bench_core() -> list[Row]:
    """One resolve of the 2-D example and of the 10-robot formation, against the reference numpy RMPflow."""
    rows = []
    for label, build, reference, target in (
        ("(a) 2-D example: 1 goal, 1 obstacle, damper", point_example, 113.0, 25.0),
        ("(b) 10-robot formation: 20-D, 10 goals, 45 pairs", formation, 4300.0, 400.0),
    ):
        tree, q, qd = build()
        rows.append((label, median_us(lambda t=tree, q=q, qd=qd: t.resolve(q, qd)), reference, target))
    return rows


def bench_robot() -> list[Row]:
    """One resolve on the Panda reach tree with ~50 spheres, and where its time goes."""
    tree, robot, q, qd = panda_reach_tree()
    spheres = next(n.map for n in tree.nodes() if isinstance(n.map, maps.LinkSpheres))
    total = median_us(resolve_step(tree, robot, q, qd))
    part = resolve_breakdown(tree, robot, q, qd, spheres)
    rest = total - part["kinematics"] - part["spheres"] - part["leaves"] - part["solve"]
    label = f"Panda reach tree + {len(spheres.radii)} spheres"
    return [
        (f"{label}: resolve", total, NAN, 100.0),
        ("  kinematics (pinocchio + shared state)", part["kinematics"], NAN, NAN),
        ("  LinkSpheres map (batched, state cached)", part["spheres"], NAN, NAN),
        ("  leaves", part["leaves"], NAN, NAN),
        ("  metric solve", part["solve"], NAN, NAN),
        ("  the rest: other maps, pullback, checks", rest, NAN, NAN),
    ]


# (label, obstacles, of which near the arm, target µs) of the world suite's rows after the reference
WORLD_CASES = (
    ("(a)", 10, 3, 150.0),
    ("(b)", 100, 3, 300.0),
    ("(c)", 1000, 3, 2000.0),
    ("", 100, 0, NAN),
    ("", 100, 10, NAN),
    ("", 100, 30, NAN),
    ("", 1000, 30, NAN),
    ("", 1000, 100, NAN),
)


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
    return rows
