"""Collision-free IK (``rmptree.plan.goal_configurations``): the compiled damped least squares against
pinocchio's kinematics, random restarts that find a goal configuration the first seeds do not, the
judges (the spheres order, the meshes decide), and what a failure reports."""

from __future__ import annotations

import numpy as np
import pytest

import rmptree as rt
from rmptree.joints import joint_table
from rmptree.plan import NoIKSolutionError, goal_configurations, ik_kernels, seeds_for
from rmptree.world import Sphere


@pytest.fixture(scope="module")
def robot():
    return rt.robots.load("panda")


def _pose_error(robot, frame, q, T):
    F = robot.frame_pose(frame, q)
    cos = np.clip((np.trace(F[:3, :3].T @ T[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.linalg.norm(F[:3, 3] - T[:3, 3])), float(np.arccos(cos))


def test_the_compiled_solver_reaches_random_poses_as_pinocchio_sees_them(robot):
    frames, frame = joint_table(robot), robot.ee_frame
    joint, R, p = robot.frame_on_joint(frame)
    offset = np.hstack([R, p[:, None]])
    rng = np.random.default_rng(1)
    params = np.array([1e-4, 1e-3, 100, 0.05, 0.3, 0.3])
    for _ in range(12):
        T = robot.frame_pose(frame, rng.uniform(robot.lower, robot.upper))
        axes = np.array([[k, *T[:3, k]] for k in range(3)])
        Q = rng.uniform(robot.lower, robot.upper, size=(32, robot.dof))
        out, errors = np.empty(Q.shape), np.empty((32, 3))
        ik_kernels.solve(
            Q, frames, joint, offset, T[:3, 3], axes, robot.lower, robot.upper, params, out, errors
        )
        reached = (errors[:, 0] <= 1e-4) & (errors[:, 1] <= 1e-3)
        assert reached.any()
        assert (out >= robot.lower).all() and (out <= robot.upper).all()
        for q, e in zip(out[reached], errors[reached]):
            pos, ang = _pose_error(robot, frame, q, T)
            assert pos == pytest.approx(e[0], abs=1e-12) and pos <= 1e-4 and ang <= 1.5e-3


def test_a_position_goal_leaves_the_orientation_free(robot):
    goal = [0.5, 0.2, 0.4]
    tree = rt.presets.reach(robot, goal)
    solution = goal_configurations(tree, [robot.q0], rt.ContactChecker(robot, rt.World()))[0]
    assert solution.accepted and solution.angle is None
    assert np.linalg.norm(robot.ee_position(solution.q) - goal) <= 0.005


def test_restarts_find_a_goal_configuration_where_the_first_seeds_touch(robot):
    """A ball where the elbow of the solution nearest q0 would be: from q0 alone (no restarts, the tree's
    descent polishing) the IK may fail or succeed, with restarts it finds one whose meshes clear the ball."""
    T = robot.frame_pose(robot.ee_frame, robot.q0)
    T[:3, 3] += [0.15, 0.15, -0.1]
    free = goal_configurations(rt.presets.reach(robot, T), [robot.q0], rt.ContactChecker(robot, rt.World()))[
        0
    ]
    elbow = robot.frame_pose("panda_link4", free.q)[:3, 3]
    world = rt.World([Sphere(elbow, 0.08, name="ball")])
    checker = rt.ContactChecker(robot, world)
    assert checker.check(free.q).in_contact  # the first seed's solution touches the ball
    tree = rt.presets.reach(robot, T, world=world)
    found = goal_configurations(tree, [robot.q0], checker, restarts=512, count=3)
    assert found and all(s.accepted and s.clearance > 0 for s in found)
    for s in found:
        pos, ang = _pose_error(robot, robot.ee_frame, s.q, T)
        assert pos <= 0.005 and ang <= 0.05 and checker.check(s.q).clearance > 0
    near = [np.abs(s.q - robot.q0).sum() for s in found]
    assert near == sorted(near)  # the nearest to the first seed first


def test_a_goal_inside_an_obstacle_says_how_many_seeds_reached_it(robot):
    T = robot.frame_pose(robot.ee_frame, robot.q0)
    world = rt.World([Sphere(T[:3, 3], 0.1, name="ball")])  # the hand's goal inside a ball
    tree = rt.presets.reach(robot, T, world=world)
    with pytest.raises(
        NoIKSolutionError, match=r"from 130 seeds \(\d+ reached the pose\).*meshes touch"
    ) as info:
        goal_configurations(tree, seeds_for(robot, count=2), rt.ContactChecker(robot, world), restarts=128)
    assert info.value.clearance < 0 and info.value.obstacle == "ball"
