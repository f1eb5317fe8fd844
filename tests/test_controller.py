"""The controller interface: a controller written from scratch runs in rollout and in MuJoCo; the package's
trees satisfy it through the base's defaults; the runners leave a caller's tree as it was."""

from __future__ import annotations

import dataclasses
import importlib.util

import numpy as np
import pytest

import rmptree as rt
from rmptree.controller import WithoutLimits
from rmptree.errors import NotSupportedError, ParameterError


class JointPD(rt.Controller):
    """q̈ = k(q* − q) − d·q̇ on the joints, written against the interface alone; it records what it was asked
    (the limits and step of every resolve)."""

    def __init__(self, robot, goal, k: float = 40.0, d: float = 13.0):
        self.robot, self.dim = robot, robot.dof
        self.goal, self.k, self.d = np.asarray(goal, dtype=float), k, d
        self.target = robot.frame_pose(robot.ee_frame, self.goal)[:3, 3]  # the goal the runners time
        self.asked: list[tuple] = []

    def resolve(self, q, qd, *, limits=None, dt=None):
        self.asked.append((limits, dt))
        return rt.Acceleration(self.k * (self.goal - q) - self.d * qd)


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


def goal_of(panda) -> np.ndarray:
    return np.asarray(panda.q0, dtype=float) + np.array([0.3, -0.2, 0.0, 0.2, 0.0, 0.3, 0.0])


def test_a_controller_of_your_own_runs_in_rollout(panda):
    pd = JointPD(panda, goal_of(panda))
    traj = rt.rollout(pd, panda.q0, dt=0.01, steps=200, stop="reached")
    assert traj.stopped == "reached" and traj.reached_at is not None and traj.reached_at < 2.0
    assert pd.errors(traj.q[-1])[0] <= 0.01  # the base's errors: the end-effector frame to the target
    limits, dt = pd.asked[0]  # "auto" limits: its robot's, over the step
    assert isinstance(limits, rt.Limits) and limits.dof == panda.dof and dt == 0.01

    pd.max_step, pd.asked = 0.0025, []  # the runner splits each step to keep under it
    rt.rollout(pd, panda.q0, dt=0.01, steps=5)
    assert pd.substeps_for(0.01) == 4
    assert len(pd.asked) == 6 + 5 * 3 and {dt for _, dt in pd.asked} == {0.0025}


@pytest.mark.skipif(importlib.util.find_spec("mujoco") is None, reason="mujoco is not installed")
def test_a_controller_of_your_own_drives_the_robot_in_mujoco(panda):
    goal = goal_of(panda)
    pd = JointPD(panda, goal)
    from rmptree.sim import simulate

    traj = simulate(pd, dt=0.02, steps=40)  # the robot is the controller's
    assert traj.period == pytest.approx(1e-3) and {dt for _, dt in pd.asked} == {traj.period}
    start, end = np.linalg.norm(panda.q0 - goal), np.linalg.norm(traj.q[-1] - goal)
    assert end < 0.1 * start and traj.sim_contact_steps == 0


def test_what_is_not_a_controller_is_refused_where_it_enters(panda):
    from rmptree.sim import simulate

    class Duck:  # resolve and dim, but not the interface
        dim = 2

        def resolve(self, q, qd):
            return None

    with pytest.raises(ParameterError, match="rollout: the tree must be an rmptree Controller.*Duck"):
        rt.rollout(Duck(), [0.0, 0.0], steps=1)
    with pytest.raises(ParameterError, match="simulate: the tree must be an rmptree Controller"):
        simulate(Duck(), steps=1)
    with pytest.raises(TypeError, match="resolve"):  # one of the two members without a default
        type("NoResolve", (rt.Controller,), {"dim": 2})()
    no_dim = type("NoDim", (rt.Controller,), {"resolve": lambda self, q, qd, **kw: None})()
    with pytest.raises(ParameterError, match=r"rollout: NoDim.dim must be a positive integer.*got None"):
        rt.rollout(no_dim, [0.0], steps=1)
    with pytest.raises(ParameterError, match="TargetSequence: the tree must have a goal"):
        rt.TargetSequence(rt.Tree(2), [("a", [0.1, 0.2, 0.3])])
    with pytest.raises(NotSupportedError, match="Tree has no goal"):
        rt.Tree(2).errors(np.zeros(2))
    with pytest.raises(NotSupportedError, match="JointPD cannot move its goal"):
        JointPD(panda, panda.q0).set_target([0.4, 0.0, 0.5])


def test_the_trees_satisfy_the_interface_through_the_defaults(panda):
    plain = rt.Tree(panda.dof)
    world = rt.World([rt.world.Sphere([0.5, 0.0, 0.4], 0.05)])
    plain.root.add(rt.maps.ObstacleDistances(panda, world)).add(rt.leaves.ObstacleAvoidance())
    assert isinstance(plain, rt.Controller)
    assert (plain.robot, plain.world, plain.limits, plain.max_step, plain.target, plain.guidance) == (
        None,
    ) * 6
    assert plain.find_robot() is panda and plain.worlds() == [world]  # the maps' robot and world
    assert plain.substeps_for(0.01) == 1
    assert rt.Tree(2).find_robot() is None and rt.Tree(2).worlds() == []

    reach = rt.presets.reach(panda, [0.5, 0.2, 0.4], world=world, family="lula")
    assert reach.robot is panda and reach.world is world and reach.worlds() == [world]
    assert reach.limits is not None and reach.substeps_for(1 / 80) == 12  # the Lula leaves' 1/960 s
    assert np.allclose(reach.target, [0.5, 0.2, 0.4]) and reach.guidance is None


def test_a_run_without_limits_leaves_the_callers_tree_as_it_was(panda):
    tree = rt.presets.reach(panda, [0.5, 0.2, 0.4])
    own = tree.limits
    assert own is not None
    q, qd = np.asarray(panda.q0, dtype=float), np.full(panda.dof, 1.5)  # fast: the limits bind
    off = WithoutLimits(tree)
    assert off.limits is None and off.robot is panda and off.substeps_for(0.01) == tree.substeps_for(0.01)
    np.testing.assert_array_equal(off.resolve(q, qd).qdd, tree.resolve(q, qd, limits=False).qdd)
    assert not np.allclose(tree.resolve(q, qd).qdd, tree.resolve(q, qd, limits=False).qdd)

    from rmptree.benchmark import run_one
    from rmptree.benchmark.motion.methods import Method
    from rmptree.benchmark.motion.suites import scenario

    built = []

    def keep(robot, target, world):
        built.append(rt.presets.reach(robot, target, world=world))
        return built[-1]

    sc = dataclasses.replace(scenario("reach-3", 0), steps=4)
    record = run_one(sc, Method("kept", keep, "the reach tree, kept"), limits=False).record
    assert record["error"] is None and record["steps"] == 4
    assert built[0].limits is not None  # the run switched its limits off without writing on it
