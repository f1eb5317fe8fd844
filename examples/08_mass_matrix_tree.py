"""08 · The mass matrix as a tree of particle maps: the seed's Section 6.2 on the Panda.

The seed views a robot as the map from q to the positions of all its particles xᵢ; their kinetic energy
½Σ mᵢ‖ẋᵢ‖² = ½q̇ᵀ(Σ mᵢJᵢᵀJᵢ)q̇ makes M(q) = Σ mᵢJᵢᵀJᵢ a Riemannian metric on q: a tree whose leaves are the
particles, each with the metric mᵢI on its position. Here each link (each joint's rigid body, with the locked
fingers merged into the hand) is six particles, not infinitely many: mass m/6 at c ± aₖeₖ along the principal
axes eₖ of its inertia about its centre of mass c, with aₖ = √(3sₖ/m) and sₖ = ½(I₁ + I₂ + I₃) − Iₖ. They have
the link's mass, centre of mass and inertia tensor, hence exactly its kinetic energy, so the tree's metric
equals pinocchio's CRBA mass matrix ``robot.mass_matrix(q)``; one particle per link at c (the point masses
alone) misses the rotational inertia. (The particles are a stand-in, not the link's shape: a body whose
inertia is large for its mass puts them far out, e.g. 0.65 m from panda_link1's centre, 0.7 kg·m² at 5 kg.)

The tree is then the innate metric of a reach: ``presets.reach`` plus the particle subtree on the root, so the
RMPflow solve weighs joint motion by kinetic energy. The same rollout with pinocchio's M(q) as a root leaf
instead gives the same motion.

What to look at: the particles (each leaf's metric drawn as a small ball at its position,
``tree/root/particleNN/Quadratic/metric``) riding on the arm while it reaches.

Run it with ``rmptree demo mass-matrix-tree``, then ``rmptree replay logs/mass_matrix_tree.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree import presets
from rmptree.record import Recorder, announce, default_log_dir, display_every

TARGET = np.array([0.45, 0.3, 0.3])  # m: a position-only reach, so the joint-space metric matters
DT = 1 / 240  # s
STEPS = 720  # 3 s
CHECKS = 100  # random configurations for the comparison with the CRBA


# 1. The particles: per joint (rigid body) of the model, 6 points in the joint frame and their masses.
def particles(robot: rt.Robot, rotational: bool = True) -> list[tuple[str, np.ndarray, float]]:
    """(joint frame name, offset in that frame (m), mass (kg)) for every particle of every body."""
    model, out = robot.model, []
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        m, c = float(inertia.mass), np.array(inertia.lever)
        if m <= 0:
            continue
        if not rotational:
            out.append((model.names[j], c, m))
            continue
        moments, axes = np.linalg.eigh(np.array(inertia.inertia))  # about c, in the joint frame
        s = np.maximum(0.5 * moments.sum() - moments, 0.0)  # second moments along each principal axis
        for k in range(3):
            a = np.sqrt(3.0 * s[k] / m) * axes[:, k]
            out += [(model.names[j], c + a, m / 6), (model.names[j], c - a, m / 6)]
    return out


def add_particles(node, robot: rt.Robot, rotational: bool = True):
    """Under ``node`` (the root), per particle: ``particleNN``: FramePosition(joint frame, offset) with a leaf
    of metric m·I and no force (ψ = 0), ``Quadratic(stiffness=0, metric=m)``."""
    for i, (frame, offset, m) in enumerate(particles(robot, rotational)):
        point = node.add(rt.maps.FramePosition(robot, frame, offset=offset), name=f"particle{i:02d}")
        point.add(rt.leaves.Quadratic(stiffness=0.0, metric=m))


def mass_tree(robot: rt.Robot, rotational: bool = True) -> rt.Tree:
    tree = rt.Tree(dim=robot.dof)
    add_particles(tree.root, robot, rotational)
    return tree


# 2. The comparison: the tree's metric A(q) = Σ mᵢJᵢᵀJᵢ against the CRBA at random configurations.
def compare(robot: rt.Robot, checks: int = CHECKS, seed: int = 0) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    exact, points = mass_tree(robot), mass_tree(robot, rotational=False)
    worst = {"six particles": 0.0, "one point mass": 0.0}
    for _ in range(checks):
        q = rng.uniform(robot.lower, robot.upper)
        M = robot.mass_matrix(q)
        for name, tree in (("six particles", exact), ("one point mass", points)):
            A = tree.natural_gradient(q).metric
            worst[name] = max(worst[name], float(np.linalg.norm(A - M) / np.linalg.norm(M)))
    return worst


# 3. The innate metric: a reach whose root carries the particles, against one whose root carries pinocchio's
# M(q) and Coriolis force. The particles' leaves have no force, but the pullback f = Σ Jᵢᵀ(0 − mᵢJ̇ᵢq̇) is
# exactly the Coriolis and centrifugal force −C(q, q̇)q̇ of the kinetic energy: the metric's curvature term.
def reach_trees(robot: rt.Robot) -> tuple[rt.Tree, rt.Tree]:
    import pinocchio as pin

    with_particles = presets.reach(robot, TARGET)
    add_particles(with_particles.root, robot)
    data = robot.model.createData()  # its own: robot.data belongs to the robot's kinematic maps
    with_crba = presets.reach(robot, TARGET)
    with_crba.root.add(
        rt.leaves.Function(
            metric=lambda q, qd: robot.mass_matrix(q),
            force=lambda q, qd: -pin.computeCoriolisMatrix(robot.model, data, q, qd) @ qd,
        ),
        name="kinetic_energy",
    )
    return with_particles, with_crba


def reach_time(tree, traj: rt.Trajectory, within: float = 0.01) -> float:
    """The first time (s) the hand is within ``within`` m of the target."""
    errors = np.array([tree.errors(q)[0] for q in traj.q])
    hits = np.flatnonzero(errors < within)
    return float(traj.t[hits[0]]) if hits.size else float("nan")


def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    out = Path(out) if out is not None else default_log_dir() / "mass_matrix_tree.rrd"
    if out.is_dir():
        out = out / "mass_matrix_tree.rrd"
    steps = STEPS if steps is None else steps
    robot = rt.robots.load("panda")
    worst = compare(robot, CHECKS if steps >= STEPS else 3)
    tree, with_crba = reach_trees(robot)
    with Recorder(out, app_id="rmptree_mass_matrix_tree", every=display_every(DT)) as rec:
        rec.log_robot(robot, spheres=False)  # the particles are the picture here, not the collision spheres
        rec.log_target(TARGET)
        rec.send_layout(["plots/position_error"], eye=((1.1, -1.0, 0.8), (0.3, 0.0, 0.35)))

        def error(k, t, q, qd, result):
            rec.scalar("plots/position_error", np.linalg.norm(result.states()["root/ee"][0] - TARGET))

        logger = rec.robot_logger(robot, tree, extra=error, metric_scale=0.04)  # the particles: 4 cm balls
        traj = rt.rollout(tree, robot.q0, dt=DT, steps=steps, on_step=logger)
    reference = rt.rollout(with_crba, robot.q0, dt=DT, steps=steps)
    plain = rt.rollout(presets.reach(robot, TARGET), robot.q0, dt=DT, steps=steps)
    n = len(particles(robot))
    print(f"mass-matrix-tree: {robot.dof} bodies × 6 particles = {n} leaves")
    print(
        f"  tree metric vs robot.mass_matrix over {CHECKS if steps >= STEPS else 3} random q: "
        f"max ‖A − M‖/‖M‖ = {worst['six particles']:.1e} (six particles), "
        f"{worst['one point mass']:.2f} (one point mass per body: no rotational inertia)"
    )
    print(
        f"  as the reach's innate metric: max |q_tree − q_pinocchio| = {np.abs(traj.q - reference.q).max():.1e} rad "
        f"over {traj.t[-1]:.2f} s (pinocchio's M(q) and Coriolis force −C(q, q̇)q̇ as a root leaf)"
    )
    print(
        f"  the reach: within 1 cm after {reach_time(with_crba, traj):.2f} s, "
        f"{100 * with_crba.errors(traj.q[-1])[0]:.2f} cm at the end; without the innate metric "
        f"{reach_time(with_crba, plain):.2f} s, {100 * with_crba.errors(plain.q[-1])[0]:.2f} cm"
    )
    announce(out)
    return out


if __name__ == "__main__":
    main()
