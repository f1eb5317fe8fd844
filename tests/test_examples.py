"""Every numbered example runs headless for a few steps and records a valid file; the CLI finds them; and the
point demo's physics holds over a full run."""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rmptree import cli
from rmptree.demos import find_demo

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("[0-9][0-9]_*.py"))
RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")


def entities(path: Path) -> dict[str, int]:
    """Entity path → rows in the recording (read through its footer, which a closed recorder writes)."""
    from rerun.chunk import RrdReader

    rows: dict[str, int] = {}
    for chunk in RrdReader(path).store().stream():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    return rows


def test_there_is_an_example():
    assert EXAMPLES, "examples/ has no NN_name.py script"


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_and_records(script, tmp_path):
    module = cli.load_demo(script)
    assert module.__doc__ and module.__doc__.strip(), f"{script.name} needs a docstring title"
    out = module.main(steps=5, out=tmp_path / f"{script.stem}.rrd")
    out = Path(out)
    assert out.is_file() and out.stat().st_size > 0
    if RERUN:
        done = subprocess.run([RERUN, "rrd", "verify", str(out)], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
    rows = entities(out)
    assert "/tree" in rows, "an example should log its declared tree (Recorder.log_tree)"
    assert any(e.startswith("/tree/") for e in rows), "an example should log its leaves under tree/"


def load_point_demo():
    return cli.load_demo(cli.demos()["point-obstacles"])


def test_point_demo_records_the_scene_and_every_leaf(tmp_path):
    demo = load_point_demo()
    rows = entities(demo.main(steps=9, out=tmp_path))  # a folder: the demo picks its file name inside
    for entity in (
        "/world/obstacles",
        "/world/goal",
        "/world/point",
        "/world/path",
        "/state/q",
        "/plots/distance_to_goal",
        "/plots/clearance",
        "/plots/potential",
    ):
        assert entity in rows, entity
    leaves = demo.build_tree().leaves()
    assert len(leaves) == 2 + len(demo.OBSTACLES)
    for leaf_path in leaves:
        for part in ("weight", "force", "metric"):
            assert f"/tree/{leaf_path}/{part}" in rows, (leaf_path, part)
    # steps 0, 4, 8 by `every`, and 9, the last, at close; the weights carry the leaf's path as series name
    assert rows["/tree/root/Damper/weight"] == 4 + 1
    assert rows["/world/point"] == 4 and rows["/plots/clearance"] == 4


def test_point_demo_reaches_the_goal_without_touching_an_obstacle():
    demo = load_point_demo()
    start = time.perf_counter()
    traj = demo.run()
    elapsed = time.perf_counter() - start
    distance = np.linalg.norm(traj.q[-1] - demo.GOAL)
    clearances = [demo.clearance(q) for q in traj.q]
    assert traj.stopped == "goal", f"stopped by {traj.stopped} at {distance:.3f} m from the goal"
    assert distance < 0.01
    assert min(clearances) > 0.0
    # The obstacles block the straight line, so clearing them is not trivial.
    for center, radius in demo.OBSTACLES:
        d = demo.GOAL - demo.START
        s = np.clip((center - demo.START) @ d / (d @ d), 0.0, 1.0)
        assert np.linalg.norm(demo.START + s * d - center) < radius
    assert elapsed < 30.0


def test_cli_lists_the_demos(capsys):
    assert cli.main(["demo", "--list"]) == 0
    assert "point-obstacles" in capsys.readouterr().out


def test_cli_unknown_demo_fails_with_the_list(capsys):
    assert cli.main(["demo", "no-such-demo"]) != 0
    err = capsys.readouterr().err
    assert "no-such-demo" in err and "point-obstacles" in err


def test_cli_finds_a_demo_by_number_and_stem():
    found = cli.demos()
    assert find_demo("1", found) == find_demo("01_point_obstacles", found) == found["point-obstacles"]
    assert find_demo(None, found) == found[cli.DEFAULT_DEMO]  # the obstacle-avoidance showcase


def test_console_script_runs_a_short_demo(tmp_path):
    out = tmp_path / "short.rrd"
    done = subprocess.run(
        [sys.executable, "-m", "rmptree.cli", "demo", "--steps", "3", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert out.is_file() and "rerun" in done.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "rmptree.cli", "demo", "nope"], capture_output=True, text=True
    )
    assert bad.returncode != 0 and "point-obstacles" in bad.stderr
