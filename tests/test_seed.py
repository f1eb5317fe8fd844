"""The seed's facts (Ratliff 2014, "the geometry of smooth maps"), each as a test that could fail.

- Eq. 8: the tree's natural gradient with an identity-metric leaf is −(JᵀJ)⁻¹Jᵀ∇ψ (Sections 4.2, 5, 6).
- End of Section 4.2: the implicit (Section 2.2) and parametric (Eq. 8) walks of one surface follow the
  same ambient path to first order in the step.
- Covariance (Sections 4.2, 5): reparameterising the root leaves the natural-gradient path unchanged to
  first order, and changes the plain gradient's path.
- Footnote 3: Euler walks of an implicit surface drift off it by O(step); re-projection removes the drift;
  Runge-Kutta drifts far less.
- Sections 2.1 / 4.1, Figures 1-2: where the Jacobian loses rank the natural gradient stays finite (the
  pseudoinverse), and the walks go through.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import rmptree as rt
from rmptree import surfaces as sf

L1, L2 = 1.0, 0.8  # the planar arm's link lengths
R = 1.0  # the sphere's radius


# ----------------------------------------------------------------------------------------------------
# Maps and potentials
# ----------------------------------------------------------------------------------------------------


def arm_fk(q):
    """Planar 2-link arm: the end-effector position."""
    a, b = q[0], q[0] + q[1]
    return np.array([L1 * np.cos(a) + L2 * np.cos(b), L1 * np.sin(a) + L2 * np.sin(b)])


def arm_jac(q):
    a, b = q[0], q[0] + q[1]
    return np.array(
        [
            [-L1 * np.sin(a) - L2 * np.sin(b), -L2 * np.sin(b)],
            [L1 * np.cos(a) + L2 * np.cos(b), L2 * np.cos(b)],
        ]
    )


def sphere_phi(q):
    """Spherical angles (θ, ϕ) ↦ the sphere of radius R (singular at the poles θ = 0, π)."""
    t, p = q
    return R * np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])


def sphere_jac(q):
    t, p = q
    return R * np.array(
        [
            [np.cos(t) * np.cos(p), -np.sin(t) * np.sin(p)],
            [np.cos(t) * np.sin(p), np.sin(t) * np.cos(p)],
            [-np.sin(t), 0.0],
        ]
    )


ARM = rt.maps.Function(arm_fk, arm_jac, input_dim=2, output_dim=2, name="arm")
SPHERE_PARAM = rt.maps.Function(sphere_phi, sphere_jac, input_dim=2, output_dim=3, name="sphere")
# The same sphere as a zero set, g(x) = ‖x‖² − R².
SPHERE_IMPLICIT = rt.maps.Function(
    lambda x: np.array([x @ x - R * R]),
    lambda x: 2.0 * x[None, :],
    input_dim=3,
    output_dim=1,
    name="sphere_implicit",
)
# A closed curve: the unit sphere ∩ the cylinder (x − 0.3)² + y² = 0.5² (seed Figure 1 top right).
CURVE = rt.maps.Function(
    lambda x: np.array([x @ x - 1.0, (x[0] - 0.3) ** 2 + x[1] ** 2 - 0.25]),
    lambda x: np.array([2.0 * x, [2.0 * (x[0] - 0.3), 2.0 * x[1], 0.0]]),
    input_dim=3,
    output_dim=2,
    name="curve",
)
CURVE_X0 = np.array([0.8, 0.0, 0.6])  # on the curve: 0.64 + 0.36 = 1 and 0.5² = 0.25

G3 = np.array([0.3, 1.4, -0.9])  # the ambient goal, off the sphere
Q0 = np.array([1.0, -1.2])  # start (θ, ϕ) on the sphere, away from the poles; the path avoids them too


def goal_potential(goal):
    """ψ(x) = ½‖x − goal‖² and ∇ψ = x − goal."""
    goal = np.asarray(goal, dtype=float)
    return (lambda x: 0.5 * float((x - goal) @ (x - goal))), (lambda x: x - goal)


def goal_leaf(goal):
    """The goal as a leaf with the identity metric (the seed's B = I)."""
    psi, grad = goal_potential(goal)
    return rt.leaves.Function(potential=psi, gradient=grad)


def tree_on(*maps, goal, dim=2):
    """A chain root → maps[0] → maps[1] → ... with the goal leaf at its end (seed Eq. 9)."""
    tree = rt.Tree(dim=dim)
    node = tree.root
    for m in maps:
        node = node.add(m)
    node.add(goal_leaf(goal))
    return tree


def ambient(phi, q_path):
    return np.array([phi.value(q) for q in q_path])


# ----------------------------------------------------------------------------------------------------
# Eq. 8: the natural gradient is −(JᵀJ)⁻¹Jᵀ∇ψ
# ----------------------------------------------------------------------------------------------------

ARM_GOAL = np.array([0.9, 0.7])
ARM_TREE = tree_on(ARM, goal=ARM_GOAL)
ANGLE = st.floats(-np.pi, np.pi, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(ANGLE, ANGLE)
def test_arm_natural_gradient_is_eq8(q1, q2):
    assume(abs(np.sin(q2)) > 0.1)  # away from the stretched / folded singularities
    q = np.array([q1, q2])
    J, grad = arm_jac(q), arm_fk(q) - ARM_GOAL
    res = ARM_TREE.natural_gradient(q)
    by_hand = -np.linalg.solve(J.T @ J, J.T @ grad)  # Eq. 8, the left pseudoinverse written out
    assert not res.singular
    np.testing.assert_allclose(res.metric, J.T @ J, rtol=1e-12, atol=1e-12)  # the pullback of B = I (Sec. 6)
    np.testing.assert_allclose(res.gradient, J.T @ grad, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(res.direction, by_hand, rtol=1e-9, atol=1e-9 * (1 + np.abs(by_hand).max()))
    # A square full-rank J: the ambient step is v = −∇ψ itself, the goal pulls straight.
    np.testing.assert_allclose(J @ res.direction, -grad, atol=1e-9)


def test_natural_gradient_steps_along_the_projected_ambient_direction():
    """On the sphere (J tall), J·direction = −U∥U∥ᵀ∇ψ (Sec. 4.2) = −V⊥V⊥ᵀ∇ψ of the implicit sphere (2.2)."""
    tree = tree_on(SPHERE_PARAM, goal=G3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = np.array([rng.uniform(0.3, np.pi - 0.3), rng.uniform(-np.pi, np.pi)])
        x = sphere_phi(q)
        res = tree.natural_gradient(q)
        U = sf.tangent_basis(SPHERE_PARAM, q, kind="parametric")  # column space of J_φ
        V = sf.tangent_basis(SPHERE_IMPLICIT, x, kind="implicit")  # null space of J_g
        assert U.shape == V.shape == (3, 2)
        np.testing.assert_allclose(U @ U.T, V @ V.T, atol=1e-12)  # one tangent space, two representations
        np.testing.assert_allclose(sphere_jac(q) @ res.direction, -(V @ V.T) @ (x - G3), atol=1e-12)
        np.testing.assert_allclose(res.direction, -np.linalg.pinv(sphere_jac(q)) @ (x - G3), atol=1e-12)


# ----------------------------------------------------------------------------------------------------
# Section 4.2: implicit and parametric walks agree to first order
# ----------------------------------------------------------------------------------------------------

STEPS = (0.04, 0.02, 0.01)


def _halving_ratios(values):
    return [a / b for a, b in zip(values, values[1:])]


def test_first_steps_agree():
    """From the same start both walks step along the same tangent: the parametric step's direction in x is
    exactly the implicit one's; its chord φ(q + εδq) − φ(q) leaves that tangent by an angle O(ε)."""
    psi, grad = goal_potential(G3)
    x0 = sphere_phi(Q0)
    V = sf.tangent_basis(SPHERE_IMPLICIT, x0)
    angles = []
    for eps in (1e-2, 1e-3):
        imp = sf.walk_implicit(SPHERE_IMPLICIT, x0, grad, step=eps, max_steps=1)
        par = sf.walk_parametric(SPHERE_PARAM, Q0, grad, step=eps, max_steps=1)
        np.testing.assert_allclose(imp.path[1] - x0, -eps * V @ V.T @ grad(x0), atol=1e-15)  # ‖v‖ < 1 here
        ambient_direction = sphere_jac(Q0) @ par.descent.directions[0]
        np.testing.assert_allclose(ambient_direction, -V @ V.T @ grad(x0), atol=1e-12)
        a, b = imp.path[1] - imp.path[0], par.path[1] - par.path[0]
        angles.append(np.arccos(min(1.0, a @ b / np.linalg.norm(a) / np.linalg.norm(b))))
    # Measured 4.7e-3 and 4.7e-4: linear in ε.
    assert angles[0] < 1e-2 and 9.0 < angles[0] / angles[1] < 11.0, angles


@pytest.mark.parametrize("reproject", [False, True], ids=["euler", "euler+reproject"])
def test_implicit_and_parametric_walks_trace_the_same_path(reproject):
    psi, grad = goal_potential(G3)
    target = R * G3 / np.linalg.norm(G3)  # the sphere's point nearest the goal, where both must stop
    gaps = []
    for eps in STEPS:
        imp = sf.walk_implicit(
            SPHERE_IMPLICIT, sphere_phi(Q0), grad, potential=psi, step=eps, reproject=reproject
        )
        par = sf.walk_parametric(SPHERE_PARAM, Q0, grad, potential=psi, step=eps)
        assert imp.converged and par.converged
        assert np.linalg.norm(par.path[-1] - target) < 1e-5
        assert np.linalg.norm(imp.path[-1] - target) < 1.5 * eps  # the implicit one has drifted outward
        gaps.append(sf.path_distance(imp.path, par.path))
    # First order: the gap halves with the step (measured 0.082, 0.041, 0.021 plain; 0.012, 0.006, 0.003
    # re-projected) and is small.
    for ratio in _halving_ratios(gaps):
        assert 1.7 < ratio < 2.3, gaps
    assert gaps[-1] < 3.0 * STEPS[-1], gaps


def test_path_distance_sees_a_different_path():
    """The comparison is not blind: the plain-gradient walk of the sphere (Sec. 5) is a different curve."""
    psi, grad = goal_potential(G3)
    nat = sf.walk_parametric(SPHERE_PARAM, Q0, grad, step=0.01)
    plain = sf.walk_parametric(SPHERE_PARAM, Q0, grad, step=0.01, metric="euclidean")
    # Measured 0.076, against 0.003-0.02 between the two natural walks above at this step.
    assert sf.path_distance(nat.path, plain.path) > 0.05


def test_walks_take_a_leaf_rayleigh_quotient():
    """ψ = ½xᵀKx on the unit sphere: both walks descend the Rayleigh quotient to K's smallest eigenvector."""
    leaf = rt.leaves.Quadratic(stiffness=[3.0, 1.0, 2.0])
    imp = sf.walk_implicit(SPHERE_IMPLICIT, sphere_phi(Q0), leaf, step=0.02, reproject=True)
    par = sf.walk_parametric(SPHERE_PARAM, Q0, leaf, step=0.02)
    assert imp.converged and par.converged
    for w in (imp, par):
        np.testing.assert_allclose(np.abs(w.path[-1]), [0.0, 1.0, 0.0], atol=1e-5)
        np.testing.assert_allclose(w.potential, [leaf.potential(x) for x in w.path])
        assert np.all(np.diff(w.potential) <= 1e-12)  # a descent
    assert np.sign(imp.path[-1, 1]) == np.sign(par.path[-1, 1])  # the same one of ±e₂


# ----------------------------------------------------------------------------------------------------
# Covariance: reparameterising the root
# ----------------------------------------------------------------------------------------------------

# Two reparameterisations q = h(s) of the sphere's angles, with their inverses to map the start.
BEND = rt.maps.Function(
    lambda s: np.array([s[0] + 0.3 * s[1] ** 2, s[1]]),
    lambda s: np.array([[1.0, 0.6 * s[1]], [0.0, 1.0]]),
    input_dim=2,
    output_dim=2,
    name="bend",
)
SCALE = rt.maps.Affine(np.diag([3.0, 0.2]), name="scale")
REPARAMETERISATIONS = {
    "bend": (BEND, lambda q: np.array([q[0] - 0.3 * q[1] ** 2, q[1]])),
    "scale": (SCALE, lambda q: q / np.array([3.0, 0.2])),
}


@pytest.mark.parametrize("name", REPARAMETERISATIONS)
def test_natural_gradient_direction_is_covariant(name):
    """Pointwise: the direction at s is J_h⁻¹ times the direction at q = h(s); the plain gradient's is not."""
    h, h_inv = REPARAMETERISATIONS[name]
    tree_q, tree_s = tree_on(SPHERE_PARAM, goal=G3), tree_on(h, SPHERE_PARAM, goal=G3)
    rng = np.random.default_rng(1)
    for _ in range(10):
        q = np.array([rng.uniform(0.3, np.pi - 0.3), rng.uniform(-np.pi, np.pi)])
        s = h_inv(q)
        Jh = h.jacobian(s)
        rq, rs = tree_q.natural_gradient(q), tree_s.natural_gradient(s)
        np.testing.assert_allclose(Jh @ rs.direction, rq.direction, atol=1e-10)
        # The plain gradient transforms as a covector (g_s = J_hᵀ g_q), so its step J_h(−g_s) ≠ −g_q.
        np.testing.assert_allclose(rs.gradient, Jh.T @ rq.gradient, atol=1e-12)
        assert np.linalg.norm(Jh @ -rs.gradient - -rq.gradient) > 0.05 * np.linalg.norm(rq.gradient)


@pytest.mark.parametrize("name", REPARAMETERISATIONS)
def test_reparameterised_root_keeps_the_natural_path_and_moves_the_plain_one(name):
    h, h_inv = REPARAMETERISATIONS[name]
    s0 = h_inv(Q0)
    tree_q, tree_s = tree_on(SPHERE_PARAM, goal=G3), tree_on(h, SPHERE_PARAM, goal=G3)

    def task_paths(metric, eps):
        dq = tree_q.descend(Q0, step=eps, tol=1e-6, max_steps=4000, metric=metric)
        ds = tree_s.descend(s0, step=eps, tol=1e-6, max_steps=4000, metric=metric)
        # Compared at equal arc length in x: the step rule measures ‖v‖ in the root's own coordinates, so
        # the two trees move at different speeds along the same curve.
        return sf.path_distance(ambient(SPHERE_PARAM, dq.q), ambient(SPHERE_PARAM, h_inv_path(ds.q)))

    def h_inv_path(s_path):
        return np.array([h.value(s) for s in s_path])

    natural = [task_paths("natural", eps) for eps in (0.02, 0.01)]
    plain = [task_paths("euclidean", eps) for eps in (0.02, 0.01)]
    # Natural: first-order agreement (the gap halves with the step and is O(step)).
    assert natural[1] < 0.6 * natural[0] and natural[1] < 1.0 * 0.01, natural
    # Plain: a different curve, and shrinking the step does not close the gap.
    assert plain[1] > 0.1 and plain[1] > 0.8 * plain[0], plain


# ----------------------------------------------------------------------------------------------------
# Footnote 3: drift of the implicit walk
# ----------------------------------------------------------------------------------------------------

SURFACES = {
    "sphere": (SPHERE_IMPLICIT, sphere_phi(Q0), G3),
    "curve": (CURVE, CURVE_X0, np.array([-0.4, 0.9, -0.5])),
}


@pytest.mark.parametrize("name", SURFACES)
def test_implicit_walk_drift(name):
    g, x0, goal = SURFACES[name]
    psi, grad = goal_potential(goal)
    euler = [sf.walk_implicit(g, x0, grad, step=eps, max_steps=3000) for eps in STEPS]
    drift = [w.drift.max() for w in euler]
    assert all(w.drift[0] < 1e-12 for w in euler)  # starts on the surface
    # Euler drift grows with the step, ~linearly (O(ε²) per step, ~1/ε steps).
    for ratio in _halving_ratios(drift):
        assert 1.6 < ratio < 2.4, drift
    assert drift[0] > 1e-3, drift
    for eps, d in zip(STEPS, drift):
        rk4 = sf.walk_implicit(g, x0, grad, step=eps, max_steps=3000, method="rk4")
        back = sf.walk_implicit(g, x0, grad, step=eps, max_steps=3000, reproject=True)
        assert rk4.drift.max() < 1e-3 * d, (eps, rk4.drift.max(), d)
        assert back.drift.max() <= 1e-8, back.drift.max()
        assert back.correction.max() > 0  # it did re-project
        assert rk4.converged and back.converged


def test_parametric_walk_cannot_drift():
    """Sec. 4.2: walking in q there is no possibility of falling off the surface."""
    psi, grad = goal_potential(G3)
    w = sf.walk_parametric(SPHERE_PARAM, Q0, grad, step=0.04)
    assert np.abs(np.linalg.norm(w.path, axis=1) - R).max() < 1e-12


# ----------------------------------------------------------------------------------------------------
# Rank loss (Sections 2.1, 4.1; Figure 1 bottom, Figure 2 right)
# ----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("q2", [0.0, 1e-9, np.pi], ids=["stretched", "nearly-stretched", "folded"])
def test_arm_singularity_gives_finite_pseudoinverse_direction(q2):
    q = np.array([0.4, q2])
    res = ARM_TREE.natural_gradient(q)
    assert res.singular and res.method == "pinv"
    assert np.isfinite(res.direction).all()
    # (JᵀJ)⁺Jᵀ = J⁺: the minimum-norm least-squares step, bounded by ‖∇ψ‖/σ_max.
    J, grad = arm_jac(q), arm_fk(q) - ARM_GOAL
    np.testing.assert_allclose(res.direction, -np.linalg.pinv(J, rcond=1e-5) @ grad, atol=1e-6)
    sigma_max = np.linalg.svd(J, compute_uv=False)[0]
    assert np.linalg.norm(res.direction) <= np.linalg.norm(grad) / sigma_max + 1e-9


PINCH_A, PINCH_K = 0.5, 0.5


def pinch_radius(u):
    d = max(0.0, abs(u) - PINCH_A)
    return PINCH_K * d * d, 2.0 * PINCH_K * d * np.sign(u)


def pinch_phi(q):
    r, _ = pinch_radius(q[0])
    return np.array([q[0], r * np.cos(q[1]), r * np.sin(q[1])])


def pinch_jac(q):
    r, dr = pinch_radius(q[0])
    c, s = np.cos(q[1]), np.sin(q[1])
    return np.array([[1.0, 0.0], [dr * c, -r * s], [dr * s, r * c]])


# A tube around the x-axis that pinches into a thread for |u| < 0.5: rank 2 outside, rank 1 inside.
PINCH = rt.maps.Function(pinch_phi, pinch_jac, input_dim=2, output_dim=3, name="pinch")
PINCH_GOAL = np.array([1.8, 0.3, 0.2])


def test_pinched_surface_natural_gradient_is_finite_in_the_thread():
    tree = tree_on(PINCH, goal=PINCH_GOAL)
    for q in ([0.0, 0.3], [0.3, 2.0], [-0.5, -1.0]):
        res = tree.natural_gradient(np.array(q))
        assert res.singular and np.isfinite(res.direction).all()
        assert res.direction[1] == 0.0  # v does not move the point: the pseudoinverse leaves it alone
        assert res.direction[0] == pytest.approx(-(q[0] - PINCH_GOAL[0]))


def test_walk_through_the_pinch():
    """Figure 2 right: the walk enters the 1-D thread (rank 1, pseudoinverse) and comes out the other side."""
    psi, grad = goal_potential(PINCH_GOAL)
    w = sf.walk_parametric(PINCH, np.array([-1.6, 0.3]), grad, potential=psi, step=0.02, max_steps=3000)
    assert w.converged and np.isfinite(w.q).all()
    assert w.q[-1, 0] > PINCH_A  # through the thread
    thread = np.abs(w.q[:, 0]) < PINCH_A
    assert thread.sum() > 20
    assert (w.rank[thread] == 1).all() and w.singular[thread].all()
    assert (w.rank[~thread & (np.abs(w.q[:, 0]) > PINCH_A + 0.05)] == 2).all()
    assert np.all(np.diff(w.potential) <= 1e-12)  # still a descent
    # Converged to a point where the ambient gradient is normal to the surface.
    x = w.path[-1]
    assert np.linalg.norm(sf.tangent_basis(PINCH, w.q[-1], kind="parametric").T @ (x - PINCH_GOAL)) < 1e-5


def test_implicit_walk_mixed_dimension():
    """Figure 1 bottom: g: R³ → R², J of rank 2 (a 1-D curve) except in a region of rank 1 (a 2-D patch)."""

    def b(u):
        d = max(0.0, abs(u) - PINCH_A)
        return d * d, 2.0 * d * np.sign(u)

    g = rt.maps.Function(
        lambda x: np.array([x[2], b(x[0])[0] * x[1]]),
        lambda x: np.array([[0.0, 0.0, 1.0], [b(x[0])[1] * x[1], b(x[0])[0], 0.0]]),
        input_dim=3,
        output_dim=2,
    )
    goal = np.array([0.0, 0.5, 0.0])  # on the 2-D patch
    psi, grad = goal_potential(goal)
    w = sf.walk_implicit(g, np.array([-1.5, 0.0, 0.0]), grad, step=0.01)
    assert w.converged and np.linalg.norm(w.path[-1] - goal) < 1e-5
    outside = np.abs(w.path[:, 0]) > PINCH_A + 1e-6
    assert outside.any() and (w.rank[outside] == 2).all() and (w.rank[~outside] == 1).all()
    assert np.abs(w.path[outside, 1]).max() == 0.0  # on the curve: only along x
    assert w.drift.max() < 1e-12
