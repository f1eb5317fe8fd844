"""09 · The Panda reaches behind and around obstacles on a table without touching them.

The tree is ``rmptree.presets.reach(robot, goal, world=world)``: the standard arm tree plus one node of
distances from the arm's 49 collision spheres to the obstacles (``ObstacleDistances``, only the pairs within
0.3 m) with one avoidance leaf on all of them (``ObstacleAvoidance``, a geometric barrier). Four goals in
turn: behind a crate, beside a bottle, under a bar, past a ball; the table is an obstacle too. An independent
check on the arm's real collision meshes (python-fcl) measures the clearance at every step.

What to look at in the recording: the obstacles, the collision spheres coloured by their clearance (red at
contact, green beyond 15 cm), the avoidance forces as arrows at the spheres that feel them
(``tree/root/obstacles/...``), and the plots: the goal error, the mesh clearance, and each leaf's metric
weight, so you see when the obstacles took over from the goal.

Run it with ``rmptree demo panda-obstacles`` (the default of ``make demo``), then
``rmptree replay logs/panda_obstacles.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import rmptree as rt
from rmptree.record import announce, default_log_dir, record_sequence
from rmptree.world import Box, Capsule, Cylinder, Sphere

# 1. The scene (m, world frame; the Panda stands at the origin, the table top is at z = 0 in front of it).
OBSTACLES = [
    Box([0.6, 0.0, -0.02], [0.7, 1.2, 0.04], name="table"),
    Box([0.45, 0.0, 0.09], [0.1, 0.3, 0.18], name="crate"),
    Cylinder([0.5, 0.3, 0.2], 0.04, 0.4, name="bottle"),
    Sphere([0.42, -0.32, 0.35], 0.08, name="ball"),
    Capsule([0.75, -0.25, 0.42], [0.75, 0.25, 0.42], 0.03, name="bar"),
]
GOALS = [
    ("behind the crate", [0.62, 0.0, 0.25]),
    ("beside the bottle", [0.55, 0.42, 0.15]),
    ("under the bar", [0.75, 0.0, 0.3]),
    ("past the ball", [0.4, -0.5, 0.15]),
]
DT = 1 / 120  # s
EYE = ((1.3, -1.0, 0.8), (0.5, 0.0, 0.2))  # the viewer's camera: (position, look-at), m
TIMEOUT = 8.0  # s per goal
MAX_STEPS = round(len(GOALS) * TIMEOUT / DT)


# 2. The tree: a reach tree that avoids the world, stepped through the goals; a contact check on the meshes.
def build() -> tuple[rt.TargetSequence, rt.ContactChecker]:
    robot = rt.robots.load("panda")
    world = rt.World(OBSTACLES)
    tree = rt.presets.reach(robot, GOALS[0][1], world=world)
    return rt.TargetSequence(tree, GOALS, hold=0.3, timeout=TIMEOUT), rt.ContactChecker(robot, world)


# 3. The run, recorded: the world, the arm and its spheres by clearance, the avoidance arrows, the leaf weights.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "panda_obstacles.rrd"
    if out.is_dir():
        out = out / "panda_obstacles.rrd"
    seq, contact = build()
    steps = MAX_STEPS if steps is None else steps
    traj = record_sequence(seq, out, dt=DT, steps=steps, contact=contact, eye=EYE)
    print(seq.summary(traj, "panda-obstacles"))
    announce(out)
    return out


if __name__ == "__main__":
    main()
