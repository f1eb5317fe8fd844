"""14 · The Panda reaches among obstacles in MuJoCo: real dynamics, torques at 1 kHz, MuJoCo's contacts as judge.

The tree is the one of ``panda-obstacles`` (``presets.reach(robot, goal, world=world)``); here it does not
integrate its own motion. ``rmptree.sim.SimModel`` builds a MuJoCo model from the Panda's URDF (its inertias,
joint limits and damping, collision meshes, fingers welded, a torque motor per joint within the URDF's
effort limits) and from the world (each obstacle a geom). ``rmptree.sim.simulate`` runs the controller loop at
the Panda's 1 kHz: read q, q̇ from MuJoCo, resolve the tree there, turn q̈ into joint torques by computed
torque (pinocchio's inverse dynamics, a small PD on a reference), step the physics. Two independent judges
watch for contact: the mesh check (python-fcl) and MuJoCo's own collision detection.

What to look at in the recording: the arm as MuJoCo moved it, its spheres coloured by clearance, the
avoidance arrows, and the plots: the goal error, the mesh clearance, the largest motor torque as a fraction
of its limit, and the number of contacts MuJoCo reports (zero all the way).

Needs MuJoCo (``pip install 'rmptree[sim]'``). Run it with ``rmptree demo panda-mujoco``, then
``rmptree replay logs/panda_mujoco.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree.record import Recorder, announce, default_log_dir, display_every
from rmptree.sim import SimModel, simulate
from rmptree.world import Box, Cylinder, Sphere

# 1. The scene (m, world frame; the Panda stands at the origin, the table top is at z = 0 in front of it).
OBSTACLES = [
    Box([0.6, 0.0, -0.02], [0.7, 1.2, 0.04], name="table"),
    Box([0.45, 0.0, 0.09], [0.1, 0.3, 0.18], name="crate"),
    Cylinder([0.5, 0.3, 0.2], 0.04, 0.4, name="bottle"),
    Sphere([0.42, -0.32, 0.35], 0.08, name="ball"),
]
GOALS = [
    ("behind the crate", [0.62, 0.0, 0.25]),
    ("beside the bottle", [0.55, 0.42, 0.15]),
    ("past the ball", [0.4, -0.5, 0.15]),
]
DT = 1 / 120  # s: one recorded step (9 control cycles of 0.93 ms)
EYE = ((1.3, -1.0, 0.8), (0.5, 0.0, 0.2))  # the viewer's camera: (position, look-at), m
TIMEOUT = 6.0  # s per goal
MAX_STEPS = round(len(GOALS) * TIMEOUT / DT)
PLOTS = ["plots/position_error", "plots/clearance", "plots/torque_ratio", "plots/mujoco_contacts"]


# 2. The tree, stepped through the goals; MuJoCo's model of the robot and the world; the mesh contact check.
def build() -> tuple[rt.TargetSequence, SimModel, rt.ContactChecker]:
    robot = rt.robots.load("panda")
    world = rt.World(OBSTACLES)
    tree = rt.presets.reach(robot, GOALS[0][1], world=world)
    sequence = rt.TargetSequence(tree, GOALS, hold=0.3, timeout=TIMEOUT)
    return sequence, SimModel(robot, world), rt.ContactChecker(robot, world)


# 3. The run in MuJoCo, recorded: the world, the arm and its spheres by clearance, the avoidance arrows, the
# plots; the sequence moves the goal on as each is reached.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "panda_mujoco.rrd"
    if out.is_dir():
        out = out / "panda_mujoco.rrd"
    seq, sim, contact = build()
    tree = seq.tree
    with Recorder(out, app_id="rmptree_panda_mujoco", every=display_every(DT)) as rec:
        rec.points("world/goals", [p for _, p in GOALS], radii=0.012, colors=[[60, 200, 90]], static=True)
        rec.send_layout(PLOTS, eye=EYE)

        def extra(k, t, q, qd, result):
            torque = sim.data.ctrl[sim.actuators]  # the torque about to be applied (N·m)
            values = {
                "position_error": seq.errors[0],
                "clearance": contact.check(q).clearance,
                "torque_ratio": float(np.max(np.abs(torque) / sim.effort)),
                "mujoco_contacts": float(len(sim.contacts())),
            }
            rec.scalars(values, prefix="plots")

        logger = rec.world_logger(tree.world, tree, extra=extra)

        def on_step(k, t, q, qd, result):
            seq.update(t, result)
            logger(k, t, q, qd, result)

        traj = simulate(
            tree,
            tree.robot.q0,
            dt=DT,
            steps=MAX_STEPS if steps is None else steps,
            model=sim,
            on_step=on_step,
            stop=seq.stop,
            contact=contact,
        )
    print(seq.summary(traj, "panda-mujoco"))
    print(traj.sim_summary())
    announce(out)
    return out


if __name__ == "__main__":
    main()
