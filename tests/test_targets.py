"""``TargetSequence``: a reach tree stepped through its targets, each held once reached; a timeout moves on;
the per-target results and the summary; bad targets refused."""

import numpy as np
import pytest

import rmptree as rt
from rmptree.errors import ParameterError
from rmptree.world import Cylinder


@pytest.fixture(scope="module")
def planar():
    return rt.robots.load("planar3")


def test_the_sequence_reaches_holds_and_moves_on(planar):
    goals = [("a", [0.8, 0.4, 0.0]), ("b", [0.2, 0.9, 0.0]), ("c", [0.9, -0.3, 0.0])]
    tree = rt.presets.reach(planar, goals[0][1])
    seq = rt.TargetSequence(tree, goals, hold=0.2, timeout=5.0)
    traj = seq.run(dt=1 / 120, steps=2000)
    assert traj.stopped == "done" and seq.done
    assert [r.name for r in seq.results] == ["a", "b", "c"]
    for r in seq.results:
        assert r.time is not None and 0.0 < r.time < 5.0 and r.position_error < 0.02 and r.clearance is None
    np.testing.assert_allclose(tree.target, goals[-1][1])
    assert tree.errors(traj.q[-1])[0] < 0.01
    text = seq.summary(traj, "planar")
    assert text.startswith("planar:") and "reached in" in text and "mesh clearance" not in text


def test_a_target_not_reached_times_out_and_says_so(planar):
    goals = [("inside a peg", [0.8, 0.0, 0.0]), ("free", [0.3, 0.8, 0.0])]
    world = rt.World([Cylinder([0.8, 0.0, 0.0], 0.1, 0.4, name="peg")])
    tree = rt.presets.reach(planar, goals[0][1], world=world)
    seq = rt.TargetSequence(tree, goals, timeout=3.0)
    seq.run(dt=1 / 120, steps=2000)
    first, second = seq.results
    assert first.time is None and first.position_error > 0.05 and first.clearance > 0.0  # held off the peg
    assert second.time is not None
    assert "not reached" in seq.report()[0] and "closest sphere" in seq.report()[0]


@pytest.mark.parametrize("targets", [[], [("no position",)], [([0.5, 0.5, 0.0], "name last")], "abc"])
def test_bad_targets_are_refused(planar, targets):
    with pytest.raises(ParameterError):
        rt.TargetSequence(rt.presets.reach(planar), targets)
