"""The compiled plan (``rmptree.compiled``): the same resolve as the Python passes, whatever changes between
calls, and the Python passes wherever a part is not a built-in it knows."""

from __future__ import annotations

import numpy as np
import pytest

import rmptree as rt
from rmptree import leaves, maps, presets
from rmptree.bench import cases
from rmptree.compiled import compile_plan
from rmptree.errors import NonFiniteError
from rmptree.evaluation import Evaluation, LazyEvaluation
from rmptree.world import Box, Capsule, Cylinder, Sphere, World


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


def both(tree, q, qd):
    """(compiled, Python) resolves at (q, q̇), and whether the first was compiled."""
    tree.compiled = True
    a = tree.resolve(q, qd)
    tree.compiled = False
    b = tree.resolve(q, qd)
    tree.compiled = True
    return a, b, isinstance(a.evaluation, LazyEvaluation)


def same(a, b, rtol=1e-12):
    for x, y in (
        (a.metric, b.metric),
        (a.force, b.force),
        (a.qdd, b.qdd),
        (a.unconstrained_qdd, b.unconstrained_qdd),
    ):
        np.testing.assert_allclose(x, y, rtol=rtol, atol=rtol * max(1.0, float(np.abs(y).max())))
    assert a.active == b.active and a.singular == b.singular


def states(robot, rng, k=6):
    return [
        (
            np.clip(robot.q0 + 0.3 * rng.normal(size=robot.dof), robot.lower, robot.upper),
            rng.normal(size=robot.dof),
        )
        for _ in range(k)
    ]


@pytest.mark.parametrize("family", ["rmpflow", "lula"])
def test_preset_trees_resolve_alike_compiled_or_not(panda, family):
    rng = np.random.default_rng(0)
    world = cases.random_world(panda, panda.q0, 30, 8, seed=2)
    tree = presets.reach(panda, cases.panda_target(panda), world=world, family=family)
    compiled = compile_plan(tree, tree.plan()) is not None
    assert compiled == (family == "rmpflow")  # lula's leaves are not in the compiled set: the Python passes
    for q, qd in states(panda, rng):
        a, b, was = both(tree, q, qd)
        assert was == compiled
        same(a, b)


def test_the_bench_trees_resolve_alike_compiled_or_not():
    rng = np.random.default_rng(1)
    for make in (
        lambda: cases.panda_world_tree(None, 0),
        lambda: cases.panda_world_tree(1000, 100),
        cases.panda_reach_tree,
    ):
        tree, robot, q, qd = make()
        for q, qd in states(robot, rng, 4):
            a, b, was = both(tree, q, qd)
            assert was
            same(a, b)
    tree, q, qd = cases.point_example()
    a, b, was = both(tree, q, qd)
    assert was
    same(a, b)


def test_changes_between_calls_take_effect(panda):
    """A new target, a leaf's gain, obstacles added, moved, removed and moving: each call sees them."""
    rng = np.random.default_rng(2)
    world = World([Sphere([0.45, 0.1, 0.5], 0.08), Box([0.3, -0.3, 0.4], [0.1, 0.2, 0.1])])
    tree = presets.reach(panda, [0.5, 0.0, 0.4], world=world)
    q, qd = states(panda, rng, 1)[0]
    same(*both(tree, q, qd)[:2])
    tree.set_target([0.3, 0.3, 0.5])
    tree.leaves_by_name["posture"].gain = 9.0
    tree.leaves_by_name["obstacles"].weight = 50.0
    a, b, was = both(tree, q, qd)
    assert was
    same(a, b)
    world.add(Capsule([0.4, 0.2, 0.3], [0.5, 0.2, 0.6], 0.05))
    world[0].position = [0.42, 0.05, 0.45]
    same(*both(tree, q, qd)[:2])
    world.add(Sphere([0.5, 0.0, 0.3], 0.05, velocity=[0.0, -0.3, 0.0], angular_velocity=[0.0, 0.0, 1.0]))
    world.add(Box([0.2, 0.2, 0.6], [0.1, 0.1, 0.1], velocity=[0.1, 0, 0], angular_velocity=[0.5, 0.2, 0.0]))
    a, b, was = both(tree, q, qd)
    assert was
    same(a, b)
    world.remove(0)
    same(*both(tree, q, qd)[:2])
    n = len(tree.nodes_by_name["obstacles"].map.pairs[0])
    assert n > 0 and a.evaluation.outputs is not None


def test_other_obstacle_kinds_near_the_arm_take_the_python_passes_for_that_call(panda):
    world = World([Sphere([2.0, 2.0, 2.0], 0.1)])
    tree = presets.reach(panda, [0.5, 0.0, 0.4], world=world)
    q, qd = panda.q0, np.zeros(panda.dof)
    assert both(tree, q, qd)[2]
    world.add(Cylinder([0.4, 0.0, 0.45], 0.05, 0.2))  # near the hand: its own pair terms, in Python
    a, b, was = both(tree, q, qd)
    assert not was and len(tree.nodes_by_name["obstacles"].map.pairs[0]) > 0
    same(a, b)


def test_a_users_leaf_keeps_the_tree_on_the_python_passes(panda):
    class Pull(leaves.Leaf):
        def evaluate(self, x, xd):
            return np.ones(x.shape[0]), -x

    tree = rt.Tree(panda.dof)
    tree.root.add(maps.FramePosition(panda)).add(Pull())
    tree.root.add(leaves.Damper())
    assert compile_plan(tree, tree.plan()) is None
    res = tree.resolve(panda.q0, np.zeros(panda.dof))
    assert isinstance(res.evaluation, Evaluation) and np.isfinite(res.qdd).all()


def test_the_lazy_evaluation_is_the_python_passes_evaluation(panda):
    world = cases.random_world(panda, panda.q0, 10, 3)
    tree = presets.reach(panda, cases.panda_target(panda), world=world)
    q, qd = panda.q0 + 0.05, 0.2 * np.ones(panda.dof)
    res = tree.resolve(q, qd)
    assert isinstance(res.evaluation, LazyEvaluation)
    eager = tree.evaluate(q, qd)
    for (M1, f1), (M2, f2) in zip(res.evaluation.outputs, eager.outputs):
        np.testing.assert_array_equal(M1, M2), np.testing.assert_array_equal(f1, f2)
    assert res.evaluation.floor == eager.floor and len(res.leaf_terms()) == len(eager.leaf_terms())


def test_a_non_finite_term_is_diagnosed_as_on_the_python_passes(panda):
    tree = presets.reach(panda, [0.5, 0.0, 0.4])
    tree.leaves_by_name["target"].gain = 1e308  # finite, but its force overflows
    with pytest.raises(NonFiniteError, match="target"):
        tree.resolve(panda.q0, np.zeros(panda.dof))
