"""What the bench times: the trees, their states (q, q̇) and the worlds they avoid. Every case is seeded, so
two runs time the same work.

- :func:`point_example` and :func:`formation`: the ``core`` suite's trees (no robot).
- :func:`panda_reach_tree`: the Panda ``presets.reach`` tree plus a node of its collision spheres.
- :func:`panda_world_tree` with :func:`random_world`: the Panda reach tree avoiding seeded obstacles.
- :func:`panda_reach_tree_with_spheres` with :func:`sphere_set`: the reach tree with n collision spheres.
"""

from __future__ import annotations

import itertools

import numpy as np

from ... import leaves, maps
from ...tree import Tree

WORLD_INFLUENCE = 0.3  # m, the reach of obstacle avoidance in the world suite
TARGET_OFFSET = np.array([0.1, -0.2, -0.1])  # m, the reach target from the end effector at q0 (world frame)


def point_example() -> tuple[Tree, np.ndarray, np.ndarray]:
    """The RMPflow paper's 2-D example: goal attractor, one circular obstacle, a damper."""
    goal = np.array([-2.5, -2.5])
    tree = Tree(dim=2)
    tree.root.add(maps.Affine(np.eye(2), -goal)).add(leaves.GoalAttractor())
    tree.root.add(maps.Distance(center=[0.0, 0.0], radius=1.0)).add(leaves.CollisionAvoidance(epsilon=0.2))
    tree.root.add(leaves.Damper(w=0.1, eta=1.0))
    return tree, np.array([2.5, 2.5]), np.array([-1.0, -1.2])


def formation(n_robots: int = 10, seed: int = 0) -> tuple[Tree, np.ndarray, np.ndarray]:
    """n planar robots in one 2n-D root: a goal per robot and collision avoidance for every pair.

    Each pair's distance is the chain y ↦ yᵢ − yⱼ (an Affine 2 × 2n) then ‖·‖/R − 1 (Distance, R = 1).
    """
    rng = np.random.default_rng(seed)
    dim = 2 * n_robots
    tree = Tree(dim=dim)
    goals = rng.uniform(-5, 5, size=(n_robots, 2))
    for i in range(n_robots):
        robot = tree.root.add(maps.Select([2 * i, 2 * i + 1]), name=f"robot{i}")
        robot.add(maps.Affine(np.eye(2), -goals[i]), name="goal").add(leaves.GoalAttractor())
    for i, j in itertools.combinations(range(n_robots), 2):
        D = np.zeros((2, dim))
        D[:, 2 * i : 2 * i + 2] = np.eye(2)
        D[:, 2 * j : 2 * j + 2] = -np.eye(2)
        pair = tree.root.add(maps.Affine(D), name=f"pair{i}-{j}")
        pair.add(maps.Distance(center=[0.0, 0.0], radius=1.0)).add(leaves.CollisionAvoidance(epsilon=1e-8))
    q = rng.uniform(-5, 5, size=dim)
    qd = rng.normal(size=dim)
    return tree, q, qd


def panda_state(robot) -> tuple[np.ndarray, np.ndarray]:
    """The seeded state every Panda case is timed at: q = q0 + 0.1·N(0, 1) clipped into the joint limits
    (rad), q̇ = 0.3·N(0, 1) (rad/s)."""
    rng = np.random.default_rng(0)
    q = np.clip(robot.q0 + 0.1 * rng.normal(size=robot.dof), robot.lower, robot.upper)
    return q, 0.3 * rng.normal(size=robot.dof)


def panda_target(robot) -> np.ndarray:
    """The reach target (3,) m: the end effector's position at q0, moved by :data:`TARGET_OFFSET`."""
    return maps.FramePosition(robot).value(robot.q0) + TARGET_OFFSET


def panda_reach_tree():
    """The Panda with ``presets.reach`` plus its collision spheres as one LinkSpheres node (no obstacles):
    (tree, robot, q, q̇)."""
    from ... import presets, robots

    robot = robots.load("panda")
    tree = presets.reach(robot, panda_target(robot))
    spheres = tree.root.add(maps.LinkSpheres(robot), name="spheres")
    spheres.add(leaves.Damper(w=1e-3, eta=0.0))  # a leaf, so the node is evaluated (obstacles come later)
    return (tree, robot, *panda_state(robot))


def random_world(robot, q, n_obstacles: int, n_near: int, seed: int = 0):
    """A World of ``n_obstacles`` random spheres and boxes (seeded): ``n_near`` of them placed 2–20 cm from
    a collision sphere of the robot at q (so within a 0.3 m influence), the rest 1.5–6 m from the base."""
    from ...world import Box, Sphere, World

    rng = np.random.default_rng(seed)
    centres = maps.LinkSpheres(robot).value(q).reshape(-1, 3)
    radii = robot.spheres.radii
    base = robot.base_pose[:3, 3]
    obstacles = []
    for k in range(n_obstacles):
        size = rng.uniform(0.03, 0.15)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        if k < n_near:  # next to a sphere of the arm, outside it: a few active pairs
            i = rng.integers(len(radii))
            centre = centres[i] + direction * (radii[i] + size * np.sqrt(3) + rng.uniform(0.02, 0.2))
        else:
            centre = base + direction * rng.uniform(1.5, 6.0)
        if rng.random() < 0.5:
            obstacles.append(Sphere(centre, size))
        else:
            Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
            Q = Q * np.sign(np.diag(R))
            Q = Q if np.linalg.det(Q) > 0 else -Q
            obstacles.append(Box(centre, 2 * size * rng.uniform(0.5, 1.0, size=3), rotation=Q))
    return World(obstacles)


def sphere_world(robot, q, n: int, seed: int = 0):
    """A World of ``n`` spheres of radius 3-15 cm, each 2-20 cm from a collision sphere of the robot at q (all
    within a 0.3 m influence), seeded: the setup of the compiled-fabrics comparison (N spheres as obstacles)."""
    from ...world import Sphere, World

    rng = np.random.default_rng(seed)
    centres = maps.LinkSpheres(robot).value(q).reshape(-1, 3)
    radii = robot.spheres.radii
    obstacles = []
    for _ in range(n):
        size, direction = rng.uniform(0.03, 0.15), rng.normal(size=3)
        i = rng.integers(len(radii))
        centre = centres[i] + direction / np.linalg.norm(direction) * (
            radii[i] + size + rng.uniform(0.02, 0.2)
        )
        obstacles.append(Sphere(centre, size))
    return World(obstacles)


def panda_sphere_world_tree(n: int, seed: int = 0):
    """The Panda reach tree avoiding :func:`sphere_world` (n spheres near the arm): (tree, robot, q, q̇)."""
    from ... import presets, robots

    robot = robots.load("panda")
    q, qd = panda_state(robot)
    world = sphere_world(robot, q, n, seed)
    return presets.reach(robot, panda_target(robot), world=world, influence=WORLD_INFLUENCE), robot, q, qd


def panda_world_tree(n_obstacles: int | None, n_near: int, seed: int = 0):
    """The Panda ``presets.reach`` tree avoiding a :func:`random_world` (its ``obstacles`` node and leaf; no
    world for ``n_obstacles=None``), at the configuration of :func:`panda_reach_tree`: (tree, robot, q, q̇)."""
    from ... import presets, robots

    robot = robots.load("panda")
    q, qd = panda_state(robot)
    target = panda_target(robot)
    world = None if n_obstacles is None else random_world(robot, q, n_obstacles, n_near, seed)
    tree = presets.reach(robot, target, world=world, influence=None if world is None else WORLD_INFLUENCE)
    return tree, robot, q, qd


def active_pairs(tree, q, qd) -> int:
    """How many (sphere, obstacle) pairs the tree's ``obstacles`` node holds after one resolve at (q, q̇)."""
    tree.resolve(q, qd)
    return len(tree.nodes_by_name["obstacles"].map.pairs[0])


def sphere_set(robot, n: int):
    """``n`` of the robot's spheres: every k-th for fewer, copies shifted by 1 mm for more (same links)."""
    from ...spheres import SphereSet

    s = robot.spheres
    idx = np.resize(np.arange(len(s.radii)), n) if n > len(s.radii) else np.linspace(0, len(s.radii) - 1, n)
    idx = np.round(idx).astype(int)
    shift = (np.arange(n) // len(s.radii))[:, None] * 1e-3
    return SphereSet([s.links[i] for i in idx], s.centers[idx] + shift, s.radii[idx], robot=s.robot)


def panda_reach_tree_with_spheres(n: int):
    """:func:`panda_reach_tree` with ``n`` spheres (:func:`sphere_set`) in its sphere node."""
    from ... import presets, robots

    robot = robots.load("panda")
    tree = presets.reach(robot, panda_target(robot))
    tree.root.add(maps.LinkSpheres(robot, sphere_set(robot, n)), name="spheres").add(
        leaves.Damper(w=1e-3, eta=0.0)
    )
    return (tree, robot, *panda_state(robot))


def resolve_step(tree, robot, q, qd):
    """One control step to be timed, ``tree.resolve(q, qd)``: the robot's kinematics is made afresh by every
    resolve, so it is part of the cost, as in a control loop (``robot`` is unused, kept for the call sites'
    unpacking of the case tuples)."""
    return lambda: tree.resolve(q, qd)
