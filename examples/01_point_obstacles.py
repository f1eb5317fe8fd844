"""01 · A point goes around three obstacles to its goal: the planar example of the RMPflow paper.

The root is the plane (q = x, in m). Leaves: a GoalAttractor on x − goal, one CollisionAvoidance on each
obstacle's scaled distance ‖x − c‖/R − 1, and a Damper on the root. The obstacles stand on the straight line
from the start to the goal, so the point must weave around them.

Run it with ``rmptree demo point-obstacles`` (or ``python examples/01_point_obstacles.py``), then open the
recording with ``.venv/bin/rerun logs/point_obstacles.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree.record import Recorder, announce, default_log_dir

# 1. The scene (m). The straight start-goal line passes 0.29-0.46 m deep through each obstacle.
START = np.array([2.5, 2.5])
GOAL = np.array([-2.5, -2.0])
OBSTACLES = [(np.array([1.3, 1.0]), 0.6), (np.array([0.0, 0.2]), 0.5), (np.array([-1.3, -1.2]), 0.6)]
DT = 0.01  # s, semi-implicit Euler
MAX_STEPS = 2000  # 20 s; the point arrives in about 13 s
EVERY = 4  # record every 4th step: 25 frames per simulated second


# 2. The tree: the paper's leaves, with a goal gain of 3 (the paper's 1 takes twice as long to arrive).
def build_tree() -> rt.Tree:
    tree = rt.Tree(dim=2)
    tree.root.add(rt.maps.Affine(np.eye(2), -GOAL), name="goal").add(rt.leaves.GoalAttractor(gain=3.0))
    for i, (center, radius) in enumerate(OBSTACLES):
        node = tree.root.add(rt.maps.Distance(center, radius), name=f"obstacle{i}")
        node.add(rt.leaves.CollisionAvoidance(epsilon=0.2, alpha=1e-5, eta=0.0))
    tree.root.add(rt.leaves.Damper(w=0.1, eta=1.0))
    return tree


def clearance(q) -> float:
    """min over obstacles of ‖q − c‖ − R (m): negative inside an obstacle."""
    return min(float(np.linalg.norm(q - c)) - r for c, r in OBSTACLES)


def arrived(t, q, qd, result):
    """Stop rule: within 1 cm of the goal, moving slower than 1 cm/s."""
    return "goal" if np.linalg.norm(q - GOAL) < 0.01 and np.linalg.norm(qd) < 0.01 else None


# 3. The run (no recording): what the tests check.
def run(steps: int = MAX_STEPS, on_step=None, tree: rt.Tree | None = None) -> rt.Trajectory:
    return rt.rollout(
        tree or build_tree(),
        START,
        np.zeros(2),
        dt=DT,
        steps=steps,
        method="euler",
        stop=arrived,
        on_step=on_step,
    )


# 4. The recording: the scene once, then per recorded step the point, its path, each leaf's root force and
# metric, and the distance to the goal, the clearance and the potential.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "point_obstacles.rrd"
    if out.is_dir():
        out = out / "point_obstacles.rrd"
    tree = build_tree()
    with Recorder(out, app_id="rmptree_point_obstacles", every=EVERY) as rec:
        rec.log_tree(tree)
        rec.send_layout(
            ["plots/distance_to_goal", "plots/clearance", "plots/potential"], eye=((0, -5, 8), (0, 0, 0))
        )
        rec.circles(
            "world/obstacles",
            [c for c, _ in OBSTACLES],
            [r for _, r in OBSTACLES],
            labels=[f"obstacle{i}" for i in range(len(OBSTACLES))],
            colors=[[200, 60, 60]],
            static=True,
        )
        rec.points("world/goal", GOAL, radii=0.06, colors=[[40, 180, 60]], labels=["goal"], static=True)
        rec.points("world/start", START, radii=0.04, colors=[[120, 120, 120]], labels=["start"], static=True)

        def draw(k, t, q, qd, result):
            rec.points("world/point", q, radii=0.05, colors=[[30, 110, 220]])
            rec.trail("world/path", q, colors=[[30, 110, 220]])
            rec.log_leaf_geometry(result)
            rec.scalars(
                {
                    "distance_to_goal": float(np.linalg.norm(q - GOAL)),
                    "clearance": clearance(q),
                    "potential": tree.natural_gradient(q).potential,
                },
                prefix="plots",
            )

        traj = run(MAX_STEPS if steps is None else steps, on_step=rec.step_logger(draw), tree=tree)
    q = traj.q[-1]
    print(
        f"point-obstacles: {len(traj) - 1} steps ({traj.t[-1]:.2f} s, stopped: {traj.stopped}), "
        f"{np.linalg.norm(q - GOAL) * 100:.2f} cm from the goal, "
        f"min clearance {min(clearance(p) for p in traj.q):.3f} m"
    )
    announce(out)
    return out


if __name__ == "__main__":
    main()
