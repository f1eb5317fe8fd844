"""The compiled plan (``rmptree.compiled``): the same resolve as the Python passes, whatever changes between
calls, and the Python passes wherever a part is not a built-in it knows."""

from __future__ import annotations

import numpy as np
import pytest

import rmptree as rt
from rmptree import leaves, maps, presets
from rmptree.bench import cases
from rmptree.compiled import CompiledPlan, NotCompiled, compile_plan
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
    """Equal metrics and forces (to ``rtol``), and accelerations equal to what the metric's conditioning
    allows (the compiled kinematics is pinocchio's to 1e-14, so a badly conditioned M amplifies that)."""
    for x, y in ((a.metric, b.metric), (a.force, b.force)):
        np.testing.assert_allclose(x, y, rtol=rtol, atol=rtol * max(1.0, float(np.abs(y).max())))
    tol = max(rtol, 1e-14 * np.linalg.cond(b.metric))
    for x, y in ((a.qdd, b.qdd), (a.unconstrained_qdd, b.unconstrained_qdd)):
        np.testing.assert_allclose(x, y, rtol=tol, atol=tol * max(1.0, float(np.abs(y).max())))
    assert [c.index for c in a.active] == [c.index for c in b.active] and a.singular == b.singular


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
    compiled = bool(compile_plan(tree, tree.plan()))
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


def test_cylinders_and_planes_are_compiled_and_a_mesh_near_the_arm_takes_the_python_passes(panda):
    import trimesh

    from rmptree.world import Mesh, Plane

    rng = np.random.default_rng(9)
    world = World([Sphere([2.0, 2.0, 2.0], 0.1)])
    tree = presets.reach(panda, [0.5, 0.0, 0.4], world=world)
    q, qd = panda.q0, 0.3 * np.ones(panda.dof)
    assert both(tree, q, qd)[2]
    world.add(
        Cylinder([0.4, 0.0, 0.45], 0.05, 0.2, velocity=[0.0, 0.1, 0.0], angular_velocity=[0.3, 0.0, 0.2])
    )
    world.add(Plane([0.0, 0.0, -0.05], [0.0, 0.1, 1.0]))
    world.add(Box([0.3, 0.3, 0.4], [0.1, 0.1, 0.1]))
    for q, qd in [(panda.q0, 0.3 * np.ones(panda.dof))] + states(panda, rng, 4):
        a, b, was = both(tree, q, qd)
        assert was  # rounded boxes, cylinders and planes: one compiled loop
        same(a, b)
    kinds = {type(world[o]).__name__ for o in tree.nodes_by_name["obstacles"].map.pairs[1]}
    assert {"Cylinder", "Plane"} <= kinds
    Q, QD = states_many(panda, rng, 5)
    assert same_as_one_by_one(tree, Q, QD).python.all()  # a moving cylinder: state by state
    still = World([Cylinder([0.4, 0.0, 0.45], 0.05, 0.2), Plane([0.0, 0.0, -0.05], [0.0, 0.1, 1.0])])
    static = presets.reach(panda, [0.5, 0.0, 0.4], world=still)
    assert not same_as_one_by_one(static, Q, QD).python.any()  # the batch kernel takes both kinds
    world.add(Mesh(trimesh.creation.box(extents=[0.1, 0.1, 0.1]), _at([0.45, 0.1, 0.5])))
    a, b, was = both(tree, panda.q0, np.zeros(panda.dof))
    assert not was  # a mesh within reach: its own pair terms, in Python, for this call
    same(a, b)


def _at(p):
    T = np.eye(4)
    T[:3, 3] = p
    return T


def test_a_users_leaf_keeps_the_tree_on_the_python_passes(panda):
    class Pull(leaves.Leaf):
        def evaluate(self, x, xd):
            return np.ones(x.shape[0]), -x

    tree = rt.Tree(panda.dof)
    tree.root.add(maps.FramePosition(panda)).add(Pull())
    tree.root.add(leaves.Damper())
    assert not compile_plan(tree, tree.plan())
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


def states_many(robot, rng, B):
    Q = np.clip(robot.q0 + 0.4 * rng.normal(size=(B, robot.dof)), robot.lower, robot.upper)
    return Q, 0.8 * rng.normal(size=(B, robot.dof))


def same_as_one_by_one(tree, Q, QD, **kw):
    many = tree.resolve_many(Q, QD, **kw)
    assert len(many) == Q.shape[0]
    for b in range(Q.shape[0]):
        one = tree.resolve(Q[b], QD[b], **kw)
        scale = float(np.abs(one.metric).max())
        np.testing.assert_allclose(many.metric[b], one.metric, rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(
            many.force[b], one.force, rtol=1e-12, atol=1e-12 * float(np.abs(one.force).max())
        )
        # M⁺f of (nearly) the same M and f: equal to what the conditioning allows
        cond = np.linalg.cond(one.metric)
        tol = 1e-13 * cond * max(1.0, float(np.abs(one.unconstrained_qdd).max()))
        np.testing.assert_allclose(many.unconstrained_qdd[b], one.unconstrained_qdd, atol=tol)
        np.testing.assert_allclose(many.qdd[b], one.qdd, atol=max(tol, 1e-9))
        sides = np.zeros(Q.shape[1])
        for bound in one.active:
            sides[bound.index] = 1.0 if bound.side == "upper" else -1.0
        assert np.array_equal(many.sides[b], sides)
    return many


def test_resolve_many_is_resolve_state_by_state(panda):
    rng = np.random.default_rng(5)
    world = cases.random_world(panda, panda.q0, 20, 6, seed=4)
    tree = presets.reach(panda, cases.panda_target(panda), world=world)
    Q, QD = states_many(panda, rng, 40)
    many = same_as_one_by_one(tree, Q, QD)
    assert not many.python.any()  # the kernel settled every state
    same_as_one_by_one(tree, Q[:5], QD[:5], limits=False)
    tree2, q, qd = cases.point_example()
    same_as_one_by_one(tree2, q + rng.normal(size=(8, 2)), rng.normal(size=(8, 2)))


def test_resolve_many_takes_resolve_for_what_the_kernel_does_not(panda):
    rng = np.random.default_rng(6)
    world = World([Sphere([0.45, 0.1, 0.5], 0.08, velocity=[0.0, 0.1, 0.0])])  # moving: state by state
    tree = presets.reach(panda, [0.5, 0.0, 0.4], world=world)
    Q, QD = states_many(panda, rng, 4)
    assert same_as_one_by_one(tree, Q, QD).python.all()
    lula = presets.reach(panda, [0.5, 0.0, 0.4], family="lula")
    assert same_as_one_by_one(lula, Q, QD).python.all()


def test_resolve_many_refuses_bad_input_naming_it(panda):
    tree = presets.reach(panda, [0.5, 0.0, 0.4])
    Q = np.tile(panda.q0, (3, 1))
    with pytest.raises(rt.errors.ShapeError, match="B ≥ 1"):
        tree.resolve_many(np.zeros((0, 7)), np.zeros((0, 7)))
    with pytest.raises(rt.errors.ShapeError, match="same shape"):
        tree.resolve_many(Q, np.zeros((2, 7)))
    with pytest.raises(rt.errors.ShapeError, match=r"\(B, 7\)"):
        tree.resolve_many(panda.q0, np.zeros(7))
    bad = Q.copy()
    bad[2, 3] = np.nan
    with pytest.raises(NonFiniteError, match="state 2"):
        tree.resolve_many(bad, np.zeros((3, 7)))


@pytest.mark.parametrize("name", ["panda", "ur5", "planar3", "kinova_description/robots/kinova.urdf"])
def test_the_kernels_kinematic_state_is_pinocchios(name):
    """rmptree.compiled.kinematics (joint poses, J, J̇ and the stacked terms) against Robot.kinematics, on the
    catalogue and on a URDF of example-robot-data without collision spheres."""
    from rmptree.compiled.kinematics import joint_table, robot_state
    from rmptree.packages import share_dirs

    if name.endswith(".urdf"):
        robot = rt.Robot.from_urdf(share_dirs()[0] / "example-robot-data" / "robots" / name)
    else:
        robot = rt.robots.load(name)
    frames = joint_table(robot)
    assert frames is not None
    rng = np.random.default_rng(7)
    nj, dof = robot.model.njoints, robot.dof
    for _ in range(20):
        q = np.clip(robot.q0 + rng.normal(size=dof), robot.lower, robot.upper)
        qd = rng.normal(size=dof)
        st = robot.kinematics(q, qd)
        T, J, dJ = np.empty((nj, 4, 4)), np.empty((6, dof)), np.empty((6, dof))
        sums, BcV, K = np.empty((nj, 12)), np.empty((nj, 6, 4)), np.empty((4, 3, dof))
        robot_state(q, qd, frames, robot.support, T, J, dJ, sums, BcV, K)
        for ours, theirs in (
            (T, st.T),
            (J, robot.data.J),
            (dJ, robot.data.dJ),
            (sums, st.sums),
            (BcV, st.BcV),
        ):
            np.testing.assert_allclose(ours, theirs, atol=1e-12)
        np.testing.assert_allclose(K.reshape(4, -1), st.K, atol=1e-12)


def test_self_collision_resolves_alike_compiled_or_not(panda):
    rng = np.random.default_rng(8)
    world = cases.random_world(panda, panda.q0, 10, 3, seed=5)
    tree = presets.reach(panda, cases.panda_target(panda), world=world, self_collision=True)
    assert isinstance(compile_plan(tree, tree.plan()), CompiledPlan)
    for q, qd in states(panda, rng, 5):
        a, b, was = both(tree, q, qd)
        assert was
        same(a, b)
    node = tree.nodes_by_name["self_collision"]
    node.map.influence = 0.05  # read at the next call
    a, b, _ = both(tree, *states(panda, rng, 1)[0])
    same(a, b)
    Q, QD = states_many(panda, rng, 6)
    same_as_one_by_one(tree, Q, QD)


@pytest.mark.parametrize("orientation", ["pose", "down"])
def test_orientation_targets_resolve_alike_compiled_or_not(panda, orientation):
    rng = np.random.default_rng(10)
    world = cases.random_world(panda, panda.q0, 10, 3, seed=6)
    T = panda.fk(panda.q0)
    target = T if orientation == "pose" else T[:3, 3]
    tree = presets.reach(panda, target, world=world, orientation=None if orientation == "pose" else "down")
    assert isinstance(compile_plan(tree, tree.plan()), CompiledPlan)
    for q, qd in states(panda, rng, 5):
        a, b, was = both(tree, q, qd)
        assert was
        same(a, b)
    tree.set_target(T[:3, 3] + 0.05, orientation=[0.0, 1.0, 0.0] if orientation == "down" else None)
    same(*both(tree, *states(panda, rng, 1)[0])[:2])
    Q, QD = states_many(panda, rng, 6)
    assert not same_as_one_by_one(tree, Q, QD).python.any()
