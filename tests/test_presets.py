"""``presets.reach``: the standard arm tree reaches seeded random targets on the Panda (both leaf families)
within 1 cm in ≤ 6 s of simulated time, inside its joint limits at every step with no help from the rollout's
clamping, at joint speeds within the URDF's limits; orientation targets to < 0.1 rad; a moved target is
followed; and the tree's handles, printing and refusals. Parts × family: every part is built by its family's
builder with the family's leaf type and data, a user's Family subclass is used by instance or by registered
name, and params are checked where they enter."""

import numpy as np
import pytest

import rmptree as rt
from rmptree import presets
from rmptree.errors import ParameterError, ShapeError, UnknownFrameError

DT = 1 / 240  # s
HORIZON = 6.0  # s
FAMILIES = ["rmpflow", "lula"]


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda", spheres=False)


@pytest.fixture(scope="module")
def panda_spheres():
    return rt.robots.load("panda")


def random_targets(robot, n, seed, spread=None, table=True):
    """Poses of the end-effector frame at random configurations within the limits (``spread``: within that
    many rad of q0 instead); with ``table``, only those above it (z > 5 cm) and off the base column (> 0.3 m).
    """
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        if spread is None:
            q = rng.uniform(robot.lower, robot.upper)
        else:
            q = np.clip(robot.q0 + rng.uniform(-spread, spread, robot.dof), robot.lower, robot.upper)
        T = robot.frame_pose(robot.ee_frame, q)
        if not table or (T[2, 3] > 0.05 and np.hypot(T[0, 3], T[1, 3]) > 0.3):
            out.append(T)
    return out


def run(tree, seconds=HORIZON, q0=None, qd0=None):
    robot = tree.robot
    # limits=None: the rollout must not clamp; the leaves alone keep the arm inside its limits.
    return rt.rollout(
        tree,
        robot.q0 if q0 is None else q0,
        qd0,
        dt=DT,
        steps=round(seconds / DT),
        substeps=tree.substeps_for(DT),
        limits=None,
    )


def check_inside_and_not_too_fast(robot, traj):
    assert np.all(traj.q >= robot.lower) and np.all(traj.q <= robot.upper), "left the joint limits"
    assert np.all(np.abs(traj.qd) <= 1.02 * robot.velocity_limit), np.abs(traj.qd).max(axis=0)


@pytest.mark.parametrize("family", FAMILIES)
def test_panda_reaches_random_position_targets(panda, family):
    for T in random_targets(panda, 4, seed=11):
        tree = presets.reach(panda, T[:3, 3], family=family)
        traj = run(tree)
        error = tree.errors(traj.q[-1])[0]
        assert error < 0.01, f"{family}: final error {error:.4f} m for target {T[:3, 3]}"
        check_inside_and_not_too_fast(panda, traj)


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("kind", ["axis", "rotation"])
def test_panda_reaches_orientation_targets(panda, family, kind):
    for T in random_targets(panda, 2, seed=3, spread=1.0):
        orientation = T[:3, 2] if kind == "axis" else T[:3, :3]
        tree = presets.reach(panda, T[:3, 3], orientation=orientation, family=family)
        assert set(tree.orientation) == ({"z"} if kind == "axis" else {"z", "x"})
        traj = run(tree)
        position, angle = tree.errors(traj.q[-1])
        assert position < 0.01 and angle < 0.1, (family, kind, position, angle)
        check_inside_and_not_too_fast(panda, traj)


def test_a_pose_target_is_position_and_rotation(panda):
    T = random_targets(panda, 1, seed=5, spread=0.8)[0]
    tree = presets.reach(panda, T)
    np.testing.assert_allclose(tree.target, T[:3, 3])
    np.testing.assert_allclose(tree.orientation["z"], T[:3, 2])
    np.testing.assert_allclose(tree.orientation["x"], T[:3, 0])
    traj = run(tree, seconds=4.0)
    T_final = panda.frame_pose(panda.ee_frame, traj.q[-1])
    assert np.linalg.norm(T_final[:3, 3] - T[:3, 3]) < 0.01
    R_err = T[:3, :3].T @ T_final[:3, :3]
    assert np.arccos(np.clip((np.trace(R_err) - 1) / 2, -1, 1)) < 0.1  # the full rotation, not just two axes


@pytest.mark.parametrize("family", FAMILIES)
def test_set_target_mid_run_moves_the_goal(panda, family):
    first, second = (T[:3, 3] for T in random_targets(panda, 2, seed=21, spread=0.8))
    tree = presets.reach(panda, first, family=family)
    half = run(tree, seconds=4.0)
    assert tree.errors(half.q[-1])[0] < 0.01
    tree.set_target(second)
    np.testing.assert_allclose(tree.target, second)
    assert tree.errors(half.q[-1])[0] > 0.05
    rest = run(tree, seconds=4.0, q0=half.q[-1], qd0=half.qd[-1])
    assert tree.errors(rest.q[-1])[0] < 0.01
    check_inside_and_not_too_fast(panda, rest)


def test_set_target_moves_the_orientation_too(panda):
    A, B = random_targets(panda, 2, seed=8, spread=0.8)
    tree = presets.reach(panda, A)
    tree.set_target(B[:3, 3], B[:3, :3])
    np.testing.assert_allclose(tree.leaves_by_name["axis_z"].target, B[:3, 2])
    np.testing.assert_allclose(tree.leaves_by_name["axis_x"].target, B[:3, 0])
    traj = run(tree, seconds=4.0)
    position, angle = tree.errors(traj.q[-1])
    assert position < 0.01 and angle < 0.1
    one_axis = presets.reach(panda, A[:3, 3], orientation=A[:3, 2])
    one_axis.set_target(B[:3, 3], B[:3, 2])
    np.testing.assert_allclose(one_axis.orientation["z"], B[:3, 2])
    with pytest.raises(ParameterError):
        presets.reach(panda, A[:3, 3]).set_target(B[:3, 3], B[:3, 2])  # built without orientation
    with pytest.raises(ParameterError):
        tree.set_target(B[:3, 3], B[:3, 2])  # a full-rotation tree needs a rotation


@pytest.mark.parametrize("family", FAMILIES)
def test_planar_arm_reaches_in_its_plane(family):
    robot = rt.robots.load("planar3", spheres=False)
    for T in random_targets(robot, 3, seed=2, spread=1.0, table=False):
        target = T[:3, 3]
        tree = presets.reach(robot, target, family=family)
        traj = run(tree)
        assert tree.errors(traj.q[-1])[0] < 0.01
        check_inside_and_not_too_fast(robot, traj)


def test_the_tree_exposes_its_parts_and_prints_them(panda):
    T = panda.frame_pose(panda.ee_frame, panda.q0)
    tree = presets.reach(panda, T[:3, 3] + [0.1, 0.0, 0.0], orientation=T[:3, :3])
    assert isinstance(tree, rt.Tree) and tree.robot is panda and tree.frame == panda.ee_frame
    assert set(tree.nodes_by_name) == {"root", "ee", "target", "axis_z", "axis_x", "joint_limits"}
    assert set(tree.leaves_by_name) == {
        "target",
        "axis_z",
        "axis_x",
        "posture",
        "joint_limits",
        "velocity_cap",
        "damping",
    }
    assert isinstance(tree.leaves_by_name["target"], rt.leaves.GoalAttractor)
    np.testing.assert_allclose(tree.nodes_by_name["target"].map.b, -tree.target)
    text = str(tree)
    assert text.startswith("ReachTree(panda, family='rmpflow', frame='panda_hand_tcp', target=[")
    for word in ("ee: FramePosition", "GoalAttractor", "AxisTarget", "PostureTarget", "JointLimitAvoidance"):
        assert word in text
    assert repr(tree).startswith("ReachTree(panda")
    lula = presets.reach(panda, family="lula", posture=np.zeros(7), velocity_cap=False)
    assert "velocity_cap" not in lula.leaves_by_name
    np.testing.assert_allclose(lula.leaves_by_name["posture"].target, 0.0)
    assert "lula.TargetAttractor(kp=30" in str(lula)
    np.testing.assert_allclose(lula.errors(panda.q0)[0], 0.0, atol=1e-12)  # no target: hold the start
    assert lula.errors(panda.q0)[1] is None


def test_the_tree_is_extendable_and_its_params_overridable(panda):
    tree = presets.reach(panda, [0.5, 0.0, 0.4], params={"target": {"gain": 5.0}}, posture=False)
    assert tree.leaves_by_name["target"].gain == 5.0 and "posture" not in tree.leaves_by_name
    elbow = tree.root.add(rt.maps.FramePosition(panda, "panda_link4"), "elbow")
    elbow.add(rt.leaves.Damper(w=0.5, eta=1.0))
    assert np.isfinite(tree.resolve(panda.q0, np.zeros(7)).qdd).all()
    assert np.isfinite(tree.natural_gradient(panda.q0).direction).all()  # every rmpflow leaf has a potential


def test_integration_hint_per_family(panda):
    assert presets.reach(panda).substeps_for(DT) == 1
    lula = presets.reach(panda, family="lula")
    assert lula.substeps_for(DT) == 4 and lula.substeps_for(0.005) == 5 and lula.substeps_for(1e-4) == 1


def test_reach_refuses_what_it_cannot_do(panda):
    with pytest.raises(ParameterError):
        presets.reach(panda, [0.5, 0, 0.4], world=object())
    with pytest.raises(ParameterError):  # this fixture's Panda was loaded without its spheres
        presets.reach(panda, [0.5, 0, 0.4], world=rt.World())
    with pytest.raises(ParameterError):
        presets.reach(panda, [0.5, 0, 0.4], influence=0.3, params={"obstacles": {"gain": -1.0}})
    with pytest.raises(ParameterError):
        presets.reach(panda, [0.5, 0, 0.4], family="fabrics")
    with pytest.raises(ParameterError):
        presets.reach(panda, [0.5, 0, 0.4], params={"tagret": {}})
    with pytest.raises(ParameterError):
        presets.reach(panda, [0.5, 0, 0.4], axis="w")
    with pytest.raises(ShapeError):
        presets.reach(panda, [0.5, 0.4])
    with pytest.raises(ShapeError):
        presets.reach(panda, [0.5, 0, 0.4], orientation=np.ones((3, 3)))
    with pytest.raises(UnknownFrameError):
        presets.reach(panda, [0.5, 0, 0.4], frame="panda_hnd")
    with pytest.raises(ParameterError):
        presets.reach("panda", [0.5, 0, 0.4])


def test_an_unreachable_target_is_reported(panda):
    import warnings

    centre, radius = panda.reach_radius()
    for q in np.random.default_rng(3).uniform(panda.lower, panda.upper, size=(50, panda.dof)):
        assert np.linalg.norm(panda.frame_pose(panda.ee_frame, q)[:3, 3] - centre) <= radius  # an upper bound
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a reachable target says nothing
        tree = presets.reach(panda, [0.5, 0.0, 0.4])
    assert tree.reachable
    far = centre + [radius + 0.1, 0.0, 0.0]
    with pytest.warns(rt.errors.UnreachableTargetWarning, match="beyond its reach"):
        tree.set_target(far)
    assert not tree.reachable
    with pytest.warns(rt.errors.UnreachableTargetWarning):
        assert not presets.reach(panda, far).reachable
    tree.set_target([0.5, 0.0, 0.4])
    assert tree.reachable


# --- parts × family -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", FAMILIES)
def test_every_part_is_built_by_its_familys_builder_with_its_leaf_type(panda_spheres, name):
    robot = panda_spheres  # with spheres: the obstacles and self-collision parts too
    family = presets.FAMILIES[name]
    T = robot.frame_pose(robot.ee_frame, robot.q0)
    tree = presets.reach(
        robot, T, family=name, world=rt.World([rt.world.Sphere([0.5, 0.0, 0.3], 0.05)]), self_collision=True
    )
    assert tree.family == name and tree.max_step == family.max_step == presets.MAX_STEP[name]
    assert tree.max_acceleration == family.max_acceleration
    built = {"axis_z": "orientation", "axis_x": "orientation"}
    for leaf_name, leaf in tree.leaves_by_name.items():
        assert isinstance(leaf, family.leaf_types[built.get(leaf_name, leaf_name)]), leaf_name
    assert [p for p in presets.PARTS if p not in ("orientation", "grasp")] == [
        n for n in tree.leaves_by_name if not n.startswith("axis_")
    ]
    assert tree.leaves_by_name["obstacles"] in tree.nodes_by_name["obstacles"].leaves
    assert set(tree.leaves()) == {
        "root/ee/target/target",
        "root/axis_z/axis_z",
        "root/axis_x/axis_x",
        "root/posture",
        "root/joint_limits/joint_limits",
        "root/velocity_cap",
        "root/damping",
        "root/obstacles/obstacles",
        "root/self_collision/self_collision",
    }


def test_the_influence_sets_the_node_and_its_leaf(panda_spheres):
    robot = panda_spheres
    world = rt.World([rt.world.Sphere([0.5, 0.0, 0.3], 0.05)])
    rmpflow = presets.reach(robot, world=world, influence=0.2)
    assert rmpflow.nodes_by_name["obstacles"].map.influence == 0.2
    assert rmpflow.leaves_by_name["obstacles"].cutoff == 0.2
    lula = presets.reach(robot, world=world, family="lula")
    assert lula.nodes_by_name["obstacles"].map.influence == presets.OBSTACLE_INFLUENCE["lula"]
    assert lula.leaves_by_name["obstacles"].modulation_radius == presets.OBSTACLE_INFLUENCE["lula"]
    tuned = presets.reach(robot, world=world, family="lula", params={"obstacles": {"modulation_radius": 0.2}})
    assert tuned.leaves_by_name["obstacles"].modulation_radius == 0.2


def test_lula_lowers_its_velocity_cap_to_the_urdf_limits_unless_told(panda):
    cap = presets.reach(panda, family="lula").leaves_by_name["velocity_cap"]
    np.testing.assert_allclose(cap.max_velocity, np.minimum(4.0, panda.velocity_limit))
    np.testing.assert_allclose(cap.region, 1.5 / 4.0 * cap.max_velocity)
    told = presets.reach(panda, family="lula", params={"velocity_cap": {"max_velocity": 3.0}})
    assert told.leaves_by_name["velocity_cap"].max_velocity == 3.0


def test_joint_limit_buffers_per_family(panda):
    def lower(tree):
        return tree.nodes_by_name["joint_limits"].map.lower

    np.testing.assert_allclose(lower(presets.reach(panda)), panda.lower)
    franka = np.asarray(rt.leaves.lula.FRANKA_JOINT_LIMIT_BUFFERS)
    np.testing.assert_allclose(lower(presets.reach(panda, family="lula")), panda.lower + franka)
    np.testing.assert_allclose(
        lower(presets.reach(panda, family="lula", joint_limit_buffer=0.0)), panda.lower
    )
    planar = rt.robots.load("planar3", spheres=False)
    np.testing.assert_allclose(lower(presets.reach(planar, family="lula")), planar.lower + 0.01)


class _StiffDamping(presets.RMPflowFamily):
    """The RMPflow family with one part changed: a user's family is a subclass with a builder overridden."""

    name = "stiff-damping"

    def damping(self, request):
        return (presets.Branch("damping", rt.leaves.Damper(w=1.0, eta=5.0)),)

    def posture(self, request):  # the posture leaf on a node of its own
        node = rt.maps.Affine(np.eye(request.robot.dof), -request.posture)
        return (presets.Branch("posture", rt.leaves.Quadratic(stiffness=1.0), (("posture", node),)),)


def test_a_users_family_by_instance_or_registered_name(panda, monkeypatch):
    tree = presets.reach(panda, [0.5, 0.0, 0.4], family=_StiffDamping())
    assert tree.family == "stiff-damping" and tree.max_step == presets.MAX_STEP["rmpflow"]
    assert tree.leaves_by_name["damping"].w == 1.0
    assert "posture" in tree.nodes_by_name and isinstance(tree.leaves_by_name["posture"], rt.leaves.Quadratic)
    plain = presets.reach(panda, [0.5, 0.0, 0.4])
    assert str(tree.leaves_by_name["target"]) == str(
        plain.leaves_by_name["target"]
    )  # the other parts as before
    assert np.isfinite(tree.resolve(panda.q0, np.zeros(7)).qdd).all()
    monkeypatch.setitem(presets.FAMILIES, "stiff-damping", _StiffDamping())
    assert str(presets.reach(panda, [0.5, 0.0, 0.4], family="stiff-damping")) == str(tree)


def test_a_family_must_write_every_builder():
    class Partial(presets.Family):
        name = "partial"

        def target(self, request):
            return ()

    with pytest.raises(TypeError, match="abstract"):
        Partial()


def test_params_are_checked_where_they_enter(panda, panda_spheres):
    with pytest.raises(ParameterError, match=r"params\['target'\].*GoalAttractor.*'gain'"):
        presets.reach(panda, params={"target": {"gian": 5.0}})
    with pytest.raises(ParameterError, match=r"lula family's TargetAttractor"):
        presets.reach(panda, family="lula", params={"target": {"gain": 5.0}})
    with pytest.raises(ParameterError, match="cutoff"):  # set from the influence, not by params
        presets.reach(panda_spheres, world=rt.World(), params={"obstacles": {"cutoff": 0.2}})
    with pytest.raises(ParameterError, match="must be a dict"):
        presets.reach(panda, params=[("target", {})])
    with pytest.raises(ParameterError, match=r"params\['posture'\] must be a dict"):
        presets.reach(panda, params={"posture": 0.3})
    with pytest.raises(ShapeError, match="joint_limit_buffer"):
        presets.reach(panda, joint_limit_buffer=[0.01, 0.02])
    # A part switched off ignores its params, as it always did.
    assert "posture" not in presets.reach(panda, posture=False, params={"posture": {"x": 1}}).leaves_by_name


def test_a_branch_may_not_reuse_a_name(panda):
    tree = presets.reach(panda)
    with pytest.raises(ParameterError, match="second leaf named 'damping'"):
        tree.add_branch(presets.Branch("damping", rt.leaves.Damper()))
    with pytest.raises(ParameterError, match="second node named 'ee'"):
        tree.add_branch(presets.Branch("elbow", rt.leaves.Damper(), (("ee", rt.maps.FramePosition(panda)),)))
