"""rmptree.record.world: obstacles drawn and followed, the spheres coloured by clearance, the avoidance forces as
arrows, and the weights of leaves on a node of varying dimension; all read back from the recording."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rmptree as rt
from rmptree._tiny import tiny_robot
from rmptree.record import Recorder, RecorderError, clearance_colors
from rmptree.world import Box, Capsule, Cylinder, Mesh, Plane, Sphere

RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
DT = 1 / 60
STEPS, EVERY = 30, 3
FRAMES = list(range(0, STEPS + 1, EVERY))  # 0, 3, ..., 30


def chunks(path: Path, entity: str):
    from rerun.chunk import RrdReader

    return [c for c in RrdReader(path).store().stream() if c.entity_path == entity]


def rows(path: Path, entity: str, column: str, *, static: bool = False) -> dict[int, list]:
    """{step: value} of one component column of an entity (the temporal rows, or the static ones at -1)."""
    out = {}
    for chunk in chunks(path, entity):
        if chunk.is_static != static:
            continue
        batch = chunk.to_record_batch()
        if column not in batch.schema.names:
            continue
        steps = [-1] * batch.num_rows if static else batch.column("step").to_pylist()
        for step, value in zip(steps, batch.column(column).to_pylist()):
            if value is not None:
                out[step] = value
    return dict(sorted(out.items()))


def ball_path(t: float):
    return np.array([0.35, -0.6 + 1.5 * t, 0.5]), np.array([0.0, 1.5, 0.0])


def panda_scene():
    """A Panda reaching past a table, a ball flying through (1.5 m/s), an ObstacleDistances node added by hand."""
    robot = rt.robots.load("panda")
    ee = robot.frame_pose(robot.ee_frame, robot.q0)[:3, 3]
    tree = rt.presets.reach(
        robot, ee + np.array([0.1, 0.2, -0.05]), limits=False
    )  # the motion the frames expect
    world = rt.World(
        [
            Box([0.35, 0.0, 0.22], [0.2, 0.3, 0.2], name="table"),
            Sphere(ball_path(0.0)[0], 0.06, name="ball", trajectory=ball_path),
        ]
    )
    node = tree.root.add(rt.maps.ObstacleDistances(robot, world, influence=0.3), "obstacles")
    node.add(rt.leaves.CollisionAvoidance(), name="avoid")
    return robot, tree, world, node


@pytest.fixture(scope="module")
def panda_run(tmp_path_factory):
    robot, tree, world, node = panda_scene()
    path = tmp_path_factory.mktemp("world") / "panda.rrd"
    with Recorder(path, every=EVERY) as rec:
        log = rec.world_logger(world, tree)

        def on_step(k, t, q, qd, result):
            log(k, t, q, qd, result)
            world.update(t + DT)  # the world the next step resolves in

        traj = rt.rollout(tree, robot.q0, dt=DT, steps=STEPS, on_step=on_step, limits=None)
    return path, robot, tree, world, node, traj


def test_obstacles_are_drawn_and_the_moving_one_follows_its_trajectory(panda_run):
    path, robot, tree, world, node, traj = panda_run
    (half,) = rows(path, "/world/table", "Boxes3D:half_sizes")[0]
    assert np.allclose(half, [0.1, 0.15, 0.1])
    assert rows(path, "/world/table", "Boxes3D:labels")[0] == ["table"]
    assert rows(path, "/world/ball", "Ellipsoids3D:half_sizes")[0] == [pytest.approx([0.06] * 3)]
    # the table is placed once; the ball at every recorded step, where its trajectory had it
    table = rows(path, "/world/table", "Transform3D:translation")
    assert list(table) == [0] and np.allclose(table[0], [0.35, 0.0, 0.22])
    ball = rows(path, "/world/ball", "Transform3D:translation")
    assert list(ball) == FRAMES
    for step, p in ball.items():
        assert np.allclose(p, ball_path(traj.t[step])[0], atol=1e-6), step
    assert len({tuple(np.ravel(p)) for p in ball.values()}) == len(
        FRAMES
    )  # it moved between every two frames


def test_spheres_are_coloured_by_their_clearance(panda_run):
    path, robot, tree, world, node, traj = panda_run
    colors = rows(path, "/world/robot/spheres", "Ellipsoids3D:colors")
    assert list(colors) == FRAMES
    assert "Ellipsoids3D:colors" not in static_columns(path, "/world/robot/spheres")  # or it would hide them
    spheres = rt.maps.LinkSpheres(robot)
    for step in (0, 21):  # the arm just above the table; the ball passing by it
        centres = spheres(traj.q[step]).reshape(-1, 3)
        ball = Sphere(ball_path(traj.t[step])[0], 0.06)
        gaps = [o.signed_distance(centres)[0] - spheres.radii for o in (world["table"], ball)]
        clearance = np.minimum(np.minimum(*gaps), 0.15)
        expected = clearance_colors(clearance).astype(np.uint32)
        packed = (expected[:, 0] << 24) | (expected[:, 1] << 16) | (expected[:, 2] << 8) | expected[:, 3]
        assert colors[step] == packed.tolist(), step
        near, far = np.argmin(clearance), np.argmax(clearance)
        assert clearance[near] < 0.1 and clearance[far] >= 0.15  # a sphere above the table, one far off
        assert colors[step][near] != colors[step][far]
    assert clearance_colors([0.0, 0.075, 0.15, 1.0]).tolist() == [
        [220, 40, 40, 255],  # red: touching
        [255, 150, 20, 255],  # orange: halfway
        [50, 185, 70, 255],  # green: from the scale on
        [50, 185, 70, 255],
    ]


def static_columns(path: Path, entity: str) -> set[str]:
    return {n for c in chunks(path, entity) if c.is_static for n in c.to_record_batch().schema.names}


def test_clearance_from_the_tree_equals_the_world_query(panda_run, tmp_path):
    """With the step's result the clearance comes from the ObstacleDistances node's distances; without it
    the world is asked: the same numbers."""
    path, robot, tree, world, node, traj = panda_run
    step = 21
    world.update(traj.t[step])
    q, qd = traj.q[step], traj.qd[step]
    result = tree.resolve(q, qd)
    with Recorder(tmp_path / "again.rrd") as rec:
        rec.log_tree(tree)
        rec.log_world(world)
        rec.log_robot(robot, sphere_color=None)
        from_tree = rec.log_clearance(robot, q, qd, result=result)
        from_world = rec.log_clearance(robot, q, qd)
        assert rec._covering and next(iter(rec._covering.values()))  # the tree's node was used
    np.testing.assert_allclose(from_tree, from_world, atol=1e-12)
    assert from_tree.min() < 0.1 and from_tree.max() == 0.15


def test_pushing_pairs_are_arrows_along_the_obstacle_normal(panda_run):
    path, robot, tree, world, node, traj = panda_run
    origins = rows(path, "/tree/root/obstacles/avoid/force", "Arrows3D:origins")
    vectors = rows(path, "/tree/root/obstacles/avoid/force", "Arrows3D:vectors")
    assert list(origins) == FRAMES and all(len(v) > 0 for v in origins.values())
    step = FRAMES[-3]  # the ball is among the arm by then
    world.update(traj.t[step])
    result = tree.resolve(traj.q[step], traj.qd[step])  # the step again, to know its pairs and forces
    i, o = node.map.pairs
    (term,) = [t for t in result.leaf_terms(root=False) if t.path == "root/obstacles/avoid"]
    push = term.force > 1e-3
    assert (o[push] == 1).any() and (o[push] == 0).any()  # both the table and the ball push
    centres = rt.maps.LinkSpheres(robot)(traj.q[step]).reshape(-1, 3)[i[push]]
    normals = np.array([world[int(k)].signed_distance(c)[1][0] for k, c in zip(o[push], centres)])
    expected = normals * (0.02 * np.log1p(term.force[push]))[:, None]
    assert np.allclose(origins[step], centres, atol=1e-6)
    assert np.allclose(vectors[step], expected, atol=1e-6)


def test_the_avoidance_leaf_has_a_weight_at_every_step(panda_run):
    path, robot, tree, world, node, traj = panda_run
    weights = rows(path, "/tree/root/obstacles/avoid/weight", "Scalars:scalars")
    assert list(weights) == FRAMES
    step = FRAMES[4]
    world.update(traj.t[step])
    terms = {t.path: t for t in tree.resolve(traj.q[step], traj.qd[step]).leaf_terms(root=False)}
    assert weights[step][0] == pytest.approx(terms["root/obstacles/avoid"].weight, rel=1e-6)
    target = rows(path, "/tree/root/ee/target/target/weight", "Scalars:scalars")
    assert target[step][0] == pytest.approx(terms["root/ee/target/target"].weight, rel=1e-6)
    assert len(set(w[0] for w in weights.values())) > 1  # it changes as the ball comes


@pytest.mark.parametrize("declared", [True, False])
def test_weights_of_a_node_whose_dimension_varies(tmp_path, declared):
    """No pair at first (a 0 x 0 metric), then pairs coming and going: the weight is 0, then the largest
    diagonal entry; known from the tree (log_tree) or found when the size changes."""
    robot = tiny_robot()
    world = rt.World([Sphere([5.0, 0.0, 0.0], 0.05, name="ball")])
    tree = rt.Tree(robot.dof)
    node = tree.root.add(rt.maps.ObstacleDistances(robot, world, influence=0.3), "obstacles")
    node.add(rt.leaves.CollisionAvoidance(), name="avoid")
    tree.root.add(rt.leaves.Damper(w=0.1), name="damper")
    centres = rt.maps.LinkSpheres(robot)(robot.q0).reshape(-1, 3)
    places = [[5.0, 0.0, 0.0], centres[2] + [0.0, 0.12, 0.0], centres[1] + [0.0, 0.0, 0.15], [5.0, 0, 0]]
    q, qd = robot.q0, np.zeros(robot.dof)
    expected, sizes = [], []
    path = tmp_path / "varying.rrd"
    with Recorder(path) as rec:
        if declared:
            rec.log_tree(tree)
        for k, place in enumerate(places):
            world["ball"].position = place
            result = tree.resolve(q, qd)
            rec.log_step(k, 0.1 * k, q, qd, result)
            (term,) = [t for t in result.leaf_terms(root=False) if t.path == "root/obstacles/avoid"]
            expected.append(term.weight)
            sizes.append(term.metric.shape[0])
    assert sizes[0] == 0 and sizes[-1] == 0 and len(set(sizes)) >= 3
    got = rows(path, "/tree/root/obstacles/avoid/weight", "Scalars:scalars")
    assert list(got) == [0, 1, 2, 3]
    assert [v[0] for v in got.values()] == pytest.approx(expected, rel=1e-6) and expected[0] == 0.0
    damper = rows(path, "/tree/root/damper/weight", "Scalars:scalars")
    assert [v[0] for v in damper.values()] == pytest.approx([0.1] * 4)


def every_kind_world() -> rt.World:
    import trimesh

    return rt.World(
        [
            Box([0.5, 0.0, 0.1], [0.2, 0.2, 0.2], name="box"),
            Sphere([0.0, 0.5, 0.3], 0.1, name="ball"),
            Capsule([0.3, -0.4, 0.0], [0.3, -0.4, 0.4], 0.05, name="post"),
            Cylinder([-0.4, 0.0, 0.2], 0.08, 0.3, name="can"),
            Plane([0.0, 0.0, -0.02], [0.0, 0.0, 1.0], name="floor"),
            Mesh(trimesh.creation.icosphere(subdivisions=1, radius=0.07), name="rock"),
        ]
    )


def test_every_kind_of_obstacle_has_a_shape(tmp_path):
    world = every_kind_world()
    path = tmp_path / "kinds.rrd"
    with Recorder(path) as rec:
        rec.log_world(world)
    for name, column in (
        ("box", "Boxes3D:half_sizes"),
        ("ball", "Ellipsoids3D:half_sizes"),
        ("post", "Capsules3D:lengths"),
        ("can", "Cylinders3D:radii"),
        ("floor", "Boxes3D:half_sizes"),
        ("rock", "Mesh3D:vertex_positions"),
    ):
        assert rows(path, f"/world/{name}", column), name
        assert rows(path, f"/world/{name}", "Transform3D:translation"), name
    assert rows(path, "/world/post", "Capsules3D:lengths")[0] == [pytest.approx(0.4)]
    # the capsule starts at −L on its own axis: from a to b once placed
    assert rows(path, "/world/post", "Capsules3D:translations")[0] == [pytest.approx([0.0, 0.0, -0.2])]
    assert rows(path, "/world/rock", "Points3D:labels")[0] == ["rock"]  # Mesh3D has no label of its own
    alpha = rows(path, "/world/box", "Boxes3D:colors")[0][0] & 0xFF
    assert 0 < alpha < 255  # translucent


def test_a_kind_of_the_users_is_drawn_as_its_collision_mesh(tmp_path):
    import trimesh

    class Slab(rt.world.Obstacle):  # a kind of the user's, with a mesh for its solid
        kind = "slab"
        bounding_radius = 0.2

        def parameters(self):
            return {"position": self._p, "rotation": self._R}

        @classmethod
        def distance(cls, x, params):
            return Box.distance(x, {**params, "half": np.array([0.1, 0.05, 0.025])})

        def describe(self):
            return []

        def collision_mesh(self):
            return trimesh.creation.box([0.2, 0.1, 0.05])

    world = rt.World([Slab([0.5, 0.0, 0.1], name="slab")])
    path = tmp_path / "slab.rrd"
    with Recorder(path) as rec:
        rec.log_world(world)
    vertices = rows(path, "/world/slab", "Mesh3D:vertex_positions")[0]
    assert np.allclose(np.ptp(np.array(vertices), axis=0), [0.2, 0.1, 0.05])
    Slab.collision_mesh = lambda self: None
    with pytest.raises(RecorderError, match="'slab' is a Slab"), Recorder(tmp_path / "no.rrd") as rec:
        rec.log_world(rt.World([Slab([0.5, 0.0, 0.1], name="slab")]))


def test_added_removed_moved_and_resized_obstacles(tmp_path):
    world = rt.World(
        [Box([0.5, 0.0, 0.1], [0.2, 0.2, 0.2], name="box"), Sphere([0, 0.5, 0.3], 0.1, name="ball")]
    )
    path = tmp_path / "changes.rrd"
    with Recorder(path) as rec:
        rec.log_world(world)
        for k in range(6):
            rec.set_time(k, 0.1 * k)
            if k == 2:
                world.add(Capsule([0.3, -0.4, 0.0], [0.3, -0.4, 0.4], 0.05, name="post"))
                world["ball"].position = [0.0, 0.6, 0.3]
            if k == 3:
                world.remove("box")
                world["ball"].radius = 0.2
            if k == 4:
                world.set_positions([[0.0, 0.7, 0.3], [0.3, -0.5, 0.2]])
            assert rec.log_world_state() == {2: 1, 4: 2}.get(k, 0), k
    assert list(rows(path, "/world/post", "Capsules3D:lengths")) == [2]
    assert list(rows(path, "/world/box", "Clear:is_recursive")) == [3]  # gone from step 3 on
    assert list(rows(path, "/world/box", "Transform3D:translation")) == [0]
    ball = rows(path, "/world/ball", "Transform3D:translation")
    assert list(ball) == [0, 2, 4] and np.allclose(ball[4], [0.0, 0.7, 0.3])
    sizes = rows(path, "/world/ball", "Ellipsoids3D:half_sizes")
    assert list(sizes) == [0, 3] and sizes[3] == [pytest.approx([0.2] * 3)]
    assert list(rows(path, "/world/post", "Transform3D:translation")) == [2, 4]


def test_clearance_warns_when_the_spheres_have_a_fixed_colour(tmp_path):
    robot = tiny_robot()
    world = rt.World([Sphere([5.0, 0.0, 0.0], 0.05)])
    with Recorder(tmp_path / "fixed.rrd") as rec:
        rec.log_world(world)
        rec.log_robot(robot)  # the default: a fixed (static) sphere colour
        with pytest.warns(UserWarning, match="sphere_color=None"):
            clearance = rec.log_clearance(robot, robot.q0)
    assert clearance.shape == (len(robot.spheres),) and np.all(clearance == 0.15)  # all far: the scale


def test_an_obstacle_named_robot_does_not_move_the_robot(tmp_path):
    robot = tiny_robot()
    world = rt.World([Sphere([5.0, 0.0, 0.0], 0.05, name="robot")])
    path = tmp_path / "named.rrd"
    with Recorder(path) as rec:
        rec.log_robot(robot)
        rec.log_world(world)
    assert rows(path, "/world/obstacle_robot", "Ellipsoids3D:half_sizes")
    assert not rows(path, "/world/robot", "Transform3D:translation")


def test_arrow_normals_of_every_kind_of_obstacle_as_it_was_at_the_step(tmp_path):
    """The normals are evaluated when the rows are sent, on each obstacle as it was at its step (batched by
    kind): equal to the obstacle's own normal at the sphere's centre, also for one that moved since."""
    robot = tiny_robot()
    world = every_kind_world()
    tree = rt.Tree(robot.dof)
    node = tree.root.add(rt.maps.ObstacleDistances(robot, world, influence=50.0), "obstacles")
    node.add(rt.leaves.CollisionAvoidance(alpha=1.0), name="avoid")
    spheres = rt.maps.LinkSpheres(robot)
    qs = [robot.q0, robot.q0 + 0.3, robot.q0 - 0.2]
    expected = []
    path = tmp_path / "normals.rrd"
    with Recorder(path) as rec:
        rec.log_tree(tree)
        for k, q in enumerate(qs):
            qd = np.zeros(robot.dof)
            result = tree.resolve(q, qd)
            rec.log_step(k, 0.1 * k, q, qd, result)
            assert rec.log_avoidance(result) > 0
            i, o = node.map.pairs
            (term,) = [t for t in result.leaf_terms(root=False) if t.path == "root/obstacles/avoid"]
            push = term.force > 1e-3
            assert set(o[push]) == set(range(len(world))), k  # every kind pushes
            centres = spheres(q).reshape(-1, 3)[i[push]]
            n = np.array([world[int(j)].signed_distance(c)[1][0] for j, c in zip(o[push], centres)])
            expected.append((centres, n * (0.02 * np.log1p(term.force[push]))[:, None]))
            world["ball"].position = world["ball"].position + [0.05, 0.0, 0.02]  # moved after the step
            world["box"].rotation = (
                np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]) @ world["box"].rotation
            )
    origins = rows(path, "/tree/root/obstacles/avoid/force", "Arrows3D:origins")
    vectors = rows(path, "/tree/root/obstacles/avoid/force", "Arrows3D:vectors")
    for k, (centres, v) in enumerate(expected):
        assert np.allclose(origins[k], centres, atol=1e-6), k
        assert np.allclose(vectors[k], v, atol=1e-6), k


def test_world_logger_takes_the_world_of_a_reach_tree(tmp_path):
    robot = tiny_robot()
    centres = rt.maps.LinkSpheres(robot)(robot.q0).reshape(-1, 3)
    world = rt.World([Sphere(centres[3] + [0.0, 0.1, 0.0], 0.05, name="ball")])
    tree = rt.presets.reach(robot, world=world)
    path = tmp_path / "reach.rrd"
    with Recorder(path, every=2) as rec:
        rt.rollout(tree, robot.q0, dt=0.01, steps=6, on_step=rec.world_logger(tree=tree))
        with pytest.raises(RecorderError, match="needs a world"):
            rec.world_logger(tree=rt.Tree(robot.dof))
    assert rows(path, "/world/ball", "Ellipsoids3D:half_sizes")
    assert list(rows(path, "/world/robot/spheres", "Ellipsoids3D:colors")) == [0, 2, 4, 6]
    assert list(rows(path, "/tree/root/obstacles/obstacles/weight", "Scalars:scalars")) == [0, 2, 4, 6]
    arrows = rows(path, "/tree/root/obstacles/obstacles/force", "Arrows3D:origins")
    assert list(arrows) == [0, 2, 4, 6] and len(arrows[0]) > 0
    if RERUN:
        done = subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
