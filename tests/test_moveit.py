"""rmptree.interop.moveit: planning scenes in (every primitive, meshes, object poses old and new, frames,
operations, the quaternion convention), scenes out (round trips over every kind the writer supports), motion
requests, and every bad input with its message. Scenes are YAML strings written to tmp_path."""

from __future__ import annotations

import math
import textwrap
import warnings

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rmptree as rt
from rmptree.errors import ConfigError, RmpTreeError
from rmptree.interop import moveit
from rmptree.interop.moveit import MoveItError, MoveItWarning, UnsupportedShapeError
from rmptree.world import Box, Capsule, Cylinder, Mesh, Plane, Sphere, World

S = math.sqrt(0.5)  # sin 45° = cos 45°: a quaternion of 90° is (0, 0, S, S) about z


def write(tmp_path, text: str, name: str = "scene.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def scene_of(objects: str, extra: str = "") -> str:
    """A robowflex-style scene (as MotionBenchMaker writes it) with the given collision objects."""
    body = textwrap.indent(textwrap.dedent(objects), "    ")
    return textwrap.dedent(extra) + "world:\n  collision_objects:\n" + body


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


# --- reading: primitives, conventions, poses ----------------------------------------------------------------


def test_every_primitive_in_both_spellings(tmp_path):
    ros = write(
        tmp_path,
        """\
        world:
          collision_objects:
            - id: crate
              header: {frame_id: ""}
              primitives: [{type: 1, dimensions: [0.2, 0.3, 0.4]}]
              primitive_poses: [{position: {x: 0.5, y: 0.0, z: 0.2}, orientation: {x: 0, y: 0, z: 0, w: 1}}]
            - id: ball
              primitives: [{type: 2, dimensions: [0.1]}]
              primitive_poses: [{position: {x: 0.0, y: 0.5, z: 0.3}, orientation: {x: 0, y: 0, z: 0, w: 1}}]
            - id: can
              primitives: [{type: 3, dimensions: [0.14, 0.03]}]
              primitive_poses: [{position: {x: 0.4, y: -0.3, z: 0.07}, orientation: {x: 0, y: 0, z: 0, w: 1}}]
        """,
    )
    mbm = write(
        tmp_path,
        scene_of(
            """\
            - id: crate
              primitives: [{type: box, dimensions: [0.2, 0.3, 0.4]}]
              primitive_poses: [{position: [0.5, 0.0, 0.2], orientation: [0, 0, 0, 1]}]
            - id: ball
              primitives: [{type: SPHERE, dimensions: [0.1]}]
              primitive_poses: [{position: [0.0, 0.5, 0.3], orientation: [0, 0, 0, 1]}]
            - id: can
              primitives: [{type: cylinder, dimensions: [0.14, 0.03]}]
              primitive_poses: [{position: [0.4, -0.3, 0.07], orientation: [0, 0, 0, 1]}]
            """
        ),
        "mbm.yaml",
    )
    for path in (ros, mbm):
        world = moveit.load_scene(path)
        assert world.names == ["crate", "ball", "can"]
        crate, ball, can = world
        assert isinstance(crate, Box) and np.allclose(crate.size, [0.2, 0.3, 0.4])
        assert np.allclose(crate.center, [0.5, 0.0, 0.2])
        assert isinstance(ball, Sphere) and ball.radius == 0.1 and np.allclose(ball.center, [0, 0.5, 0.3])
        # shape_msgs' cylinder is [height, radius], its axis z: as rmptree's Cylinder
        assert isinstance(can, Cylinder) and can.height == 0.14 and can.radius == 0.03
        assert np.allclose(can.axis, [0, 0, 1])


def test_quaternions_are_x_y_z_w(tmp_path):
    """A box 0.4 long in x turned 90° about z, (x, y, z, w) = (0, 0, S, S): its long side lies along y.
    Read as (w, x, y, z), the same numbers would turn it 180° about (0, 1, 1)/√2 and leave it along x."""
    for orientation in (f"[0, 0, {S!r}, {S!r}]", f"{{x: 0, y: 0, z: {S!r}, w: {S!r}}}"):
        path = write(
            tmp_path,
            scene_of(
                f"""\
                - id: bar
                  primitives: [{{type: box, dimensions: [0.4, 0.1, 0.1]}}]
                  primitive_poses: [{{position: [0, 0, 0], orientation: {orientation}}}]
                """
            ),
        )
        (bar,) = moveit.load_scene(path)
        assert np.allclose(bar.rotation, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
        d = bar.signed_distance([[0.0, 0.25, 0.0], [0.25, 0.0, 0.0]])[0]
        assert np.allclose(d, [0.05, 0.2])


def test_nearly_unit_quaternions_are_normalised(tmp_path):
    q = np.array([0.0, 0.0, S, S]) * (1 + 5e-7)
    path = write(
        tmp_path,
        scene_of(
            f"""\
            - id: bar
              primitives: [{{type: box, dimensions: [0.4, 0.1, 0.1]}}]
              primitive_poses: [{{position: [0, 0, 0], orientation: {q.tolist()}}}]
            """
        ),
    )
    (bar,) = moveit.load_scene(path)
    assert np.allclose(bar.rotation.T @ bar.rotation, np.eye(3), atol=1e-14)


def test_object_pose_new_and_old_style(tmp_path):
    """Newer MoveIt: shapes relative to the object's pose; older: no pose, shapes in the header frame."""
    new = write(
        tmp_path,
        scene_of(
            f"""\
            - id: shelf
              pose: {{position: [1.0, 0.0, 0.0], orientation: [0, 0, {S!r}, {S!r}]}}
              primitives: [{{type: box, dimensions: [0.4, 0.1, 0.1]}}, {{type: sphere, dimensions: [0.05]}}]
              primitive_poses:
                - {{position: [0.5, 0.0, 0.0], orientation: [0, 0, 0, 1]}}
                - {{position: [0.0, 0.0, 0.3], orientation: [0, 0, 0, 1]}}
            """
        ),
        "new.yaml",
    )
    old = write(
        tmp_path,
        scene_of(
            f"""\
            - id: shelf
              primitives: [{{type: box, dimensions: [0.4, 0.1, 0.1]}}, {{type: sphere, dimensions: [0.05]}}]
              primitive_poses:
                - {{position: [1.0, 0.5, 0.0], orientation: [0, 0, {S!r}, {S!r}]}}
                - {{position: [1.0, 0.0, 0.3], orientation: [0, 0, 0, 1]}}
            """
        ),
        "old.yaml",
    )
    for path in (new, old):
        scene = moveit.read_scene(path)
        board, ball = scene.world
        assert scene.objects == {"shelf": ("shelf", "shelf/1")}  # a second shape: id/1
        assert np.allclose(board.center, [1.0, 0.5, 0.0]) and np.allclose(ball.center, [1.0, 0.0, 0.3])
        assert np.allclose(board.rotation @ [1, 0, 0], [0, 1, 0])


def test_meshes_in_both_spellings(tmp_path):
    """A unit tetrahedron as shape_msgs/Mesh, at a mesh pose; ROS's {x, y, z} and {vertex_indices} or lists."""
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    ros_vertices = ", ".join(f"{{x: {x}, y: {y}, z: {z}}}" for x, y, z in vertices)
    ros_faces = ", ".join(f"{{vertex_indices: {f}}}" for f in faces)
    for spelled_vertices, spelled_faces in (
        (f"[{ros_vertices}]", f"[{ros_faces}]"),
        (str(vertices), str(faces)),
    ):
        path = write(
            tmp_path,
            scene_of(
                f"""\
                - id: wedge
                  meshes: [{{vertices: {spelled_vertices}, triangles: {spelled_faces}}}]
                  mesh_poses: [{{position: [2.0, 0.0, 0.0], orientation: [0, 0, 0, 1]}}]
                """
            ),
        )
        (wedge,) = moveit.load_scene(path)
        assert isinstance(wedge, Mesh) and wedge.watertight
        assert np.allclose(wedge.position, [2.0, 0.0, 0.0])
        d = wedge.signed_distance([[2.0, 0.0, -0.5], [2.1, 0.1, 0.1]])[0]
        assert np.allclose(d, [0.5, -0.1])


def test_fixed_frames_and_chains(tmp_path):
    path = write(
        tmp_path,
        scene_of(
            """\
            - id: on_table
              header: {frame_id: table}
              primitives: [{type: sphere, dimensions: [0.05]}]
              primitive_poses: [{position: [0.1, 0, 0], orientation: [0, 0, 0, 1]}]
            - id: on_shelf
              header: {frame_id: shelf}
              primitives: [{type: sphere, dimensions: [0.05]}]
              primitive_poses: [{position: [0.1, 0, 0], orientation: [0, 0, 0, 1]}]
            """,
            f"""\
            fixed_frame_transforms:
              - header: {{frame_id: table}}
                child_frame_id: shelf
                transform: {{translation: [0, 0, 0.5], rotation: [0, 0, {S!r}, {S!r}]}}
              - header: {{frame_id: world}}
                child_frame_id: table
                transform: {{translation: [1, 0, 0], rotation: [0, 0, 0, 1]}}
            """,
        ),
    )
    scene = moveit.read_scene(path)
    assert scene.planning_frame == "world"
    on_table, on_shelf = scene.world
    assert np.allclose(on_table.center, [1.1, 0, 0])
    assert np.allclose(on_shelf.center, [1.0, 0.1, 0.5])  # shelf turned 90° about z: its x is the world's y


def test_unknown_frame_is_named_and_frames_can_be_added(tmp_path):
    path = write(
        tmp_path,
        scene_of(
            """\
            - id: held
              header: {frame_id: panda_link0}
              primitives: [{type: sphere, dimensions: [0.05]}]
              primitive_poses: [{position: [0.3, 0, 0], orientation: [0, 0, 0, 1]}]
            """,
            """\
            fixed_frame_transforms:
              - {child_frame_id: world, transform: {translation: [0, 0, 0], rotation: [0, 0, 0, 1]}}
            """,
        ),
    )
    with pytest.raises(MoveItError) as err:
        moveit.load_scene(path)
    message = str(err.value)
    assert str(path) in message and "'held'" in message and "header.frame_id" in message
    assert "unknown frame 'panda_link0'" in message and "'world'" in message
    T = np.eye(4)
    T[2, 3] = 0.5
    (held,) = moveit.load_scene(path, frames={"panda_link0": T})
    assert np.allclose(held.center, [0.3, 0, 0.5])


def test_operations_apply_in_order(tmp_path):
    path = write(
        tmp_path,
        scene_of(
            """\
            - id: a
              primitives: [{type: sphere, dimensions: [0.05]}]
              primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]
            - id: b
              pose: {position: [1, 0, 0], orientation: [0, 0, 0, 1]}
              primitives: [{type: sphere, dimensions: [0.05]}]
              primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]
            - id: b
              operation: 2
              primitives: [{type: sphere, dimensions: [0.02]}]
              primitive_poses: [{position: [1, 0, 0.5], orientation: [0, 0, 0, 1]}]
            - id: b
              operation: move
              pose: {position: [2, 0, 0], orientation: [0, 0, 0, 1]}
            - id: a
              operation: REMOVE
            """
        ),
    )
    scene = moveit.read_scene(path)
    assert scene.objects == {"b": ("b", "b/1")}
    b0, b1 = scene.world
    assert np.allclose(b0.center, [2, 0, 0]) and np.allclose(b1.center, [2, 0, 0.5])  # APPENDed, then MOVEd
    assert b1.radius == 0.02


def test_a_cylinder_with_two_cap_spheres_is_a_capsule(tmp_path):
    path = write(
        tmp_path,
        scene_of(
            """\
            - id: rod
              primitives: [{type: cylinder, dimensions: [0.4, 0.05]}, {type: sphere, dimensions: [0.05]},
                           {type: sphere, dimensions: [0.05]}]
              primitive_poses:
                - {position: [0, 0, 0.5], orientation: [0, 0, 0, 1]}
                - {position: [0, 0, 0.3], orientation: [0, 0, 0, 1]}
                - {position: [0, 0, 0.7], orientation: [0, 0, 0, 1]}
            - id: not_a_rod
              primitives: [{type: cylinder, dimensions: [0.4, 0.05]}, {type: sphere, dimensions: [0.05]},
                           {type: sphere, dimensions: [0.04]}]
              primitive_poses:
                - {position: [1, 0, 0.5], orientation: [0, 0, 0, 1]}
                - {position: [1, 0, 0.3], orientation: [0, 0, 0, 1]}
                - {position: [1, 0, 0.7], orientation: [0, 0, 0, 1]}
            """
        ),
    )
    scene = moveit.read_scene(path)
    rod = scene.world["rod"]
    assert isinstance(rod, Capsule) and np.allclose(rod.a, [0, 0, 0.3]) and np.allclose(rod.b, [0, 0, 0.7])
    assert scene.objects["not_a_rod"] == ("not_a_rod", "not_a_rod/1", "not_a_rod/2")


def test_robot_state_and_what_is_not_read(tmp_path):
    path = write(
        tmp_path,
        scene_of(
            """\
            - id: a
              primitives: [{type: sphere, dimensions: [0.05]}]
              primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]
            """,
            """\
            name: kitchen
            robot_model_name: panda
            robot_state:
              joint_state: {name: [j1, j2], position: [0.1, 0.2]}
              attached_collision_objects: [{link_name: panda_hand, object: {id: tool}}]
            allowed_collision_matrix: {entry_names: [], entry_values: []}
            colour_of_the_day: blue
            """,
        ),
    )
    with pytest.warns(MoveItWarning, match="colour_of_the_day.*tool"):
        scene = moveit.read_scene(path)
    assert scene.name == "kitchen" and scene.robot_model == "panda"
    assert dict(scene.robot_state) == {"j1": 0.1, "j2": 0.2}
    keys = [i.key for i in scene.ignored]
    assert keys == ["allowed_collision_matrix", "colour_of_the_day", "robot_state.attached_collision_objects"]


def test_a_dict_is_read_like_its_yaml():
    doc = {
        "world": {
            "collision_objects": [
                {
                    "id": "ball",
                    "primitives": [{"type": 2, "dimensions": [0.1]}],
                    "primitive_poses": [{"position": [0, 0, 1], "orientation": [0, 0, 0, 1]}],
                }
            ]
        }
    }
    (ball,) = moveit.load_scene(doc)
    assert np.allclose(ball.center, [0, 0, 1])


# --- writing: round trips ---------------------------------------------------------------------------------------


def _turned(axis, angle):
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(axis, float) / np.linalg.norm(axis) * angle).as_matrix()


def _every_kind() -> World:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = _turned([1, 2, 3], 0.7), [0.1, -0.6, 0.4]
    return World(
        [
            Box([0.5, 0.1, 0.2], [0.2, 0.3, 0.05], rotation=_turned([0, 1, 1], 0.4), name="crate"),
            Sphere([0.3, -0.4, 0.5], 0.07, name="ball"),
            Cylinder([0.2, 0.5, 0.3], 0.04, 0.25, rotation=_turned([1, 0, 0], 1.1), name="can"),
            Capsule([0.6, 0.0, 0.1], [0.4, 0.3, 0.6], 0.03, name="bar"),
            Mesh(trimesh.creation.icosphere(subdivisions=1, radius=0.1), pose=T, name="rock"),
            Mesh(trimesh.creation.box([0.1, 0.2, 0.3]), name="brick"),
        ]
    )


def _assert_same(a: World, b: World) -> None:
    assert a.names == b.names
    for x, y in zip(a, b):
        assert type(x) is type(y), (x, y)
        assert np.allclose(x.position, y.position, rtol=0, atol=1e-12)
        if not isinstance(x, Sphere):
            assert np.allclose(x.rotation, y.rotation, rtol=0, atol=1e-12), x.name
        if isinstance(x, Mesh):
            assert np.array_equal(x.geometry.faces, y.geometry.faces)
            assert np.allclose(x.geometry.vertices, y.geometry.vertices, rtol=0, atol=0)
        else:
            for key, value in x.shape_parameters().items():
                assert np.allclose(value, y.shape_parameters()[key], rtol=0, atol=1e-12), (x.name, key)
    points = np.random.default_rng(0).uniform(-0.2, 0.9, (50, 3))
    assert np.allclose(a.signed_distance(points).distance, b.signed_distance(points).distance, atol=1e-12)


@pytest.mark.parametrize("style", ["ros", "mbm"])
def test_round_trip_of_every_kind(tmp_path, style):
    world = _every_kind()
    path = moveit.save_scene(world, tmp_path / "out.yaml", name="demo", style=style, robot_state={"j1": 0.5})
    scene = moveit.read_scene(path)
    _assert_same(world, scene.world)
    assert scene.name == "demo" and scene.planning_frame == "world" and dict(scene.robot_state) == {"j1": 0.5}
    assert scene.objects["bar"] == ("bar",)  # a capsule comes back as one Capsule
    text = path.read_text()
    assert ("type: 1" in text) == (style == "ros") and ("type: box" in text) == (style == "mbm")


def test_written_scene_is_plain_ros_message_yaml(tmp_path):
    doc = moveit.scene_dict(World([Box([1, 2, 3], [0.1, 0.2, 0.3], name="b")]))
    (obj,) = doc["world"]["collision_objects"]
    assert obj["id"] == "b" and obj["header"] == {"frame_id": "world"} and obj["operation"] == 0
    assert obj["primitives"] == [{"type": 1, "dimensions": [0.1, 0.2, 0.3]}]
    assert obj["primitive_poses"] == [
        {"position": {"x": 1.0, "y": 2.0, "z": 3.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
    ]
    assert "pose" not in obj  # read alike by MoveIt before and after 1.1


def test_writer_refuses_a_plane_and_writes_a_ball_capsule_as_a_sphere(tmp_path):
    with pytest.raises(UnsupportedShapeError, match="'floor' is a Plane"):
        moveit.save_scene(World([Plane([0, 0, 0], [0, 0, 1], name="floor")]), tmp_path / "x.yaml")
    path = moveit.save_scene(World([Capsule([1, 0, 0], [1, 0, 0], 0.1, name="pea")]), tmp_path / "y.yaml")
    (pea,) = moveit.load_scene(path)
    assert isinstance(pea, Sphere) and pea.radius == 0.1 and np.allclose(pea.center, [1, 0, 0])


def test_a_non_watertight_mesh_is_written_as_the_hull_the_world_uses(tmp_path):
    box = trimesh.creation.box([0.2, 0.2, 0.2])
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])  # two triangles short: not watertight
    with pytest.warns(UserWarning, match="convex hull"):
        world = World([Mesh(open_box, name="open")])
    back = moveit.load_scene(moveit.save_scene(world, tmp_path / "m.yaml"))
    assert back["open"].watertight
    _assert_same(world, back)


# --- requests ---------------------------------------------------------------------------------------------------

JOINTS = [f"panda_joint{i}" for i in range(1, 8)]
START = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
GOAL = [0.45, 0.2, 0.19, -1.87, -0.38, 2.0, -0.19]


def request_text(start_names=None, start=None, goal_names=None, goal=None, extra: str = "") -> str:
    """A request as MotionBenchMaker writes it: fingers in the start state, a joint goal."""
    names = (start_names or JOINTS) + ["panda_finger_joint1", "panda_finger_joint2"]
    positions = list(start or START) + [0.065, 0.065]
    goal_names = goal_names or JOINTS
    constraints = "\n".join(
        f"      - {{joint_name: {n}, position: {p!r}}}" for n, p in zip(goal_names, goal or GOAL)
    )
    return (
        "group_name: panda_arm\nplanner_id: BKPIECEGood\nstart_state:\n  joint_state:\n"
        f"    name: {names}\n    position: {positions}\n".replace("'", "")
        + "goal_constraints:\n  - joint_constraints:\n"
        + constraints
        + "\n"
        + extra
    )


def test_request_start_goal_and_extra_joints_in_any_order(tmp_path, panda):
    order = [6, 2, 0, 5, 1, 4, 3]
    path = write(
        tmp_path,
        request_text(
            start_names=[JOINTS[i] for i in order],
            start=[START[i] for i in order],
            goal_names=[JOINTS[i] for i in reversed(order)],
            goal=[GOAL[i] for i in reversed(order)],
        ),
        "request0001.yaml",
    )
    request = moveit.load_request(path, panda)
    assert np.allclose(request.start, START) and np.allclose(request.goal, GOAL)
    assert dict(request.extra_joints) == {"panda_finger_joint1": 0.065, "panda_finger_joint2": 0.065}
    assert request.group == "panda_arm" and request.joint_names == tuple(JOINTS)
    assert request.goal_pose is None and request.goal_count == 1
    with pytest.raises(ValueError):
        request.start[0] = 1.0  # read-only


def test_request_pose_goal(tmp_path, panda):
    """Position and orientation constraints give goal_pose; the target point offset is taken off."""
    extra = """\
    position_constraints:
      - link_name: panda_hand
        header: {frame_id: world}
        target_point_offset: {x: 0, y: 0, z: 0.1}
        constraint_region:
          primitives: [{type: 2, dimensions: [0.01]}]
          primitive_poses: [{position: {x: 0.5, y: 0.0, z: 0.4}, orientation: {x: 0, y: 0, z: 0, w: 1}}]
    orientation_constraints:
      - link_name: panda_hand
        header: {frame_id: panda_link0}
        orientation: {x: 1, y: 0, z: 0, w: 0}
    """
    text = request_text() + textwrap.indent(textwrap.dedent(extra), "    ")
    request = moveit.load_request(write(tmp_path, text, "r.yaml"), panda)
    R = np.diag([1.0, -1.0, -1.0])  # 180° about x: the hand points down
    assert request.goal_link == "panda_hand"
    assert np.allclose(request.goal_orientation, R)
    assert np.allclose(request.goal_position, [0.5, 0.0, 0.5])  # 0.1 along the hand's z (down) reaches 0.4
    assert np.allclose(request.goal_pose[:3, :3], R) and np.allclose(request.goal_pose[:3, 3], [0.5, 0, 0.5])


def test_request_errors_name_the_field(tmp_path, panda):
    missing = write(tmp_path, request_text(start_names=JOINTS[:6] + ["elbow"]), "missing.yaml")
    with pytest.raises(MoveItError, match=r"missing.yaml: start_state.joint_state: .*\['panda_joint7'\]"):
        moveit.load_request(missing, panda)
    unknown = write(tmp_path, request_text(goal_names=JOINTS[:6] + ["panda_finger_joint1"]), "unknown.yaml")
    with pytest.raises(MoveItError) as err:
        moveit.load_request(unknown, panda)
    message = str(err.value)
    assert "goal_constraints[0].joint_constraints[6].joint_name" in message
    assert "no joint 'panda_finger_joint1'" in message and "panda_joint7" in message  # the robot's joints
    partial = write(tmp_path, request_text(goal_names=JOINTS[:5], goal=GOAL[:5]), "partial.yaml")
    with pytest.raises(MoveItError, match=r"free: a goal configuration"):
        moveit.load_request(partial, panda)
    offset = textwrap.indent(
        textwrap.dedent(
            """\
            position_constraints:
              - link_name: panda_hand
                target_point_offset: [0, 0, 0.1]
                constraint_region: {primitive_poses: [{position: [0.5, 0, 0.4], orientation: [0, 0, 0, 1]}]}
            """
        ),
        "    ",
    )
    with pytest.raises(MoveItError, match=r"target_point_offset: a non-zero offset"):
        moveit.load_request(request_text() + offset, panda)
    with pytest.raises(MoveItError, match=r"link_name: .*'panda_palm'"):
        moveit.load_request(request_text() + offset.replace("panda_hand", "panda_palm"), panda)
    framed = offset.replace("target_point_offset: [0, 0, 0.1]", "header: {frame_id: camera}")
    with pytest.raises(MoveItError, match=r"header.frame_id: unknown frame 'camera'.*'panda_link0'"):
        moveit.load_request(request_text() + framed, panda)
    no_start = write(tmp_path, "group_name: panda_arm\n", "nostart.yaml")
    with pytest.raises(MoveItError, match=r"nostart.yaml: start_state: missing key"):
        moveit.load_request(no_start, panda)


# --- bad input: the file, the object, the field -----------------------------------------------------------------

AT_ORIGIN = "primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]"


def crate_at(position: str, orientation: str) -> str:
    return (
        "- {id: crate, primitives: [{type: box, dimensions: [1, 1, 1]}], "
        f"primitive_poses: [{{position: {position}, orientation: {orientation}}}]}}"
    )


MESH_AT_ORIGIN = "mesh_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]"
BAD = [
    (
        "- {id: can, primitives: [{type: 7, dimensions: [1]}], " + AT_ORIGIN + "}",
        MoveItError,
        r"collision object 'can': world.collision_objects\[0\].primitives\[0\].type: unknown primitive type 7; "
        r"known \(shape_msgs/SolidPrimitive\): 1 BOX, 2 SPHERE, 3 CYLINDER, 4 CONE",
    ),
    (
        "- {id: can, primitives: [{type: torus, dimensions: [1]}], " + AT_ORIGIN + "}",
        MoveItError,
        r"'can'.*primitives\[0\].type: unknown primitive type 'torus'",
    ),
    (
        "- {id: can, primitives: [{type: cylinder, dimensions: [0.1, 0.2, 0.3]}], " + AT_ORIGIN + "}",
        MoveItError,
        r"'can'.*primitives\[0\].dimensions: a cylinder needs 2 values \[height, radius\], got 3",
    ),
    (
        "- {id: crate, primitives: [{type: box, dimensions: [0.1, 0, 0.3]}], " + AT_ORIGIN + "}",
        MoveItError,
        r"'crate'.*dimensions: the box's y must be > 0 \[m\], got 0",
    ),
    (
        crate_at("[0, 0, 0]", "[0, 0, 0, 0]"),
        MoveItError,
        r"'crate'.*primitive_poses\[0\].orientation: the quaternion is zero",
    ),
    (
        crate_at("[0, 0, 0]", "[0, 0, 0, 1.1]"),
        MoveItError,
        r"'crate'.*primitive_poses\[0\].orientation: "
        r"the quaternion \(x, y, z, w\) = \[0.0, 0.0, 0.0, 1.1\] has norm 1.1, not 1",
    ),
    (
        crate_at("[0, 0]", "[0, 0, 0, 1]"),
        MoveItError,
        r"'crate'.*primitive_poses\[0\].position: expected 3 numbers \[x, y, z\], got 2",
    ),
    (
        "- {id: crate, primitives: [{type: box}], " + AT_ORIGIN + "}",
        MoveItError,
        r"'crate': world.collision_objects\[0\].primitives\[0\].dimensions: missing key",
    ),
    (
        "- {id: crate, primitives: [{type: box, dimensions: [1, 1, 1]}],\n"
        "   primitive_poses: [{orientation: [0, 0, 0, 1]}]}",
        MoveItError,
        r"'crate'.*primitive_poses\[0\].position: missing key",
    ),
    (
        "- {id: crate, primitives: [{type: box, dimensions: [1, 1, 1]}, {type: sphere, dimensions: [1]}], "
        + AT_ORIGIN
        + "}",
        MoveItError,
        r"'crate'.*primitive_poses: 1 poses for 2 primitives",
    ),
    (
        "- {primitives: [{type: box, dimensions: [1, 1, 1]}], " + AT_ORIGIN + "}",
        MoveItError,
        r"world.collision_objects\[0\].id: missing key",
    ),
    (
        "- {id: crate, primitives: [{type: box, dimensions: [1, yes, 1]}], " + AT_ORIGIN + "}",
        MoveItError,
        r"'crate'.*dimensions\[1\]: expected a number, got bool True",
    ),
    (
        "- {id: cone, primitives: [{type: 4, dimensions: [0.2, 0.1]}], " + AT_ORIGIN + "}",
        UnsupportedShapeError,
        r"'cone'.*primitives\[0\].type: a cone has no exact counterpart",
    ),
    (
        "- {id: floor, planes: [{coef: [0, 0, 1, 0]}], " + AT_ORIGIN.replace("primitive", "plane") + "}",
        UnsupportedShapeError,
        r"'floor'.*planes: MoveIt's plane is an infinitely thin two-sided plane",
    ),
    (
        "- {id: wedge, meshes: [{vertices: [[0, 0, 0], [1, 0, 0], [0, 1, 0]], triangles: [[0, 1, 3]]}], "
        + MESH_AT_ORIGIN
        + "}",
        MoveItError,
        r"'wedge'.*meshes\[0\].triangles\[0\]: vertex index out of range: \[0, 1, 3\] for 3 vertices",
    ),
    (
        "- {id: wedge, meshes: [{vertices: [[0, 0, 0], [1, 0, 0], [0, 1, 0]], triangles: [[0, 1]]}], "
        + MESH_AT_ORIGIN
        + "}",
        MoveItError,
        r"'wedge'.*meshes\[0\].triangles\[0\]: a triangle needs 3 vertex indices, got 2",
    ),
    (
        "- {id: flat, meshes: [{vertices: [[0, 0, 0], [1, 0, 0], [0, 1, 0]], triangles: [[0, 1, 2]]}], "
        + MESH_AT_ORIGIN
        + "}",
        MoveItError,
        r"'flat'.*meshes\[0\]: Mesh 'flat'.mesh: not watertight, and its convex hull (fails|is flat)",
    ),
    (
        "- {id: a, operation: 9, primitives: [{type: sphere, dimensions: [1]}], " + AT_ORIGIN + "}",
        MoveItError,
        r"world.collision_objects\[0\].operation: unknown operation 9; known: 0 ADD, 1 REMOVE, 2 APPEND, 3 MOVE",
    ),
    ("- {id: ghost, operation: 1}", MoveItError, r"'ghost'.*REMOVE of an object that is not in the scene"),
    (
        "- {id: a, primitives: [{type: sphere, dimensions: [1]}], " + AT_ORIGIN + "}\n"
        "- {id: a, operation: move, primitive_poses: [{position: [1, 0, 0], orientation: [0, 0, 0, 1]}]}",
        MoveItError,
        r"'a': world.collision_objects\[1\].pose: MOVE needs the object's new pose",
    ),
    (
        "- {id: a, primitives: [{type: sphere, dimensions: [1]}, {type: sphere, dimensions: [1]}],\n"
        "   primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]},\n"
        "                     {position: [1, 0, 0], orientation: [0, 0, 0, 1]}]}\n"
        "- {id: a/1, primitives: [{type: sphere, dimensions: [1]}], " + AT_ORIGIN + "}",
        MoveItError,
        r"cannot make the World: .*the name 'a/1' is taken",
    ),
]


@pytest.mark.parametrize("objects, kind, message", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_scenes_name_the_file_the_object_and_the_field(tmp_path, objects, kind, message):
    path = write(tmp_path, scene_of(objects), "scene0042.yaml")
    with pytest.raises(kind, match=message) as err:
        moveit.load_scene(path)
    assert str(err.value).startswith(f"{path}: ")
    assert isinstance(err.value, ConfigError) and isinstance(err.value, ValueError)


def test_malformed_files(tmp_path):
    with pytest.raises(MoveItError, match=r"scene.yaml: not valid YAML at line 3, column 3"):
        moveit.load_scene(write(tmp_path, "world:\n  collision_objects: [\n  - id: a\n"))
    with pytest.raises(
        MoveItError, match=r"list.yaml: expected a mapping of keys at the top of the planning scene"
    ):
        moveit.load_scene(write(tmp_path, "- 1\n- 2\n", "list.yaml"))
    with pytest.raises(MoveItError, match=r"nothing.yaml: cannot read the planning scene"):
        moveit.load_scene(tmp_path / "nothing.yaml")
    with pytest.raises(MoveItError, match=r"world.collision_objects: expected a list, got a mapping"):
        moveit.load_scene({"world": {"collision_objects": {"id": "a"}}})
    with pytest.raises(MoveItError, match=r"world.octomap: an octomap"):
        moveit.load_scene({"world": {"octomap": {"octomap": {"data": [1, 2, 3]}}}})
    doubled = {
        "fixed_frame_transforms": [
            {"child_frame_id": "t", "transform": {"translation": [0, 0, 0], "rotation": [0, 0, 0, 1]}},
            {"child_frame_id": "t", "transform": {"translation": [1, 0, 0], "rotation": [0, 0, 0, 1]}},
        ]
    }
    with pytest.raises(
        MoveItError, match=r"fixed_frame_transforms\[0\].child_frame_id: the frame 't' is defined"
    ):
        moveit.load_scene(doubled)


def test_empty_scene_is_an_empty_world():
    scene = moveit.read_scene("name: empty\nworld: {collision_objects: []}\n")
    assert len(scene.world) == 0 and scene.name == "empty" and scene.source == "<planning scene text>"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert repr(scene).startswith("PlanningScene('empty', 0 objects")


# --- fuzzing: every mutation of a valid file loads or raises the library's error ----------------------------------

WEIRD = [None, "x", "", [], {}, [1, 2], {"x": 1}, float("nan"), float("inf"), -1.0, 0.0, 1e308, True, 10**400]


def _paths(doc, prefix=()):
    """Every (path, value) below ``doc`` (dicts by key, lists by index)."""
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for key, value in items:
        yield prefix + (key,)
        yield from _paths(value, prefix + (key,))


def _mutated(doc, path, replacement):
    import copy

    doc = copy.deepcopy(doc)
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    if replacement == "<delete>":
        del parent[path[-1]]
    else:
        parent[path[-1]] = replacement
    return doc


VALID_SCENE = moveit.scene_dict(_every_kind(), style="ros")
VALID_SCENE["world"]["collision_objects"][0]["pose"] = {"position": [0, 0, 0.1], "orientation": [0, 0, 0, 1]}
VALID_SCENE["fixed_frame_transforms"].append(
    {
        "header": {"frame_id": "world"},
        "child_frame_id": "t",
        "transform": {"translation": [0, 0, 1], "rotation": [0, 0, 0, 1]},
    }
)
SCENE_PATHS = list(_paths(VALID_SCENE))


@settings(derandomize=True, max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    mutations=st.lists(
        st.tuples(st.sampled_from(SCENE_PATHS), st.sampled_from([*WEIRD, "<delete>"])), min_size=1, max_size=3
    )
)
def test_fuzzed_scenes_load_or_raise_the_library_error(mutations):
    doc = VALID_SCENE
    for path, replacement in mutations:
        try:
            doc = _mutated(doc, path, replacement)
        except (KeyError, IndexError, TypeError):  # an earlier mutation removed the path
            continue
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a mesh made open is replaced by its hull, with a warning
        try:
            world = moveit.load_scene(doc)
        except RmpTreeError:
            return
    for o in world:
        assert np.isfinite(o.position).all() and np.isfinite(o.rotation).all()


def _valid_request() -> dict:
    import yaml

    pose_goal = {
        "position_constraints": [
            {
                "link_name": "panda_hand",
                "header": {"frame_id": "world"},
                "target_point_offset": {"x": 0, "y": 0, "z": 0.1},
                "constraint_region": {
                    "primitive_poses": [{"position": [0.5, 0, 0.4], "orientation": [0, 0, 0, 1]}]
                },
            }
        ],
        "orientation_constraints": [
            {"link_name": "panda_hand", "header": {"frame_id": "panda_link0"}, "orientation": [1, 0, 0, 0]}
        ],
    }
    doc = yaml.safe_load(request_text())
    doc["goal_constraints"][0].update(pose_goal)
    return doc


VALID_REQUEST = _valid_request()
REQUEST_PATHS = list(_paths(VALID_REQUEST))


@settings(derandomize=True, max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    mutations=st.lists(
        st.tuples(st.sampled_from(REQUEST_PATHS), st.sampled_from([*WEIRD, "<delete>"])),
        min_size=1,
        max_size=3,
    )
)
def test_fuzzed_requests_load_or_raise_the_library_error(panda, mutations):
    doc = VALID_REQUEST
    for path, replacement in mutations:
        try:
            doc = _mutated(doc, path, replacement)
        except (KeyError, IndexError, TypeError):
            continue
    try:
        request = moveit.load_request(doc, panda)
    except RmpTreeError:
        return
    assert request.start.shape == (7,) and np.isfinite(request.start).all()
    for value in (request.goal, request.goal_pose, request.goal_position):
        assert value is None or np.isfinite(value).all()
