"""Long rollouts (issue 6, section 2): 10⁵ steps stay bounded and finite, and geometric (GDS) leaves do not
gain energy when undriven.

A tree of GDS leaves (metric G(x, ẋ), potential Φ, damping B) resolved at the root is itself a GDS
(Cheng et al. 2018, RMPflow, Theorem 2): along q̈ = M⁻¹f its total energy

    E = Σ_leaves ½ẋᵀG(x, ẋ)ẋ + Φ(x)

changes at the rate −Σ ẋᵀBẋ ≤ 0. Undamped it is conserved up to the integrator's error (which shrinks with
the step as Runge-Kutta's does); damped it decreases at every step. G is read from each leaf's metric
M = G + Ξ: for the gated barriers (CollisionAvoidance, ObstacleAvoidance, JointLimitAvoidance)
M = w·(ε + 2a²) and G = w·(ε + a²) elementwise, a = min(0, ẋ); for the Damper G = M = w·I.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import rmptree as rt
from rmptree import leaves, maps
from rmptree.world import Cylinder

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
GATED = (leaves.CollisionAvoidance, leaves.ObstacleAvoidance, leaves.JointLimitAvoidance)


def energy(res) -> float:
    """E = Σ ½ẋᵀG(x, ẋ)ẋ + Φ(x) over the leaves of one resolve (their node states are in ``res``)."""
    total = 0.0
    for term in res.leaf_terms(root=False):
        leaf, x, xd = term.leaf, term.x, term.xd
        if isinstance(leaf, GATED):
            a2 = np.minimum(xd, 0.0) ** 2
            g = np.diag(term.metric) * (leaf.epsilon + a2) / (leaf.epsilon + 2.0 * a2)
            total += 0.5 * float(g @ (xd * xd)) + leaf.potential(x)
        elif isinstance(leaf, leaves.Damper):
            total += 0.5 * float(xd @ term.metric @ xd)
        else:  # pragma: no cover - the trees below hold only these
            raise TypeError(f"no energy for {leaf!r}")
    return total


def energies(tree, q0, qd0, dt, steps, **kwargs):
    """A Runge-Kutta rollout and E at each of its rows (from the resolve the rollout makes there)."""
    E = []
    traj = rt.rollout(
        tree,
        q0,
        qd0,
        dt=dt,
        steps=steps,
        method="rk4",
        on_step=lambda k, t, q, qd, res: E.append(energy(res)),
        **kwargs,
    )
    assert len(E) == len(traj) and np.isfinite(traj.q).all() and np.isfinite(traj.qd).all()
    return traj, np.array(E)


# --- 10⁵ steps of the point among obstacles ------------------------------------------------------------------


def point_example():
    spec = importlib.util.spec_from_file_location("point_obstacles", EXAMPLES / "01_point_obstacles.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_point_example_for_1e5_steps_with_a_goal_that_keeps_moving():
    """The demo's tree (goal attractor, three obstacles, damper; semi-implicit Euler at 100 Hz) for 10⁵ steps
    (1,000 s), the goal swapped between the demo's start and goal every 20 s so the point keeps weaving
    between the obstacles: every state finite, the point within its arena, never inside an obstacle, its speed
    bounded, and every goal reached."""
    ex = point_example()
    tree = ex.build_tree()
    goal_map = tree.root.children[0].map  # Affine(I, −goal)
    goals, every = [ex.GOAL, ex.START], 2000
    errors = []

    def swap(k, t, q, qd, res):
        if k % every == every - 1:
            errors.append(float(np.linalg.norm(q + goal_map.b)))  # distance to the current goal
        if k % every == 0:
            goal_map.b = -goals[(k // every) % 2]

    steps = 100_000
    traj = rt.rollout(tree, ex.START, np.zeros(2), dt=ex.DT, steps=steps, method="euler", on_step=swap)
    assert len(traj) == steps + 1 and traj.stopped == "steps"
    assert np.isfinite(traj.q).all() and np.isfinite(traj.qd).all() and np.isfinite(traj.qdd).all()
    assert np.abs(traj.q).max() < 4.0  # start and goal lie within 3.3 m of the origin
    assert np.linalg.norm(traj.qd, axis=1).max() < 3.0  # m/s
    centers = np.array([c for c, _ in ex.OBSTACLES])
    radii = np.array([r for _, r in ex.OBSTACLES])
    clearance = np.linalg.norm(traj.q[:, None, :] - centers[None], axis=2) - radii
    assert clearance.min() > 0.0
    assert len(errors) == steps // every and max(errors) < 0.02  # each goal reached within 2 cm in 20 s


# --- energy: a point billiard ------------------------------------------------------------------------------

OBSTACLES = [(np.array([0.6, 0.2]), 0.3), (np.array([-0.5, 0.4]), 0.25), (np.array([0.0, -0.6]), 0.35)]
ARENA = 1.5  # m, the radius of the round wall the point bounces inside


def billiard(damping: float) -> rt.Tree:
    """A point (R²) in a round arena with three round obstacles: CollisionAvoidance on each obstacle's
    Distance and on the wall's (1 − ‖x‖/R, a Compose), and a Damper of weight 1 and gain ``damping``. No goal."""
    tree = rt.Tree(2)
    wall = tree.root.add(maps.Compose(maps.Affine([[-1.0]]), maps.Distance([0.0, 0.0], ARENA)), name="wall")
    wall.add(leaves.CollisionAvoidance(epsilon=0.2, alpha=1e-5))
    for i, (center, radius) in enumerate(OBSTACLES):
        tree.root.add(maps.Distance(center, radius), name=f"obstacle{i}").add(
            leaves.CollisionAvoidance(epsilon=0.2, alpha=1e-5)
        )
    tree.root.add(leaves.Damper(w=1.0, eta=damping))
    return tree


START, SPEED = np.array([0.1, 0.9]), np.array([1.0, -0.3])


def test_undriven_collision_avoidance_conserves_energy_to_the_integrators_error():
    """20 s of bouncing (4,000 RK4 steps): E stays within 1e-5 of its start, and the largest excursion shrinks
    ~16x when the step halves (RK4's fourth order): the drift is the integrator's, not the leaves'."""
    coarse, E_coarse = energies(billiard(0.0), START, SPEED, dt=0.01, steps=2000)
    fine, E_fine = energies(billiard(0.0), START, SPEED, dt=0.005, steps=4000)
    gain_coarse = (E_coarse - E_coarse[0]).max() / E_coarse[0]
    gain_fine = (E_fine - E_fine[0]).max() / E_fine[0]
    assert gain_fine < 1e-5, gain_fine
    assert gain_fine < gain_coarse / 8, (gain_coarse, gain_fine)
    np.testing.assert_allclose(E_fine, E_fine[0], rtol=2e-5)
    # It did bounce: off the wall and round the obstacles, without touching either.
    assert np.linalg.norm(fine.q, axis=1).max() > 1.1
    for center, radius in OBSTACLES:
        assert (np.linalg.norm(fine.q - center, axis=1) > radius).all()
    assert (np.linalg.norm(fine.q, axis=1) < ARENA).all()


def test_a_damped_billiard_loses_energy_at_every_step():
    _, E = energies(billiard(0.2), START, SPEED, dt=0.005, steps=4000)
    assert (np.diff(E) < 0).all(), np.diff(E).max()
    assert E[-1] < 0.5 * E[0]


# --- energy: the planar arm among pegs ----------------------------------------------------------------------


def polar(radius: float, degrees: float) -> list[float]:
    a = np.radians(degrees)
    return [radius * np.cos(a), radius * np.sin(a), 0.0]


@pytest.fixture(scope="module")
def planar3():
    return rt.robots.load("planar3")


def pegs() -> rt.World:
    """The maze demo's five pegs on a ring of 0.8 m round the arm's base."""
    return rt.World([Cylinder(polar(0.8, a), 0.07, 0.4, name=f"peg_{a}") for a in (-100, -40, 15, 80, 140)])


def arm_tree(robot, damping: float, world: rt.World) -> rt.Tree:
    """planar3 among pegs: JointLimitAvoidance on the joint-limit gaps, ObstacleAvoidance on the
    sphere-to-peg distances (pairs within 0.3 m, the leaf's cutoff), a Damper on the root. No goal."""
    tree = rt.Tree(robot.dof)
    tree.root.add(maps.JointLimitGaps(robot)).add(leaves.JointLimitAvoidance(length_scale=0.1, gain=5.0))
    tree.root.add(maps.ObstacleDistances(robot, world, influence=0.3)).add(
        leaves.ObstacleAvoidance(cutoff=0.3, gain=20.0)
    )
    tree.root.add(leaves.Damper(w=0.2, eta=damping))
    return tree


ARM_SPEED = np.array([1.5, -1.0, 2.0])  # rad/s: it swings into the pegs and against its joint limits


def test_undriven_arm_leaves_do_not_gain_energy(planar3):
    """4 s of an arm thrown at the pegs and its joint limits, nothing driving it (2,000 RK4 steps of 2 ms): E
    never rises more than 1e-3 above its start (it rises ~7e-5 at this step, ~3e-7 at 1 ms: the integrator's
    error, largest where a velocity gate, only C¹, switches), the arm stays within its limits and off the
    pegs (their collision meshes, checked exactly)."""
    world = pegs()
    traj, E = energies(
        arm_tree(planar3, 0.0, world), planar3.q0, ARM_SPEED, dt=0.002, steps=2000, limits=None
    )
    gain = (E - E[0]).max() / E[0]
    assert gain < 1e-3, gain
    assert ((traj.q > planar3.lower) & (traj.q < planar3.upper)).all()
    assert (planar3.upper - np.abs(traj.q)).min() < 0.3  # it did go near a limit
    checker = rt.ContactChecker(planar3, world)  # the collision meshes, not the spheres
    assert min(checker.check(q).clearance for q in traj.q[::10]) > 0.0


def test_damped_arm_leaves_lose_energy_at_every_step(planar3):
    _, E = energies(arm_tree(planar3, 2.0, pegs()), planar3.q0, ARM_SPEED, dt=0.002, steps=1000, limits=None)
    assert (np.diff(E) < 0).all(), np.diff(E).max()
    assert E[-1] < 0.8 * E[0]
