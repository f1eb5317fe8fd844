"""06 · The planar 3-link arm follows a potential across its workspace: the seed's Section 4.2 on a real robot.

The arm (``robots/planar3.urdf``: links of 0.5, 0.4 and 0.3 m, joints about z) is the smooth map x = φ(q)
from its three joint angles to its tip in the plane. The potential ψ(x) = ½k‖x − g‖² pulls the tip to a goal
g; the goal moves across the workspace four times. The walk is the seed's Eq. 8,

    q ← q + ε_t J⁺v,   v = −∇ψ(x),

the first-order natural gradient of a tree with one leaf (metric B = I on the tip's position): ``tree.descend``
with ``metric="natural"``. J is 3x3 of rank 2 (the tip's z never moves), so JᵀJ is singular and the tree
takes the pseudoinverse: the minimum-norm joint step that moves the tip along v. Because that step is defined
by the workspace's geometry, the tip walks the straight line to each goal, whatever the joint angles. (The
steps are Runge-Kutta steps of Eq. 8's field, seed footnote 3; Euler steps of 1 cm stray up to 4 mm from
the line.)

A second arm takes the plain parametric gradient −Jᵀ∇ψ (Section 5) with the same step length in the
workspace: its tip curves, the more so where the arm is badly conditioned.

What to look at: the two tips' paths (blue: natural gradient; grey: plain gradient), the goals, the leaf's
descent direction −∇ψ at the tip (``tree/root/tip/goal/Quadratic/force``) and the plots of the distance to the
goal and each tip's distance from the straight line.

Run it with ``rmptree demo planar-arm-potential``, then ``rmptree replay logs/planar_arm_potential.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree.record import Recorder, announce, default_log_dir

# 1. The goals (m, in the arm's plane z = 0; its reach is 1.2 m) and the walk.
GOALS = [np.array(g) for g in ([-0.6, 0.6, 0.0], [0.9, 0.3, 0.0], [0.2, -0.9, 0.0], [0.4, 0.4, 0.0])]
STIFFNESS = 50.0  # k in ψ = ½k‖x − g‖²; ‖∇ψ‖ = k·distance
STEP = 0.01  # ε: at most 1 cm of tip motion per step (the step and stop rules measure v in the metric)
METHOD = "rk4"  # each step integrates the field with one Runge-Kutta step (seed footnote 3)
TOL = 1e-3  # stop when ‖v‖_A = k·distance ≤ 1e-3, i.e. 20 µm from the goal
MAX_STEPS = 600  # per goal
EVERY = 2  # record every 2nd iteration


def build_tree(robot: rt.Robot) -> tuple[rt.Tree, rt.maps.Affine]:
    """root q ∈ R³ → tip: FramePosition → goal: Affine(I, −g) → Quadratic(k, metric I)."""
    tree = rt.Tree(dim=robot.dof)
    offset = rt.maps.Affine(np.eye(3), -GOALS[0])
    tip = tree.root.add(rt.maps.FramePosition(robot, robot.ee_frame), name="tip")
    tip.add(offset, name="goal").add(rt.leaves.Quadratic(stiffness=STIFFNESS, metric=1.0))
    return tree, offset


def off_line(points: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The distances (m) of points (N, 3) from the straight segment from ``start`` to ``goal``."""
    d = goal - start
    s = np.clip((points - start) @ d / (d @ d), 0.0, 1.0)
    return np.linalg.norm(points - (start + s[:, None] * d), axis=1)


# 2. The walks: each method from the arm's q0 through all goals, each goal starting where the last ended.
def run(max_steps: int = MAX_STEPS) -> dict[str, dict]:
    robot = rt.robots.load("planar3")
    tree, offset = build_tree(robot)
    tip = rt.maps.FramePosition(robot, robot.ee_frame)
    out = {}
    for metric in ("natural", "euclidean"):
        q, segments = robot.q0.copy(), []
        for goal in GOALS:
            offset.b = -goal
            walk = tree.descend(
                q, step=STEP, tol=TOL, max_steps=max_steps, metric=metric, norm="metric", method=METHOD
            )
            tips = np.array([tip(p) for p in walk.q])
            segments.append(
                dict(
                    q=walk.q,
                    tips=tips,
                    goal=goal,
                    converged=walk.converged,
                    steps=walk.iterations,
                    error=float(np.linalg.norm(tips[-1] - goal)),
                    deviation=float(off_line(tips, tips[0], goal).max()),
                )
            )
            q = walk.q[-1]
        out[metric] = dict(segments=segments, q=np.concatenate([s["q"] for s in segments]))
    out["robot"], out["tree"], out["offset"] = robot, tree, offset
    return out


def report(runs: dict) -> str:
    robot = runs["robot"]
    lines = ["planar-arm-potential: the tip to 4 goals across the workspace, ε = 1 cm per step"]
    for metric, label in (("natural", "natural gradient J⁺v (Eq. 8)"), ("euclidean", "plain gradient −Jᵀ∇ψ")):
        segs = runs[metric]["segments"]
        Q = runs[metric]["q"]
        inside = bool(np.all((Q >= robot.lower) & (Q <= robot.upper)))
        lines.append(
            f"  {label:<29} steps {'/'.join(str(s['steps']) for s in segs):<16} "
            f"final error ≤ {max(s['error'] for s in segs) * 1e3:.3f} mm, "
            f"off the straight line ≤ {max(s['deviation'] for s in segs) * 1e3:.1f} mm, "
            f"converged {sum(s['converged'] for s in segs)}/{len(segs)}, "
            f"joint limits {'respected' if inside else 'exceeded'}"
        )
    return "\n".join(lines)


# 3. The recording, replayed from the walks at every 2nd iteration: both arms, their tips' paths, the goal, the
# natural walk's leaf (its descent direction and metric at the tip) and the distances.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "planar_arm_potential.rrd"
    if out.is_dir():
        out = out / "planar_arm_potential.rrd"
    runs = run(MAX_STEPS if steps is None else steps)
    robot, tree, offset = runs["robot"], runs["tree"], runs["offset"]
    with Recorder(out, app_id="rmptree_planar_arm_potential", every=EVERY) as rec:
        rec.log_tree(tree)
        rec.log_robot(robot, "world/natural", spheres=False)
        rec.log_robot(robot, "world/plain", color=(150, 150, 160, 255), spheres=False)
        rec.points("world/goals", GOALS, radii=0.025, colors=[[40, 180, 60]], static=True)
        rec.send_layout(
            ["plots/distance_to_goal", "plots/off_the_line"],
            eye=((0.0, -1.2, 2.4), (0.0, 0.0, 0.0)),
            timeline="step",
        )
        paths = {m: [s for s in runs[m]["segments"] for _ in s["q"]] for m in ("natural", "euclidean")}
        tips = {m: np.concatenate([s["tips"] for s in runs[m]["segments"]]) for m in ("natural", "euclidean")}
        n = max(len(runs["natural"]["q"]), len(runs["euclidean"]["q"]))
        for k in sorted({*range(0, n, EVERY), n - 1}):  # every 2nd iteration, and the last
            rec.set_time(k)
            distances, deviations = {}, {}
            for metric, path in (("natural", "world/natural"), ("euclidean", "world/plain")):
                i = min(k, len(runs[metric]["q"]) - 1)  # a walk that ended holds its last pose
                q, seg = runs[metric]["q"][i], paths[metric][i]
                rec.log_robot_state(robot, q, path=path)
                rec.trail(
                    f"{path}/tip_path",
                    tips[metric][i],
                    colors=[[30, 110, 220] if metric == "natural" else [150, 150, 160]],
                )
                name = path.split("/")[-1]  # the series: natural, plain
                distances[name] = float(np.linalg.norm(tips[metric][i] - seg["goal"]))
                deviations[name] = float(off_line(tips[metric][i : i + 1], seg["tips"][0], seg["goal"])[0])
                if metric == "natural":
                    offset.b = -seg["goal"]
                    result = tree.natural_gradient(q)
                    rec.log_step(k, None, q, None, result, force=True)
                    rec.log_task_geometry(result)
                    rec.points("world/goal", seg["goal"], radii=0.04, colors=[[40, 180, 60]])
            rec.scalars(distances, prefix="plots/distance_to_goal")
            rec.scalars(deviations, prefix="plots/off_the_line")
    print(report(runs))
    announce(out)
    return out


if __name__ == "__main__":
    main()
