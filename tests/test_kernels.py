"""The compiled hot path (``rmptree._jit``): each kernel against its formula written here in numpy, the batch
forms against the single ones, and bad input refused before a kernel reads it (numba checks no bounds)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rmptree as rt
from rmptree.errors import ShapeError
from rmptree.maps import distance
from rmptree.terms import Dense, Diagonal

seeds = st.integers(0, 2**32 - 1)


def close(a, b):
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * max(1.0, float(np.abs(b).max(initial=0.0))))


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(1, 4), st.floats(0.0, 0.2))
def test_goal_attractor_one_state_and_many_are_the_formula(seed, m, tol):
    rng = np.random.default_rng(seed)
    p = dict(w_u=rng.uniform(1, 30), w_l=rng.uniform(0.1, 1), sigma=rng.uniform(0.05, 2))
    p |= dict(alpha=rng.uniform(0.5, 10), eta=rng.uniform(0, 30), gain=rng.uniform(0, 20), tol=tol)
    leaf = rt.leaves.GoalAttractor(**p)
    X, Xd = rng.normal(size=(5, m)) * rng.uniform(0.01, 3), rng.normal(size=(5, m))
    w, F = leaf.stacked(X, Xd)
    for k in range(5):
        x, v = X[k], Xd[k]
        r = np.linalg.norm(x)
        beta = np.exp(-r * r / (2 * p["sigma"] ** 2))
        wk = (p["w_u"] - p["w_l"]) * beta + p["w_l"]
        grad_phi = p["gain"] * wk * np.tanh(p["alpha"] * r) / r * x if r > tol else 0 * x
        grad_w = -beta * (p["w_u"] - p["w_l"]) / p["sigma"] ** 2 * x
        xi = -0.5 * (v @ v * grad_w - 2 * v * (v @ grad_w))
        M, f = leaf.evaluate(x, v)
        (
            close(M, wk * np.eye(m)),
            close(f, -grad_phi - p["eta"] * wk * v - xi),
            close(F[k], f),
            close(w[k], wk),
        )
        close(leaf.evaluate_first_order(x)[1], grad_phi)


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(1, 16))
def test_distance_one_and_many_are_the_formula(seed, n):
    rng = np.random.default_rng(seed)
    c, R = rng.normal(size=n), rng.uniform(0.1, 3)
    d = rt.maps.Distance(c, R)
    X, Xd = rng.normal(size=(6, n)), rng.normal(size=(6, n))
    X[0] = c  # at the centre: J and J̇ẋ are zero
    y, J, a = distance.stacked(X, Xd, np.tile(c, (6, 1)), np.full(6, R))
    for k in range(6):
        diff, r = X[k] - c, np.linalg.norm(X[k] - c)
        yk, Jk, ak = d.evaluate(X[k], Xd[k])
        close(yk, [r / R - 1]), close(y[k], yk), close(J[k], Jk), close(a[k], ak)
        if k:
            u = diff / r
            close(Jk, (u / R)[None]), close(ak, [(Xd[k] @ Xd[k] - (u @ Xd[k]) ** 2) / (R * r)])
        else:
            assert not Jk.any() and not ak.any()


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(1, 40), st.integers(1, 9), st.booleans())
def test_pullbacks_are_jt_m_j_and_jt_f_minus_m_curvature(seed, m, n, curving):
    rng = np.random.default_rng(seed)
    J, f, a = rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=m)
    A = rng.normal(size=(m, m))
    for term, M in ((Dense(A @ A.T, f), A @ A.T), (Diagonal(np.abs(a) + 0.1, f), np.diag(np.abs(a) + 0.1))):
        up = term.pull(J, a if curving else None)
        close(up.metric, J.T @ M @ J)
        close(up.force, J.T @ (f - M @ a if curving else f))
        assert np.array_equal(up.metric, up.metric.T)


@settings(max_examples=60, deadline=None)
@given(seeds)
def test_the_step_box_is_its_formula(seed):
    rng = np.random.default_rng(seed)
    n = 7
    limits = rt.Limits(
        -np.full(n, 2.0), np.full(n, 2.0), rng.uniform(1, 3, n), acceleration=rng.uniform(5, 20, n)
    )
    box = rt.feasible.StepBox(limits, 1e-3)
    q, qd = rng.uniform(-2.2, 2.2, n), rng.uniform(-1.2, 1.2, n) * limits.velocity
    a, v, h, c = limits.acceleration, limits.velocity, 1e-3, limits.acceleration * (1.5e-3 + limits.reaction)
    speed = lambda x: np.minimum(np.sqrt(np.maximum(2 * a * x + c * c, 0)) - c, v)  # noqa: E731
    expected = np.stack([np.minimum((speed(2 - q) - qd) / h, a), np.minimum((speed(q + 2) + qd) / h, a)])
    qdd = rng.normal(size=n) * 20
    raw, inside = box.check(q, qd, qdd)
    close(raw, expected)
    assert inside == bool((expected[0] >= qdd).all() and (expected[1] >= -qdd).all())
    assert not box.check(q, qd, np.zeros(0))[1]


def test_a_kernel_fed_wrong_shapes_raises_the_librarys_error_not_a_crash():
    leaf = rt.leaves.ObstacleAvoidance()
    with pytest.raises(ShapeError, match="differ in shape"):
        leaf.evaluate(np.ones(3), np.ones(2))
    with pytest.raises(ShapeError, match="length scales"):
        rt.leaves.JointLimitAvoidance(length_scale=[0.1, 0.2]).evaluate(np.ones(3), np.ones(3))
    with pytest.raises(ShapeError):
        rt.leaves.PostureTarget(np.zeros(3)).evaluate(np.ones(4), np.ones(4))
    with pytest.raises(ShapeError):
        rt.leaves.VelocityCap([1.0, 2.0]).evaluate(np.ones(2), np.ones(3))
    with pytest.raises(ShapeError):
        rt.maps.Distance([0.0, 0.0]).evaluate(np.ones(3), np.ones(3))
    with pytest.raises(ShapeError):
        rt.leaves.GoalAttractor().evaluate(np.ones(3), np.ones(2))


def test_kernels_load_from_numbas_cache_in_a_new_process():
    """A second import compiles nothing: the kernels come from the cache (the first import of this test
    session compiled them, or found them compiled)."""
    code = "import rmptree, rmptree._jit as j; print(j.compile_seconds())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert float(out.stdout) < 5.0 and "compiling" not in out.stderr


@pytest.mark.parametrize("kind", ["sphere", "box", "capsule", "cylinder", "plane"])
def test_each_kinds_pair_terms_from_python_are_its_compiled_formula(kind):
    """``Obstacle.pair_terms`` and ``signed_distance`` (one vectorised call from Python) against the compiled
    ``primitives.pair`` of the obstacle's own ``kernel_row``, point by point, with ḋ = n·v and
    d̈ = n·a + vᵀ(∇n)v. (The formulas themselves are checked against fcl, dense surface sampling and finite
    differences in tests/test_world.py and tests/test_obstacles.py.)"""
    from rmptree.world import Box, Capsule, Cylinder, Plane, Sphere
    from rmptree.world.primitives import pair

    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q if np.linalg.det(Q) > 0 else -Q
    shape = {
        "sphere": lambda: Sphere([0.1, -0.2, 0.3], 0.15),
        "box": lambda: Box([0.1, -0.2, 0.3], [0.2, 0.3, 0.4], rotation=Q),
        "capsule": lambda: Capsule([0.1, -0.2, 0.3], [0.3, 0.1, 0.2], 0.05),
        "cylinder": lambda: Cylinder([0.1, -0.2, 0.3], 0.15, 0.4, rotation=Q),
        "plane": lambda: Plane([0.1, 0, 0.2], [0.3, -0.2, 1.0]),
    }[kind]()
    code, column = shape.kernel_row()
    cols = np.ascontiguousarray(column[:, None])
    x = np.concatenate([0.5 * rng.normal(size=(400, 3)), shape.position + 0.02 * rng.normal(size=(20, 3))])
    v, a = rng.normal(size=x.shape), rng.normal(size=x.shape)
    d_py, n_py, c_py = type(shape).pair_terms(x, shape.parameters(), v)
    d_sd, n_sd = shape.signed_distance(x)
    np.testing.assert_array_equal(d_py, d_sd)
    np.testing.assert_array_equal(n_py, n_sd)
    for k in range(len(x)):
        d, n0, n1, n2, c, rate, acc = pair(x[k], v[k], a[k], cols, 0, code)
        n = np.array([n0, n1, n2])
        assert d == d_py[k] and c == c_py[k]
        np.testing.assert_array_equal(n, n_py[k])
        assert rate == pytest.approx(n @ v[k], abs=1e-12) and acc == pytest.approx(n @ a[k] + c, abs=1e-9)
    assert (d_py < 0).any() and (d_py > 0).any()
