"""05 · The Panda reaches four position-and-orientation targets across its workspace, within its joint limits.

The tree is ``rmptree.presets.reach`` (the RMPflow family): the hand's TCP position to the target, its z and x
axes to the target rotation's, a posture leaf, joint-limit avoidance, a joint-velocity cap and a damper. One
rollout at 240 Hz; once the hand is within 1 cm and 0.05 rad of a target and has held it for 0.5 s, the target
moves on (``tree.set_target``).

What to look at in the recording: the arm's meshes and collision spheres, the targets (their axes in red,
green, blue), each task-space leaf's force arrow and metric ellipsoid at the hand (``tree/root/ee/...``,
``tree/root/axis_z/...``), and the plots: the errors, every leaf's weight, and the joints' margins to their
limits.

Run it with ``rmptree demo panda-reach`` (or ``python examples/05_panda_reach.py``), then open the recording
with ``rmptree replay logs/panda_reach.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree import presets
from rmptree.record import Recorder, announce, default_log_dir, display_every


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# 1. The targets (m, world frame; the robot stands at the origin). DOWN points the hand's z axis at the floor.
DOWN = np.diag([1.0, -1.0, -1.0])
FORWARD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z along +x: a side grasp
TARGETS = [
    ("front, down", np.array([0.50, 0.00, 0.35]), DOWN),
    ("left, low, turned 45°", np.array([0.40, 0.35, 0.20]), rot_z(np.pi / 4) @ DOWN),
    ("right, high, forward", np.array([0.55, -0.25, 0.55]), FORWARD),
    ("right, back, turned 30°", np.array([0.30, -0.40, 0.30]), rot_z(np.pi / 6) @ DOWN),
]
DT = 1 / 240  # s
REACHED = (0.01, 0.05)  # within 1 cm and 0.05 rad counts as reached
HOLD = 0.5  # s held at a target before the next
TIMEOUT = 6.0  # s per target
MAX_STEPS = round(len(TARGETS) * TIMEOUT / DT)


# 2. The sequence: watch the errors at every step, move the target on once it is reached and held.
class Sequence:
    """Steps through TARGETS; per target it keeps when it was reached and the errors when it was left."""

    def __init__(self, tree: presets.ReachTree):
        self.tree = tree
        self.index, self.started, self.reached_at = 0, 0.0, None
        self.results: list[dict] = []
        self.errors = (np.inf, np.inf)
        self.done = False
        tree.set_target(TARGETS[0][1], TARGETS[0][2])

    def measure(self, result) -> tuple[float, float]:
        """(position error m, largest axis angle rad), from the tree's own nodes at this step (no extra
        kinematics)."""
        states = result.states()
        position = float(np.linalg.norm(states["root/ee"][0] - self.tree.target))
        angle = max(
            float(np.arccos(np.clip(states[f"root/axis_{k}"][0] @ axis, -1.0, 1.0)))
            for k, axis in self.tree.orientation.items()
        )
        return position, angle

    def update(self, t: float, result) -> None:
        self.errors = position, angle = self.measure(result)
        if self.reached_at is None and position < REACHED[0] and angle < REACHED[1]:
            self.reached_at = t
        held = self.reached_at is not None and t - self.reached_at >= HOLD
        if held or t - self.started >= TIMEOUT:
            self.results.append(
                dict(
                    name=TARGETS[self.index][0],
                    time=None if self.reached_at is None else self.reached_at - self.started,
                    position_error=position,
                    axis_error=angle,
                )
            )
            self.index += 1
            if self.index == len(TARGETS):
                self.done = True
                return
            self.started, self.reached_at = t, None
            self.tree.set_target(TARGETS[self.index][1], TARGETS[self.index][2])


# 3. The run: one rollout, the sequence updated at every step before ``on_step`` (e.g. a recorder) sees it.
def build() -> Sequence:
    robot = rt.robots.load("panda")
    return Sequence(presets.reach(robot, TARGETS[0][1], orientation=TARGETS[0][2]))


def run(seq: Sequence, steps: int = MAX_STEPS, on_step=None) -> rt.Trajectory:
    def update(k, t, q, qd, result):
        seq.update(t, result)
        if on_step is not None:
            on_step(k, t, q, qd, result)

    return rt.rollout(
        seq.tree,
        seq.tree.robot.q0,
        dt=DT,
        steps=steps,
        on_step=update,
        stop=lambda *_: "done" if seq.done else None,
    )


def report(traj: rt.Trajectory, seq: Sequence, robot: rt.Robot) -> str:
    margin = np.minimum(traj.q - robot.lower, robot.upper - traj.q).min()
    lines = [f"panda-reach: {len(traj) - 1} steps, {traj.t[-1]:.2f} s simulated, stopped: {traj.stopped}"]
    for r in seq.results:
        when = "not reached" if r["time"] is None else f"reached in {r['time']:.2f} s"
        lines.append(
            f"  {r['name']:<24} {when:<18} final error {100 * r['position_error']:.2f} cm, "
            f"{r['axis_error']:.3f} rad"
        )
    lines.append(
        f"  joint limits {'respected' if margin >= 0 else 'VIOLATED'}: smallest margin {margin:.3f} rad"
    )
    return "\n".join(lines)


# 4. The recording: the arm once, then per recorded step (~30 per simulated second) its links and spheres, the
# leaves' arrows and ellipsoids (Recorder.robot_logger), the target when it has moved, and the errors.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "panda_reach.rrd"
    if out.is_dir():
        out = out / "panda_reach.rrd"
    seq = build()
    with Recorder(out, app_id="rmptree_panda_reach", every=display_every(DT)) as rec:
        rec.points(
            "world/targets", [p for _, p, _ in TARGETS], radii=0.008, colors=[[120, 160, 120]], static=True
        )
        rec.send_layout(
            ["plots/position_error", "plots/axis_error", "robot/limits"],
            eye=((0.9, -0.8, 0.6), (0.35, 0.0, 0.35)),
        )
        shown = {}

        def extra(k, t, q, qd, result):
            if shown.get("target") != seq.index and not seq.done:  # a new target since the last frame
                shown["target"] = seq.index
                name, position, rotation = TARGETS[seq.index]
                rec.log_target(position, rotation, label=name)
            position, angle = seq.errors  # measured by seq.update at this step
            rec.scalars({"position_error": position, "axis_error": angle}, prefix="plots")

        traj = run(
            seq,
            MAX_STEPS if steps is None else steps,
            on_step=rec.robot_logger(seq.tree.robot, seq.tree, extra=extra),
        )
    print(report(traj, seq, seq.tree.robot))
    announce(out)
    return out


if __name__ == "__main__":
    main()
