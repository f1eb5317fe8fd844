"""Leaves: the published RMPflow formulas written out by hand, potentials against their gradients, metrics
symmetric PSD, batched evaluation equal to one-by-one, and bad parameters refused."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rmptree as rt
from rmptree.errors import MetricError, NoPotentialError, ParameterError


def goal_attractor_by_hand(x, xd, w_u=10.0, w_l=1.0, sigma=1.0, alpha=1.0, eta=2.0, gain=1.0, tol=0.005):
    """Cheng et al. 2018, appendix, term by term."""
    norm = np.linalg.norm(x)
    beta = math.exp(-(norm**2) / 2 / sigma**2)
    w = (w_u - w_l) * beta + w_l
    s = (1 - math.exp(-2 * alpha * norm)) / (1 + math.exp(-2 * alpha * norm))
    grad_phi = s / norm * w * x * gain if norm > tol else 0.0 * x
    b_xd = eta * w * xd
    grad_w = -beta * (w_u - w_l) / sigma**2 * x
    xi = -0.5 * (np.dot(xd, xd) * grad_w - 2 * xd * np.dot(xd, grad_w))
    return w * np.eye(len(x)), -grad_phi - b_xd - xi


def collision_by_hand(x, xd, epsilon=0.2, alpha=1e-5, eta=0.0):
    if x < 0:
        w, grad_w = 1e10, 0.0
    else:
        w, grad_w = 1.0 / x**4, -4.0 / x**5
    u = epsilon + min(0.0, xd) * xd
    g = w * u
    grad_u = 2 * min(0.0, xd)
    grad_phi = alpha * w * grad_w
    xi = 0.5 * xd**2 * u * grad_w
    m = min(max(g + 0.5 * xd * w * grad_u, -1e5), 1e5)
    f = min(max(-grad_phi - xi - eta * g * xd, -1e10), 1e10)
    return m, f


@pytest.mark.parametrize("params", [{}, dict(w_u=5.0, w_l=0.5, sigma=0.3, alpha=3.0, eta=1.0, gain=2.0)])
def test_goal_attractor_is_the_published_formula(params):
    rng = np.random.default_rng(0)
    leaf = rt.leaves.GoalAttractor(**params)
    for dim in (2, 3):
        for _ in range(10):
            x, xd = rng.normal(size=dim), rng.normal(size=dim)
            M, f = leaf.evaluate(x, xd)
            M_ref, f_ref = goal_attractor_by_hand(x, xd, **params)
            np.testing.assert_allclose(M, M_ref, rtol=1e-12)
            np.testing.assert_allclose(f, f_ref, rtol=1e-10, atol=1e-12)


def test_goal_attractor_has_no_pull_inside_its_tolerance():
    leaf = rt.leaves.GoalAttractor(tol=0.01)
    np.testing.assert_allclose(leaf.gradient(np.array([0.005, 0.0])), [0.0, 0.0])
    assert leaf.potential(np.array([0.005, 0.0])) == 0.0


@pytest.mark.parametrize("x", [0.05, 0.3, 1.0, 2.5, -0.1])
@pytest.mark.parametrize("xd", [-2.0, -0.1, 0.0, 0.7])
@pytest.mark.parametrize("params", [{}, dict(epsilon=1e-8, alpha=1e-3, eta=0.5)])
def test_collision_avoidance_is_the_published_formula(x, xd, params):
    M, f = rt.leaves.CollisionAvoidance(**params).evaluate(np.array([x]), np.array([xd]))
    m_ref, f_ref = collision_by_hand(x, xd, **params)
    np.testing.assert_allclose(M, [m_ref], rtol=1e-12)  # the diagonal
    np.testing.assert_allclose(f, [f_ref], rtol=1e-12)


def test_collision_avoidance_vector_path_equals_scalar_path():
    leaf = rt.leaves.CollisionAvoidance(eta=0.3)
    x, xd = np.array([0.2, 1.5, -0.3, 0.7]), np.array([-1.0, 0.4, -0.2, 0.0])
    M, f = leaf.metric(x, xd), leaf.force(x, xd)
    for k in range(4):
        m1, f1 = leaf.evaluate(x[k : k + 1], xd[k : k + 1])
        assert M[k, k] == pytest.approx(m1[0]) and f[k] == pytest.approx(f1[0])
    assert np.count_nonzero(M - np.diag(np.diag(M))) == 0


def test_collision_avoidance_only_acts_when_approaching():
    leaf = rt.leaves.CollisionAvoidance(epsilon=0.0, alpha=0.0)
    M_away, f_away = leaf.evaluate(np.array([0.5]), np.array([0.5]))
    M_in, f_in = leaf.evaluate(np.array([0.5]), np.array([-0.5]))
    assert M_away[0] == 0.0 and f_away[0] == pytest.approx(0.0, abs=0.0) or f_away[0] > 0
    assert M_in[0] > 0 and f_in[0] > 0  # pushes the distance up


def test_damper():
    damper = rt.leaves.Damper(w=2.0, eta=3.0)
    M, f = damper.evaluate(np.zeros(3), np.array([1.0, -1.0, 0.5]))
    np.testing.assert_allclose(M, [2.0, 2.0, 2.0])  # w·I, handed over as its diagonal
    np.testing.assert_allclose(damper.metric(np.zeros(3)), 2.0 * np.eye(3))
    np.testing.assert_allclose(f, [-6.0, 6.0, -3.0])


def test_quadratic():
    K = np.array([[2.0, 0.5], [0.5, 1.0]])
    leaf = rt.leaves.Quadratic(stiffness=K, metric=[3.0, 1.0], damping=0.5)
    x, xd = np.array([1.0, -2.0]), np.array([0.2, 0.4])
    M, f = leaf.evaluate(x, xd)
    np.testing.assert_allclose(M, np.diag([3.0, 1.0]))
    np.testing.assert_allclose(f, -K @ x - 0.5 * xd)
    assert leaf.potential(x) == pytest.approx(0.5 * x @ K @ x)


def _fd_gradient(fn, x, h=1e-6):
    return np.array([(fn(x + h * e) - fn(x - h * e)) / (2 * h) for e in np.eye(len(x))])


@pytest.mark.parametrize(
    "leaf, x",
    [
        (rt.leaves.GoalAttractor(), np.array([0.7, -0.4])),
        (rt.leaves.GoalAttractor(sigma=0.2, alpha=4.0, gain=3.0), np.array([2.0, 1.0, -0.5])),
        (rt.leaves.GoalAttractor(), np.array([40.0, 30.0])),  # far from the goal: the quadrature's range
        (rt.leaves.CollisionAvoidance(alpha=1e-3), np.array([0.6])),
        (rt.leaves.Quadratic(stiffness=[1.0, 4.0]), np.array([0.3, -0.2])),
    ],
)
def test_potential_gradient_is_the_gradient_of_the_potential(leaf, x):
    grad = leaf.gradient(x)
    np.testing.assert_allclose(_fd_gradient(leaf.potential, x), grad, rtol=1e-5, atol=1e-8)


finite = st.floats(-5, 5, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6))
def test_builtin_metrics_are_symmetric_psd(values):
    x, xd = np.array(values[:3]), np.array(values[3:])
    for leaf in (
        rt.leaves.GoalAttractor(),
        rt.leaves.Damper(),
        rt.leaves.CollisionAvoidance(eta=1.0),
        rt.leaves.Quadratic(metric=[1.0, 2.0, 0.0]),
    ):
        M, f = leaf.metric(x, xd), leaf.force(x, xd)
        assert np.isfinite(M).all() and np.isfinite(f).all()
        np.testing.assert_allclose(M, M.T)
        assert np.linalg.eigvalsh(M)[0] >= -1e-9 * max(1.0, np.abs(M).max())


@pytest.mark.parametrize(
    "leaf",
    [
        rt.leaves.GoalAttractor(sigma=0.5),
        rt.leaves.CollisionAvoidance(eta=0.2),
        rt.leaves.Damper(w=0.3),
        rt.leaves.Quadratic(stiffness=[[2.0, 0.1], [0.1, 1.0]], metric=2.0, damping=0.3),
    ],
    ids=lambda leaf: type(leaf).__name__,
)
def test_batched_leaf_equals_one_by_one(leaf):
    rng = np.random.default_rng(3)
    X, Xd = rng.uniform(0.1, 2.0, size=(6, 2)), rng.normal(size=(6, 2))
    batch = type(leaf).batched([leaf] * 6)
    M, F = batch.evaluate(X, Xd)
    M1, G = batch.evaluate_first_order(X)
    for k in range(6):
        Mk, Fk = leaf.metric(X[k], Xd[k]), leaf.force(X[k], Xd[k])
        Bk, Gk = leaf.evaluate_first_order(X[k])
        Bk = np.diag(Bk) if Bk.ndim == 1 else Bk
        np.testing.assert_allclose(M[k], Mk, rtol=1e-12)
        np.testing.assert_allclose(F[k], Fk, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(M1[k], Bk, rtol=1e-12)
        np.testing.assert_allclose(G[k], Gk, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(
    "make, word",
    [
        (lambda: rt.leaves.GoalAttractor(sigma=0.0), "sigma"),
        (lambda: rt.leaves.GoalAttractor(gain=-1.0), "gain"),
        (lambda: rt.leaves.CollisionAvoidance(epsilon=float("nan")), "epsilon"),
        (lambda: rt.leaves.Damper(w=-2), "w"),
        (lambda: rt.leaves.Quadratic(stiffness=[[1.0, 2.0], [0.0, 1.0]]), "symmetric"),
        (lambda: rt.leaves.Quadratic(metric=[[1.0, 0.0], [0.0, -1.0]]), "positive"),
        (lambda: rt.leaves.Function(), "at least one"),
    ],
)
def test_bad_leaf_parameters_are_refused(make, word):
    with pytest.raises((ParameterError, MetricError), match=word):
        make()


def test_function_leaf_defaults_and_validation():
    leaf = rt.leaves.Function(potential=lambda x: float(x @ x), name="bowl")
    np.testing.assert_allclose(leaf.gradient(np.array([1.0, 2.0])), [2.0, 4.0], rtol=1e-6)
    M, f = leaf.evaluate(np.array([1.0, 2.0]), np.zeros(2))
    np.testing.assert_allclose(M, np.eye(2))
    np.testing.assert_allclose(f, [-2.0, -4.0], rtol=1e-6)
    bad = rt.leaves.Function(
        metric=lambda x, xd: np.array([[1.0, 2.0], [0.0, 1.0]]), force=lambda x, xd: -x, name="skewed"
    )
    with pytest.raises(MetricError, match="skewed"):
        bad.evaluate(np.ones(2), np.zeros(2))
    with pytest.raises(NoPotentialError):
        rt.leaves.Function(force=lambda x, xd: -x).potential(np.ones(2))
