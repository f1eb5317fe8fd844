"""rmptree.record: recordings are readable, complete after errors, deterministic on request, and lazy."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rmptree as rt
from rmptree import record
from rmptree.record import Recorder, RecorderError, geometry
from rmptree.record import columns as buffers

RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")


def small_tree() -> rt.Tree:
    tree = rt.Tree(dim=2)
    tree.root.add(rt.maps.Affine(np.eye(2), -np.array([1.0, 0.5]))).add(rt.leaves.GoalAttractor())
    tree.root.add(rt.maps.Distance([0.5, 0.0], 0.2)).add(rt.leaves.CollisionAvoidance())
    tree.root.add(rt.leaves.Damper(w=0.1))
    return tree


def read(path: Path) -> dict[str, dict]:
    """Entity path → {"rows": total rows, "steps": sorted step values, "static": any static chunk}."""
    from rerun.chunk import RrdReader

    out: dict[str, dict] = {}
    for chunk in RrdReader(path).store().stream():  # store() needs the footer that close() writes
        entry = out.setdefault(chunk.entity_path, {"rows": 0, "steps": [], "static": False})
        entry["rows"] += chunk.num_rows
        entry["static"] |= chunk.is_static
        if "step" in chunk.timeline_names:
            entry["steps"] += chunk.to_record_batch().column("step").to_pylist()
    for entry in out.values():
        entry["steps"].sort()
    return out


def test_recorder_writes_a_readable_rrd(tmp_path):
    tree = small_tree()
    path = tmp_path / "sub" / "run.rrd"
    with Recorder(path, recording_id="t") as rec:
        rec.log_tree(tree)
        traj = rt.rollout(tree, [0.0, 0.0], dt=0.01, steps=20, on_step=rec.log_step)
    assert path.is_file() and rec.closed and rec.steps_logged == len(traj)
    data = read(path)
    assert data["/tree"]["static"]
    assert data["/state/q"]["steps"] == list(range(21))
    assert data["/state/qd"]["steps"] == list(range(21))
    for leaf_path in tree.leaves():
        assert data[f"/tree/{leaf_path}/weight"]["steps"] == list(range(21)), leaf_path
    if RERUN:
        assert subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True).returncode == 0


def test_every_skips_steps_but_keeps_the_last(tmp_path):
    path = tmp_path / "every.rrd"
    with Recorder(path, every=3) as rec:
        rt.rollout(small_tree(), [0.0, 0.0], dt=0.01, steps=10, on_step=rec.log_step)
    assert read(path)["/state/q"]["steps"] == [0, 3, 6, 9, 10]


def test_step_logger_draws_on_recorded_steps_only(tmp_path):
    drawn = []
    path = tmp_path / "draw.rrd"
    with Recorder(path, every=4) as rec:

        def draw(k, t, q, qd, result):
            drawn.append(k)
            rec.points("world/point", q)
            rec.trail("world/path", q)
            rec.log_leaf_geometry(result)

        rt.rollout(small_tree(), [0.0, 0.0], dt=0.01, steps=9, on_step=rec.step_logger(draw))
    assert drawn == [0, 4, 8, 9]
    data = read(path)
    assert data["/world/path"]["steps"] == [0, 4, 8, 9]
    assert data["/tree/root/Distance/CollisionAvoidance/metric"]["rows"] == 4
    assert data["/tree/root/Damper/force"]["rows"] == 4


def test_a_run_that_raises_keeps_what_was_logged(tmp_path):
    path = tmp_path / "crash.rrd"
    tree = small_tree()

    def on_step(k, t, q, qd, result):
        rec.log_step(k, t, q, qd, result)
        rec.scalar("plots/k", k)
        if k == 7:
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"), Recorder(path) as rec:
        rt.rollout(tree, [0.0, 0.0], dt=0.01, steps=50, on_step=on_step)
    data = read(path)
    assert data["/state/q"]["steps"] == list(range(8))
    assert data["/plots/k"]["rows"] == 8
    assert data["/tree/root/Damper/weight"]["steps"] == list(range(8))


def test_scalars_beyond_one_batch_are_all_sent(tmp_path):
    path = tmp_path / "many.rrd"
    n = 2 * buffers.SCALAR_BATCH + 5
    with Recorder(path) as rec:
        for k in range(n):
            rec.set_time(k, 0.001 * k)
            rec.scalars({"a": k, "b": -k}, prefix="plots")
    data = read(path)
    assert data["/plots/a"]["steps"] == list(range(n)) and data["/plots/b"]["rows"] == n


@pytest.mark.skipif(RERUN is None, reason="the rerun CLI is not installed")
def test_deterministic_recordings_compare_equal(tmp_path):
    paths = []
    for name in ("a.rrd", "b.rrd"):
        tree = small_tree()
        with Recorder(tmp_path / name, deterministic=True, every=2) as rec:
            rec.log_tree(tree)
            rt.rollout(tree, [0.0, 0.0], dt=0.01, steps=15, on_step=rec.log_step)
        paths.append(str(tmp_path / name))
    done = subprocess.run([RERUN, "rrd", "compare", *paths], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_layout_is_saved_with_the_recording(tmp_path):
    from rerun.chunk import RrdReader

    path = tmp_path / "layout.rrd"
    with Recorder(path) as rec:
        rec.log_tree(small_tree())
        rec.send_layout(["plots/a"], eye=((0, -4, 9), (0, 0, 0)))
        rec.set_time(0, 0.0)
        rec.scalar("plots/a", 1.0)
    reader = RrdReader(path)
    assert reader.blueprints() and reader.recordings()
    assert read(path)["/plots/a"]["rows"] == 1


def test_closed_recorder_refuses_to_log(tmp_path):
    rec = Recorder(tmp_path / "c.rrd")
    rec.close()
    rec.close()  # twice is fine
    with pytest.raises(RecorderError, match="closed"):
        rec.scalar("x", 1.0)
    assert "closed" in repr(rec)


def test_bad_arguments(tmp_path):
    with pytest.raises(rt.errors.ParameterError):
        Recorder(tmp_path / "unused.rrd", every=0)
    tree = rt.Tree(dim=4)
    tree.root.add(rt.leaves.Damper())
    result = tree.resolve(np.zeros(4), np.ones(4))
    with Recorder(tmp_path / "d.rrd") as rec, pytest.raises(RecorderError, match="dimension 4"):
        rec.log_leaf_geometry(result)


def test_ellipse_axes_follow_the_metric():
    c = np.array([1.0, -1.0])
    pts = record.ellipse_points(c, np.diag([9.0, 0.0]), scale=0.5)
    assert np.allclose(np.abs(pts - c).max(axis=0), [0.5 * np.log(10.0), 0.0])  # rank 1: a segment along x
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    pts = record.ellipse_points(c, rot @ np.diag([9.0, 0.0]) @ rot.T, scale=0.5)
    assert np.allclose(np.abs(pts - c).max(axis=0), [0.0, 0.5 * np.log(10.0)])


def test_quaternion_of_random_rotations():
    rng = np.random.default_rng(0)
    for _ in range(50):
        R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        R *= np.sign(np.linalg.det(R))
        x, y, z, w = geometry.quaternion_xyzw(R)
        back = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        assert np.allclose(back, R, atol=1e-12)


def test_lift3_puts_planar_points_in_z0():
    assert np.array_equal(record.lift3([1.0, 2.0]), [[1.0, 2.0, 0.0]])
    with pytest.raises(rt.errors.ShapeError):
        record.lift3(np.zeros((3, 4)))


def test_default_log_dir_is_the_checkouts_logs():
    folder = record.default_log_dir()
    assert folder.is_dir()
    checkout = Path(rt.__file__).resolve().parents[1]
    if (checkout / "pyproject.toml").is_file():
        assert folder == checkout / "logs"


def test_import_rmptree_does_not_import_rerun():
    code = "import sys, rmptree, rmptree.record, rmptree.cli; print('rerun' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


# --- robots -------------------------------------------------------------------------------------------------


def columns(path: Path, entity: str, *names: str) -> dict[str, list]:
    """The temporal rows of one entity: {"step": [...], name: [...]} sorted by step."""
    from rerun.chunk import RrdReader

    rows: dict[str, list] = {"step": [], **{n: [] for n in names}}
    for chunk in RrdReader(path).store().stream():
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        rows["step"] += batch.column("step").to_pylist()
        for n in names:
            rows[n] += batch.column(n).to_pylist()
    order = np.argsort(rows["step"], kind="stable")
    return {k: [v[i] for i in order] for k, v in rows.items()}


def static_rows(path: Path, entity: str) -> list:
    """The static record batches of one entity."""
    from rerun.chunk import RrdReader

    return [
        c.to_record_batch()
        for c in RrdReader(path).store().stream()
        if c.entity_path == entity and c.is_static
    ]


def arm_tree(robot, target) -> rt.Tree:
    tree = rt.Tree(dim=robot.dof)
    ee = tree.root.add(rt.maps.FramePosition(robot), name="ee")
    ee.add(rt.maps.Affine(np.eye(3), -np.asarray(target)), name="goal").add(rt.leaves.GoalAttractor(gain=5.0))
    tree.root.add(rt.maps.FrameAxis(robot, axis="x"), name="axis").add(rt.leaves.AxisTarget([0.0, 1.0, 0.0]))
    tree.root.add(rt.leaves.Damper(w=0.1, eta=2.0))
    return tree


def record_arm(path: Path, robot, steps: int = 20, every: int = 3) -> tuple[rt.Tree, rt.Trajectory, Recorder]:
    tree = arm_tree(robot, [0.4, 0.6, 0.0])
    with Recorder(path, every=every) as rec:
        rec.log_tree(tree)
        rec.log_robot(robot)
        rec.log_target([0.4, 0.6, 0.0], np.eye(3))

        def draw(k, t, q, qd, result):
            rec.log_robot_state(robot, q, qd)
            assert rec.log_task_geometry(result) == 2  # the goal at the tip, the axis at its tip

        traj = rt.rollout(tree, robot.q0, dt=0.01, steps=steps, on_step=rec.step_logger(draw))
    return tree, traj, rec


def test_robot_recording_has_links_meshes_spheres_and_leaves(tmp_path, monkeypatch):
    monkeypatch.setattr(buffers, "BLOCK_BATCH", 3)  # rows are sent in several batches, mid-run and at close
    robot = rt.robots.load("planar3")
    path = tmp_path / "arm.rrd"
    tree, traj, rec = record_arm(path, robot)
    frames = list(range(0, 21, 3)) + [20]  # every 3rd step, and the last at close
    assert rec.steps_logged == len(frames)
    data = read(path)
    for link in ("base_link", "link1", "link2", "link3"):
        assert data[f"/world/robot/{link}"]["steps"] == frames, link  # one transform per recorded step
        (mesh,) = static_rows(path, f"/world/robot/{link}/visual")
        vertices = mesh.column("Mesh3D:vertex_positions").to_pylist()[0]
        triangles = mesh.column("Mesh3D:triangle_indices").to_pylist()[0]
        assert len(vertices) > 8 and len(triangles) >= 12
        assert len(mesh.column("Mesh3D:vertex_colors").to_pylist()[0]) == len(vertices)
    assert data["/world/robot/ee"]["steps"] == frames  # the end-effector frame, drawn with axes
    spheres = columns(path, "/world/robot/spheres", "Ellipsoids3D:centers")
    assert spheres["step"] == frames
    assert all(len(c) == len(robot.spheres) for c in spheres["Ellipsoids3D:centers"])
    for leaf in ("root/ee/goal/GoalAttractor", "root/axis/AxisTarget"):
        for part in ("force", "metric", "weight"):
            assert data[f"/tree/{leaf}/{part}"]["steps"] == frames, (leaf, part)
    assert data["/robot/limits/margin"]["steps"] == frames and data["/robot/limits/active"]["steps"] == frames
    assert "/world/target" in data and "/world/target/axes" in data
    if RERUN:
        done = subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr


def test_link_transforms_and_spheres_are_the_robots_poses(tmp_path, monkeypatch):
    """What the viewer gets (translations, quaternions, sphere centres) is pinocchio's frame placements,
    base pose included."""
    c, s = np.cos(0.7), np.sin(0.7)
    base = np.array([[c, -s, 0.0, 0.3], [s, c, 0.0, -0.2], [0.0, 0.0, 1.0, 0.5], [0.0, 0.0, 0.0, 1.0]])
    robot = rt.robots.load("planar3", base_pose=base)
    path = tmp_path / "poses.rrd"
    monkeypatch.setattr(buffers, "BLOCK_BATCH", 2)
    tree, traj, _ = record_arm(path, robot, steps=9, every=3)
    for link in ("base_link", "link2", "ee"):
        got = columns(path, f"/world/robot/{link}", "Transform3D:translation", "Transform3D:quaternion")
        for step, (p,), (quat,) in zip(
            got["step"], got["Transform3D:translation"], got["Transform3D:quaternion"]
        ):
            T = robot.frame_pose(link, traj.q[step])
            assert np.allclose(p, T[:3, 3], atol=1e-6), (link, step)
            x, y, z, w = quat
            R = np.array(
                [
                    [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
                ]
            )
            assert np.allclose(R, T[:3, :3], atol=1e-6), (link, step)
    spheres = columns(path, "/world/robot/spheres", "Ellipsoids3D:centers")
    centres = rt.maps.LinkSpheres(robot)
    for step, got in zip(spheres["step"], spheres["Ellipsoids3D:centers"]):
        assert np.allclose(np.array(got), centres(traj.q[step]).reshape(-1, 3), atol=1e-6)


def test_leaf_arrows_sit_at_the_frame_and_follow_the_force(tmp_path):
    robot = rt.robots.load("planar3")
    tree = arm_tree(robot, [0.4, 0.6, 0.0])
    q, qd = robot.q0, np.zeros(robot.dof)
    path = tmp_path / "leaf.rrd"
    with Recorder(path) as rec:
        rec.log_tree(tree)
        result = tree.resolve(q, qd)
        rec.log_step(0, 0.0, q, qd, result)
        rec.log_task_geometry(result, force_scale=0.05)
        rec.set_time(1, 0.01)
        first_order = tree.natural_gradient(q)
        rec.log_task_geometry(first_order)
    arrows = columns(path, "/tree/root/ee/goal/GoalAttractor/force", "Arrows3D:origins", "Arrows3D:vectors")
    tip = robot.frame_pose(robot.ee_frame, q)[:3, 3]
    assert np.allclose(arrows["Arrows3D:origins"][0], [tip], atol=1e-6)
    term = next(t for t in result.leaf_terms() if t.path == "root/ee/goal/GoalAttractor")
    f = term.force
    expected = f / np.linalg.norm(f) * 0.05 * np.log1p(np.linalg.norm(f))
    assert np.allclose(arrows["Arrows3D:vectors"][0], [expected], atol=1e-6)
    # a first-order result's arrow is the descent direction −∇ψ (towards the goal)
    towards = np.asarray(arrows["Arrows3D:vectors"][1][0]) @ (np.array([0.4, 0.6, 0.0]) - tip)
    assert towards > 0
    for term in result.leaf_terms():  # the weights: each leaf's largest metric eigenvalue
        got = columns(path, f"/tree/{term.path}/weight", "Scalars:scalars")["Scalars:scalars"]
        assert np.isclose(got[0][0], term.weight, rtol=1e-6), term.path
    axis = columns(path, "/tree/root/axis/AxisTarget/metric", "Ellipsoids3D:centers")
    x_axis = robot.frame_pose(robot.ee_frame, q)[:3, 0]
    assert np.allclose(axis["Ellipsoids3D:centers"][0], [tip + 0.1 * x_axis], atol=1e-6)  # the axis tip


def test_panda_meshes_resolve_package_uris_with_their_colours():
    robot = rt.robots.load("panda", spheres=False)
    meshes = record.link_meshes(robot)
    assert set(meshes) == {f"panda_link{i}" for i in range(8)} | {
        "panda_hand",
        "panda_leftfinger",
        "panda_rightfinger",
    }
    for link, mesh in meshes.items():
        assert mesh.source == "visual" and len(mesh.triangles) > 100, link
        assert mesh.vertices.shape == mesh.normals.shape and mesh.colors.shape == (len(mesh.vertices), 4)
        assert np.abs(mesh.vertices).max() < 0.3, link  # metres, in the link frame
    # the .dae materials: the white shell and the dark joints of the arm
    shades = {tuple(c) for c in np.unique(meshes["panda_link4"].colors, axis=0)}
    assert len(shades) >= 2
    assert record.link_meshes(robot) is meshes  # cached


def test_log_robot_state_needs_log_robot(tmp_path):
    robot = rt.robots.load("planar3")
    with Recorder(tmp_path / "x.rrd") as rec, pytest.raises(RecorderError, match="log_robot"):
        rec.log_robot_state(robot, robot.q0)


def test_batched_quaternions_match_the_scalar_ones():
    rng = np.random.default_rng(1)
    Rs = []
    for _ in range(200):
        R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        Rs.append(R * np.sign(np.linalg.det(R)))
    for axis in np.eye(3)[[0, 1, 2]].tolist() + [[1, -1, 0], [1, 1, 1]]:  # rotations by π: w = 0
        a = np.asarray(axis) / np.linalg.norm(axis)
        Rs.append(2 * np.outer(a, a) - np.eye(3))
    Rs.append(np.eye(3))
    batched = geometry.quaternions_xyzw(np.array(Rs))
    for R, q in zip(Rs, batched):
        ref = geometry.quaternion_xyzw(R)
        assert np.allclose(q, ref, atol=1e-12) or np.allclose(q, -ref, atol=1e-12)


def test_display_every_aims_at_30_frames_a_second():
    assert record.display_every(0.01) == 3
    assert record.display_every(1 / 240) == 8
    assert record.display_every(0.1) == 1
    with pytest.raises(rt.errors.ParameterError):
        record.display_every(0.0)


# --- the command line -------------------------------------------------------------------------------------


def test_replay_prints_the_viewer_command(tmp_path, capsys):
    from rmptree import cli

    path = tmp_path / "run.rrd"
    with Recorder(path) as rec:
        rec.log_tree(small_tree())
    assert cli.main(["replay", "--print", str(path)]) == 0
    command = capsys.readouterr().out.strip()
    assert "rerun" in command and command.endswith(str(path))
    assert cli.main(["replay", "--print", str(tmp_path / "missing.rrd")]) == 2
    assert "no such recording" in capsys.readouterr().err


def test_leaves_below_distances_and_spheres_are_pulled_back_to_the_point(tmp_path):
    """A leaf on a distance below a frame's position, or below one sphere of LinkSpheres, is drawn at that
    point with its force pulled back: the repulsion points away from the obstacle."""
    robot = rt.robots.load("planar3")
    obstacle = np.array([0.9, 0.9, 0.0])
    tree = rt.Tree(dim=robot.dof)
    tip = tree.root.add(rt.maps.FramePosition(robot), name="tip")
    tip.add(rt.maps.Distance(obstacle, 0.1), name="obstacle").add(rt.leaves.CollisionAvoidance())
    spheres = tree.root.add(rt.maps.LinkSpheres(robot), name="spheres")
    spheres.add(rt.maps.Select([3, 4, 5]), name="s1").add(rt.maps.Distance(obstacle, 0.1)).add(
        rt.leaves.CollisionAvoidance()
    )
    tree.root.add(rt.leaves.Damper())
    q = robot.q0
    path = tmp_path / "pulled.rrd"
    with Recorder(path) as rec:
        rec.log_tree(tree)
        rec.set_time(0, 0.0)
        assert rec.log_task_geometry(tree.resolve(q, np.zeros(robot.dof))) == 2  # the Damper has no place
    centre = rt.maps.LinkSpheres(robot)(q).reshape(-1, 3)[1]
    p_tip = robot.frame_pose(robot.ee_frame, q)[:3, 3]
    for entity, point in (
        ("/tree/root/tip/obstacle/CollisionAvoidance/force", p_tip),
        ("/tree/root/spheres/s1/Distance/CollisionAvoidance/force", centre),
    ):
        got = columns(path, entity, "Arrows3D:origins", "Arrows3D:vectors")
        (origin,), (vector,) = got["Arrows3D:origins"][0], got["Arrows3D:vectors"][0]
        assert np.allclose(origin, point, atol=1e-6), entity
        away = (point - obstacle) / np.linalg.norm(point - obstacle)
        assert np.dot(vector, away) > 0.99 * np.linalg.norm(vector) > 0, entity


def _blueprint_ranges(path) -> list:
    """The vertical ranges (ScalarAxis) of the layouts saved in the recording at ``path`` (only the one sent at
    close has any)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    ranges = []
    for blueprint in reader.blueprints():
        for chunk in reader.store(store=blueprint).stream().to_chunks():
            batch = chunk.to_record_batch()
            if "ScalarAxis:range" in batch.schema.names:
                ranges += [tuple(r[0]) for r in batch.column("ScalarAxis:range").to_pylist()]
    return ranges


def test_plot_ranges_follow_the_data_and_keep_the_contact_line(tmp_path):
    path = tmp_path / "ranges.rrd"
    clearance = np.linspace(0.178, 0.014, 40)
    with Recorder(path) as rec:
        rec.send_layout(["plots/clearance", "plots/error"])
        for k, c in enumerate(clearance):
            rec.set_time(k, 0.01 * k)
            rec.scalars({"clearance": c, "error": 10.0 + k}, prefix="plots")
        ranges = rec.plot_ranges()
    lo, hi = ranges["plots/clearance"]
    assert lo < 0.0 < 0.014 and 0.178 < hi < 0.2  # 0 (contact) in view, and the data filling it
    lo, hi = ranges["plots/error"]
    assert 7.0 < lo < 10.0 and 49.0 < hi < 52.0  # not stretched to 0: no contact line there
    assert np.allclose(
        sorted(_blueprint_ranges(path)), sorted(ranges.values()), rtol=1e-6
    )  # float32 in the file
    contact = read(path)["/plots/clearance/contact"]
    assert contact["steps"] == [0, 39] and contact["static"]  # a line at 0 over the run, named "contact"


def test_a_recording_without_layout_gets_one_at_close(tmp_path):
    from rerun.chunk import RrdReader

    path = tmp_path / "own.rrd"
    with Recorder(path) as rec:
        for k in range(5):
            rec.set_time(k, 0.1 * k)
            rec.scalars({f"metric{i}": float(k * i) for i in range(7)}, prefix="mine")
            rec.scalar("speed", float(k))
        ranges = rec.plot_ranges()
    assert list(ranges) == ["mine", "speed"]  # seven series under one parent: one plot of them, not seven
    assert RrdReader(path).blueprints()
    assert len(_blueprint_ranges(path)) == 2


def test_the_layout_made_at_close_plots_no_series_twice(tmp_path):
    with Recorder(tmp_path / "nested.rrd") as rec:
        rec.set_time(0, 0.0)
        rec.scalars({"gap": 1.0, "drift/a": 2.0, "drift/b": 3.0, "psi/a": 4.0, "psi/b": 5.0}, prefix="plots")
        rec.scalars({"norm/a": 1.0, "norm/b": 2.0}, prefix="plots")
        plots = list(rec.plot_ranges())
    assert plots == [
        "plots/drift",
        "plots/gap",
        "plots/norm",
        "plots/psi",
    ]  # not "plots", which holds them all
