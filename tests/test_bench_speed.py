"""``rmptree bench``'s parts, without timing anything: the sphere sets of the speed table's scaling rows, its
table and plot, the suites' table and the command line (timings themselves are never asserted)."""

import subprocess
import sys

import numpy as np
import pytest

import rmptree as rt
from rmptree import cli
from rmptree.benchmark.speed import cases, command, speed


def test_scaling_sphere_sets_have_the_size_asked_for_on_real_links():
    robot = rt.robots.load("panda")
    for n in speed.SPHERES:
        s = cases.sphere_set(robot, n)
        assert len(s.radii) == n and set(s.links) <= set(robot.spheres.links)
        assert rt.maps.LinkSpheres(robot, s).value(robot.q0).shape == (3 * n,)
    more = cases.sphere_set(robot, 98)
    assert len({tuple(c) for c in np.round(more.centers, 6)}) == 98  # copies are shifted, not stacked


def test_table_and_plot(tmp_path):
    rows = [
        dict(name="world: 10", group="obstacles", size=10, pairs=5, median=2.0, low=1.0, high=3.0, target=150.0),
        dict(name="world: 0 obstacles", group="obstacles", size=0, pairs=0, median=1.0, low=1.0, high=1.0, target=None),
        dict(name="spheres: 12", group="spheres", size=12, median=1.5, low=1.4, high=1.6),
        dict(name="spheres: 49", group="spheres", size=49, median=2.5, low=2.4, high=2.6),
    ]  # fmt: skip
    text = speed.table(rows)
    assert "world: 10" in text and "1–3" in text and "150" in text
    png = speed.plot(rows, tmp_path / "speed.png")
    assert png is not None and png.stat().st_size > 1000


def test_suite_table_leaves_missing_references_and_targets_blank(capsys):
    nan = float("nan")
    command.print_table("core", [("(a) a case", 12.34, 113.0, 25.0), ("  a part", 1.0, nan, nan)])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "rmptree bench core: median time per Tree.resolve (CPU time)"
    assert lines[1] == f"{'case':<52} {'median µs':>10} {'reference µs':>13} {'target µs':>10}"
    assert lines[2] == f"{'(a) a case':<52} {12.3:>10} {113:>13} {25:>10}"
    assert lines[3] == f"{'  a part':<52} {1.0:>10} {'':>13} {'':>10}"


def test_the_console_script_hands_bench_its_arguments(capsys):
    with pytest.raises(SystemExit) as done:  # argparse's --help exits 0 after printing the usage
        cli.main(["bench", "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: rmptree bench") and "{core,record,robot,speed,world}" in out
    assert command.parser().parse_args([]).suite == "core"


def test_the_speed_cases_share_one_state_and_target():
    robot = rt.robots.load("panda")
    tree, _, q, qd = cases.panda_reach_tree()
    q2, qd2 = cases.panda_state(robot)
    np.testing.assert_array_equal(q, q2)
    np.testing.assert_array_equal(qd, qd2)
    assert any(isinstance(node.map, rt.maps.LinkSpheres) for node in tree.nodes())
    np.testing.assert_allclose(
        cases.panda_target(robot) - rt.maps.FramePosition(robot).value(robot.q0), cases.TARGET_OFFSET
    )


def test_the_speed_benchmark_keeps_its_command_path():
    """``python -m rmptree.bench SUITE`` and ``rmptree.bench.main`` are the speed benchmark's."""
    import rmptree.bench

    assert rmptree.bench.main is command.main
    out = subprocess.run(
        [sys.executable, "-m", "rmptree.bench", "--help"], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0 and "core" in out.stdout
