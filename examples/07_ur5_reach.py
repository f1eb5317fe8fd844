"""07 · The UR5 reaches four targets, one rollout per target, each starting where the last one stopped.

The same ``rmptree.presets.reach`` tree as the Panda's (example 05) on a 6-DOF arm from the catalogue: the
tool frame ``tool0`` to a position and a rotation. Each target is one ``rollout`` that stops once the tool is
within 1 cm and 0.05 rad of it and has (nearly) stopped moving; the recording joins the rollouts on one
timeline by offsetting each one's step and time.

Run it with ``rmptree demo ur5-reach``, then ``rmptree replay logs/ur5_reach.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree import presets
from rmptree.record import Recorder, announce, default_log_dir, display_every

# 1. The targets (m, world; the UR5's base at the origin). DOWN: the tool's z axis at the floor.
DOWN = np.diag([1.0, -1.0, -1.0])
FORWARD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # the tool's z along +x
TARGETS = [
    ("left, low, down", np.array([0.40, 0.30, 0.30]), DOWN),
    ("front, forward", np.array([0.55, -0.10, 0.45]), FORWARD),
    ("right, low, down", np.array([0.20, -0.50, 0.20]), DOWN),
    ("back left, down", np.array([-0.30, 0.45, 0.40]), DOWN),
]
DT = 1 / 240  # s
TIMEOUT = 6.0  # s per target
STEPS = round(TIMEOUT / DT)


def arrived(tree: presets.ReachTree):
    """Stop rule: within 1 cm and 0.05 rad of the target, joints slower than 0.05 rad/s."""

    def stop(t, q, qd, result):
        states = result.states()
        position = np.linalg.norm(states["root/ee"][0] - tree.target)
        angle = max(
            np.arccos(np.clip(states[f"root/axis_{k}"][0] @ a, -1, 1)) for k, a in tree.orientation.items()
        )
        return "reached" if position < 0.01 and angle < 0.05 and np.linalg.norm(qd) < 0.05 else None

    return stop


def build_tree() -> presets.ReachTree:
    return presets.reach(rt.robots.load("ur5"), TARGETS[0][1], orientation=TARGETS[0][2])


def run(tree: presets.ReachTree, steps: int = STEPS, on_step=None) -> list[rt.Trajectory]:
    """One rollout per target (each at most ``steps`` steps), each from where the last stopped.
    ``on_step(k, t, q, qd, result)`` gets the step and time counted from the first rollout's start."""
    q, qd, k0, t0, trajs = tree.robot.q0, None, 0, 0.0, []
    for _, position, rotation in TARGETS:
        tree.set_target(position, rotation)

        def shifted(k, t, q, qd, result, k0=k0, t0=t0):
            if on_step is not None:
                on_step(k0 + k, t0 + t, q, qd, result)

        traj = rt.rollout(tree, q, qd, dt=DT, steps=steps, stop=arrived(tree), on_step=shifted)
        trajs.append(traj)
        q, qd = traj.q[-1], traj.qd[-1]
        k0, t0 = k0 + len(traj), t0 + traj.t[-1] + DT
    return trajs


def report(trajs: list[rt.Trajectory], tree: presets.ReachTree) -> str:
    robot = tree.robot
    q = np.concatenate([t.q for t in trajs])
    margin = np.minimum(q - robot.lower, robot.upper - q).min()
    lines = [f"ur5-reach: {sum(len(t) for t in trajs)} steps, {sum(t.t[-1] for t in trajs):.2f} s simulated"]
    for (name, position, rotation), traj in zip(TARGETS, trajs):
        tree.set_target(position, rotation)
        error, angle = tree.errors(traj.q[-1])
        lines.append(
            f"  {name:<18} {traj.stopped:<8} after {traj.t[-1]:.2f} s, error {100 * error:.2f} cm, {angle:.3f} rad"
        )
    lines.append(
        f"  joint limits {'respected' if margin >= 0 else 'VIOLATED'}: smallest margin {margin:.3f} rad"
    )
    return "\n".join(lines)


def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "ur5_reach.rrd"
    if out.is_dir():
        out = out / "ur5_reach.rrd"
    tree = build_tree()
    with Recorder(out, app_id="rmptree_ur5_reach", every=display_every(DT)) as rec:
        rec.send_layout(["plots/position_error", "robot/limits"], eye=((1.0, -1.0, 0.8), (0.1, 0.0, 0.3)))
        shown = {}

        def extra(k, t, q, qd, result):  # besides the arm and the leaves: the target, and the distance to it
            if not np.array_equal(shown.get("target"), tree.target):  # a new rollout, a new target
                shown["target"] = tree.target
                name, position, rotation = next(x for x in TARGETS if np.array_equal(x[1], tree.target))
                rec.log_target(position, rotation, label=name)
            rec.scalar("plots/position_error", np.linalg.norm(result.states()["root/ee"][0] - tree.target))

        trajs = run(
            tree, STEPS if steps is None else steps, on_step=rec.robot_logger(tree.robot, tree, extra=extra)
        )
    print(report(trajs, tree))
    announce(out)
    return out


if __name__ == "__main__":
    main()
