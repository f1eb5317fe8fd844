"""12 · The planar 3-link arm threads its links between pegs to reach in and out of a ring.

Five pegs stand on a ring of radius 0.8 m around the arm's base, in its plane of motion; the goals lie
inside and outside the ring, so the arm's last links must pass through the gaps. The tree is the same
``presets.reach(robot, goal, world=world)`` as on the Panda: the planar arm's 22 collision spheres against
the pegs, one avoidance leaf, the goal attractor, posture, joint limits, velocity cap and damping.

What to look at (top view): the spheres turning orange as a link slips between two pegs, the avoidance
arrows, and the plots of each leaf's metric weight: the obstacle leaf takes over in the gaps.

Run it with ``rmptree demo planar-maze``, then ``rmptree replay logs/planar_maze.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree.record import announce, default_log_dir, record_sequence
from rmptree.world import Cylinder


def polar(radius: float, degrees: float) -> list[float]:
    """A point of the arm's plane (z = 0) at ``radius`` m and ``degrees`` from the x axis."""
    a = np.radians(degrees)
    return [radius * np.cos(a), radius * np.sin(a), 0.0]


# 1. The maze: pegs of radius 7 cm on the ring; goals inside (r ≤ 0.5 m) and outside (r ≥ 1 m) it.
PEGS = [Cylinder(polar(0.8, a), 0.07, 0.4, name=f"peg_{a}") for a in (-100, -40, 15, 80, 140)]
GOALS = [
    ("in, middle", polar(0.45, 50)),
    ("out, right", polar(1.05, -10)),
    ("in, front", polar(0.5, -10)),
    ("out, low", polar(1.0, -70)),
    ("in, low", polar(0.5, -70)),
    ("in, left", polar(0.5, 110)),
    ("out, left", polar(1.0, 110)),
]
DT = 1 / 120  # s
EYE = ((0.0, -1.3, 2.3), (0.0, 0.05, 0.0))  # the viewer's camera: (position, look-at), m
TIMEOUT = 6.0  # s per goal
MAX_STEPS = round(len(GOALS) * TIMEOUT / DT)


def build() -> rt.TargetSequence:
    robot = rt.robots.load("planar3")
    tree = rt.presets.reach(robot, GOALS[0][1], world=rt.World(PEGS))
    return rt.TargetSequence(tree, GOALS, hold=0.2, timeout=TIMEOUT)


# 2. The recording: the pegs, the arm, its spheres by clearance, the avoidance arrows, the leaves' weights.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "planar_maze.rrd"
    if out.is_dir():
        out = out / "planar_maze.rrd"
    seq = build()
    steps = MAX_STEPS if steps is None else steps
    traj = record_sequence(seq, out, dt=DT, steps=steps, eye=EYE)
    print(seq.summary(traj, "planar-maze"))
    announce(out)
    return out


if __name__ == "__main__":
    main()
