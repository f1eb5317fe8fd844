"""Every formula written twice for speed (a Python-float twin of a numpy formula) agrees with it.

The twins kept are those `rmptree bench` shows paying ≥ 10 % on their case (the 2-D example of `bench
core`): the goal attractor, the RMPflow collision leaf and the point distance on small vectors, and the scalar
node's pullback. Each is checked here against the numpy form on random inputs."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import rmptree as rt
from rmptree.maps import distance
from rmptree.terms import Dense

seeds = st.integers(0, 2**32 - 1)


def close(a, b):
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * max(1.0, float(np.abs(b).max(initial=0.0))))


@settings(max_examples=80, deadline=None)
@given(seeds, st.integers(1, 4), st.floats(0.0, 0.2))
def test_goal_attractor_floats_equal_its_numpy_formula(seed, m, tol):
    rng = np.random.default_rng(seed)
    leaf = rt.leaves.GoalAttractor(
        w_u=rng.uniform(1, 30),
        w_l=rng.uniform(0.1, 1),
        sigma=rng.uniform(0.05, 2),
        alpha=rng.uniform(0.5, 10),
        eta=rng.uniform(0, 30),
        gain=rng.uniform(0, 20),
        tol=tol,
    )
    X, Xd = rng.normal(size=(5, m)) * rng.uniform(0.01, 3), rng.normal(size=(5, m))
    w, F = leaf.stacked(X, Xd)
    _, G = leaf.stacked(X, None)
    for k in range(5):
        M, f = leaf.evaluate(X[k], Xd[k])
        close(M, w[k] * np.eye(m))
        close(f, F[k])
        close(leaf.evaluate_first_order(X[k])[1], G[k])


@settings(max_examples=80, deadline=None)
@given(seeds)
def test_collision_avoidance_scalar_equals_its_array_formula(seed):
    rng = np.random.default_rng(seed)
    leaf = rt.leaves.CollisionAvoidance(
        epsilon=rng.uniform(0, 1), alpha=rng.uniform(0, 1e-3), eta=rng.uniform(0, 2)
    )
    x = np.concatenate([rng.uniform(-0.5, 3.0, size=20), [0.0, 1e-9, -1e-9]])
    xd = rng.normal(size=x.size)
    m, f = leaf._arrays(x, xd)
    for k in range(x.size):
        mk, fk = leaf._scalar(float(x[k]), float(xd[k]))
        close(np.array([mk, fk]), np.array([m[k], f[k]]))
        M1, f1 = leaf.evaluate(x[k : k + 1], xd[k : k + 1])  # the scalar path, through the public call
        close(M1, [[m[k]]])


@settings(max_examples=80, deadline=None)
@given(seeds, st.integers(1, 16))
def test_distance_floats_equal_its_numpy_formula(seed, n):
    rng = np.random.default_rng(seed)
    c, R = rng.normal(size=n), rng.uniform(0.1, 3)
    d = rt.maps.Distance(c, R)
    X, Xd = rng.normal(size=(6, n)), rng.normal(size=(6, n))
    X[0] = c  # at the centre: J and J̇ẋ are zero in both
    y, J, a = distance.stacked(X, Xd, np.tile(c, (6, 1)), np.full(6, R))
    for k in range(6):
        yk, Jk, ak = d.evaluate(X[k], Xd[k])
        close(yk, y[k]), close(Jk, J[k]), close(ak, a[k])


@settings(max_examples=80, deadline=None)
@given(seeds, st.integers(1, 7), st.booleans())
def test_scalar_pullback_equals_the_matrix_formula(seed, n, curving):
    rng = np.random.default_rng(seed)
    J, m, f, a = rng.normal(size=(1, n)), rng.uniform(0, 5), rng.normal(size=1), rng.normal(size=1)
    up = Dense(np.array([[m]]), f).pull(J, a if curving else None)
    force = f - m * a if curving else f
    close(up.metric, J.T @ (m * J))
    close(up.force, J.T @ force)
