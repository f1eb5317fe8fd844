"""``rmptree bench speed``'s parts, without timing anything: the sphere sets of its scaling rows, the table
and the plot (timings themselves are never asserted)."""

import numpy as np

import rmptree as rt
from rmptree import bench_speed


def test_scaling_sphere_sets_have_the_size_asked_for_on_real_links():
    robot = rt.robots.load("panda")
    for n in bench_speed.SPHERES:
        s = bench_speed._sphere_set(robot, n)
        assert len(s.radii) == n and set(s.links) <= set(robot.spheres.links)
        assert rt.maps.LinkSpheres(robot, s).value(robot.q0).shape == (3 * n,)
    more = bench_speed._sphere_set(robot, 98)
    assert len({tuple(c) for c in np.round(more.centers, 6)}) == 98  # copies are shifted, not stacked


def test_table_and_plot(tmp_path):
    rows = [
        dict(name="world: 10", group="obstacles", size=10, pairs=5, median=2.0, low=1.0, high=3.0, target=150.0),
        dict(name="world: 0 obstacles", group="obstacles", size=0, pairs=0, median=1.0, low=1.0, high=1.0, target=None),
        dict(name="spheres: 12", group="spheres", size=12, median=1.5, low=1.4, high=1.6),
        dict(name="spheres: 49", group="spheres", size=49, median=2.5, low=2.4, high=2.6),
    ]  # fmt: skip
    text = bench_speed.table(rows)
    assert "world: 10" in text and "1–3" in text and "150" in text
    png = bench_speed.plot(rows, tmp_path / "speed.png")
    assert png is not None and png.stat().st_size > 1000
