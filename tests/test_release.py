"""The guided tree's obstacle distances, let go near its goal configuration (rmptree.maps.ReleasedDistances)."""

from __future__ import annotations

import numpy as np
import pytest

import rmptree as rt
from rmptree.errors import ParameterError
from rmptree.maps import ObstacleDistances, ReleasedDistances, registered_maps
from rmptree.world import Box

# A wall 5 mm from the Panda's hand spheres at q_g: closer than the 2 cm the avoidance is easy at.
Q_GOAL = np.array([0.0, 0.3, 0.0, -2.0, 0.0, 2.3, 0.785])


@pytest.fixture(scope="module")
def robot():
    return rt.robots.load("panda")


def wall_at(robot, gap: float) -> rt.World:
    """A box whose face is ``gap`` m beyond the collision sphere farthest along +x at Q_GOAL."""
    d = ObstacleDistances(robot, rt.World(), influence=0.3)
    centres = d.spheres.evaluate(Q_GOAL, np.zeros(robot.dof))[0].reshape(-1, 3)
    front = float(np.max(centres[:, 0] + d.radii))
    return rt.World([Box([front + gap + 0.05, 0.0, 0.4], [0.1, 1.0, 1.0], name="wall")])


def test_the_map_is_registered_for_the_jacobian_check():
    assert ReleasedDistances in registered_maps()


def test_near_the_goal_every_pair_reads_at_least_the_clearance_and_far_from_it_the_plain_distance(robot):
    world = wall_at(robot, 0.005)
    plain = ObstacleDistances(robot, world, influence=0.3)
    released = ReleasedDistances(robot, world, influence=0.3, clearance=0.02, radius=0.05)
    b = released.release_at(Q_GOAL)
    d_goal, *_ = plain.evaluate(Q_GOAL, np.zeros(robot.dof))
    assert 0.0 < d_goal.min() < 0.02 and b.max() == pytest.approx(0.02 - d_goal.min())
    y_goal, *_ = released.evaluate(Q_GOAL, np.zeros(robot.dof))
    assert y_goal.min() >= 0.02 - 1e-12  # at q_g: no pair closer than the clearance
    # only the pairs q_g needs, each by what it needs
    assert np.count_nonzero(b) == np.count_nonzero(d_goal < 0.02)
    far = Q_GOAL + np.r_[0.5, np.zeros(robot.dof - 1)]  # beyond the radius
    for m in (plain, released):
        m.evaluate(far, np.zeros(robot.dof))
    np.testing.assert_array_equal(
        released.evaluate(far, np.ones(robot.dof))[0], plain.evaluate(far, np.ones(7))[0]
    )
    released.release_at(None)
    np.testing.assert_array_equal(released.evaluate(Q_GOAL, np.zeros(7))[0], d_goal)


def test_the_guided_tree_releases_at_its_goal_configuration(robot):
    world = wall_at(robot, 0.005)
    pose = robot.frame_pose(robot.ee_frame, Q_GOAL)
    tree = rt.presets.reach(robot, pose, world=world, plan=True, start=robot.q0, goal_configuration=Q_GOAL)
    distances = tree.nodes_by_name["obstacles"].map
    assert isinstance(distances, ReleasedDistances)
    goal = np.clip(Q_GOAL, robot.lower, robot.upper)
    assert distances.reference is not None and np.allclose(distances.reference, goal)  # planned: the goal
    tree.resolve(robot.q0, np.zeros(robot.dof))  # following the path: still the goal
    assert np.allclose(distances.reference, goal)
    plain = rt.presets.reach(robot, pose, world=world)
    assert type(plain.nodes_by_name["obstacles"].map) is ObstacleDistances  # the reactive tree: unchanged
    tree.set_target(robot.frame_pose(robot.ee_frame, robot.q0))
    assert distances.reference is None  # a new goal: released again once its configuration is known


def _final_error(robot, world) -> float:
    pose = robot.frame_pose(robot.ee_frame, Q_GOAL)
    tree = rt.presets.reach(robot, pose, world=world, plan=True, start=robot.q0, goal_configuration=Q_GOAL)
    traj = rt.rollout(tree, robot.q0, dt=1 / 80, steps=800, execute=True, contact=True)
    assert traj.first_contact is None and tree.guidance.status == "following"
    return tree.errors(traj.q[-1])[0]


def test_the_release_lets_the_guided_tree_reach_a_goal_whose_spheres_overlap_a_wall(robot, monkeypatch):
    world = wall_at(robot, -0.003)  # a hand sphere 3 mm into the wall at q_g; the meshes clear it
    released = _final_error(robot, world)
    monkeypatch.setattr(ReleasedDistances, "release_at", lambda self, goal: None)
    held = _final_error(robot, world)
    assert released <= 0.01 < held  # measured: 7.6 mm, and 11.6 mm held back by the wall


def test_bad_release_settings_are_refused(robot):
    with pytest.raises(ParameterError, match="clearance"):
        ReleasedDistances(robot, rt.World(), clearance=-0.01)
    with pytest.raises(ParameterError, match="tight_margin"):
        rt.presets.GuidanceSettings.of({"tight_margin": -0.01})


def test_obstacles_added_after_the_release_are_avoided_as_before(robot):
    world = rt.World()
    released = ReleasedDistances(robot, world, influence=0.3)
    released.release_at(Q_GOAL)  # nothing to let go in an empty world
    world.add(wall_at(robot, 0.005)["wall"])
    plain = ObstacleDistances(robot, world, influence=0.3)
    np.testing.assert_array_equal(
        released.evaluate(Q_GOAL, np.zeros(robot.dof))[0], plain.evaluate(Q_GOAL, np.zeros(robot.dof))[0]
    )
