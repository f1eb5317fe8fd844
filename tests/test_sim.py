"""MuJoCo in the loop (rmptree.sim): models built from the robots' URDFs match pinocchio's, a Panda reaches
among obstacles with no contact by either judge, moving obstacles are mocap bodies, and bad input is refused
with rmptree's errors. Run whenever mujoco is installed (the test extra installs it)."""

from __future__ import annotations

import importlib.util
import sys
import textwrap

import numpy as np
import pytest

import rmptree as rt
from rmptree.errors import LimitError, ParameterError, RmpTreeError
from rmptree.world import Box, Capsule, Cylinder, Mesh, Plane, Sphere

needs_mujoco = pytest.mark.skipif(
    importlib.util.find_spec("mujoco") is None, reason="mujoco is not installed"
)

DT = 1 / 80  # s: the benchmark's step
GOAL = [0.6, -0.2, 0.2]  # m: in front of the crate, beside the ball (2 cm of mesh clearance on the way)


def three_obstacles() -> rt.World:
    return rt.World(
        [
            Box([0.45, 0.0, 0.09], [0.1, 0.3, 0.18], name="crate"),
            Sphere([0.4, -0.3, 0.35], 0.08, name="ball"),
            Cylinder([0.5, 0.3, 0.2], 0.04, 0.4, name="bottle"),
        ]
    )


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


# --- a small robot the test writes: 3 links, box and cylinder collisions, an OBJ mesh, inertias ----------------

SMALL_URDF = """\
<?xml version="1.0"?>
<robot name="small">
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="2.0"/>
      <inertia ixx="0.0083" ixy="0" ixz="0" iyy="0.0083" iyz="0" izz="0.0133"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision>
  </link>
  <link name="upper">
    <inertial><origin xyz="0 0 0.15" rpy="0.1 0 0"/><mass value="1.0"/>
      <inertia ixx="0.0079" ixy="0.0001" ixz="0" iyy="0.0078" iyz="0.0002" izz="0.0008"/></inertial>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision>
  </link>
  <link name="fore">
    <inertial><origin xyz="0 0 0.12"/><mass value="0.6"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0003"/></inertial>
    <collision><origin xyz="0 0 0.12"/><geometry><box size="0.05 0.05 0.24"/></geometry></collision>
    <collision><origin xyz="0 0 0.26" rpy="0 0.3 0"/><geometry><mesh filename="tip.obj"/></geometry></collision>
    <visual><origin xyz="0 0 0.26"/><geometry><mesh filename="tip.obj" scale="1.2 1.2 1.2"/></geometry></visual>
  </link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="2"/><dynamics damping="0.1"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="10" velocity="2"/><dynamics damping="0.05"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="fore"/><child link="tip"/><origin xyz="0 0 0.3"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    import trimesh

    folder = tmp_path_factory.mktemp("small")
    trimesh.creation.box(extents=[0.04, 0.04, 0.04]).export(str(folder / "tip.obj"))
    path = folder / "small.urdf"
    path.write_text(SMALL_URDF)
    return rt.Robot.from_urdf(
        path, acceleration_limit=20.0, jerk_limit=2000.0, control_rate=500, ee_frame="tip", q0=[0.0, 0.3]
    )


def joint_target_tree(robot, goal) -> rt.Tree:
    """q̈ = −K(q − goal) − Dq̇ on the joints: a tree that needs no collision spheres."""
    tree = rt.Tree(dim=robot.dof)
    tree.root.add(rt.maps.Affine(np.eye(robot.dof), -np.asarray(goal))).add(
        rt.leaves.Quadratic(stiffness=25.0, damping=10.0)
    )
    return tree


# --- the model: built from each robot's URDF, it is the robot pinocchio has -----------------------------------


def assert_model_matches(robot, sim, seed: int = 0) -> None:
    """Link poses, mass matrix and gravity/Coriolis torques of MuJoCo's model equal pinocchio's."""
    import pinocchio as pin

    rng = np.random.default_rng(seed)
    data = robot.model.createData()
    links = [link for link in robot.link_names() if link in sim.parts.links]
    for _ in range(3):
        q = rng.uniform(np.maximum(robot.lower, -3.0), np.minimum(robot.upper, 3.0))
        qd = rng.normal(size=robot.dof)
        sim.set_state(q, qd)
        np.testing.assert_allclose(sim.mass_matrix(), robot.mass_matrix(q), atol=1e-10)
        bias = pin.rnea(robot.model, data, q, qd, np.zeros(robot.dof))
        np.testing.assert_allclose(sim.data.qfrc_bias[sim.dofs], bias, atol=1e-9)
        for link in links:
            body = sim.data.body(sim.parts.links[link])
            T = robot.frame_pose(link, q)
            np.testing.assert_allclose(body.xpos, T[:3, 3], atol=1e-12, err_msg=link)
            np.testing.assert_allclose(body.xmat.reshape(3, 3), T[:3, :3], atol=1e-12, err_msg=link)


@needs_mujoco
def test_panda_model_is_pinocchios(panda):
    from rmptree.sim import SimModel

    sim = SimModel(panda)
    assert_model_matches(panda, sim)
    np.testing.assert_allclose(sim.effort, [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_allclose(sim.model.actuator_ctrlrange[sim.actuators, 1], sim.effort)
    np.testing.assert_allclose(
        sim.model.jnt_range[[sim.model.joint(j).id for j in panda.joint_names]],
        np.column_stack([panda.lower, panda.upper]),
    )
    np.testing.assert_allclose(sim.damping, 0.003)
    assert sim.model.nv == panda.dof  # the fingers are welded, not joints
    assert set(sim.parts.welded) >= {"panda_finger_joint1", "panda_finger_joint2"}
    assert {link for _, (_, link) in sim.robot_geoms.items()} >= {f"panda_link{i}" for i in range(8)}


@needs_mujoco
def test_locked_fingers_are_welded_at_their_value():
    from rmptree.sim import SimModel

    robot = rt.robots.load("panda", gripper="open")
    sim = SimModel(robot)
    assert sim.parts.welded["panda_finger_joint1"] == pytest.approx(0.04)
    sim.set_state(robot.q0)
    for finger in ("panda_leftfinger", "panda_rightfinger"):
        np.testing.assert_allclose(
            sim.data.body(finger).xpos, robot.frame_pose(finger, robot.q0)[:3, 3], atol=1e-12
        )
    gap = np.linalg.norm(sim.data.body("panda_leftfinger").xpos - sim.data.body("panda_rightfinger").xpos)
    assert gap == pytest.approx(0.08, abs=1e-9)


@needs_mujoco
def test_ur5_model_and_a_reach():
    from rmptree.sim import SimModel, simulate

    robot = rt.robots.load("ur5")
    sim = SimModel(robot)
    assert_model_matches(robot, sim, seed=1)
    assert "ur5/world" in sim.parts.links.values()  # its URDF's root link is named "world", MuJoCo's own body
    goal = robot.ee_position(robot.q0) + np.array([0.1, 0.15, -0.1])
    tree = rt.presets.reach(robot, goal)
    traj = simulate(tree, dt=0.05, steps=30, model=sim)
    assert traj.period == pytest.approx(0.05 / 7)  # 125 Hz, shortened to 7 cycles a step
    assert traj.substeps == 8 and traj.timestep <= 1e-3
    assert tree.errors(traj.q[-1])[0] < 0.01
    assert traj.max_torque_ratio < 1.0 and traj.clipped_cycles == 0


@needs_mujoco
def test_a_small_urdf_written_here(small, tmp_path):
    from rmptree.sim import SimModel, simulate

    world = rt.World([Box([0.35, 0.0, 0.3], [0.05, 0.3, 0.6], name="wall")])
    sim = SimModel(small, world, mesh_dir=tmp_path)
    assert_model_matches(small, sim, seed=2)
    mj = sim.mj
    types = {name: int(sim.model.geom(name).type[0]) for name in sim.parts.geoms}
    assert types == {
        "base/collision0": mj.mjtGeom.mjGEOM_BOX,
        "upper/collision0": mj.mjtGeom.mjGEOM_CYLINDER,
        "fore/collision0": mj.mjtGeom.mjGEOM_BOX,
        "fore/collision1": mj.mjtGeom.mjGEOM_MESH,
    }
    np.testing.assert_allclose(sim.model.geom("upper/collision0").size[:2], [0.04, 0.15])
    np.testing.assert_allclose(sim.effort, [20.0, 10.0])
    np.testing.assert_allclose(sim.damping, [0.1, 0.05])
    np.testing.assert_allclose(sim.model.dof_damping[sim.dofs], [0.1, 0.05])
    converted = list(tmp_path.glob("tip-*.stl"))
    assert len(converted) == 1  # the OBJ became a binary STL in mesh_dir, not beside the URDF
    # A joint-space target, reached in MuJoCo with gravity compensated and the damping cancelled.
    goal = [1.0, -0.6]
    traj = simulate(joint_target_tree(small, goal), dt=0.02, steps=100, robot=small, model=sim)
    assert traj.period == pytest.approx(0.002) and traj.substeps == 2
    np.testing.assert_allclose(traj.q[-1], goal, atol=1e-3)
    assert traj.rms_qdd_error < 0.1  # 2 ms cycles, 2 physics steps each: the torque is held over both
    assert traj.sim_contact_steps == 0
    one = simulate(joint_target_tree(small, goal), dt=0.02, steps=20, robot=small, model=sim, substeps=1)
    assert one.max_qdd_error < 1e-9  # one physics step per cycle: MuJoCo realises the commanded q̈ exactly


@needs_mujoco
def test_a_base_pose_places_the_model(small):
    from rmptree.sim import SimModel

    turn = np.eye(4)
    turn[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    turn[:3, 3] = [0.3, -0.2, 0.75]
    placed = rt.Robot.from_urdf(small.urdf_path, base_pose=turn, ee_frame="tip", q0=[0.0, 0.3])
    sim = SimModel(placed)
    assert_model_matches(placed, sim, seed=4)
    np.testing.assert_allclose(sim.data.body("base").xpos, turn[:3, 3], atol=1e-12)


@needs_mujoco
def test_visual_geometry_never_collides(small, tmp_path):
    from rmptree.sim import SimModel

    sim = SimModel(small, visual=True, mesh_dir=tmp_path)
    visual = sim.model.geom("fore/visual0")
    assert visual.contype[0] == 0 and visual.conaffinity[0] == 0 and visual.group[0] == 2
    assert "fore/visual0" not in sim.parts.geoms and sim.model.nmesh == 2  # scaled: a mesh of its own
    assert_model_matches(small, sim, seed=3)  # visuals add no mass


def test_meshes_mujoco_cannot_read_are_converted_to_binary_stl(tmp_path):
    import trimesh

    from rmptree.sim.errors import SimError
    from rmptree.sim.meshes import is_binary_stl, stl_file

    box = trimesh.creation.box(extents=[0.1, 0.2, 0.3])
    binary, ascii_ = tmp_path / "binary.stl", tmp_path / "ascii.stl"
    box.export(str(binary))
    box.export(str(ascii_), file_type="stl_ascii")
    assert is_binary_stl(binary) and not is_binary_stl(ascii_)
    cache = tmp_path / "cache"
    assert stl_file(binary, cache) == binary  # read as it is
    converted = stl_file(ascii_, cache)
    assert converted.parent == cache and is_binary_stl(converted)
    assert stl_file(ascii_, cache) == converted  # the second time from the cache
    np.testing.assert_allclose(trimesh.load(str(converted)).extents, [0.1, 0.2, 0.3])
    with pytest.raises(SimError, match="link 'x'.*not found"):
        stl_file(tmp_path / "missing.dae", cache, where="link 'x'")


# --- the loop: a Panda among three obstacles --------------------------------------------------------------------


@needs_mujoco
def test_panda_reaches_among_three_obstacles_without_contact(panda):
    from rmptree.sim import SimTrajectory, simulate

    tree = rt.presets.reach(panda, GOAL, world=three_obstacles())
    traj = simulate(tree, panda.q0, dt=DT, steps=200, contact=True)
    assert isinstance(traj, SimTrajectory) and isinstance(traj, rt.Trajectory)
    assert traj.stopped == "steps" and len(traj) == 201
    assert traj.period == pytest.approx(DT / 13)  # 1 kHz, shortened to 13 cycles of 0.96 ms a step
    assert tree.errors(traj.q[-1])[0] < 0.01 and traj.reached
    assert traj.first_contact is None and traj.min_clearance > 0.005  # the meshes (ContactChecker)
    assert traj.sim_contact_steps == 0 and traj.sim_contacts.max() == 0  # MuJoCo's own contacts
    assert not traj.sim_contact_pairs and traj.first_sim_contact is None
    assert 0.0 < traj.max_torque_ratio < 1.0 and traj.clipped_cycles == 0
    assert traj.rms_qdd_error < 0.01 and traj.reference_resets == 0  # the model is the controller's
    assert np.all(np.isfinite(traj.torque[:-1])) and np.all(traj.torque_ratio[:-1] <= traj.max_torque_ratio)
    assert traj.cycles.q.shape == (200 * 13 + 1, panda.dof)
    ratios = traj.ratios()
    assert ratios["velocity"] <= 1.0 + 1e-6  # the limit-aware tree keeps the speeds in MuJoCo too
    assert not traj.position_limited.any() and traj.guard_steps == 0
    arrays = rt.interop.trajectory_arrays(traj)  # what reads a rollout reads a simulated run
    assert arrays["q"].shape == traj.q.shape and "contact_clearance" in arrays
    assert "no MuJoCo contact" in traj.sim_summary() and "no contact" in traj.contact_summary()


@needs_mujoco
def test_mujoco_reports_contacts_the_mesh_check_sees(panda):
    from rmptree.sim import simulate

    world = rt.World([Sphere([0.45, 0.0, 0.45], 0.08, name="ball")])
    tree = rt.presets.reach(panda, [0.5, 0.0, 0.3])  # no avoidance: the hand runs into the ball
    traj = simulate(tree, dt=0.05, steps=30, world=world, contact=True)
    first = traj.first_sim_contact
    assert first is not None and first.obstacle == "ball" and first.obstacle_geom == "obstacle/ball"
    assert first.link == traj.first_contact.link == "panda_hand"
    assert abs(first.time - traj.first_contact.time) < 0.05 and first.depth > 0
    assert traj.sim_contact_steps > 0 and traj.sim_contacts.max() >= 1
    stopped = simulate(tree, dt=0.05, steps=30, world=world, stop_on_contact=True)
    assert stopped.stopped == "contact" and stopped.t[-1] == pytest.approx(0.45)


@needs_mujoco
def test_a_moving_obstacle_is_a_mocap_body(panda):
    from rmptree.sim import SimModel, simulate

    def path(t):
        return np.array([0.6, 0.5 - 0.2 * t, 0.8]), np.array([0.0, -0.2, 0.0])

    ball = Sphere([0.6, 0.5, 0.8], 0.05, name="ball", trajectory=path)
    world = rt.World([ball, Box([0.4, -0.3, 0.1], [0.1, 0.1, 0.2], name="crate")])
    sim = SimModel(panda, world)
    assert len(sim.mocap) == 1 and sim.model.body("obstacle/ball").mocapid[0] == sim.mocap[0]
    assert sim.model.geom("obstacle/crate").bodyid[0] == 0  # a static obstacle is a geom of the world body
    seen = []

    def look(k, t, q, qd, result):
        seen.append(
            (t, sim.data.body("obstacle/ball").xpos.copy(), sim.data.geom("obstacle/ball").xpos.copy())
        )

    tree = rt.presets.reach(panda, [0.5, 0.0, 0.4], world=world)
    simulate(tree, dt=0.05, steps=20, model=sim, on_step=look)
    for t, body, geom in seen:
        np.testing.assert_allclose(body, path(t)[0], atol=1e-12)
        np.testing.assert_allclose(geom, path(t)[0], atol=1e-12)
    assert seen[-1][1][1] == pytest.approx(0.3)  # moved 20 cm in 1 s, as world.update said
    np.testing.assert_allclose(sim.data.mocap_pos[sim.mocap[0]], path(1.0)[0], atol=1e-12)


@needs_mujoco
def test_every_obstacle_kind_becomes_a_geom(panda):
    import trimesh

    from rmptree.sim import SimModel

    world = rt.World(
        [
            Plane([0, 0, -0.5], [0, 0, 1], name="floor"),
            Capsule([0.5, -0.2, 0.5], [0.5, 0.2, 0.5], 0.03, name="bar"),
            Mesh(trimesh.creation.icosphere(radius=0.05), pose=np.eye(4), name="rock"),
            Box(
                [0.4, 0.3, 0.1],
                [0.1, 0.2, 0.3],
                rotation=np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]),
                name="turned",
            ),
        ]
    )
    sim = SimModel(panda, world)
    mj, model = sim.mj, sim.model
    assert model.geom("obstacle/floor").type == mj.mjtGeom.mjGEOM_PLANE
    bar = model.geom("obstacle/bar")
    assert bar.type == mj.mjtGeom.mjGEOM_CAPSULE
    np.testing.assert_allclose(bar.size[:2], [0.03, 0.2])
    np.testing.assert_allclose(
        sim.data.geom("obstacle/bar").xmat.reshape(3, 3)[:, 2] @ [0, 1, 0], 1.0, atol=1e-12
    )
    assert model.geom("obstacle/rock").type == mj.mjtGeom.mjGEOM_MESH
    np.testing.assert_allclose(model.geom("obstacle/turned").size, [0.05, 0.1, 0.15])
    np.testing.assert_allclose(
        sim.data.geom("obstacle/turned").xmat.reshape(3, 3), world["turned"].rotation, atol=1e-12
    )
    assert {name for _, (name, _) in sim.obstacle_geoms.items()} == {f"obstacle/{n}" for n in world.names}


# --- bad input ---------------------------------------------------------------------------------------------------


@needs_mujoco
def test_a_robot_without_urdf_is_refused(small):
    from rmptree.sim import SimError, SimModel

    bare = rt.Robot(small.model.copy(), name="bare")
    assert bare.urdf_path is None
    with pytest.raises(SimError, match="bare.*no URDF"):
        SimModel(bare)


def test_without_mujoco_the_error_names_the_extra(monkeypatch, small):
    import rmptree.sim as sim

    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now fails as if it were not installed
    with pytest.raises(sim.MissingSimulatorError, match=r"rmptree\[sim\]") as info:
        sim.SimModel(small)
    assert isinstance(info.value, ImportError) and isinstance(info.value, RmpTreeError)
    with pytest.raises(ImportError, match=r"rmptree\[sim\]"):
        sim.simulate(joint_target_tree(small, [0.0, 0.0]), robot=small, steps=1)


@needs_mujoco
def test_bad_input_is_refused(panda, small):
    from rmptree.sim import SimError, SimModel, simulate
    from rmptree.world import Obstacle

    tree = joint_target_tree(small, [0.0, 0.0])
    with pytest.raises(SimError, match="integrator"):
        SimModel(small, integrator="verlet")
    with pytest.raises(SimError, match="kp"):
        simulate(tree, robot=small, steps=1, kp=-1.0)
    with pytest.raises(ParameterError, match="whole number"):
        simulate(tree, robot=small, steps=2.5)
    with pytest.raises(SimError, match="rate"):
        simulate(tree, robot=small, steps=1, rate=0)
    with pytest.raises(SimError, match="no robot"):
        simulate(joint_target_tree(small, [0.0, 0.0]), steps=1)
    with pytest.raises(SimError, match="2 coordinates.*7 joints"):
        simulate(tree, robot=panda, steps=1)
    with pytest.raises(LimitError, match="elbow"):
        simulate(tree, [0.0, 3.0], robot=small, steps=1)
    built = SimModel(small, rt.World([Sphere([1, 0, 0], 0.1, name="ball")]))
    with pytest.raises(SimError, match="another World"):
        simulate(tree, robot=small, steps=1, model=built, world=rt.World([Sphere([1, 0, 0], 0.1)]))
    with pytest.raises(SimError, match="stage's period"):
        simulate(tree, robot=small, steps=1, execute=rt.CommandStage(small.limits, 0.5))
    with pytest.raises(SimError, match="acceleration and jerk"):
        simulate(
            tree, robot=small, steps=1, execute=True, limits=rt.Limits(small.lower, small.upper, [2.0, 2.0])
        )
    with pytest.raises(SimError, match="moving=.*'cart'"):
        SimModel(small, rt.World([Sphere([1, 0, 0], 0.1, name="ball")]), moving=["cart"])

    class Blob(Obstacle):  # a kind of obstacle with no MuJoCo shape and no collision mesh
        kind = "blob"

        @property
        def bounding_radius(self):
            return 0.1

        def parameters(self):
            return {"position": self.position}

        @classmethod
        def distance(cls, x, params):
            d = x - params["position"]
            r = np.linalg.norm(d, axis=-1)
            return r - 0.1, d / r[..., None]

        def describe(self):
            return []

    with pytest.raises(
        SimError, match=r"'blob_0' is a Blob \(kind 'blob'\).*solid\(\) or collision_mesh\(\)"
    ):
        SimModel(small, rt.World([Blob([1.0, 0.0, 0.0])]))


def test_the_sim_package_imports_without_mujoco(monkeypatch):
    """``import rmptree.sim`` never imports mujoco itself (only a build or a run does)."""
    import subprocess

    code = textwrap.dedent(
        """
        import sys
        sys.modules["mujoco"] = None
        import rmptree.sim
        print(rmptree.sim.EXTRA)
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "sim"


@needs_mujoco
def test_a_benchmark_scenario_in_mujoco(panda):
    from rmptree.benchmark.motion.suites import scenario
    from rmptree.sim.reach import reach_scenario, table

    record = reach_scenario(scenario("reach-3", 1), panda)
    assert record["success"] and record["stopped"] == "goal" and record["seed"] == 1
    assert record["final_error"] < 0.01 and not record["collision"] and not record["sim_collision"]
    assert record["duration"] == pytest.approx(record["time_to_goal"] + 0.5, abs=DT)  # settled 0.5 s there
    assert 0 < record["max_torque_ratio"] < 1 and record["clipped_cycles"] == 0
    # through the command stage (execute=True): the realised motion keeps velocity, acceleration and jerk
    assert record["max_velocity_ratio"] <= 1.0 and record["max_jerk_ratio"] <= 1.0
    assert record["max_acceleration_ratio"] <= 1.001
    assert "1/1 succeeded" in table([record])


@needs_mujoco
def test_the_benchmark_in_mujoco_from_the_command_line(tmp_path, capsys, monkeypatch):
    """``rmptree bench reach --sim mujoco``: the default methods' trees run in MuJoCo (the first-order ones
    skipped, said so), the records gain MuJoCo's fields and the table its columns; a first-order method
    asked for, or MuJoCo missing, is refused before anything runs."""
    import json

    from rmptree import cli
    from rmptree.benchmark import report

    argv = ["bench", "reach", "--suite", "reach-3", "--scenarios", "2", "--sim", "mujoco", "--quiet"]
    argv += ["--out", str(tmp_path), "--no-recordings", "--no-plots"]
    assert cli.main(argv) == 0
    captured = capsys.readouterr()
    assert "skipping rmpflow-first-order, pinv-no-avoidance, gradient-no-avoidance" in captured.err
    assert "in MuJoCo" in captured.out and "MuJoCo contacts %" in captured.out
    assert "max torque ratio" in captured.out
    doc = json.loads((tmp_path / "reach-3-mujoco.json").read_text())
    assert doc["sim"] == "mujoco" and doc["methods"] == ["rmpflow", "lula"] and doc["complete"]
    records = doc["scenarios"]
    assert [(r["method"], r["seed"]) for r in records] == [
        (m, s) for m in ("rmpflow", "lula") for s in (0, 1)
    ]
    for r in records:
        assert r["sim"] == "mujoco" and r["error"] is None
        assert r["success"] and r["stopped"] == "goal" and not r["collision"] and r["executable"]
        assert r["sim_contacts"] == 0 and not r["sim_collision"] and r["first_sim_contact"] is None
        assert 0 < r["max_torque_ratio"] < 1 and r["clipped_cycles"] == 0
        assert 0 <= r["rms_qdd_error"] < 1e-6  # one physics step per control cycle: q̈ tracked to round-off
        assert r["max_acceleration_ratio"] <= 1.001 and r["max_jerk_ratio"] <= 1.0
    assert (tmp_path / "reach-3-mujoco.md").is_file() and not (tmp_path / "reach-3.json").exists()
    # the kinematic table has no MuJoCo columns
    assert "MuJoCo" not in report.table([{k: v for k, v in r.items() if k != "sim"} for r in records])

    assert cli.main(argv[:-2] + ["--methods", "rmpflow,pinv-no-avoidance"]) == 2
    assert "pinv-no-avoidance is first order" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "mujoco", None)  # as if MuJoCo were not installed
    assert cli.main(argv[:-2] + ["--methods", "rmpflow"]) == 2
    assert "pip install 'rmptree[sim]'" in capsys.readouterr().err
