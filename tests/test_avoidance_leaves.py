"""The obstacle-avoidance leaves of both families: their formulas by hand, a range that ends smoothly (no jump
when a pair enters or leaves the active set), pushes that are finite at and past contact, the geometric
leaf's potential and energy balance, and refusals of bad parameters."""

import math

import numpy as np
import pytest

import rmptree as rt
from rmptree import leaves
from rmptree.errors import ParameterError
from rmptree.leaves import lula


def barrier_by_hand(x, xd, ell, rc, mu, eps, kappa, eta, delta):
    """ObstacleAvoidance's docstring, one scalar at a time (x ≥ 0)."""

    def w(z):
        z = min(max(z, 0.0), rc)
        return mu * (1 - z / rc) ** 2 / (z / ell + delta) ** 4

    h = 1e-7
    dw = (w(x + h) - w(x - h)) / (2 * h)
    a2 = min(0.0, xd) ** 2
    u = eps + a2
    metric = w(x) * (eps + 2 * a2)
    force = -0.25 * kappa * ell**2 * eps * dw - 0.5 * xd * xd * u * dw - eta * w(x) * u * xd
    return metric, force


@pytest.mark.parametrize(
    "params",
    [
        dict(),
        dict(length_scale=0.02, cutoff=0.1, weight=2.0, epsilon=0.5, gain=10.0, damping=3.0, soften=0.2),
    ],
)
def test_obstacle_avoidance_is_its_formula(params):
    leaf = leaves.ObstacleAvoidance(**params)
    p = dict(length_scale=0.085, cutoff=0.3, weight=300.0, epsilon=7e-4, gain=5.0, damping=0.0, soften=0.1)
    p.update(params)
    rng = np.random.default_rng(3)
    x = rng.uniform(0.001, 0.9 * p["cutoff"], 12)
    xd = rng.normal(size=12)
    m, f = leaf.evaluate(x, xd)
    assert m.shape == f.shape == (12,)  # a diagonal metric: one value per pair
    for i in range(12):
        mi, fi = barrier_by_hand(
            x[i],
            xd[i],
            p["length_scale"],
            p["cutoff"],
            p["weight"],
            p["epsilon"],
            p["gain"],
            p["damping"],
            p["soften"],
        )
        assert m[i] == pytest.approx(mi, rel=1e-9)
        assert f[i] == pytest.approx(fi, rel=1e-5, abs=1e-9)


def test_obstacle_avoidance_fades_out_smoothly_at_its_cutoff():
    leaf = leaves.ObstacleAvoidance(cutoff=0.3)
    x = np.array([0.3 - 1e-4, 0.3, 0.3 + 1e-4, 0.5, 3.0])
    for v in (0.0, -1.0, 1.0):
        m, f = leaf.evaluate(x, np.full(5, v))
        assert np.all(m[1:] == 0.0) and np.all(f[1:] == 0.0)  # silent at and beyond the cutoff
        m_mid, f_mid = leaf.evaluate(np.array([0.15]), np.array([v]))
        assert m[0] < 1e-6 * m_mid[0] and abs(f[0]) < 1e-2 * abs(f_mid[0])  # nearly so just inside: no jump
    # w and w' are continuous at the cutoff: the metric and force just inside scale as (rc − x)² and (rc − x).
    m1, f1 = leaf.evaluate(np.array([0.3 - 1e-3]), np.zeros(1))
    m2, f2 = leaf.evaluate(np.array([0.3 - 2e-3]), np.zeros(1))
    assert m2[0] / m1[0] == pytest.approx(4.0, rel=0.05) and f2[0] / f1[0] == pytest.approx(2.0, rel=0.05)


@pytest.mark.parametrize(
    "leaf", [leaves.ObstacleAvoidance(), lula.CollisionAvoidance()], ids=["rmpflow", "lula"]
)
def test_avoidance_pushes_finitely_at_and_past_contact(leaf):
    x = np.array([0.0, -0.0, 1e-12, -1e-3, -0.05, -1.0, 1e-300, 0.01])
    for v in (0.0, -10.0, -1e3):
        m, f = leaf.evaluate(x, np.full(x.shape, v))
        assert np.isfinite(m).all() and np.isfinite(f).all()
        assert np.all(m > 0.0) and np.all(f > 0.0)  # at rest or closing in: every push is outwards
    near, far = leaf.evaluate(np.array([0.01, 0.1]), np.array([-0.5, -0.5]))[0]
    assert near > far > 0.0  # the metric grows towards the obstacle


def test_obstacle_avoidance_metric_rises_only_while_approaching():
    leaf = leaves.ObstacleAvoidance()
    x = np.full(3, 0.03)
    m, f = leaf.evaluate(x, np.array([-1.0, 0.0, 1.0]))
    assert m[0] > m[1] == m[2]  # moving away: the metric at rest ε·w
    # The curvature term ½ẋ²·u·w' (of the metric's x-dependence) pushes out at any speed, most when closing.
    assert f[0] > f[2] > f[1] > 0.0


def test_obstacle_avoidance_potential_and_energy():
    leaf = leaves.ObstacleAvoidance(gain=5.0)
    rng = np.random.default_rng(1)
    h = 1e-7
    for x in rng.uniform(0.002, 0.29, 10):
        fd = (leaf.potential(np.array([x + h])) - leaf.potential(np.array([x - h]))) / (2 * h)
        assert leaf.gradient(np.array([x]))[0] == pytest.approx(fd, rel=1e-5)
        assert leaf.force(np.array([x]))[0] == pytest.approx(-fd, rel=1e-5)  # at rest f = −∇Φ
    # A GDS: undriven, ½ẋ²·w·u + Φ is conserved (no damping): thrown at the obstacle, it bounces back.
    tree = rt.Tree(1)
    tree.root.add(leaf)

    def energy(x, v):
        w, _ = leaf._weights(np.array([x]))
        return 0.5 * float(w[0]) * (leaf.epsilon + min(0.0, v) ** 2) * v * v + leaf.potential(np.array([x]))

    traj = rt.rollout(
        tree,
        [0.2],
        [-1.0],
        dt=2e-4,
        steps=20000,
        method="rk4",
        stop=lambda t, q, qd, r: q[0] > 0.2 and qd[0] > 0,
    )
    assert traj.stopped == "stop rule" and traj.q.min() > 0.0  # never touched
    E = np.array([energy(q[0], v[0]) for q, v in zip(traj.q, traj.qd)])
    np.testing.assert_allclose(E, E[0], rtol=1e-4)  # RK4 at 0.2 ms: 1e-5 off after the bounce


def braking_by_hand(x, xd, brake, lookahead, **p):
    """ObstacleAvoidance's braking-distance form, from its docstring, one scalar at a time: the GDS metric
    m = g + ½ẋ·∂g/∂ẋ of g = w(x̃(x, ẋ))·u(ẋ) by a finite difference in ẋ, and the plain form's force at x̃."""
    ell, rc, mu, eps, kappa, delta = (p[k] for k in ("ell", "rc", "mu", "eps", "kappa", "delta"))

    def w(z):
        z = min(max(z, 0.0), rc)
        return mu * (1 - z / rc) ** 2 / (z / ell + delta) ** 4

    def distance(x, v):
        a2, xp = min(0.0, v) ** 2, max(x, 0.0)
        return x - (lookahead * xp * a2 / (a2 + 2 * brake * lookahead * xp) if a2 else 0.0)

    def g(x, v):
        return w(distance(x, v)) * (eps + min(0.0, v) ** 2)

    h = 1e-7
    xt = distance(x, xd)
    metric = g(x, xd) + 0.5 * xd * (g(x, xd + h) - g(x, xd - h)) / (2 * h)
    dw = (w(xt + h) - w(xt - h)) / (2 * h)
    force = -dw * (0.25 * kappa * ell**2 * eps + 0.5 * xd * xd * (eps + min(0.0, xd) ** 2))
    return metric, force


def test_obstacle_avoidance_with_a_braking_distance_is_its_formula():
    leaf = leaves.ObstacleAvoidance(brake=1.5, lookahead=0.4)
    p = dict(ell=0.085, rc=0.3, mu=300.0, eps=7e-4, kappa=5.0, delta=0.1)
    rng = np.random.default_rng(4)
    x = rng.uniform(0.002, 0.25, 16)
    xd = -np.abs(rng.normal(size=16))  # closing: the braking distance matters
    m, f = leaf.evaluate(x, xd)
    for i in range(16):
        mi, fi = braking_by_hand(x[i], xd[i], 1.5, 0.4, **p)
        assert m[i] == pytest.approx(mi, rel=1e-5)
        assert f[i] == pytest.approx(fi, rel=1e-5)
    # At rest or moving away, and past contact, it is the plain form exactly; closing, it weighs more.
    plain = leaves.ObstacleAvoidance()
    for v in (0.0, 0.3, 2.0):
        for a, b in zip(leaf.evaluate(x, np.full(16, v)), plain.evaluate(x, np.full(16, v))):
            np.testing.assert_array_equal(a, b)
    below = np.array([-0.01, -1e-4, 0.0])
    for a, b in zip(leaf.evaluate(below, np.full(3, -0.5)), plain.evaluate(below, np.full(3, -0.5))):
        np.testing.assert_array_equal(a, b)
    assert np.all(leaf.evaluate(x, xd)[0] > plain.evaluate(x, xd)[0])
    # x̃ ≥ (1 − λ)x: however fast the approach, the barrier is one on x (finite, pushing out).
    fast_m, fast_f = leaf.evaluate(x, np.full(16, -50.0))
    assert np.all(np.isfinite(fast_m)) and np.all(fast_m > 0.0) and np.all(fast_f > 0.0)


def test_obstacle_avoidance_with_a_braking_distance_never_gains_energy():
    """Thrown at the obstacle alone, the braking form turns back without touching, and
    E = ½w(x̃)·u·ẋ² + Φ(x) never increases: a GDS with a damping that acts only while closing. (Alone only
    the ask matters, not the metric: it turns back at 2.8 cm where the plain form, whose ask the window
    inflates in the outer part of the range, turns at 4.9 cm; in a tree the larger metric is what counts.)"""
    braking = leaves.ObstacleAvoidance(gain=5.0, brake=1.0)
    tree = rt.Tree(1)
    tree.root.add(braking)
    traj = rt.rollout(
        tree, [0.25], [-0.6], dt=2e-4, steps=20000, method="rk4", stop=lambda t, q, qd, r: qd[0] > 0
    )

    def energy(x, v):
        a2 = min(0.0, v) ** 2
        lam_x = braking.lookahead * max(x, 0.0)
        xt = x - (lam_x * a2 / (a2 + 2.0 * braking.brake * lam_x) if a2 else 0.0)
        w, _ = braking._weights(np.array([xt]))
        return 0.5 * float(w[0]) * (braking.epsilon + a2) * v * v + braking.potential(np.array([x]))

    assert traj.stopped == "stop rule" and traj.q.min() > 0.02
    E = np.array([energy(q[0], v[0]) for q, v in zip(traj.q, traj.qd)])
    assert np.all(np.diff(E) <= 1e-9 * E[0]) and E[-1] < 0.99 * E[0]


def test_lula_collision_avoidance_is_its_formula():
    p = dict(repulsion_gain=800.0, repulsion_length=0.01, damping_gain=50.0, damping_length=0.04)
    p.update(velocity_gate_length=0.01, modulation_radius=0.5, metric=10000.0)
    p.update(exploder_length=0.02, exploder_eps=0.001)
    leaf = lula.CollisionAvoidance(**p)
    rng = np.random.default_rng(5)
    x, xd = rng.uniform(0.0, 0.7, 10), 0.05 * rng.normal(size=10)
    m, f = leaf.evaluate(x, xd)
    for xi, vi, mi, fi in zip(x, xd, m, f):
        a = 800 * math.exp(-0.5 * (xi / 0.01) ** 2) + 50 * math.exp(-0.5 * (xi / 0.04) ** 2) * max(0.0, -vi)
        fade = max(0.0, 1 - xi / 0.5)
        metric = 10000 * fade**2 / (xi / 0.02 + 0.001) / (1 + math.exp(vi / 0.01))
        assert mi == pytest.approx(metric, rel=1e-12, abs=1e-300)
        assert fi == pytest.approx(metric * a, rel=1e-12, abs=1e-300)
    assert leaf.evaluate(np.array([0.6]), np.array([-1.0]))[0][0] == 0.0  # beyond the modulation radius
    assert leaf.evaluate(np.array([0.1]), np.array([1.0]))[0][0] < 1e-30  # moving away: gated off


@pytest.mark.parametrize(
    "make",
    [
        lambda: leaves.ObstacleAvoidance(length_scale=0),
        lambda: leaves.ObstacleAvoidance(cutoff=0.04),  # not beyond the length scale
        lambda: leaves.ObstacleAvoidance(gain=-1),
        lambda: leaves.ObstacleAvoidance(epsilon=float("nan")),
        lambda: leaves.ObstacleAvoidance(brake=0.0),
        lambda: leaves.ObstacleAvoidance(brake=-1.0),
        lambda: leaves.ObstacleAvoidance(brake=1.0, lookahead=1.0),
        lambda: leaves.ObstacleAvoidance(lookahead=0.0),
        lambda: lula.CollisionAvoidance(modulation_radius=0),
        lambda: lula.CollisionAvoidance(metric=-1),
    ],
)
def test_bad_avoidance_parameters_are_refused(make):
    with pytest.raises(ParameterError):
        make()


def test_avoidance_reprs():
    assert repr(leaves.ObstacleAvoidance(name="obstacles")).startswith("ObstacleAvoidance(length_scale=0.085")
    assert repr(lula.CollisionAvoidance()).startswith("lula.CollisionAvoidance(repulsion_gain=800")
