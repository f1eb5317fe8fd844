"""11 · Two balls are thrown at the Panda's hand; it holds its target, gets out of the way, and comes back.

Each ball flies a ballistic arc (gravity included) whose top is at the hand: the first from the left at
1.5 m/s, the second from the right, lower. The balls are obstacles with a ``trajectory`` (position and
velocity as functions of time), so the tree sees them move: the distance map's rate ḋ includes each ball's
own velocity, and the avoidance leaf brakes the approach before the ball arrives: its metric grows with the
closing speed (w·2ẋ²), so a fast ball is felt from ~20 cm while a still obstacle nearby barely weighs.

What to look at: the balls' arcs, the hand ducking under the first and rising over the second, the spheres
going red-orange-green, the avoidance arrows, and the plots: the distance to the target (how far the arm
gave way) and every leaf's weight (the obstacle leaf overriding the target while a ball passes).

Run it with ``rmptree demo panda-dodge``, then ``rmptree replay logs/panda_dodge.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree.record import Recorder, announce, default_log_dir, display_every
from rmptree.world import Sphere

HOLD = [0.5, 0.0, 0.35]  # m: the target the hand holds
GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s²
DT = 1 / 120  # s
STEPS = round(6.0 / DT)


def throw(apex, velocity, t_apex):
    """A ballistic flight through ``apex`` (m) at time ``t_apex`` (s), moving at ``velocity`` (m/s) there:
    t → (position, velocity), the form an obstacle's ``trajectory`` takes."""
    apex, velocity = np.asarray(apex, float), np.asarray(velocity, float)

    def at(t):
        s = t - t_apex
        return apex + velocity * s + 0.5 * GRAVITY * s * s, velocity + GRAVITY * s

    return at


# 1. The balls (radius 6 cm): over the hand from the left at t = 2 s, at the wrist from the right at t = 4 s.
BALLS = [
    Sphere(
        [0.0, 5.0, 0.0], 0.06, name="ball_left", trajectory=throw([0.5, 0.0, 0.42], [0.0, -1.5, 0.0], 2.0)
    ),
    Sphere(
        [0.0, -5.0, 0.0], 0.06, name="ball_right", trajectory=throw([0.45, 0.0, 0.3], [0.0, 1.5, 0.0], 4.0)
    ),
]


# 2. The tree: hold the target, avoid the (moving) world; the mesh contact check.
def build() -> tuple[rt.presets.ReachTree, rt.ContactChecker]:
    robot = rt.robots.load("panda")
    world = rt.World(BALLS)
    tree = rt.presets.reach(robot, HOLD, world=world)
    return tree, rt.ContactChecker(robot, world)


# 3. The run, recorded: the rollout moves the balls (world.update(t)) before each resolve.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "panda_dodge.rrd"
    if out.is_dir():
        out = out / "panda_dodge.rrd"
    tree, contact = build()
    with Recorder(out, app_id="rmptree_panda_dodge", every=display_every(DT)) as rec:
        rec.send_layout(
            ["plots/target_distance", "plots/clearance"], eye=((1.2, -1.2, 0.7), (0.45, 0.0, 0.35))
        )

        def extra(k, t, q, qd, result):
            rec.scalars(
                {"target_distance": tree.errors(q)[0], "clearance": contact.check(q).clearance},
                prefix="plots",
            )

        on_step = rec.world_logger(tree.world, tree, extra=extra)
        traj = rt.rollout(
            tree,
            tree.robot.q0,
            dt=DT,
            steps=STEPS if steps is None else steps,
            on_step=on_step,
            contact=contact,
        )
    away = max(tree.errors(q)[0] for q in traj.q)
    print(f"panda-dodge: {len(traj) - 1} steps, {traj.t[-1]:.2f} s simulated, stopped: {traj.stopped}")
    print(
        f"  gave way up to {100 * away:.1f} cm; back within {100 * tree.errors(traj.q[-1])[0]:.2f} cm at the end"
    )
    print(traj.contact_summary())
    announce(out)
    return out


if __name__ == "__main__":
    main()
