"""13 · Under the table: the reactive tree stalls above it, the guided tree plans a way round and reaches.

The goal is under a table top, the hand pointing forward (MotionBenchMaker's ``table_under_pick``, built by
hand from five boxes). The straight way down is blocked by the top: the reactive tree
(``presets.reach(robot, goal, world=world)``) settles above it, in a local minimum of its potential. The guided
tree (``presets.reach(..., plan=True)``) finds a goal configuration with its own collision-free IK, plans a
path with OMPL (RRT-Connect, the robot's collision spheres against the boxes) and follows it as one more leaf,
a point that runs along the path ahead of the arm; over the path's last stretch the pose target takes over.
Avoidance, joint limits and the jerk-limited command stage act all the way, as in every preset tree.

What to look at: the two arms side by side (the reactive one 1.2 m to the left, its table with it), the
planned path's end-effector trace and its ghosts (orange), the hand following it under the table, and the
plots: each arm's distance to the goal, the progress along the path and the pose target's gate.

Run it with ``rmptree demo panda-under-table``, then ``rmptree replay logs/panda_under_table.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree.record import Recorder, announce, default_log_dir, display_every
from rmptree.world import Box

# 1. The table (m): a top 3 cm thick at 30 cm, 30 cm deep from x = 0.47, 80 cm wide, on four legs.
TOP, FRONT, DEPTH, WIDTH, LEG = 0.3, 0.47, 0.3, 0.8, 0.03


def table() -> list[Box]:
    boxes = [Box([FRONT + DEPTH / 2, 0.0, TOP], [DEPTH, WIDTH, 0.03], name="top")]
    for i, (x, y) in enumerate((x, y) for x in (FRONT + LEG, FRONT + DEPTH - LEG) for y in (-0.37, 0.37)):
        boxes.append(Box([x, y, (TOP - 0.015) / 2], [LEG, LEG, TOP - 0.015], name=f"leg_{i}"))
    return boxes


# The goal: the hand 17 cm high under the top, pointing forward (its z axis along +x, its x axis up).
GOAL = np.array([[0.0, 0.0, 1.0, 0.6], [0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.17], [0.0, 0.0, 0.0, 1.0]])
ASIDE = (0.0, 1.2, 0.0)  # m: where the reactive arm is drawn, beside the guided one
DT = 1 / 120  # s
STEPS = round(8.0 / DT)
EYE = ((1.6, -1.3, 1.1), (0.4, 0.6, 0.25))  # the viewer's camera: (position, look-at), m


# 2. The two trees, each with its own robot and world (drawn side by side).
def build() -> tuple[rt.presets.ReachTree, rt.presets.ReachTree]:
    reactive = rt.presets.reach(rt.robots.load("panda"), GOAL, world=rt.World(table()))
    robot = rt.robots.load("panda")
    guided = rt.presets.reach(robot, GOAL, world=rt.World(table()), plan=True, start=robot.q0)
    return reactive, guided


# 3. The runs: the reactive one first, then the guided one recorded with the reactive arm beside it.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    import rerun as rr

    out = Path(out) if out is not None else default_log_dir() / "panda_under_table.rrd"
    if out.is_dir():
        out = out / "panda_under_table.rrd"
    steps = STEPS if steps is None else steps
    reactive, guided = build()
    print(f"panda-under-table: {guided.guidance.summary()}")
    before = rt.rollout(reactive, reactive.robot.q0, dt=DT, steps=steps, execute=True, contact=True)
    with Recorder(out, app_id="rmptree_panda_under_table", every=display_every(DT)) as rec:
        rec.send_layout(["plots/goal_distance", "plots/guidance"], eye=EYE)
        rec.rec.log("world/reactive", rr.Transform3D(translation=ASIDE), static=True)
        rec.log_world(reactive.world, "world/reactive")
        rec.log_robot(reactive.robot, "world/reactive/robot")
        rec.log_target(GOAL[:3, 3], GOAL, entity="world/goal", static=True)

        def extra(k, t, q, qd, result):
            q_reactive = before.q[min(k, len(before.q) - 1)]
            rec.log_robot_state(reactive.robot, q_reactive, path="world/reactive/robot")
            distances = {"guided": guided.errors(q)[0], "reactive": reactive.errors(q_reactive)[0]}
            rec.scalars(distances, prefix="plots/goal_distance")

        on_step = rec.world_logger(
            guided.world, guided, path="world/guided", robot_path="world/guided/robot", extra=extra
        )
        after = rt.rollout(
            guided, guided.robot.q0, dt=DT, steps=steps, on_step=on_step, execute=True, contact=True
        )
    for name, tree, traj in (("reactive", reactive, before), ("guided", guided, after)):
        error, angle = tree.errors(traj.q[-1])
        print(
            f"  {name}: {100 * error:.1f} cm and {angle:.3f} rad from the goal after {traj.t[-1]:.2f} s;"
            f" {traj.contact_summary().strip()}"
        )
    print(f"  guided: {guided.guidance.summary()}")
    announce(out)
    return out


if __name__ == "__main__":
    main()
