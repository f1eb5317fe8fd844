"""The compiled plan (``rmptree.compiled``): the same resolve as the Python passes, whatever changes between
calls, and the Python passes wherever a part is not a built-in it knows."""

from __future__ import annotations

import numpy as np
import pytest

import rmptree as rt
from rmptree import layout, leaves, maps, presets
from rmptree.benchmark.speed import cases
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
    from rmptree.compiled.kinematics import robot_state
    from rmptree.joints import joint_table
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


# --- what compiles: the declarations of the maps and leaves ----------------------------------------------------

DECLARED_MAPS = [c for c in maps.registered_maps() if layout.python_reason(c) is None]


@pytest.mark.parametrize("cls", DECLARED_MAPS, ids=lambda c: c.__name__)
def test_every_compiled_map_gives_its_python_terms(cls):
    """Each built-in map with a compiled kernel, under an elementwise leaf that reads x and ẋ (so its value,
    J, J̇ẋ and ẏ all enter M and f): the compiled plan's metric and force are the Python passes'."""
    rng = np.random.default_rng(11)
    m, n = cls.example(rng)
    tree = rt.Tree(n)
    tree.root.add(m).add(leaves.CollisionAvoidance(epsilon=0.3, eta=0.5))
    tree.root.add(leaves.Damper(w=0.2))
    assert isinstance(tree.compiled_plan(), CompiledPlan), tree.compiled_plan()
    robot = getattr(m, "robot", None)
    for _ in range(4):
        q = robot.q0 + 0.3 * rng.normal(size=n) if robot is not None else rng.normal(size=n)
        a, b, was = both(tree, q, rng.normal(size=n))
        assert was
        same(a, b)


def test_the_declared_maps_cover_every_map_kernel():
    assert {c.compiled.layout.kind for c in DECLARED_MAPS} == set(layout.MapKind)


def _near(robot):
    return World([Sphere([0.35, 0.1, 0.5], 0.06), Box([0.3, -0.2, 0.4], [0.05, 0.1, 0.05])])


# A tree per leaf kernel: its leaf on a node of the kind it is made for (the test adds a damper on the root).
LEAF_TREES = {
    layout.LeafKind.GOAL: lambda r, t: (
        t.root.add(maps.FramePosition(r))
        .add(maps.Affine(np.eye(3), -r.fk(r.q0)[:3, 3] - 0.05))
        .add(leaves.GoalAttractor(gain=3.0))
    ),
    layout.LeafKind.POSTURE: lambda r, t: t.root.add(leaves.PostureTarget(r.q0, threshold=0.2)),
    layout.LeafKind.BARRIER: lambda r, t: (
        t.root.add(maps.JointLimitGaps(r)).add(leaves.JointLimitAvoidance(length_scale=0.3)),
        t.root.add(maps.ObstacleDistances(r, _near(r), influence=1.0)).add(
            leaves.ObstacleAvoidance(cutoff=1.0, brake=1.0)
        ),
    ),
    layout.LeafKind.CAP: lambda r, t: t.root.add(leaves.VelocityCap(r.velocity_limit * 0.3)),
    layout.LeafKind.DAMPER: lambda r, t: t.root.add(maps.LinkSpheres(r)).add(leaves.Damper(w=0.5, eta=3.0)),
    layout.LeafKind.COLLISION: lambda r, t: t.root.add(maps.Distance(r.q0, 0.5)).add(
        leaves.CollisionAvoidance(epsilon=0.1, eta=1.0)
    ),
    layout.LeafKind.AXIS_TARGET: lambda r, t: t.root.add(maps.FrameAxis(r, axis="x")).add(
        leaves.AxisTarget([0.0, 0.6, 0.8], weight=2.0)
    ),
}


def test_every_leaf_kernel_has_its_tree():
    assert set(LEAF_TREES) == set(layout.LeafKind)


@pytest.mark.parametrize("kind", list(layout.LeafKind), ids=lambda k: k.name)
def test_every_compiled_leaf_gives_its_python_terms(panda, kind):
    tree = rt.Tree(panda.dof)
    LEAF_TREES[kind](panda, tree)
    tree.root.add(leaves.Damper(w=0.1))
    plan = tree.compiled_plan()
    assert isinstance(plan, CompiledPlan), plan
    assert kind in plan.leaves[:, 0].tolist()
    rng = np.random.default_rng(12)
    for q, qd in states(panda, rng, 3):
        a, b, was = both(tree, q, 2.0 * qd)
        assert was
        same(a, b)


def test_a_users_subclass_that_changes_only_parameters_compiles(panda):
    """Subclasses keeping their base's formula (other defaults, a parameter computed by a property) take the
    compiled plan, with the same terms as the Python passes; set between calls, their parameters count."""

    class FirmGoal(leaves.GoalAttractor):
        def __init__(self):
            super().__init__(gain=4.0, w_u=20.0, sigma=0.2)

    class ScheduledPosture(leaves.PostureTarget):
        stage = 0

        @property
        def theta(self):  # a threshold that widens with the stage
            return 0.1 * (1 + self.stage)

    tree = rt.Tree(panda.dof)
    tree.root.add(maps.FramePosition(panda)).add(maps.Affine(np.eye(3), [-0.4, 0.1, -0.5])).add(FirmGoal())
    posture = tree.root.add(ScheduledPosture(panda.q0, gain=6.0))
    tree.root.add(leaves.Damper(w=0.1))
    assert isinstance(tree.compiled_plan(), CompiledPlan)
    rng = np.random.default_rng(13)
    for q, qd in states(panda, rng, 3):
        a, b, was = both(tree, q, qd)
        assert was
        same(a, b)
    before = tree.resolve(panda.q0 + 0.4, np.zeros(panda.dof)).qdd
    posture.stage = 5
    a, b, was = both(tree, panda.q0 + 0.4, np.zeros(panda.dof))
    assert was and not np.allclose(a.qdd, before)  # the property's new value reached the kernel
    same(a, b)


def test_a_subclass_that_overrides_the_formula_takes_the_python_passes_and_says_why(panda):
    class HalfDamper(leaves.Damper):
        def evaluate(self, x, xd):
            m, f = super().evaluate(x, xd)
            return 0.5 * m, 0.5 * f

    class Shifted(maps.FramePosition):
        def evaluate_from(self, st, q, qd):
            y, J, a, yd = super().evaluate_from(st, q, qd)
            return y + 0.1, J, a, yd

    tree = rt.Tree(panda.dof)
    tree.root.add(Shifted(panda), name="hand").add(leaves.GoalAttractor())
    tree.root.add(HalfDamper(), name="half")
    tree.root.add(leaves.Damper())
    plan = tree.compiled_plan()
    assert isinstance(plan, NotCompiled) and not plan
    reasons = {path: why for path, _, why in plan.reasons}
    assert reasons == {
        "root/hand": "Shifted overrides FramePosition.evaluate_from, the formula of its compiled kernel",
        "root/half": "HalfDamper overrides Damper.evaluate, the formula of its compiled kernel",
    }
    assert "root/hand: Shifted overrides FramePosition.evaluate_from" in str(plan)
    text = str(tree)
    assert (
        "hand: FramePosition('panda_hand_tcp') → R^3  [Python passes: Shifted overrides FramePosition" in text
    )
    assert "HalfDamper(w=1, eta=1) 'half'  [Python passes: HalfDamper overrides Damper.evaluate" in text
    assert "Damper(w=1, eta=1)\n" in text + "\n"  # the built-in damper is not marked
    res = tree.resolve(panda.q0, np.ones(panda.dof))
    assert isinstance(res.evaluation, Evaluation)
    reference = rt.Tree(panda.dof)
    reference.root.add(maps.FramePosition(panda)).add(maps.Affine(np.eye(3), [0.1, 0.1, 0.1])).add(
        leaves.GoalAttractor()
    )
    reference.root.add(leaves.Damper(w=0.5, eta=1.0))
    reference.root.add(leaves.Damper())
    np.testing.assert_allclose(res.qdd, reference.resolve(panda.q0, np.ones(panda.dof)).qdd, rtol=1e-10)


def test_a_declaration_naming_what_is_not_there_is_refused():
    with pytest.raises(rt.errors.ParameterError, match=r"no parameters \['stiffness'\]"):
        layout.Compiled(rt.leaves.rmpflow.GOAL, stiffness=2.0)

    class Leaky(leaves.Damper):
        compiled = layout.Compiled(rt.leaves.rmpflow.DAMPER, eta="leak")

    tree = rt.Tree(2)
    tree.root.add(Leaky())
    with pytest.raises(rt.errors.ParameterError, match=r"Leaky at root/Leaky: .* eta is read from \.leak"):
        tree.resolve(np.zeros(2), np.zeros(2))
    tree = rt.Tree(2)
    leaf = tree.root.add(leaves.Damper())
    tree.resolve(np.zeros(2), np.zeros(2))
    leaf.w = "strong"  # set between calls: the next call names it
    with pytest.raises(
        rt.errors.ParameterError, match=r"Damper at root/Damper: compiled parameter w .* 'strong'"
    ):
        tree.resolve(np.zeros(2), np.zeros(2))


def test_a_posture_weight_set_between_calls_reaches_both_passes(panda):
    tree = rt.Tree(panda.dof)
    posture = tree.root.add(leaves.PostureTarget(panda.q0 + 0.2))
    tree.root.add(leaves.Damper(w=0.05))
    q, qd = panda.q0, np.zeros(panda.dof)
    before = tree.resolve(q, qd).qdd
    posture.weight = 2.0
    a, b, was = both(tree, q, qd)
    assert was and not np.allclose(a.qdd, before)
    same(a, b)
