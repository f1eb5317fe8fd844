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
from rmptree.record import Recorder, RecorderError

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
    n = 2 * record._SCALAR_BATCH + 5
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
        x, y, z, w = record._quaternion_xyzw(R)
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
    if (Path(record.__file__).resolve().parents[1] / "pyproject.toml").is_file():
        assert folder == Path(record.__file__).resolve().parents[1] / "logs"


def test_import_rmptree_does_not_import_rerun():
    code = "import sys, rmptree, rmptree.record, rmptree.cli; print('rerun' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
