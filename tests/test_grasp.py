"""The grasp approach (``presets.reach(..., grasp=name)``): a Panda with its gripper open closes around a can
that plain obstacle avoidance keeps it 3.5 cm from; the hand found on the kinematic chain; bad input."""

import numpy as np
import pytest

import rmptree as rt
from rmptree import presets
from rmptree.errors import ParameterError, UnknownFrameError
from rmptree.maps import GraspDistances
from rmptree.world import Box, Cylinder, UnknownObstacleError

DT, STEPS = 1 / 80, 400  # s: 5 s of motion, the grasp is reached in ~2.3 s


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda", gripper="open")  # fingers 4 cm each side of the hand's centre


def can_scene(x=0.5, y=0.0):
    """A can (radius 3 cm, 20 cm tall) standing on a table whose top is at 20 cm, and the grasp pose of the
    end-effector frame: centred on the can, approached from the side (the hand's z axis along −y of the world,
    its fingers along x, 1 cm from the can on each side)."""
    table = Box([x, y, 0.1], [0.4, 0.6, 0.2], name="table")
    can = Cylinder([x, y, 0.3], 0.03, 0.2, name="can_1")
    grasp_pose = np.eye(4)
    grasp_pose[:3, :3] = [
        [0.0, 1.0, 0.0],
        [0.0, 0.0, -1.0],
        [-1.0, 0.0, 0.0],
    ]  # columns: x_hand, y_hand, z_hand
    grasp_pose[:3, 3] = can.center
    return rt.World([table, can]), grasp_pose


def clearance_to(robot, world, q, name="can_1") -> float:
    """m: the smallest distance of the robot's collision meshes to one obstacle at q."""
    report = rt.ContactChecker(robot, world, margin=1.0).check(q)
    return min(report.distance(link, name) for link in report.links)


def test_the_hand_closes_around_the_can_it_grasps(panda):
    world, pose = can_scene()
    tree = presets.reach(panda, pose, world=world, grasp="can_1")
    traj = rt.rollout(tree, panda.q0, dt=DT, steps=STEPS, contact=True)
    position_error, angle_error = tree.errors(traj.q[-1])
    assert position_error < 0.01 and angle_error < 0.1
    assert traj.first_contact is None and traj.min_clearance > 0.003  # m, the meshes, all the way
    # The fingers are round the can: their meshes within a centimetre of it, on either side.
    report = rt.ContactChecker(panda, world).check(traj.q[-1])
    for finger in ("panda_leftfinger", "panda_rightfinger"):
        assert 0.0 < report.distance(finger, "can_1") < 0.012
    assert 0.0 < clearance_to(panda, world, traj.q[-1]) < 0.01


def test_without_grasp_the_avoidance_stops_the_hand_short(panda):
    # The motivation: the same goal with the can only avoided, as every obstacle is.
    world, pose = can_scene()
    tree = presets.reach(panda, pose, world=world)
    traj = rt.rollout(tree, panda.q0, dt=DT, steps=STEPS, contact=True)
    position_error, _ = tree.errors(traj.q[-1])
    assert position_error > 0.025 and traj.first_contact is None
    assert clearance_to(panda, world, traj.q[-1]) > 0.012  # m: held off by the spheres and the barrier


def test_the_grasp_tree_and_its_nodes(panda):
    world, pose = can_scene()
    tree = presets.reach(panda, pose, world=world, grasp="can_1")
    assert tree.grasp == "can_1" and tree.world is world
    hand = presets.hand_links(panda)  # the tcp frame's link has no spheres: the hand's, and below it
    assert hand[0] == "panda_hand" and set(hand) == {
        "panda_hand",
        "panda_leftfinger",
        "panda_rightfinger",
        "panda_hand_tcp",
    }
    nodes = tree.nodes_by_name
    assert nodes["obstacles"].map.world.names == ["table"]  # every sphere, the world less the can
    assert nodes["obstacles_grasped"].map.world.names == ["can_1"]  # the arm's spheres, the can
    grasp = nodes["grasp"].map
    assert isinstance(grasp, GraspDistances) and grasp.world.names == ["can_1"]
    hand = set(hand)
    assert set(grasp.spheres.links) == hand & set(panda.spheres.links)
    assert not hand & set(nodes["obstacles_grasped"].map.spheres.links)
    assert len(grasp.radii) + len(nodes["obstacles_grasped"].map.radii) == len(panda.spheres)
    assert isinstance(tree.leaves_by_name["grasp"], rt.leaves.ObstacleAvoidance)
    assert tree.leaves_by_name["grasp"].cutoff == grasp.influence == presets.RMPflowFamily.grasp_influence
    # The margin is let go only near the goal, and follows it when the target moves.
    q, qd = panda.q0, np.zeros(7)  # the hand 26 cm from the grasp pose: no margin
    state = panda.kinematics(q, qd)
    assert grasp.shift(state, q, qd)[0] == 0.0
    tree.set_target(panda.frame_pose(panda.ee_frame, q))  # the goal where the hand is: all of it
    assert grasp.shift(state, q, qd)[0] == pytest.approx(grasp.margin)
    # The obstacle moving is seen by every node (it belongs to each node's world).
    world["can_1"].position = [0.5, 0.05, 0.3]
    assert tree.resolve(panda.q0, np.zeros(7)).qdd is not None
    lula = presets.reach(panda, pose, world=world, grasp="can_1", family="lula")
    assert isinstance(lula.leaves_by_name["grasp"], rt.leaves.lula.CollisionAvoidance)
    assert lula.leaves_by_name["grasp"].modulation_radius == presets.LulaFamily.grasp_influence


def test_bad_grasp_input_is_named(panda):
    world, pose = can_scene()
    with pytest.raises(UnknownObstacleError, match=r"grasp='can_2'.*obstacles are \['table', 'can_1'\]"):
        presets.reach(panda, pose, world=world, grasp="can_2")
    with pytest.raises(ParameterError, match="needs world="):
        presets.reach(panda, pose, grasp="can_1")
    with pytest.raises(ParameterError, match="grasp_links and grasp_margin configure a grasp"):
        presets.reach(panda, pose, world=world, grasp_margin=0.01)
    with pytest.raises(UnknownFrameError, match="no link 'panda_palm'"):
        presets.reach(panda, pose, world=world, grasp="can_1", grasp_links=["panda_palm"])
    with pytest.raises(ParameterError, match="none of the hand's links"):
        presets.reach(panda, pose, world=world, grasp="can_1", grasp_links=["panda_hand_tcp"])
    with pytest.raises(ParameterError, match="grasp_margin"):
        presets.reach(panda, pose, world=world, grasp="can_1", grasp_margin=-0.01)
