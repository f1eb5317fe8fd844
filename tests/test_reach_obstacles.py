"""``presets.reach(robot, target, world=...)``: the Panda reaches goals among obstacles, both leaf families,
without its collision spheres touching them; the tree's obstacle node and leaf; a world changed between
steps is followed."""

import numpy as np
import pytest

import rmptree as rt
from rmptree import presets
from rmptree.world import Box, Capsule, Sphere, World

DT = 1 / 80  # s, RMP2's control period


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


# Goals with an obstacle near the straight path of the hand, in front of the Panda at q0.
SCENES = [
    ([0.55, 0.1, 0.3], [Sphere([0.45, 0.0, 0.45], 0.08)]),
    ([0.3, 0.4, 0.3], [Sphere([0.4, 0.2, 0.4], 0.1), Sphere([0.4, -0.2, 0.4], 0.1)]),
    (
        [0.35, -0.45, 0.45],
        [Box([0.4, -0.2, 0.55], [0.15, 0.1, 0.1]), Capsule([0.6, 0.2, 0.2], [0.6, -0.3, 0.2], 0.05)],
    ),
]


def clearance_run(tree, robot, seconds):
    node = tree.nodes_by_name["obstacles"]
    closest = [np.inf]

    def on_step(k, t, q, qd, res):
        d = node.map.evaluate(q, qd)[0]
        closest.append(d.min() if d.size else np.inf)

    def reached(t, q, qd, res):
        return "reached" if tree.errors(q)[0] < 0.01 else None

    traj = rt.rollout(tree, robot.q0, dt=DT, steps=round(seconds / DT), on_step=on_step, stop=reached)
    return traj, min(closest)


@pytest.mark.parametrize("family", ["rmpflow", "lula"])
@pytest.mark.parametrize("scene", range(len(SCENES)))
def test_reach_among_obstacles_without_touching(panda, family, scene):
    goal, obstacles = SCENES[scene]
    world = World(obstacles)
    tree = presets.reach(panda, goal, world=world, family=family)
    traj, closest = clearance_run(tree, panda, seconds=12.0)
    assert traj.stopped == "reached", f"{family} stopped {tree.errors(traj.q[-1])[0]:.3f} m short"
    assert closest > 0.0  # no collision sphere ever touched an obstacle


def test_without_the_world_the_same_reach_touches(panda):
    """The scene is a real test of avoidance: without it, the hand's spheres go through the ball."""
    goal, obstacles = SCENES[0]
    world = World(obstacles)
    blind = presets.reach(panda, goal)
    watch = rt.maps.ObstacleDistances(panda, world, influence=0.3)
    closest = np.inf
    traj = rt.rollout(blind, panda.q0, dt=DT, steps=400)
    for q in traj.q:
        d = watch.evaluate(q, np.zeros(7))[0]
        closest = min(closest, d.min() if d.size else np.inf)
    assert closest < 0.0


@pytest.mark.parametrize("family", ["rmpflow", "lula"])
def test_the_obstacle_node_and_leaf(panda, family):
    world = World([Sphere([0.5, 0.0, 0.5], 0.1)])
    tree = presets.reach(panda, [0.5, 0.2, 0.3], world=world, family=family, influence=0.25)
    node = tree.nodes_by_name["obstacles"]
    assert isinstance(node.map, rt.maps.ObstacleDistances) and node.map.influence == 0.25
    leaf = tree.leaves_by_name["obstacles"]
    if family == "rmpflow":
        assert isinstance(leaf, rt.leaves.ObstacleAvoidance) and leaf.cutoff == 0.25
    else:
        assert isinstance(leaf, rt.leaves.lula.CollisionAvoidance) and leaf.modulation_radius == 0.25
    assert tree.world is world and "obstacles" in str(tree)
    tuned = presets.reach(panda, [0.5, 0.2, 0.3], world=world, params={"obstacles": {"gain": 7.0}})
    assert tuned.leaves_by_name["obstacles"].gain == 7.0
    if family == "rmpflow":  # the barrier reads the distance after braking; params can switch that off
        assert (leaf.brake, leaf.lookahead) == (1.0, 0.4)
        plain = presets.reach(panda, [0.5, 0.2, 0.3], world=world, params={"obstacles": {"brake": None}})
        assert plain.leaves_by_name["obstacles"].brake is None


@pytest.mark.parametrize("seed", [72, 96, 145])
def test_balls_meeting_the_upper_arm_are_avoided_within_the_joint_limits(seed):
    """The moving scenes where, with the joint limits on (the limit-aware resolve, the jerk-limited
    command stage at 1 kHz), balls at 0.35-0.4 m/s touched the plain barrier's arm (mesh clearance -1.0,
    -0.6, -0.4 mm): a sphere near the shoulder that the acceleration limits can move at 0.1-1 m/s², or an
    arm at its goal braked too late. The braking-distance barrier (the preset's default) passes them."""
    from rmptree.benchmark import get_method, run_one, scenario

    record = run_one(scenario("moving", seed), get_method("rmpflow")).record
    assert not record["collision"] and record["min_clearance"] > 0.002 and record["executable"]


def test_a_world_changed_between_steps_is_followed(panda):
    """An obstacle moved into the arm's way (as by a perception loop) is felt at the next resolve; one
    removed stops pushing."""
    world = World()
    tree = presets.reach(panda, world=world)  # hold still at q0
    q, qd = panda.q0, np.zeros(7)
    free = tree.resolve(q, qd).qdd  # the joint-limit leaf's small push at q0
    hand = panda.frame_pose(panda.ee_frame, q)[:3, 3]
    world.add(Sphere(hand + [0.0, 0.0, 0.12], 0.05, name="drop"))  # just above the hand
    qdd = tree.resolve(q, qd).qdd - free
    J = rt.maps.FramePosition(panda, panda.ee_frame).evaluate(q, qd)[1]
    assert (J @ qdd)[2] < 0.0  # the hand is pushed down, away from the ball
    world.remove("drop")
    np.testing.assert_allclose(tree.resolve(q, qd).qdd, free, atol=1e-12)


@pytest.mark.parametrize("family", ["rmpflow", "lula"])
def test_self_collision_part_keeps_a_folding_arm_off_itself(panda, family):
    """Goal and posture both at a fold where the hand overlaps the upper arm (−1.7 cm between spheres): without
    the self-collision part the arm folds into itself, with it the spheres stay apart."""
    fold = panda.q0.copy()
    fold[3], fold[5] = panda.lower[3] + 0.02, 1.2
    goal = panda.frame_pose(panda.ee_frame, fold)[:3, 3]
    watch = rt.maps.SelfDistances(panda, influence=0.1)

    def closest(tree):
        traj = rt.rollout(tree, panda.q0, dt=1 / 120, steps=480)
        return min(watch.evaluate(q, np.zeros(7))[0].min() for q in traj.q)

    tree = presets.reach(panda, goal, family=family, posture=fold, self_collision=True)
    assert isinstance(tree.nodes_by_name["self_collision"].map, rt.maps.SelfDistances)
    assert type(tree.leaves_by_name["self_collision"]).__name__ in ("ObstacleAvoidance", "CollisionAvoidance")
    assert closest(presets.reach(panda, goal, family=family, posture=fold)) < -0.01
    assert closest(tree) > 0.0


# --- bad input: reported or refused, never a NaN acceleration ---------------------------------------------


def test_a_start_overlapping_an_obstacle_is_reported_and_pushed_out(panda):
    hand = panda.frame_pose(panda.ee_frame, panda.q0)[:3, 3]
    world = World([Sphere(hand + [0.0, 0.0, 0.03], 0.04, name="stuck")])  # inside the hand at q0
    tree = presets.reach(panda, world=world)
    res = tree.resolve(panda.q0, np.zeros(7))
    assert np.isfinite(res.qdd).all() and np.linalg.norm(res.qdd) > 0.0
    traj = rt.rollout(tree, panda.q0, dt=DT, steps=60, contact=True)
    assert traj.start_in_collision and traj.first_contact.time == 0.0
    assert traj.first_contact.obstacle == "stuck" and traj.first_contact.depth > 0.0
    assert np.isfinite(traj.qdd).all()
    assert traj.contact_clearance[-1] > traj.contact_clearance[0]  # the arm backs out
    assert "already in collision" in traj.contact_summary()


def test_an_invalid_world_mid_rollout_stops_with_a_clear_error_and_keeps_the_rows(panda):
    def thrown(t):
        if t > 0.2:
            return np.array([np.nan, 0.0, 0.5]), np.zeros(3)  # a perception glitch
        return np.array([0.6, 0.0, 0.6]), np.zeros(3)

    world = World([Sphere([0.6, 0.0, 0.6], 0.05, name="ball", trajectory=thrown)])
    tree = presets.reach(panda, [0.5, 0.1, 0.3], world=world)
    with pytest.raises(rt.world.TrajectoryError, match="ball") as caught:
        rt.rollout(tree, panda.q0, dt=DT, steps=100)
    rows = caught.value.trajectory
    assert 10 <= len(rows) <= 20 and np.isfinite(rows.qdd).all()  # what came before is kept
    assert np.isfinite(world["ball"].position).all()  # the obstacle kept its last valid state


def test_degenerate_obstacles_are_refused_where_they_enter():
    ball = Sphere([0.5, 0.0, 0.5], 0.1)
    with pytest.raises(rt.world.ObstacleError):
        ball.radius = -0.1
    with pytest.raises(rt.errors.RmpTreeError):
        ball.position = [np.inf, 0.0, 0.0]
    with pytest.raises(rt.errors.RmpTreeError):
        Box([0.0, 0.0, 0.0], [0.1, 0.0, 0.1])
    assert ball.radius == 0.1 and np.isfinite(ball.position).all()
