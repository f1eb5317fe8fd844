"""The tree: pullback equals the flattened sum (Eq. 10-11), chains equal compositions (Eq. 9), fusion and
child order change nothing, the RMPflow 2-D example by hand, and bad input named where it enters."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rmptree as rt
from rmptree.errors import MetricError, NonFiniteError, NoPotentialError, ShapeError
from rmptree.tree import TreeError

# --- random trees of nonlinear maps ----------------------------------------------------------------


def _sine_map(rng, n, m):
    """y = sin(Ax) + Bx: nonlinear, with an analytic Jacobian and J̇ẋ."""
    A, B = rng.normal(size=(m, n)), 0.3 * rng.normal(size=(m, n))
    return rt.maps.Function(
        lambda x: np.sin(A @ x) + B @ x,
        lambda x: np.cos(A @ x)[:, None] * A + B,
        lambda x, xd: -np.sin(A @ x) * (A @ xd) ** 2,
        input_dim=n,
        output_dim=m,
    )


def _random_map(rng, n):
    kind = rng.integers(4)
    m = int(rng.integers(1, 4))
    if kind == 0:
        return rt.maps.Affine(rng.normal(size=(m, n)), rng.normal(size=m))
    if kind == 1:
        return rt.maps.Distance(rng.normal(size=n), 0.5 + rng.random())
    if kind == 2:
        return _sine_map(rng, n, m)
    return rt.maps.Compose(_sine_map(rng, m, m), rt.maps.Affine(rng.normal(size=(m, n))))


def _random_leaf(rng, m):
    kind = rng.integers(4)
    if kind == 0:
        L = rng.normal(size=(m, m))
        return rt.leaves.Quadratic(
            stiffness=rng.random() + 0.1, metric=L @ L.T + 0.1 * np.eye(m), damping=0.2
        )
    if kind == 1:
        return rt.leaves.GoalAttractor(sigma=0.5 + rng.random())
    if kind == 2:
        return rt.leaves.Damper(w=rng.random(), eta=rng.random())
    return rt.leaves.CollisionAvoidance(epsilon=0.5, alpha=1e-3, eta=0.1)


def random_tree(seed, dim=3, max_nodes=7, fuse=True, twins=False):
    """A random tree; with ``twins`` every node gets a second, isomorphic sibling (to exercise fusion)."""
    rng = np.random.default_rng(seed)
    tree = rt.Tree(dim, fuse=fuse)
    nodes = [tree.root]
    for _ in range(int(rng.integers(1, max_nodes))):
        parent = nodes[int(rng.integers(len(nodes)))]
        child = parent.add(_random_map(rng, parent.dim))
        nodes.append(child)
        child.add(_random_leaf(rng, child.dim))
        if twins and child.dim == 1 and isinstance(child.map, rt.maps.Distance):
            twin = parent.add(rt.maps.Distance(rng.normal(size=parent.dim), 0.7))
            twin.add(child.leaves[0])
    if rng.random() < 0.5:
        tree.root.add(rt.leaves.Damper(w=0.5))
    return tree


def flattened(tree, q, qd):
    """Σ over leaves of J_totᵀ B J_tot and J_totᵀ(f − B·(J̇q̇)_tot), each leaf's chain composed by hand."""
    M, f = np.zeros((tree.dim, tree.dim)), np.zeros(tree.dim)
    A, g = np.zeros((tree.dim, tree.dim)), np.zeros(tree.dim)

    def walk(node, x, xd, J, a):
        for leaf in node.leaves:
            B, fl = leaf.metric(x, xd), leaf.force(x, xd)
            B1, grad = leaf.evaluate_first_order(x)
            B1 = np.diag(B1) if B1.ndim == 1 else B1
            M[:] += J.T @ B @ J
            f[:] += J.T @ (fl - B @ a)
            A[:] += J.T @ B1 @ J
            g[:] += J.T @ grad
        for child in node.children:
            y, Jc = child.map.value(x), child.map.jacobian(x)
            walk(child, y, Jc @ xd, Jc @ J, Jc @ a + child.map.jdot_xdot(x, xd))

    walk(tree.root, q, qd, np.eye(tree.dim), np.zeros(tree.dim))
    return M, f, A, g


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.booleans())
def test_pullback_equals_the_flattened_sum(seed, twins):
    tree = random_tree(seed, twins=twins)
    rng = np.random.default_rng(seed + 1)
    q, qd = rng.normal(size=tree.dim), rng.normal(size=tree.dim)
    M, f, A, g = flattened(tree, q, qd)
    res = tree.resolve(q, qd)
    first = tree.evaluate(q, np.zeros(tree.dim), order=1).pull.root
    if tree.plan().has_potential:
        ng = tree.natural_gradient(q)
        assert np.array_equal(ng.metric, first.matrix()) and np.array_equal(ng.gradient, first.force)
    else:  # only velocity leaves: nothing to descend
        with pytest.raises(rt.errors.NoPotentialError, match="no leaf of this tree has a potential"):
            tree.natural_gradient(q)
    scale = max(1.0, np.abs(M).max())
    np.testing.assert_allclose(res.metric, M, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(res.force, f, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(f).max()))
    np.testing.assert_allclose(first.matrix(), A, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(A).max()))
    np.testing.assert_allclose(first.force, g, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(g).max()))
    # Symmetric PSD, and each leaf's root terms add up to the total.
    np.testing.assert_allclose(res.metric, res.metric.T, atol=1e-9 * scale)
    assert np.linalg.eigvalsh(res.metric)[0] >= -1e-8 * scale
    terms = res.leaf_terms()
    np.testing.assert_allclose(sum(t.root_metric for t in terms), res.metric, atol=1e-9 * scale)


@pytest.mark.parametrize("bounds", ["both", "some"])
def test_the_pullback_through_plus_minus_one_rows_equals_the_flattened_sum(bounds):
    # Joint-limit gaps: [I; −I] when every joint is bounded both ways (summed in halves), fewer rows otherwise.
    from rmptree._tiny import tiny_robot

    robot = tiny_robot()
    if bounds == "some":
        robot.lower[1], robot.upper[3] = -np.inf, np.inf
    tree = rt.Tree(robot.dof)
    gaps = tree.root.add(rt.maps.JointLimitGaps(robot, buffer=0.05))
    gaps.add(rt.leaves.JointLimitAvoidance(length_scale=0.3))
    tree.root.add(rt.leaves.Damper(w=0.1))
    assert gaps.map.output_dim == (8 if bounds == "both" else 6)
    q, qd = robot.q0 + 0.05, np.array([0.4, -0.3, 0.2, -0.5])
    M, f, _, _ = flattened(tree, q, qd)
    res = tree.resolve(q, qd)
    np.testing.assert_allclose(res.metric, M, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(res.force, f, rtol=1e-12, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_fused_and_unfused_evaluation_agree(seed):
    fused, plain = random_tree(seed, twins=True), random_tree(seed, twins=True, fuse=False)
    rng = np.random.default_rng(seed)
    q, qd = rng.normal(size=3), rng.normal(size=3)
    a, b = fused.resolve(q, qd), plain.resolve(q, qd)
    np.testing.assert_allclose(a.metric, b.metric, rtol=1e-10, atol=1e-10 * max(1, np.abs(b.metric).max()))
    np.testing.assert_allclose(a.force, b.force, rtol=1e-10, atol=1e-10 * max(1, np.abs(b.force).max()))
    sa, sb = a.states(), b.states()
    assert sa.keys() == sb.keys()
    for key in sa:
        np.testing.assert_allclose(sa[key][1], sb[key][1], rtol=1e-12, atol=1e-12)


def test_fusion_groups_a_formation():
    from rmptree.benchmark.speed import formation

    tree, q, qd = formation()
    plan = tree.plan()
    assert sorted(g.k for _, g in plan.groups) == [10, 45]
    plain, _, _ = formation()
    plain.fuse = False
    np.testing.assert_allclose(tree.resolve(q, qd).qdd, plain.resolve(q, qd).qdd, rtol=1e-9)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_result_does_not_depend_on_the_order_children_were_added(seed):
    rng = np.random.default_rng(seed)
    specs = [(_random_map(rng, 3), _random_leaf(rng, 1)) for _ in range(4)]

    def build(order):
        tree = rt.Tree(3)
        for k in order:
            map_, leaf = specs[k]
            node = tree.root.add(map_)
            if leaf.dim is None or leaf.dim == node.dim:
                node.add(
                    rt.leaves.Damper(w=0.3)
                    if isinstance(leaf, rt.leaves.CollisionAvoidance) and node.dim > 1
                    else leaf
                )
        tree.root.add(rt.leaves.Damper(w=0.1))
        return tree

    q, qd = rng.normal(size=3), rng.normal(size=3)
    a, b = build([0, 1, 2, 3]).resolve(q, qd), build([3, 1, 0, 2]).resolve(q, qd)
    np.testing.assert_allclose(a.metric, b.metric, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.force, b.force, rtol=1e-12, atol=1e-12)


def test_a_chain_of_nodes_equals_one_compose_node():
    rng = np.random.default_rng(7)
    inner, outer = _sine_map(rng, 3, 2), rt.maps.Distance([0.3, -0.2], 0.6)
    leaf = rt.leaves.CollisionAvoidance(alpha=1e-2, eta=0.3)
    chain, single = rt.Tree(3), rt.Tree(3)
    chain.root.add(inner).add(outer).add(leaf)
    single.root.add(rt.maps.Compose(outer, inner)).add(leaf)
    for _ in range(5):
        q, qd = rng.normal(size=3), rng.normal(size=3)
        a, b = chain.resolve(q, qd), single.resolve(q, qd)
        np.testing.assert_allclose(a.metric, b.metric, rtol=1e-12)
        np.testing.assert_allclose(a.force, b.force, rtol=1e-12)


# --- the RMPflow 2-D example by hand ---------------------------------------------------------------


def test_rmpflow_2d_example_matches_a_hand_computation():
    goal, c, R = np.array([-2.5, -2.5]), np.array([0.0, 0.0]), 1.0
    tree = rt.Tree(dim=2)
    tree.root.add(rt.maps.Affine(np.eye(2), -goal)).add(rt.leaves.GoalAttractor())
    tree.root.add(rt.maps.Distance(center=c, radius=R)).add(rt.leaves.CollisionAvoidance(epsilon=0.2))
    tree.root.add(rt.leaves.Damper(w=0.1, eta=1.0))
    q, qd = np.array([2.5, 2.5]), np.array([-1.0, -1.2])

    # Goal attractor (w_u=10, w_l=1, σ=1, α=1, η=2, gain=1) on x = q − goal, identity Jacobian.
    x = q - goal
    r = np.linalg.norm(x)
    beta = np.exp(-(r**2) / 2)
    w = 9 * beta + 1
    grad_w = -beta * 9 * x
    xi = -0.5 * (qd @ qd * grad_w - 2 * qd * (qd @ grad_w))
    f_goal = -np.tanh(r) * w * x / r - 2 * w * qd - xi
    # Collision avoidance (ε=0.2, α=1e-5, η=0) on d = ‖q − c‖/R − 1, J = (q − c)ᵀ/(R‖q − c‖).
    d = np.linalg.norm(q - c) / R - 1
    J = ((q - c) / (R * np.linalg.norm(q - c)))[None, :]
    dd = float((J @ qd)[0])
    jdot = (qd @ qd - (dd * R) ** 2) / (R * np.linalg.norm(q - c))
    wc, gwc = d**-4, -4 * d**-5
    u = 0.2 + min(0, dd) * dd
    m_c = wc * u + 0.5 * dd * wc * 2 * min(0, dd)
    f_c = -1e-5 * wc * gwc - 0.5 * dd**2 * u * gwc
    M = w * np.eye(2) + m_c * J.T @ J + 0.1 * np.eye(2)
    f = f_goal + J[0] * (f_c - m_c * jdot) - 0.1 * qd
    res = tree.resolve(q, qd)
    np.testing.assert_allclose(res.metric, M, rtol=1e-12)
    np.testing.assert_allclose(res.force, f, rtol=1e-12)
    np.testing.assert_allclose(res.qdd, np.linalg.solve(M, f), rtol=1e-10)
    assert not res.singular and res.method == "cholesky"


def test_print_tree_shows_the_declaration():
    tree = rt.Tree(dim=2)
    goal = tree.root.add(rt.maps.Affine(np.eye(2), [1.0, 0.0]), name="goal")
    goal.add(rt.leaves.GoalAttractor(gain=2.0))
    tree.root.add(rt.leaves.Damper(w=0.1, eta=1.0))
    text = str(tree)
    assert text.splitlines()[0] == "Tree(dim=2)"
    assert "goal: Affine(2x2) → R^2" in text and "GoalAttractor(" in text and "gain=2" in text
    assert "Damper(w=0.1, eta=1)" in text
    assert list(tree.leaves()) == ["root/Damper", "root/goal/GoalAttractor"]


# --- solvers ---------------------------------------------------------------------------------------


def test_singular_root_metric_falls_back_and_says_so():
    tree = rt.Tree(3)
    tree.root.add(rt.maps.Select([0, 1])).add(rt.leaves.Quadratic(stiffness=1.0))
    res = tree.resolve(np.ones(3), np.zeros(3))
    assert res.singular and res.method == "pinv"
    np.testing.assert_allclose(res.qdd, [-1.0, -1.0, 0.0])
    damped = rt.Tree(3, damping=1e-3)
    damped.root.add(rt.maps.Select([0, 1])).add(rt.leaves.Quadratic(stiffness=1.0))
    res = damped.resolve(np.ones(3), np.zeros(3))
    assert res.singular and res.method == "damped"
    np.testing.assert_allclose(res.qdd, [-1.0 / 1.001, -1.0 / 1.001, 0.0])
    ng = tree.natural_gradient(np.ones(3))
    assert ng.singular and np.isfinite(ng.direction).all()


def test_the_conditioning_certificate_of_a_diagonal_root_floor_is_sound():
    # λ ≤ λ_min(M) gives rcond₁(M) ≥ λ/(√n·n·max diag M): the solve then skips LAPACK's estimate.
    from rmptree.solve import solve_metric

    rng = np.random.default_rng(4)
    certified = 0
    for _ in range(300):
        n = int(rng.integers(2, 9))
        J = rng.normal(size=(int(rng.integers(1, n + 1)), n)) * rng.lognormal(0.0, 2.0, size=n)
        d = 10.0 ** rng.uniform(-12, 1, size=n)
        M = J.T @ J + np.diag(d)
        bound = d.min() / (np.sqrt(n) * n * M.diagonal().max())
        assert bound <= 1.0 / (np.linalg.norm(M, 1) * np.linalg.norm(np.linalg.inv(M), 1)) * (1 + 1e-9)
        certified += bound > 1e-10
        f = rng.normal(size=n)
        x, singular, method = solve_metric(M, f, 1e-10, 0.0, floor=d.min())
        x0, singular0, method0 = solve_metric(M, f, 1e-10, 0.0)  # LAPACK's estimate only
        if bound > 1e-10:
            assert method == method0 == "cholesky" and np.array_equal(x, x0)
    assert 20 < certified < 280  # both ways taken
    # The Panda reach tree's root (posture and damper, diagonal) certifies its metric: 0.1 + 0.05.
    robot = rt.robots.load("panda")
    tree = rt.presets.reach(robot, [0.5, 0.3, 0.4])
    res = tree.resolve(robot.q0, np.zeros(robot.dof))
    assert res.method == "cholesky" and res.evaluation.floor == pytest.approx(0.15)


def test_natural_gradient_is_the_metric_weighted_step():
    tree = rt.Tree(2)
    K = np.diag([1.0, 4.0])
    tree.root.add(rt.leaves.Quadratic(stiffness=K, metric=np.diag([2.0, 0.5])))
    ng = tree.natural_gradient([1.0, 1.0])
    np.testing.assert_allclose(ng.gradient, [1.0, 4.0])
    np.testing.assert_allclose(ng.direction, [-0.5, -8.0])
    assert ng.potential == pytest.approx(2.5)


# --- bad input -------------------------------------------------------------------------------------


def test_a_map_that_does_not_fit_its_parent_is_refused_naming_the_node():
    tree = rt.Tree(2)
    arm = tree.root.add(rt.maps.Affine(np.ones((3, 2))), name="arm")
    with pytest.raises(ShapeError, match="root/arm"):
        arm.add(rt.maps.Affine(np.ones((2, 2))))
    with pytest.raises(ShapeError, match="root/arm"):
        arm.add(rt.leaves.Quadratic(stiffness=np.eye(2)))
    with pytest.raises(TreeError, match="root/arm"):
        arm.add("not a map")


@pytest.mark.parametrize(
    "q, qd", [(np.zeros(3), np.zeros(2)), (np.zeros(2), np.zeros(3)), ([[0.0, 0.0]], [0, 0])]
)
def test_a_state_of_the_wrong_length_is_refused(q, qd):
    tree = rt.Tree(2)
    tree.root.add(rt.leaves.Damper())
    with pytest.raises(ShapeError, match="expected shape \\(2,\\)"):
        tree.resolve(q, qd)


def test_non_finite_state_is_refused():
    tree = rt.Tree(2)
    tree.root.add(rt.leaves.Damper())
    with pytest.raises(NonFiniteError, match="state"):
        tree.resolve([np.nan, 0.0], [0.0, 0.0])
    with pytest.raises(NonFiniteError, match="state"):
        tree.natural_gradient([np.inf, 0.0])


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the NaN is the point
def test_a_map_producing_nan_is_named():
    tree = rt.Tree(2)
    bad = rt.maps.Function(
        lambda x: np.array([np.log(x[0])]),
        lambda x: np.array([[1 / x[0], 0.0]]),
        lambda x, xd: np.array([-(xd[0] ** 2) / x[0] ** 2]),
        name="log",
    )
    tree.root.add(bad, name="logmap").add(rt.leaves.Quadratic())
    with pytest.raises(NonFiniteError, match="root/logmap"):
        tree.resolve([-1.0, 0.0], [0.0, 0.0])


def test_a_user_leaf_with_a_bad_metric_is_named():
    tree = rt.Tree(2)
    leaf = rt.leaves.Function(metric=lambda x, xd: -np.eye(2), force=lambda x, xd: -x, name="upside-down")
    tree.root.add(rt.maps.Identity()).add(leaf)
    with pytest.raises(MetricError, match="upside-down"):
        tree.resolve([1.0, 0.0], [0.0, 0.0])


def test_first_order_needs_a_potential_on_every_leaf():
    tree = rt.Tree(2)
    tree.root.add(rt.leaves.Function(force=lambda x, xd: -x, name="push"))
    with pytest.raises(NoPotentialError, match="push"):
        tree.natural_gradient([1.0, 0.0])


def test_a_silent_leaf_adds_nothing_and_is_still_seen():
    # A leaf that adds nothing at this state returns leaves.silent(m); the tree skips adding its zeros.
    class Quiet(rt.leaves.Leaf):
        def evaluate(self, x, xd):
            return rt.leaves.silent(x.shape[0]) if abs(xd[0]) < 1.0 else (np.ones(x.shape[0]), -xd)

    def tree(with_quiet):
        t = rt.Tree(2)
        t.root.add(rt.maps.Affine(np.eye(2), [-1.0, 0.5])).add(rt.leaves.GoalAttractor())
        if with_quiet:
            t.root.add(rt.maps.Identity()).add(Quiet(), name="quiet")
        return t

    q = np.array([0.3, -0.2])
    for qd, quiet in (([0.5, 0.1], True), ([1.5, 0.1], False)):
        with_, without = tree(True).resolve(q, qd), tree(False).resolve(q, qd)
        assert np.array_equal(with_.metric, without.metric) == quiet
        term = [t for t in with_.leaf_terms() if t.path.endswith("quiet")][0]
        assert (not term.metric.any() and not term.root_force.any()) == quiet
    alone = rt.Tree(2)
    alone.root.add(rt.leaves.VelocityCap(1.0))  # silent at rest: nothing acts, nothing moves
    res = alone.resolve(q, [0.0, 0.0])
    assert res.singular and not res.qdd.any() and not res.metric.any()
    m, f = rt.leaves.VelocityCap(1.0).evaluate(q, np.zeros(2))  # unpacks like any (M, f)
    assert m.shape == f.shape == (2,) and not m.flags.writeable


def test_an_empty_tree_says_so():
    with pytest.raises(rt.RmpTreeError, match="no leaves"):
        rt.Tree(2).resolve([0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ShapeError):
        rt.Tree(0)


def test_each_map_is_evaluated_once_per_solve():
    calls = {"value": 0, "jacobian": 0, "jdot": 0}

    def counted(key, fn):
        def wrapper(*args):
            calls[key] += 1
            return fn(*args)

        return wrapper

    inner = _sine_map(np.random.default_rng(0), 2, 2)
    user = rt.maps.Function(
        counted("value", inner._value),
        counted("jacobian", inner._jacobian),
        counted("jdot", inner._jdot),
        input_dim=2,
        output_dim=2,
    )
    tree = rt.Tree(2)
    node = tree.root.add(user)
    node.add(rt.leaves.GoalAttractor())
    node.add(rt.maps.Distance([0.5, 0.5])).add(rt.leaves.CollisionAvoidance())
    node.add(rt.maps.Distance([-0.5, 0.5])).add(rt.leaves.CollisionAvoidance())
    tree.resolve([0.1, 0.2], [0.3, -0.1])
    assert calls == {"value": 1, "jacobian": 1, "jdot": 1}


def test_moving_a_goal_or_obstacle_between_steps_is_seen_by_fused_groups():
    from rmptree.benchmark.speed import formation

    tree, q, qd = formation()
    plain, _, _ = formation()
    plain.fuse = False
    tree.resolve(q, qd)  # builds the fused plan and its stacked parameters
    for t in (tree, plain):
        t.root.children[0].children[0].map.b = [1.0, -2.0]  # robot0's goal
        t.root.children[-1].children[0].map.center = [0.3, 0.1]  # the last pair's distance offset
        t.root.children[-1].children[0].map.radius = 0.5
    np.testing.assert_allclose(tree.resolve(q, qd).qdd, plain.resolve(q, qd).qdd, rtol=1e-9)


def test_max_acceleration_scales_qdd_and_says_so():
    tree = rt.Tree(2)
    tree.root.add(rt.leaves.Quadratic(stiffness=100.0))
    free = tree.resolve([1.0, 1.0], [0.0, 0.0])
    tree.max_acceleration = 50.0
    capped = tree.resolve([1.0, 1.0], [0.0, 0.0])
    assert not free.clamped and capped.clamped
    assert np.linalg.norm(capped.qdd) == pytest.approx(50.0)
    np.testing.assert_allclose(capped.qdd / 50.0, free.qdd / np.linalg.norm(free.qdd))
    assert not tree.resolve([0.1, 0.0], [0.0, 0.0]).clamped  # below the cap: untouched


def test_a_metric_of_subnormal_scale_still_gives_the_leaf_its_acceleration():
    """M⁻¹f does not depend on the metric's scale: a leaf with a weight of 1e-310 (subnormal) on one
    coordinate of a 2-D root (a singular root metric: the pseudoinverse path) asks for the same acceleration
    as with weight 1; the fallback solve rescales M instead of rounding its 1e-310 to zero."""
    for weight in (1.0, 1e-310):
        tree = rt.Tree(2)
        tree.root.add(rt.maps.Select([0])).add(rt.leaves.Damper(w=weight, eta=2.0))  # q̈₀ = −η·q̇₀ for any w
        res = tree.resolve([1.0, -1.0], [1.0, -0.5])
        assert res.singular
        np.testing.assert_allclose(res.qdd, [-2.0, 0.0], rtol=1e-9, atol=1e-12)
