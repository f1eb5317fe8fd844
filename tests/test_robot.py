"""Robots: building from URDF, frames and limits, the base pose, kinematic maps against pinocchio, the seed's
kinetic-energy metric (Section 6.2), and bad input named where it enters."""

import numpy as np
import pytest

import rmptree as rt
from rmptree._pinocchio import pinocchio
from rmptree._tiny import TINY_URDF
from rmptree.errors import LimitError, RobotError, ShapeError, UnknownFrameError
from rmptree.robot import Robot

pin = pinocchio()


def tiny(base_pose=None, **kwargs):
    kwargs.setdefault("q0", [0.2, -0.4, 0.1, 0.5])
    kwargs.setdefault("ee_frame", "tip")
    return Robot(pin.buildModelFromXML(TINY_URDF), name="tiny", base_pose=base_pose, **kwargs)


def write(tmp_path, text, name="robot.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_robot_attributes(tmp_path):
    robot = Robot.from_urdf(write(tmp_path, TINY_URDF), q0=[0.2, -0.4, 0.1, 0.5], ee_frame="tip")
    assert robot.dof == 4 and robot.joint_names == ["j1", "j2", "j3", "j4"]
    np.testing.assert_allclose(robot.lower, [-2.5, -2.0, -0.1, -3.0])
    np.testing.assert_allclose(robot.velocity_limit, [2.0, 2.0, 0.5, 3.0])
    assert "tip" in robot.frames() and "l2" in robot.link_names()
    assert robot.ee_frame == "tip" and robot.name == "robot"
    M = robot.mass_matrix(robot.q0)
    np.testing.assert_allclose(M, M.T)
    assert np.linalg.eigvalsh(M)[0] > 0


def test_locked_joints_leave_the_configuration(tmp_path):
    robot = Robot.from_urdf(
        write(tmp_path, TINY_URDF), locked_joints=["j3"], q0=[0.1, 0.2, 0.3], ee_frame="tip"
    )
    assert robot.dof == 3 and "j3" not in robot.joint_names


def test_an_unknown_frame_lists_the_closest_names():
    robot = tiny()
    with pytest.raises(UnknownFrameError, match="closest: tip"):
        rt.maps.FramePosition(robot, "tipp")
    with pytest.raises(UnknownFrameError):
        tiny(ee_frame="gripper")


def test_a_link_and_a_joint_of_one_name_resolve_to_the_link(tmp_path):
    # Unitree's Z1 names a fixed joint and its child link alike; pinocchio's getFrameId refuses such a name.
    urdf = TINY_URDF.replace('joint name="tip_joint"', 'joint name="tip"')
    robot = Robot.from_urdf(write(tmp_path, urdf), q0=[0.2, -0.4, 0.1, 0.5], ee_frame="tip")
    assert robot.frames().count("tip") == 2
    assert robot.model.frames[robot.frame_id("tip")].type == pin.FrameType.BODY
    np.testing.assert_allclose(
        rt.maps.FramePosition(robot).value(robot.q0),
        rt.maps.FramePosition(tiny()).value(robot.q0),
        atol=1e-12,
    )


CONTINUOUS = (
    TINY_URDF.replace('name="j1" type="revolute"', 'name="j1" type="continuous"')
    .replace('name="j4" type="revolute"', 'name="j4" type="continuous"')
    .replace('<axis xyz="1 0 0"/><limit lower="-3.0"', '<axis xyz="0.6 0 0.8"/><limit lower="-3.0"')
)


def test_continuous_joints_are_configured_by_their_angle(tmp_path):
    # pinocchio configures a continuous joint by (cos θ, sin θ); the robot by θ, unbounded.
    robot = Robot.from_urdf(write(tmp_path, CONTINUOUS), ee_frame="tip")
    original = pin.buildModelFromXML(CONTINUOUS)
    assert original.nq == 6 and robot.dof == robot.model.nq == 4
    assert np.isinf(robot.lower[[0, 3]]).all() and np.isinf(robot.upper[[0, 3]]).all()
    np.testing.assert_allclose(robot.lower[1:3], [-2.0, -0.1])
    np.testing.assert_allclose(robot.velocity_limit, [2.0, 2.0, 0.5, 3.0])
    assert robot.q0[0] == robot.q0[3] == 0.0
    data, tip = original.createData(), original.getFrameId("tip")
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-7.0, 7.0, 4) * [1.0, 0.2, 0.02, 1.0]
        q_pin = np.concatenate([[np.cos(q[0]), np.sin(q[0])], q[1:3], [np.cos(q[3]), np.sin(q[3])]])
        pin.framesForwardKinematics(original, data, q_pin)
        np.testing.assert_allclose(robot.frame_pose("tip", q), data.oMf[tip].homogeneous, atol=1e-12)
        M = pin.crba(original, data, q_pin)
        np.testing.assert_allclose(robot.mass_matrix(q), np.triu(M) + np.triu(M, 1).T, atol=1e-12)
    gaps = rt.maps.JointLimitGaps(robot)
    assert gaps.output_dim == 4  # the two bounded joints' gaps only
    tree = rt.presets.reach(robot, rt.maps.FramePosition(robot).value(robot.q0) + [0.05, 0.05, 0.0])
    traj = rt.rollout(tree, robot.q0, dt=0.01, steps=300)
    assert np.isfinite(traj.q).all() and tree.errors(traj.q[-1])[0] < 1e-3


def test_bad_robot_input(tmp_path):
    with pytest.raises(RobotError, match="not found"):
        Robot.from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(RobotError, match="cannot parse URDF"):
        Robot.from_urdf(write(tmp_path, "<robot name='x'><link name='a'/><joint name='j' type='revolute'>"))
    with pytest.raises(RobotError, match="cannot lock joint 'j9'.*j1"):
        Robot.from_urdf(write(tmp_path, TINY_URDF), locked_joints=["j9"])
    with pytest.raises(RobotError, match="q0 is outside the joint limits at j3"):
        tiny(q0=[0.0, 0.0, 0.9, 0.0])
    with pytest.raises(ShapeError):
        tiny(base_pose=np.ones((4, 4)))


def test_base_pose_moves_every_frame():
    c, s = np.cos(0.7), np.sin(0.7)
    T = np.array([[c, -s, 0, 0.4], [s, c, 0, -0.3], [0, 0, 1, 0.25], [0, 0, 0, 1.0]])
    here, there = tiny(), tiny(base_pose=T)
    q = here.q0
    for frame in ("l2", "tip"):
        np.testing.assert_allclose(there.frame_pose(frame, q), T @ here.frame_pose(frame, q), atol=1e-12)
        p_here = rt.maps.FramePosition(here, frame).value(q)
        np.testing.assert_allclose(
            rt.maps.FramePosition(there, frame).value(q), T[:3, :3] @ p_here + T[:3, 3]
        )
    # The mass matrix does not depend on where the robot stands.
    np.testing.assert_allclose(there.mass_matrix(q), here.mass_matrix(q), atol=1e-12)


def _frame_with_offset(robot, frame, offset):
    """A pinocchio frame at ``offset`` in ``frame``: pinocchio's own Jacobian and acceleration of that point."""
    model = robot.model.copy()
    f = model.frames[model.getFrameId(frame)]
    placement = f.placement * pin.SE3(np.eye(3), np.asarray(offset, float))
    fid = model.addFrame(pin.Frame("probe", f.parentJoint, placement, pin.FrameType.OP_FRAME))
    return model, model.createData(), fid


@pytest.mark.parametrize("frame, offset", [("tip", [0.0, 0.0, 0.0]), ("l2", [0.1, -0.05, 0.2])])
def test_frame_position_matches_pinocchio(frame, offset):
    T = np.eye(4)
    T[:3, 3] = [0.2, 0.1, -0.3]
    robot = tiny(base_pose=T)
    model, data, fid = _frame_with_offset(robot, frame, offset)
    fp = rt.maps.FramePosition(robot, frame, offset=offset)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, qd = rng.uniform(-1, 1, 4) * 0.5, rng.normal(size=4)
        y, J, a = fp.evaluate(q, qd)
        pin.forwardKinematics(model, data, q, qd, np.zeros(4))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        np.testing.assert_allclose(y, data.oMf[fid].translation, atol=1e-12)
        np.testing.assert_allclose(J, pin.getFrameJacobian(model, data, fid, LWA)[:3], atol=1e-12)
        np.testing.assert_allclose(
            a, pin.getFrameClassicalAcceleration(model, data, fid, LWA).linear, atol=1e-10
        )


def test_kinematic_state_is_shared_and_refreshed(monkeypatch):
    calls = []
    original = pin.computeJointJacobiansTimeVariation
    monkeypatch.setattr(pin, "computeJointJacobiansTimeVariation", lambda *a: (calls.append(1), original(*a)))
    from rmptree._tiny import tiny_robot

    robot = tiny_robot()
    tree = rt.Tree(robot.dof)
    for frame in ("l2", "l3", "tip"):  # three kinematic maps of one robot: one pinocchio call per solve
        tree.root.add(rt.maps.FramePosition(robot, frame)).add(rt.leaves.Quadratic())
    tree.root.add(rt.maps.LinkSpheres(robot)).add(rt.leaves.Damper())
    q, qd = robot.q0.copy(), np.ones(4)
    a = tree.resolve(q, qd).states()["root/FramePosition#3"][0]
    assert len(calls) == 1
    q += 0.1  # in place: the cache compares values, not identities
    b = tree.resolve(q, qd).states()["root/FramePosition#3"][0]
    assert len(calls) == 2 and np.linalg.norm(a - b) > 1e-3


def test_joint_limit_gaps():
    robot = tiny()
    gaps = rt.maps.JointLimitGaps(robot, buffer=0.05)
    y = gaps.value(np.zeros(4))
    np.testing.assert_allclose(y, np.concatenate([-robot.lower - 0.05, robot.upper - 0.05]))


# --- the seed's Section 6.2: the kinetic-energy metric is a tree of particle maps ---------------------------

POINT_MASSES = """<?xml version="1.0"?>
<robot name="particles">
  <link name="base"/>
  {links}
  {joints}
</robot>"""


def point_mass_robot(tmp_path):
    """A 4-joint spatial chain whose links are point masses (zero rotational inertia), off their joint axes."""
    specs = [  # (mass kg, centre of mass in the link frame, joint axis, joint origin)
        (1.2, "0.0 0.1 0.2", "0 0 1", "0 0 0.1"),
        (0.9, "0.3 0.0 0.05", "0 1 0", "0 0 0.3"),
        (0.6, "0.25 0.05 0.0", "0 1 0", "0.4 0 0"),
        (0.4, "0.1 -0.05 0.02", "1 0 0", "0.3 0 0"),
    ]
    links, joints = [], []
    parent = "base"
    for i, (m, com, axis, origin) in enumerate(specs):
        links.append(
            f'<link name="p{i}"><inertial><origin xyz="{com}"/><mass value="{m}"/>'
            '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        )
        joints.append(
            f'<joint name="q{i}" type="revolute"><parent link="{parent}"/><child link="p{i}"/>'
            f'<origin xyz="{origin}"/><axis xyz="{axis}"/><limit lower="-3" upper="3" effort="1" velocity="1"/>'
            "</joint>"
        )
        parent = f"p{i}"
    path = write(tmp_path, POINT_MASSES.format(links="\n".join(links), joints="\n".join(joints)))
    robot = Robot.from_urdf(path, ee_frame="p3")
    masses = [
        (f"p{i}", m, np.array([float(v) for v in com.split()])) for i, (m, com, _, _) in enumerate(specs)
    ]
    return robot, masses


def test_particle_tree_metric_is_the_mass_matrix(tmp_path):
    robot, masses = point_mass_robot(tmp_path)
    tree = rt.Tree(robot.dof)
    for link, m, com in masses:  # xᵢ = φᵢ(q), the particle's position, with metric mᵢI
        tree.root.add(rt.maps.FramePosition(robot, link, offset=com)).add(
            rt.leaves.Quadratic(stiffness=0.0, metric=m)
        )
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rng.uniform(-2, 2, robot.dof)
        A = tree.natural_gradient(q).metric  # Σ mᵢ JᵢᵀJᵢ, by the tree's pullback
        np.testing.assert_allclose(A, robot.mass_matrix(q), rtol=1e-10, atol=1e-12)


def test_start_outside_the_limits_is_refused():
    robot = tiny()
    tree = rt.Tree(robot.dof)
    tree.robot = robot
    tree.root.add(rt.leaves.Damper())
    with pytest.raises(LimitError, match="j3"):
        rt.rollout(tree, [0.0, 0.0, 0.5, 0.0], dt=0.01, steps=2)


def test_rollout_clamps_limits_and_reports_them():
    robot = tiny()
    tree = rt.Tree(robot.dof)
    tree.root.add(rt.leaves.Quadratic(stiffness=50.0, damping=0.0))  # pulls every joint to 0 hard
    q0 = np.array([2.4, 1.9, 0.25, 2.9])
    traj = rt.rollout(tree, q0, dt=0.01, steps=200, limits=robot)
    assert np.all(np.abs(traj.qd) <= robot.velocity_limit + 1e-12)
    assert traj.velocity_limited.any() and not traj.position_limited[0].any()
    assert all(kind == "velocity" for _, _, kind in traj.limit_events())
    # Pushed outward instead, the position limit binds and is reported.
    tree2 = rt.Tree(robot.dof)
    tree2.root.add(rt.maps.Affine(np.eye(4), -np.array([9.0, 0.0, 0.0, 0.0]))).add(rt.leaves.Quadratic(10.0))
    traj2 = rt.rollout(tree2, robot.q0, dt=0.01, steps=300, limits=robot, clearance=lambda q: float(q[0]))
    assert traj2.q[:, 0].max() <= robot.upper[0] + 1e-12 and traj2.position_limited[:, 0].any()
    assert ("j1", "position") in {(j, k) for _, j, k in traj2.limit_events()}
    np.testing.assert_allclose(traj2.clearance, traj2.q[:, 0])


def test_link_spheres_match_per_sphere_pinocchio_frames():
    """The batched sphere map against pinocchio's own frame Jacobian and acceleration, sphere by sphere."""
    T = np.eye(4)
    T[:3, 3] = [0.5, -0.2, 0.1]
    robot = rt.robots.load("panda", base_pose=T)
    spheres = rt.maps.LinkSpheres(robot)
    assert len(spheres.radii) >= 40
    model = robot.model.copy()
    ids = []
    for k, (link, c) in enumerate(zip(robot.spheres.links, robot.spheres.centers)):
        f = model.frames[model.getFrameId(link)]
        placement = f.placement * pin.SE3(np.eye(3), c)
        ids.append(model.addFrame(pin.Frame(f"s{k}", f.parentJoint, placement, pin.FrameType.OP_FRAME)))
    data = model.createData()
    rng = np.random.default_rng(1)
    q = np.clip(robot.q0 + 0.3 * rng.normal(size=7), robot.lower, robot.upper)
    qd = rng.normal(size=7)
    y, J, a = spheres.evaluate(q, qd)
    J3, Y = spheres.columns(
        robot.kinematics(q, qd)
    )  # the obstacle map's layout: velocities from the per-joint terms
    pin.forwardKinematics(model, data, q, qd, np.zeros(7))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k, fid in enumerate(ids):
        rows = slice(3 * k, 3 * k + 3)
        np.testing.assert_allclose(y[rows], data.oMf[fid].translation, atol=1e-12)
        np.testing.assert_allclose(J[rows], pin.getFrameJacobian(model, data, fid, LWA)[:3], atol=1e-12)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, LWA).linear
        np.testing.assert_allclose(a[rows], acc, atol=1e-10)
        vel = pin.getFrameVelocity(model, data, fid, LWA).linear
        np.testing.assert_allclose(Y[:, :, k], [y[rows], vel, acc], atol=1e-10)
        np.testing.assert_array_equal(J3[:, k], J[rows])


def test_catalogue():
    assert {"panda", "ur5", "planar3"} <= set(rt.robots.names())
    for name in ("panda", "ur5", "planar3"):
        robot = rt.robots.load(name)
        assert robot.spheres is not None and len(robot.spheres) > 0
        robot.check_within_limits(robot.q0)
        rt.maps.FramePosition(robot).value(robot.q0)
    assert rt.robots.load("panda").dof == 7 and rt.robots.load("ur5").dof == 6
    with pytest.raises(RobotError, match="unknown robot 'pandas'.*panda"):
        rt.robots.load("pandas")


def test_a_sphere_file_that_does_not_match_the_robot_is_refused(tmp_path):
    robot = rt.robots.load("planar3")
    other = rt.robots.load("panda").spheres
    with pytest.raises(rt.errors.SphereFileError, match="panda_link"):
        robot.set_spheres(other)


def test_a_missing_mesh_is_named_when_the_geometry_is_loaded(tmp_path):
    urdf = TINY_URDF.replace(
        '<link name="l2">',
        '<link name="l2"><visual><geometry><mesh filename="package://nowhere/arm.stl"/></geometry></visual>',
    )
    robot = Robot.from_urdf(write(tmp_path, urdf), q0=[0, 0, 0, 0], ee_frame="tip")  # kinematics need no mesh
    with pytest.raises(RobotError, match="package://nowhere/arm.stl"):
        with rt.Recorder(tmp_path / "run.rrd") as rec:
            rec.log_robot(robot)


# --- joints locked at a value, and the Panda's gripper ----------------------------------------------------


def test_joints_are_locked_at_the_values_given(tmp_path):
    urdf = write(tmp_path, TINY_URDF)
    robot = Robot.from_urdf(urdf, locked_joints={"j3": 0.2}, q0=[0.1, 0.2, 0.3], ee_frame="tip")
    assert robot.dof == 3 and robot.locked_joints == {"j3": 0.2}
    full = Robot.from_urdf(urdf, q0=[0.1, 0.2, 0.2, 0.3], ee_frame="tip")
    np.testing.assert_allclose(
        robot.frame_pose("tip", [0.1, 0.2, 0.3]), full.frame_pose("tip", [0.1, 0.2, 0.2, 0.3])
    )
    # Names alone keep their meaning: the neutral value clipped into the limits, recorded as such.
    by_name = Robot.from_urdf(urdf, locked_joints=["j3"], q0=[0.1, 0.2, 0.3], ee_frame="tip")
    assert by_name.locked_joints == {"j3": 0.0}
    assert tiny().locked_joints == {}  # a robot built from a model locked nothing
    # A continuous joint is locked at an angle.
    turned = Robot.from_urdf(write(tmp_path, CONTINUOUS), locked_joints={"j4": 0.7}, ee_frame="tip")
    whole = Robot.from_urdf(write(tmp_path, CONTINUOUS), ee_frame="tip")
    assert turned.locked_joints == pytest.approx({"j4": 0.7})
    np.testing.assert_allclose(
        turned.frame_pose("tip", [0.3, 0.2, 0.1]), whole.frame_pose("tip", [0.3, 0.2, 0.1, 0.7]), atol=1e-12
    )


def test_bad_locked_joints_name_the_joint(tmp_path):
    urdf = write(tmp_path, TINY_URDF)
    with pytest.raises(LimitError, match=r"cannot lock joint 'j3' at 0.5: outside its limits \[-0.1, 0.3\]"):
        Robot.from_urdf(urdf, locked_joints={"j3": 0.5}, ee_frame="tip")
    with pytest.raises(RobotError, match="cannot lock joint 'j9'.*j1"):
        Robot.from_urdf(urdf, locked_joints={"j9": 0.0}, ee_frame="tip")
    for bad in (float("nan"), "0.1", True):
        with pytest.raises(RobotError, match="locked joint 'j3': the value must be a finite number"):
            Robot.from_urdf(urdf, locked_joints={"j3": bad}, ee_frame="tip")


def test_the_fingers_spheres_and_meshes_follow_the_gripper():
    closed, opened = rt.robots.load("panda"), rt.robots.load("panda", gripper="open")
    assert closed.locked_joints == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    assert opened.locked_joints == {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}
    assert rt.robots.load("panda", gripper="closed").locked_joints == closed.locked_joints
    assert rt.robots.load("panda", gripper=0.02).locked_joints["panda_finger_joint2"] == 0.02
    q = closed.q0 + 0.1
    hand = closed.frame_pose("panda_hand", q)
    np.testing.assert_allclose(opened.frame_pose("panda_hand", q), hand, atol=1e-12)  # the arm is the same
    finger_axis = hand[:3, 1]  # the fingers slide along the hand's y axis, the left one towards +y
    centres = {r: rt.maps.LinkSpheres(r).value(q).reshape(-1, 3) for r in (closed, opened)}
    links = np.array(closed.spheres.links)
    for link, sign in (("panda_leftfinger", 1.0), ("panda_rightfinger", -1.0)):
        moved = centres[opened][links == link] - centres[closed][links == link]
        np.testing.assert_allclose(moved, np.tile(sign * 0.04 * finger_axis, (len(moved), 1)), atol=1e-12)
    # The contact check sees the meshes where they are: a wall 0.2 m out along +y of the hand, facing it.
    wall = rt.world.Plane(hand[:3, 3] + 0.2 * finger_axis, -finger_axis, name="wall")
    gaps = {}
    for r in (closed, opened):
        report = rt.ContactChecker(r, rt.World([wall]), margin=1.0).check(q)
        gaps[r] = {link: report.distance(link, "wall") for link in ("panda_leftfinger", "panda_rightfinger")}
    left = gaps[closed]["panda_leftfinger"] - gaps[opened]["panda_leftfinger"]  # m, towards the wall
    right = gaps[opened]["panda_rightfinger"] - gaps[closed]["panda_rightfinger"]  # m, away from it
    assert left == pytest.approx(0.04, abs=1e-9) and right == pytest.approx(0.04, abs=1e-9)


def test_a_gripper_is_asked_of_the_catalogue():
    with pytest.raises(RobotError, match="ur5.*no gripper in its catalogue entry.*robots with one: panda"):
        rt.robots.load("ur5", gripper="open")
    with pytest.raises(RobotError, match="gripper must be 'open', 'closed' or a number"):
        rt.robots.load("panda", gripper="half")
    with pytest.raises(LimitError, match="panda_finger_joint1' at 0.05: outside its limits"):
        rt.robots.load("panda", gripper=0.05)
    entry = rt.robots.entry("panda")["gripper"]
    assert entry == {"joints": ["panda_finger_joint1", "panda_finger_joint2"], "open": 0.04, "closed": 0.0}


def test_a_malformed_gripper_entry_is_named(tmp_path, monkeypatch):
    import json

    monkeypatch.setenv("RMPTREE_ROBOTS", str(tmp_path))
    entry = {"name": "bot", "urdf": "bot.urdf", "q0": [0.0], "ee_frame": "tip"}
    for gripper in (
        {"joints": [], "open": 0.04, "closed": 0.0},
        {"joints": ["f"], "open": "wide", "closed": 0},
    ):
        (tmp_path / "bot.json").write_text(json.dumps({**entry, "gripper": gripper}))
        with pytest.raises(RobotError, match=r"bot.json: 'gripper' must be an object"):
            rt.robots.entry("bot")
