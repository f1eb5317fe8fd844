"""What a new user trips over: errors that say what to do, and the helpers a user expects."""

from __future__ import annotations

import numpy as np
import pytest

import rmptree as rt
from rmptree import leaves, presets
from rmptree.errors import NoPotentialError, ParameterError, ShapeError, UnknownNameError
from rmptree.world import Sphere, World, WorldError


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


def test_orientation_by_name(panda):
    tree = presets.reach(panda, [0.5, 0.0, 0.3], orientation="down")
    axis = next(iter(tree.orientation.values()))
    assert np.allclose(axis, [0, 0, -1])
    with pytest.raises(ShapeError, match="unknown direction 'sideways'.*down, up"):
        presets.reach(panda, [0.5, 0.0, 0.3], orientation="sideways")


def test_a_world_of_one_obstacle():
    ball = Sphere([0.5, 0.0, 0.4], 0.05)
    assert list(World(ball)) == [ball]
    with pytest.raises(WorldError, match="an obstacle or a list of obstacles, got 5"):
        World(5)


def test_an_unknown_part_name_lists_the_names_closest_first(panda):
    tree = presets.reach(panda, [0.5, 0.0, 0.3])
    with pytest.raises(UnknownNameError, match=r"no leaf named 'targt'; its leaves: target, ") as info:
        tree.leaves_by_name["targt"]
    assert isinstance(info.value, KeyError)
    with pytest.raises(KeyError, match="its nodes: "):
        tree.nodes_by_name["elbow"]
    assert tree.leaves_by_name.get("targt") is None  # .get and `in` keep a dict's meaning


def test_rollout_refuses_a_fractional_step_count(panda):
    tree = presets.reach(panda, [0.5, 0.0, 0.3])
    with pytest.raises(ParameterError, match="steps must be a whole number, got 2.5"):
        rt.rollout(tree, panda.q0, None, 0.01, 2.5)
    assert len(rt.rollout(tree, panda.q0, None, 0.01, 2.0).t) == 3


def test_a_first_order_solve_without_a_potential_says_so():
    tree = rt.Tree(2)
    tree.root.add(leaves.Damper())
    with pytest.raises(NoPotentialError, match="no leaf of this tree has a potential"):
        tree.natural_gradient(np.zeros(2))
    tree.root.add(rt.maps.Affine(np.eye(2), -np.ones(2))).add(leaves.GoalAttractor())
    assert tree.natural_gradient(np.zeros(2)).direction @ np.ones(2) > 0  # towards the goal at (1, 1)


def test_forward_kinematics(panda):
    q = panda.q0 + 0.1
    T = panda.fk(q)
    assert T.shape == (4, 4) and np.allclose(T, panda.frame_pose(panda.ee_frame, q))
    assert np.allclose(panda.fk(q, "panda_link4"), panda.frame_pose("panda_link4", q))
    assert np.allclose(panda.ee_position(q), T[:3, 3])


def test_rollout_stops_when_reached_and_says_when(panda):
    target = panda.ee_position(panda.q0) + [0.0, 0.1, -0.05]
    tree = presets.reach(panda, target)
    free = rt.rollout(tree, panda.q0, None, 0.02, 150)
    assert free.stopped == "steps" and free.reached and 0 < free.reached_at < 3.0
    k = int(np.searchsorted(free.t, free.reached_at))
    assert tree.errors(free.q[k])[0] <= 0.01 < tree.errors(free.q[k - 1])[0]  # the first row within 1 cm
    stopped = rt.rollout(tree, panda.q0, None, 0.02, 150, stop="reached")
    assert stopped.stopped == "reached" and stopped.t[-1] == free.reached_at
    with pytest.raises(ParameterError, match="stop must be a function or 'reached'"):
        rt.rollout(tree, panda.q0, None, 0.02, 5, stop="done")
    plain = rt.Tree(2)
    plain.root.add(leaves.Damper())
    assert rt.rollout(plain, np.zeros(2), None, 0.01, 3).reached_at is None  # no goal: nothing to reach
    with pytest.raises(ParameterError, match="needs a tree with a goal"):
        rt.rollout(plain, np.zeros(2), None, 0.01, 3, stop="reached")


def test_a_raw_tree_on_a_robot_gets_its_limits_in_rollout(panda):
    tree = rt.Tree(panda.dof)
    goal = panda.ee_position(panda.q0) + [0.3, 0.0, 0.0]
    tree.root.add(rt.maps.FramePosition(panda)).add(rt.maps.Affine(np.eye(3), -goal)).add(
        leaves.GoalAttractor(gain=200.0)
    )
    tree.root.add(leaves.Damper(w=0.1))
    traj = rt.rollout(tree, panda.q0, None, 0.01, 40)
    assert traj.limits is not None and np.array_equal(traj.limits.acceleration, panda.acceleration_limit)
    ratios = traj.ratios()
    assert ratios["acceleration"] <= 1.0 + 1e-6 and ratios["velocity"] <= 1.0 + 1e-6


def test_a_preset_part_can_be_removed_replaced_or_added(panda):
    tree = presets.reach(panda, [0.5, 0.0, 0.3])
    q, qd = panda.q0, np.zeros(panda.dof)
    before, count = tree.resolve(q, qd), len(tree.leaves())
    tree.remove("posture")
    assert "posture" not in tree.leaves_by_name and len(tree.leaves()) == count - 1
    assert not np.allclose(tree.resolve(q, qd).metric, before.metric)  # the posture's metric is gone
    stronger = tree.replace("target", leaves.GoalAttractor(gain=40.0))
    assert tree.leaves_by_name["target"] is stronger and stronger.name == "target"
    assert stronger in tree.nodes_by_name["target"].leaves
    tree.remove("joint_limits")  # a node: its leaf goes with it
    assert "joint_limits" not in tree.nodes_by_name and "joint_limits" not in tree.leaves_by_name
    elbow = tree.root.add(rt.maps.FramePosition(panda, "panda_link4"), name="elbow")  # adding: any node
    elbow.add(leaves.Damper(w=0.1))
    assert np.isfinite(tree.resolve(q, qd).qdd).all()
    with pytest.raises(UnknownNameError):
        tree.remove("nothing")


def _written_arm(tmp_path, fingers: int) -> str:
    """A URDF: 4 revolute links in a chain, a flange and a tcp frame, then ``fingers`` one-joint fingers."""
    inertia = '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
    link = '<link name="{0}"><inertial><mass value="1"/>' + inertia + "</inertial></link>"
    joint = (
        '<joint name="{0}" type="{1}"><parent link="{2}"/><child link="{3}"/><origin xyz="0 0 0.2"/>'
        '<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>'
    )
    parts = [link.format("base")]
    for i in range(4):
        parts += [
            link.format(f"l{i}"),
            joint.format(f"j{i}", "revolute", "base" if i == 0 else f"l{i - 1}", f"l{i}"),
        ]
    parts += [link.format("flange"), joint.format("flange_joint", "fixed", "l3", "flange")]
    parts += [link.format("tcp"), joint.format("tcp_joint", "fixed", "flange", "tcp")]
    for k in range(fingers):
        parts += [
            link.format(f"finger_{k}"),
            joint.format(f"finger_joint_{k}", "prismatic", "l3", f"finger_{k}"),
        ]
    path = tmp_path / f"arm{fingers}.urdf"
    path.write_text('<robot name="arm">' + "".join(parts) + "</robot>")
    return str(path)


@pytest.mark.parametrize("fingers", [0, 2])
def test_the_default_end_effector_is_the_tool_frame_at_the_end_of_the_arm(tmp_path, fingers):
    robot = rt.Robot.from_urdf(_written_arm(tmp_path, fingers))
    assert robot.ee_frame == "tcp" and "j3" in robot.ee_frame_reason  # not a finger, the file's last frame
    assert robot.dof == 4 + fingers


def test_the_kinova_end_effector_is_not_a_finger_tip():
    from rmptree.packages import share_dirs

    urdf = next(d for d in share_dirs() if (d / "example-robot-data").is_dir()) / "example-robot-data"
    robot = rt.Robot.from_urdf(str(urdf / "robots/kinova_description/robots/kinova.urdf"))
    assert robot.ee_frame == "j2s6s200_end_effector", robot.ee_frame_reason


def test_non_convex_links_warn_once_per_robot():
    import warnings

    from rmptree.packages import share_dirs

    urdf = next(d for d in share_dirs() if (d / "example-robot-data").is_dir()) / "example-robot-data"
    robot = rt.Robot.from_urdf(str(urdf / "robots/kinova_description/robots/kinova.urdf"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        checker = rt.ContactChecker(robot, World())
    lines = [str(w.message) for w in caught if "non-convex" in str(w.message)]
    assert len(lines) == 1 and "j2s6s200_link_1" in lines[0]
    assert "non-convex piece" in checker.geometry["j2s6s200_link_1"]


def test_a_robot_on_a_table_is_not_in_contact_with_it(panda):
    from rmptree.world import Box, Plane

    table = Box([0.3, 0.0, -0.02], [1.2, 1.2, 0.04], name="table")  # its top at z = 0, under the base
    floor = Plane([0, 0, -0.0005], [0, 0, 1], name="floor")  # 0.5 mm under the base
    ball = Sphere([0.45, 0.0, 0.35], 0.05, name="ball")
    checker = rt.ContactChecker(panda, World([table, floor, ball]))
    report = checker.check(panda.q0)
    assert not report.in_contact and report.obstacle in ("ball", "table", "floor")
    assert set(checker.excluded) == {("panda_link0", "table"), ("panda_link0", "floor")}
    assert np.isnan(report.distance("panda_link0", "table"))
    strict = rt.ContactChecker(panda, World([table, floor, ball]), supports=False)
    assert strict.check(panda.q0).in_contact and strict.check(panda.q0).link == "panda_link0"
    # A hand pushed into the table is still contact: only the fixed base is excused.
    low = panda.q0.copy()
    low[1], low[3] = 1.4, -0.6  # the shoulder bent forward and down
    assert checker.check(low).in_contact and checker.check(low).link != "panda_link0"
    allowed = rt.ContactChecker(panda, World([table, floor, ball]), allowed=[("panda_hand", "ball")])
    assert allowed.excluded[("panda_hand", "ball")] == "allowed"
    traj = rt.rollout(presets.reach(panda, [0.5, 0.2, 0.4]), panda.q0, None, 0.02, 3, contact=checker)
    assert "not judged: panda_link0 / table (support)" in traj.contact_summary()


def test_an_obstacle_through_the_base_is_still_contact(panda):
    from rmptree.world import Box

    block = Box([0.0, 0.0, 0.05], [0.3, 0.3, 0.1], name="block")  # 10 cm into the base
    checker = rt.ContactChecker(panda, World([block]))
    assert checker.excluded == {} and checker.check(panda.q0).in_contact
