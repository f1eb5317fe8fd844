"""Property-based tests over random trees of random nonlinear maps and every built-in leaf family (issue 6,
section 2), where ``test_tree.py`` (pullback = flattened sum, child order, chain = composition, fusion) and
``test_seed.py`` (the reparameterisation on two fixed maps) stop:

- the resolve is finite, and every metric (each leaf's, in its own space, and the root's) is symmetric PSD, for
  random parameters of GoalAttractor, Damper, Quadratic, CollisionAvoidance, ObstacleAvoidance,
  JointLimitAvoidance, PostureTarget, VelocityCap, AxisTarget and the lula leaves, on random Distance /
  Affine / Compose / Stack / Function maps, at random states (including states past contact);
- the same for the first-order solve of the leaves that have a potential;
- a random reparameterisation of the root q = h(s) leaves the natural-gradient step unchanged in task space to
  first order (the gap between the two steps is O(ε²)), and leaves the resolved acceleration unchanged exactly;
- every built-in leaf and robot-free map, given garbage for any one parameter, is built or raises an
  RmpTreeError (nothing else escapes).

Trees are drawn by Hypothesis (so a failure shrinks to a small tree); the maps' matrices from a drawn seed.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, note, settings
from hypothesis import strategies as st

import rmptree as rt
from rmptree import leaves, maps
from rmptree.errors import NoPotentialError, RmpTreeError
from rmptree.leaves import lula

PROPERTY = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
pos = st.floats(0.05, 5.0)  # a positive parameter
nonneg = st.floats(0.0, 5.0)


# --- random maps ------------------------------------------------------------------------------------------


def sine_map(rng, n: int, m: int) -> maps.Function:
    """y = sin(Ax) + Bx, with its analytic Jacobian and J̇ẋ."""
    A, B = rng.normal(size=(m, n)), 0.3 * rng.normal(size=(m, n))
    return maps.Function(
        lambda x: np.sin(A @ x) + B @ x,
        lambda x: np.cos(A @ x)[:, None] * A + B,
        lambda x, xd: -np.sin(A @ x) * (A @ xd) ** 2,
        input_dim=n,
        output_dim=m,
        name="sine",
    )


@st.composite
def a_map(draw, n: int) -> maps.Map:
    """A random map from Rⁿ: a Distance, an Affine, a Compose or a Stack of them, or a sine map."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(["distance", "affine", "compose", "stack", "sine", "inside"]))
    m = draw(st.integers(1, 3))
    radius = draw(st.floats(0.2, 2.0))
    if kind == "distance":
        return maps.Distance(rng.normal(size=n), radius)
    if kind == "affine":
        return maps.Affine(rng.normal(size=(m, n)), rng.normal(size=m))
    if kind == "compose":
        return maps.Compose(maps.Distance(rng.normal(size=m), radius), maps.Affine(rng.normal(size=(m, n))))
    if kind == "stack":
        return maps.Stack([maps.Distance(rng.normal(size=n), radius), maps.Affine(rng.normal(size=(m, n)))])
    if kind == "inside":  # 1 − ‖x − c‖/R: the distance to the wall of a ball, from inside
        return maps.Compose(maps.Affine([[-1.0]]), maps.Distance(rng.normal(size=n), radius))
    return sine_map(rng, n, m)


# --- random leaves ----------------------------------------------------------------------------------------

GDS = "gds"  # geometric, with a potential: the first-order solver takes them
ALL = "all"  # also the lula leaves (acceleration policies, no potential) and the velocity caps


@st.composite
def a_leaf(draw, m: int, family: str = ALL) -> leaves.Leaf:
    """A built-in leaf for a node of dimension m, with random parameters in their valid ranges."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kinds = ["goal", "damper", "quadratic", "collision", "obstacle", "joint_limits", "posture"]
    if m == 3:
        kinds.append("axis")
    if family == ALL:
        kinds += ["cap", "lula_target", "lula_cspace", "lula_limits", "lula_cap", "lula_damping"]
        kinds += ["lula_collision"] + (["lula_axis"] if m in (3, 6) else [])
    kind = draw(st.sampled_from(kinds))
    if kind == "goal":
        return leaves.GoalAttractor(
            w_u=draw(pos) + 1.0,
            w_l=draw(pos),
            sigma=draw(pos),
            alpha=draw(pos),
            eta=draw(nonneg),
            gain=draw(pos),
        )
    if kind == "damper":
        return leaves.Damper(w=draw(pos), eta=draw(nonneg))
    if kind == "quadratic":
        L = rng.normal(size=(m, m))
        metric = draw(st.sampled_from(["scalar", "matrix"]))
        return leaves.Quadratic(
            stiffness=draw(pos),
            metric=draw(pos) if metric == "scalar" else L @ L.T + 0.05 * np.eye(m),
            damping=draw(nonneg),
        )
    if kind == "collision":
        return leaves.CollisionAvoidance(epsilon=draw(pos), alpha=draw(st.floats(0, 1e-2)), eta=draw(nonneg))
    if kind == "obstacle":
        ell = draw(st.floats(0.01, 0.5))
        return leaves.ObstacleAvoidance(
            length_scale=ell,
            cutoff=ell * draw(st.floats(1.5, 10.0)),
            weight=draw(pos),
            epsilon=draw(pos),
            gain=draw(nonneg) * 10,
            damping=draw(nonneg),
            soften=draw(st.floats(0.02, 1.0)),
            brake=draw(st.none() | pos),
            lookahead=draw(st.floats(0.05, 0.95)),
        )
    if kind == "joint_limits":
        return leaves.JointLimitAvoidance(
            length_scale=draw(st.floats(0.01, 0.5)),
            weight=draw(pos),
            epsilon=draw(pos),
            gain=draw(nonneg) * 10,
            damping=draw(nonneg),
            soften=draw(st.floats(0.02, 1.0)),
        )
    if kind == "posture":
        return leaves.PostureTarget(
            rng.normal(size=m),
            weight=draw(pos),
            gain=draw(nonneg),
            damping=draw(nonneg),
            threshold=draw(st.none() | pos),
        )
    if kind == "axis":
        return leaves.AxisTarget(
            rng.normal(size=3) + 0.1, weight=draw(pos), gain=draw(nonneg), damping=draw(nonneg)
        )
    if kind == "cap":
        return leaves.VelocityCap(
            draw(pos), onset=draw(st.floats(0.0, 0.95)), weight=draw(pos), gain=draw(nonneg)
        )
    if kind == "lula_target":
        return lula.TargetAttractor(
            kp=draw(nonneg) * 10,
            kd=draw(nonneg) * 10,
            eps=draw(pos) / 10,
            alpha_length=draw(pos) / 10,
            min_alpha=draw(st.floats(0.0, 1.0)),
            max_metric=draw(nonneg) * 1000,
            min_metric=draw(nonneg) * 1000,
            boost=draw(nonneg) * 5,
            boost_length=draw(pos) / 10,
        )
    if kind == "lula_cspace":
        return lula.CSpaceTarget(
            rng.normal(size=m),
            metric=draw(nonneg) * 10,
            kp=draw(nonneg) * 10,
            kd=draw(nonneg) * 10,
            robust_threshold=draw(pos),
            inertia=draw(nonneg),
        )
    if kind == "lula_limits":
        return lula.JointLimits(
            metric=draw(nonneg) * 100,
            length_scale=draw(pos) / 10,
            exploder_eps=draw(pos) / 100,
            velocity_gate_length=draw(pos) / 10,
            damper=draw(nonneg) * 10,
            potential_gain=draw(nonneg),
            potential_length=draw(pos) / 10,
            potential_eps=draw(pos) / 100,
        )
    if kind == "lula_cap":
        vmax = draw(pos)
        return lula.VelocityCap(vmax, region=vmax * draw(st.floats(0.05, 1.0)), gain=draw(nonneg) * 100)
    if kind == "lula_damping":
        return lula.Damping(kd=draw(nonneg) * 10, metric=draw(nonneg) * 10, inertia=draw(nonneg) * 10)
    if kind == "lula_collision":
        return lula.CollisionAvoidance(
            repulsion_gain=draw(nonneg) * 100,
            repulsion_length=draw(pos) / 10,
            damping_gain=draw(nonneg) * 10,
            damping_length=draw(pos) / 10,
            velocity_gate_length=draw(pos) / 10,
            modulation_radius=draw(pos),
            metric=draw(nonneg) * 1000,
            exploder_length=draw(pos) / 10,
            exploder_eps=draw(pos) / 100,
        )
    return lula.AxisTarget(rng.normal(size=3) + 0.1, kp=draw(nonneg) * 10, kd=draw(nonneg), metric=draw(pos))


# --- random trees -----------------------------------------------------------------------------------------


@st.composite
def a_tree(draw, family: str = ALL, damper: bool = False, dim: int | None = None) -> rt.Tree:
    """A random tree: 1-5 mapped nodes under a root of dimension 1-3, each node with 0-2 leaves (the last
    node added gets at least one); with ``damper`` the root always carries a Damper (a regular root metric)."""
    n = dim if dim is not None else draw(st.integers(1, 3))
    tree = rt.Tree(n)
    nodes = [tree.root]
    for k in range(draw(st.integers(1, 5))):
        parent = draw(st.sampled_from(nodes))
        child = parent.add(draw(a_map(parent.dim)))
        nodes.append(child)
        for _ in range(draw(st.integers(1 if k == 0 else 0, 2))):
            child.add(draw(a_leaf(child.dim, family)))
    for _ in range(draw(st.integers(0, 1))):
        tree.root.add(draw(a_leaf(n, family)))
    if damper:
        tree.root.add(leaves.Damper(w=draw(st.floats(0.1, 2.0)), eta=draw(nonneg)))
    return tree


def states(n: int):
    return st.tuples(
        st.lists(st.floats(-3, 3), min_size=n, max_size=n), st.lists(st.floats(-3, 3), min_size=n, max_size=n)
    ).map(lambda qs: (np.array(qs[0]), np.array(qs[1])))


def assert_symmetric_psd(M: np.ndarray, what: str) -> None:
    assert np.isfinite(M).all(), f"{what}: not finite"
    scale = max(1.0, float(np.abs(M).max()))
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-9 * scale, err_msg=f"{what}: not symmetric")
    lowest = float(np.linalg.eigvalsh(0.5 * (M + M.T))[0])
    assert lowest >= -1e-9 * scale, f"{what}: not PSD (smallest eigenvalue {lowest:.3g}, scale {scale:.3g})"


# --- the resolve is finite, metrics symmetric PSD ------------------------------------------------------------


@PROPERTY
@given(st.data())
def test_resolve_is_finite_and_every_metric_symmetric_psd(data):
    tree = data.draw(a_tree(ALL))
    note(str(tree))
    q, qd = data.draw(states(tree.dim))
    res = tree.resolve(q, qd)
    assert np.isfinite(res.qdd).all() and np.isfinite(res.force).all()
    assert_symmetric_psd(res.metric, "root metric")
    for term in res.leaf_terms(root=False):
        assert_symmetric_psd(term.metric, f"{term.path} metric at x={term.x}, xd={term.xd}")
        assert np.isfinite(term.force).all(), f"{term.path}: force not finite at x={term.x}, xd={term.xd}"


@PROPERTY
@given(st.data())
def test_natural_gradient_is_finite_and_its_metric_symmetric_psd(data):
    tree = data.draw(a_tree(GDS))
    note(str(tree))
    q, _ = data.draw(states(tree.dim))
    if not tree.plan().has_potential:  # dampers only: nothing to descend, said as such
        with pytest.raises(NoPotentialError):
            tree.natural_gradient(q)
        return
    ng = tree.natural_gradient(q)
    assert np.isfinite(ng.gradient).all() and np.isfinite(ng.direction).all()
    assert np.isfinite(ng.potential)
    assert_symmetric_psd(ng.metric, "root metric (first order)")
    for term in ng.leaf_terms(root=False):
        assert_symmetric_psd(term.metric, f"{term.path} metric at x={term.x}")
    # The direction descends: ψ decreases along it (to first order, −gᵀA⁺g ≤ 0).
    assert float(ng.gradient @ ng.direction) <= 1e-9 * max(1.0, float(ng.gradient @ ng.gradient))


# --- reparameterising the root ------------------------------------------------------------------------------


@st.composite
def a_reparameterisation(draw, n: int) -> maps.Function:
    """q = h(s) = A s + c ⊙ sin(B s) + b on Rⁿ, a diffeomorphism: σ_min(A) ≥ 0.5 > ‖diag(c) B‖."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    A = 2.0 * np.eye(n) + rng.uniform(-0.5, 0.5, size=(n, n)) / n
    B = rng.uniform(-1.0, 1.0, size=(n, n))
    c = rng.uniform(-0.1, 0.1, size=n) / n
    b = rng.normal(size=n)
    return maps.Function(
        lambda s: A @ s + c * np.sin(B @ s) + b,
        lambda s: A + (c * np.cos(B @ s))[:, None] * B,
        lambda s, sd: -c * np.sin(B @ s) * (B @ sd) ** 2,
        input_dim=n,
        output_dim=n,
        name="h",
    )


def reparameterised(tree: rt.Tree, h: maps.Map) -> rt.Tree:
    """The same tree on s, q = h(s): a root whose only child is h, carrying the original root's subtree."""
    out = rt.Tree(tree.dim)
    top = out.root.add(h, name="q")

    def copy(src, dst):
        for leaf in src.leaves:
            dst.add(leaf)
        for child in src.children:
            copy(child, dst.add(child.map, name=child.name))

    copy(tree.root, top)
    return out


def task_states(tree: rt.Tree, q: np.ndarray) -> np.ndarray:
    """Every node's value at q, concatenated (the task-space point the step lands on)."""
    st_ = tree.natural_gradient(q).states()
    return np.concatenate([x for path, (x, _) in sorted(st_.items()) if path != "root"])


@PROPERTY
@given(st.data())
def test_reparameterising_the_root_keeps_the_natural_gradient_step_to_first_order(data):
    """With q = h(s): the s-tree's direction maps to the q-tree's (J_h v_s = v_q), and the task-space points the
    two steps reach agree to O(ε²): halving ε quarters the gap. (test_seed checks two fixed h on one map.)"""
    tree = data.draw(a_tree(GDS, damper=True))
    note(str(tree))
    assume(tree.plan().has_potential)  # dampers alone: no first-order step (NoPotentialError, tested above)
    h = data.draw(a_reparameterisation(tree.dim))
    tree_s = reparameterised(tree, h)
    s0, _ = data.draw(states(tree.dim))
    q0 = h.value(s0)
    ng_q, ng_s = tree.natural_gradient(q0), tree_s.natural_gradient(s0)
    assume(np.linalg.cond(ng_q.metric) < 1e8)
    vq, vs = ng_q.direction, ng_s.direction
    scale = max(1.0, float(np.abs(vq).max()))
    np.testing.assert_allclose(h.jacobian(s0) @ vs, vq, rtol=1e-6, atol=1e-8 * scale)
    assume(np.linalg.norm(vq) > 1e-6)  # a step to take

    def gap(eps):
        step = eps / np.linalg.norm(vq)
        return float(
            np.abs(task_states(tree, q0 + step * vq) - task_states(tree, h.value(s0 + step * vs))).max()
        )

    g1, g2 = gap(1e-3), gap(5e-4)
    assert g2 <= 0.3 * g1 + 1e-11, (g1, g2)  # quadratic in ε (a first-order gap would halve)
    assert g1 <= 1e-3  # and small next to the step


@PROPERTY
@given(st.data())
def test_reparameterising_the_root_keeps_the_resolved_acceleration(data):
    """RMPflow is covariant too: with q = h(s), q̇ = J_h ṡ, the q-tree's q̈ equals J_h s̈ + J̇_h ṡ, for every
    leaf family (the pullback does not care whether a leaf is geometric)."""
    tree = data.draw(a_tree(ALL, damper=True))
    note(str(tree))
    h = data.draw(a_reparameterisation(tree.dim))
    tree_s = reparameterised(tree, h)
    s, sd = data.draw(states(tree.dim))
    q, Jh = h.value(s), h.jacobian(s)
    res_q, res_s = tree.resolve(q, Jh @ sd), tree_s.resolve(s, sd)
    assume(np.linalg.cond(res_q.metric) < 1e8)
    qdd = Jh @ res_s.qdd + h.jdot_xdot(s, sd)
    scale = max(1.0, float(np.abs(res_q.qdd).max()))
    np.testing.assert_allclose(qdd, res_q.qdd, rtol=1e-6, atol=1e-7 * scale)


def test_a_root_metric_too_small_to_invert_gives_a_finite_flagged_result():
    """Found by the resolve property: a leaf with a positive but subnormal weight (a metric scalar of 1e-93 on
    lula.JointLimits, gated by e⁻⁵⁰⁰ while moving away) makes a root metric of ~1e-313, whose
    pseudoinverse overflowed (1/σ = inf) and gave q̈ = inf·0 = NaN. Such singular values now count as zero."""
    tree = rt.Tree(1)
    tree.root.add(leaves.Damper(w=4e-313, eta=0.0))
    res = tree.resolve([0.0], [1.0])
    assert res.singular and np.isfinite(res.qdd).all()
    tree = rt.Tree(1)
    tree.root.add(lula.JointLimits(metric=1e-93))  # moving away at 10 rad/s: M = 1e-93·e⁻⁵⁰⁰/50 ≈ 1e-312
    res = tree.resolve([0.5], [10.0])
    assert 0 < res.metric[0, 0] < 1e-308 and np.isfinite(res.qdd).all()


# --- constructors: garbage in, rmptree's error out ------------------------------------------------------------

CONSTRUCTORS = {  # each built-in leaf and robot-free map, with the arguments it needs
    leaves.GoalAttractor: {},
    leaves.Damper: {},
    leaves.Quadratic: {},
    leaves.CollisionAvoidance: {},
    leaves.ObstacleAvoidance: {},
    leaves.JointLimitAvoidance: {},
    leaves.PostureTarget: {"target": [0.0, 0.0]},
    leaves.VelocityCap: {"max_velocity": 1.0},
    leaves.AxisTarget: {},
    lula.TargetAttractor: {},
    lula.AxisTarget: {},
    lula.CSpaceTarget: {"target": [0.0, 0.0]},
    lula.JointLimits: {},
    lula.VelocityCap: {},
    lula.Damping: {},
    lula.CollisionAvoidance: {},
    maps.Identity: {},
    maps.Distance: {"center": [0.0, 0.0]},
    maps.Affine: {"A": np.eye(2)},
    maps.Select: {"indices": [0]},
}
GARBAGE = [
    "abc", None, [1, 2], [[1, 2], [3]], {"a": 1}, float("nan"), float("inf"), -1.0, 0.0, 10**400, True,
    np.array([1.0, -1.0]), object(),
]  # fmt: skip
KNOWN: set = set()  # (class, parameter) pairs still escaping with a builtin error; none left


def _constructor_cases():
    for cls in CONSTRUCTORS:
        for param in inspect.signature(cls.__init__).parameters:
            if param in ("self", "name"):
                continue
            marks = ()
            if (cls, param) in KNOWN:
                marks = pytest.mark.xfail(
                    strict=True, raises=(TypeError, ValueError, OverflowError), reason="not validated yet"
                )
            yield pytest.param(
                cls, param, marks=marks, id=f"{cls.__module__.split('.')[-1]}.{cls.__name__}.{param}"
            )


@pytest.mark.parametrize("cls, param", list(_constructor_cases()))
def test_constructors_refuse_garbage_with_rmptrees_own_errors(cls, param):
    """A wrong type, NaN, inf, a negative, a huge integer, a ragged list... for each parameter in turn: the
    object is built (the value was acceptable) or an RmpTreeError says why not; nothing else escapes."""
    for bad in GARBAGE:
        try:
            cls(**{**CONSTRUCTORS[cls], param: bad})
        except RmpTreeError:
            pass
