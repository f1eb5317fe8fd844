"""10 · The Panda reaches into the four compartments of a shelf, each through its opening.

The shelf is seven boxes (three boards, two sides, a back and a divider); the tree is
``presets.reach(robot, goal, world=world)`` as in ``panda-obstacles``. A reactive policy cannot plan its way
out of one compartment and into the next, so each cell is visited as a person would: a point in front of
its opening, the point inside, and back out (``rt.TargetSequence``). The independent mesh check reports the
clearance.

What to look at: the spheres turning orange and red as the hand enters a compartment, the avoidance arrows
holding the forearm off the boards, and the plots of the goal error and the mesh clearance.

Run it with ``rmptree demo panda-shelf``, then ``rmptree replay logs/panda_shelf.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import rmptree as rt
from rmptree.record import announce, default_log_dir, record_sequence
from rmptree.world import Box

# 1. The shelf (m): its front at x = 0.55, 0.3 deep, 0.8 wide, boards 2 cm thick at three heights.
FRONT, DEPTH, WIDTH, BOARD = 0.55, 0.3, 0.8, 0.02
MIDDLE = FRONT + DEPTH / 2
SHELF = [
    Box([MIDDLE, 0.0, z], [DEPTH, WIDTH, BOARD], name=f"board_{i}") for i, z in enumerate((0.05, 0.35, 0.65))
]
SHELF += [
    Box([MIDDLE, 0.4, 0.35], [DEPTH, BOARD, 0.62], name="side_left"),
    Box([MIDDLE, -0.4, 0.35], [DEPTH, BOARD, 0.62], name="side_right"),
    Box([FRONT + DEPTH + BOARD / 2, 0.0, 0.35], [BOARD, WIDTH, 0.62], name="back"),
    Box([MIDDLE, 0.0, 0.35], [DEPTH, BOARD, 0.6], name="divider"),
]
CELLS = [
    ("lower left", 0.2, 0.18),
    ("upper right", -0.2, 0.5),
    ("upper left", 0.2, 0.5),
    ("lower right", -0.2, 0.18),
]
GOALS = []
for cell, y, z in CELLS:  # in front of the opening, inside, and out again
    GOALS += [
        (f"before {cell}", [0.42, y, z]),
        (f"into {cell}", [0.72, y, z]),
        (f"out of {cell}", [0.42, y, z]),
    ]
DT = 1 / 120  # s
EYE = ((-0.4, -1.4, 1.0), (0.55, 0.0, 0.35))  # the viewer's camera: (position, look-at), m
TIMEOUT = 6.0  # s per goal
MAX_STEPS = round(len(GOALS) * TIMEOUT / DT)


# 2. The tree, the goal sequence and the mesh contact check.
def build() -> tuple[rt.TargetSequence, rt.ContactChecker]:
    robot = rt.robots.load("panda")
    world = rt.World(SHELF)
    tree = rt.presets.reach(robot, GOALS[0][1], world=world)
    return rt.TargetSequence(tree, GOALS, hold=0.2, timeout=TIMEOUT), rt.ContactChecker(robot, world)


# 3. The recording, as in panda-obstacles.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "panda_shelf.rrd"
    if out.is_dir():
        out = out / "panda_shelf.rrd"
    seq, contact = build()
    steps = MAX_STEPS if steps is None else steps
    traj = record_sequence(seq, out, dt=DT, steps=steps, contact=contact, eye=EYE)
    print(seq.summary(traj, "panda-shelf"))
    announce(out)
    return out


if __name__ == "__main__":
    main()
