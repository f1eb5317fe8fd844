"""Arm leaves, both families: formulas written out by hand at random states, metrics symmetric PSD, forces
finite at and past the limits, potentials against their gradients, the GDS energy balance, and rollouts that
show the velocity cap and the joint-limit barrier doing their job."""

import math

import numpy as np
import pytest

import rmptree as rt
from rmptree import leaves, maps
from rmptree.errors import NoPotentialError, ParameterError, ShapeError
from rmptree.leaves import lula

RNG_STATES = 20


def ev(leaf, x, xd):
    """leaf.evaluate with the metric as a matrix (leaves may hand over a diagonal)."""
    M, f = leaf.evaluate(x, xd)
    return (np.diag(M) if np.ndim(M) == 1 else M), f


def ev1(leaf, x):
    B, g = leaf.evaluate_first_order(x)
    return (np.diag(B) if np.ndim(B) == 1 else B), g


def states(dim, seed=0, n=RNG_STATES, scale=1.0):
    rng = np.random.default_rng(seed)
    return [(scale * rng.normal(size=dim), rng.normal(size=dim)) for _ in range(n)]


# --- the formulas, by hand --------------------------------------------------------------------------------


def posture_by_hand(q, qd, target, weight, gain, damping, threshold):
    delta = q - target
    scale = 1.0 if threshold is None else 1.0 / math.sqrt(1.0 + delta @ delta / threshold**2)
    return weight * np.eye(len(q)), -weight * gain * scale * delta - weight * damping * qd


@pytest.mark.parametrize("threshold", [None, 0.5])
def test_posture_target_is_its_formula(threshold):
    target = np.linspace(-1, 1, 5)
    leaf = leaves.PostureTarget(target, weight=0.7, gain=3.0, damping=2.0, threshold=threshold)
    for q, qd in states(5):
        M, f = ev(leaf, q, qd)
        M_ref, f_ref = posture_by_hand(q, qd, target, 0.7, 3.0, 2.0, threshold)
        np.testing.assert_allclose(M, M_ref)
        np.testing.assert_allclose(f, f_ref, rtol=1e-12, atol=1e-12)


def test_posture_acceleration_saturates_at_gain_times_threshold():
    leaf = leaves.PostureTarget(np.zeros(3), weight=5.0, gain=4.0, damping=0.0, threshold=0.5)
    M, f = ev(leaf, np.array([100.0, 0, 0]), np.zeros(3))
    np.testing.assert_allclose(np.linalg.solve(M, f), [-2.0, 0, 0], rtol=1e-4)  # k·θ, whatever the weight


def joint_limit_by_hand(x, xd, ell=0.1, mu=1.0, eps=0.2, kappa=20.0, eta=0.0, delta=0.1):
    m, f = [], []
    for xi, vi in zip(x, xd):
        s = max(xi, 0.0) / ell + delta
        w0 = mu / s**4
        dw = -4.0 * mu / (ell * s**5)
        w = w0 + dw * xi if xi < 0 else w0
        approach = min(0.0, vi)
        u = eps + approach**2
        m.append(w * (eps + 2 * approach**2))
        grad_phi = 0.25 * kappa * ell**2 * eps * dw
        xi_term = 0.5 * vi**2 * u * dw
        f.append(-grad_phi - xi_term - eta * w * u * vi)
    return np.diag(m), np.array(f)


@pytest.mark.parametrize(
    "params", [{}, dict(length_scale=0.05, weight=2.0, epsilon=0.1, gain=5.0, damping=1.0)]
)
def test_joint_limit_avoidance_is_its_formula(params):
    by_hand = dict(
        ell=params.get("length_scale", 0.1),
        mu=params.get("weight", 1.0),
        eps=params.get("epsilon", 0.2),
        kappa=params.get("gain", 20.0),
        eta=params.get("damping", 0.0),
    )
    leaf = leaves.JointLimitAvoidance(**params)
    for x, xd in states(6, seed=1, scale=0.2):  # gaps on both sides of zero, approaching and receding
        M, f = ev(leaf, x, xd)
        M_ref, f_ref = joint_limit_by_hand(x, xd, **by_hand)
        np.testing.assert_allclose(M, M_ref, rtol=1e-12)
        np.testing.assert_allclose(f, f_ref, rtol=1e-10, atol=1e-12)


def test_joint_limit_avoidance_acts_mostly_while_approaching():
    leaf = leaves.JointLimitAvoidance()
    x = np.array([0.05])
    m_in, f_in = ev(leaf, x, np.array([-1.0]))
    m_out, f_out = ev(leaf, x, np.array([1.0]))
    assert m_in[0, 0] > 5 * m_out[0, 0]
    assert f_in[0] > f_out[0] > 0.0  # always pushes inwards; harder while closing the gap


def velocity_cap_by_hand(qd, vmax, onset, mu, k):
    m, f = [], []
    for v, vm in zip(qd, np.broadcast_to(vmax, qd.shape)):
        v0 = onset * vm
        span = vm - v0
        sigma = max(0.0, abs(v) - v0) / span
        s = min(sigma, 0.95)
        g = mu * s**2 / (1 - s) + mu * s * (2 - s) / (1 - s) ** 2 * (sigma - s)
        dg = mu * s * (2 - s) / (1 - s) ** 2
        m.append(g + 0.5 * abs(v) * dg / span)
        f.append(-k * g * v)
    return np.diag(m), np.array(f)


def test_velocity_cap_is_its_formula_and_silent_below_onset():
    vmax = np.array([1.0, 2.0, 1.5, 0.5])
    leaf = leaves.VelocityCap(vmax, onset=0.6, weight=4.0, gain=7.0)
    rng = np.random.default_rng(2)
    for _ in range(RNG_STATES):
        qd = rng.uniform(-1.2, 1.2, 4) * vmax  # below onset, in the region, and past the cap
        M, f = ev(leaf, np.zeros(4), qd)
        M_ref, f_ref = velocity_cap_by_hand(qd, vmax, 0.6, 4.0, 7.0)
        np.testing.assert_allclose(M, M_ref, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(f, f_ref, rtol=1e-12, atol=1e-14)
    M, f = ev(leaf, np.zeros(4), 0.5 * vmax)
    assert not M.any() and not f.any()


def test_axis_target_is_its_formula_and_normalises_its_target():
    leaf = leaves.AxisTarget([0, 0, 2.0], weight=2.0, gain=10.0, damping=3.0)
    np.testing.assert_allclose(leaf.target, [0, 0, 1])
    for a, ad in states(3, seed=3):
        a = a / np.linalg.norm(a)
        M, f = ev(leaf, a, ad)
        np.testing.assert_allclose(M, 2.0 * np.eye(3))
        np.testing.assert_allclose(f, -2.0 * 10.0 * (a - [0, 0, 1]) - 2.0 * 3.0 * ad)
    leaf.target = [1, 0, 0]
    np.testing.assert_allclose(leaf.force(np.array([1.0, 0, 0])), 0.0)


# --- lula, by hand --------------------------------------------------------------------------------------


def lula_target_by_hand(x, xd):
    kp, kd, eps, la, amin, mmax, mmin, boost, lb = 30, 85, 0.075, 0.05, 0.01, 10000, 2500, 20, 0.02
    delta = -x
    r = np.linalg.norm(delta)
    a = kp * delta / (r + eps) - kd * xd
    alpha = (1 - amin) * math.exp(-0.5 * (r / la) ** 2) + amin
    d = delta / r
    M = alpha * mmax * np.eye(3) + (1 - alpha) * mmin * np.outer(d, d)
    beta = math.exp(-0.5 * (r / lb) ** 2)
    M = M * (beta * boost + 1 - beta)
    return M, M @ a


def test_lula_target_attractor_is_its_formula():
    leaf = lula.TargetAttractor()
    for x, xd in states(3, seed=4, scale=0.05):
        M, f = ev(leaf, x, xd)
        M_ref, f_ref = lula_target_by_hand(x, xd)
        np.testing.assert_allclose(M, M_ref, rtol=1e-12)
        np.testing.assert_allclose(f, f_ref, rtol=1e-10)
    M, f = ev(leaf, np.zeros(3), np.zeros(3))  # at the goal: isotropic, boosted, no pull
    np.testing.assert_allclose(M, 20 * 10000 * np.eye(3))
    np.testing.assert_allclose(f, 0.0)


def test_lula_axis_target_boost_follows_the_position_error():
    leaf = lula.AxisTarget([0, 0, 1])
    a, ad = np.array([1.0, 0, 0]), np.array([0.0, 0.3, 0])
    acc = 210 * (np.array([0, 0, 1]) - a) - 60 * ad
    M3, f3 = ev(leaf, a, ad)
    np.testing.assert_allclose(M3, 10 * np.eye(3))
    np.testing.assert_allclose(f3, 10 * acc)
    for dist in (0.0, 0.05, 1.0):
        x = np.concatenate([[dist, 0, 0], a])
        M6, f6 = ev(leaf, x, np.concatenate([np.zeros(3), ad]))
        beta = math.exp(-0.5 * (dist / 0.08) ** 2)
        m = 10 * (beta * 3000 + 1 - beta)
        np.testing.assert_allclose(M6[3:, 3:], m * np.eye(3))
        assert not M6[:3].any() and not f6[:3].any()
        np.testing.assert_allclose(f6[3:], m * acc)
    with pytest.raises(ShapeError):
        rt.Tree(4).root.add(leaf)


def test_lula_cspace_target_is_robust_beyond_its_threshold():
    q_star = np.array(lula.FRANKA_DEFAULT_Q)
    leaf = lula.CSpaceTarget(q_star)
    for q, qd in states(7, seed=5, scale=0.4):
        M, f = ev(leaf, q_star + q, qd)
        r = np.linalg.norm(q)
        pull = -100 * q if r <= 0.5 else -100 * 0.5 * q / r
        np.testing.assert_allclose(M, 51 * np.eye(7))
        np.testing.assert_allclose(f, 50 * (pull - 50 * qd), rtol=1e-12)


def test_lula_joint_limits_is_its_formula():
    leaf = lula.JointLimits()
    for x, xd in states(5, seed=6, scale=0.05):
        M, f = ev(leaf, x, 0.02 * xd)
        xp, v = np.maximum(x, 0), 0.02 * xd
        m = 1000 / (xp / 0.01 + 1e-3) / (1 + np.exp(v / 0.01))
        a = 1.0 / ((xp / 0.1) ** 2 + 1e-2) - 200 * v
        np.testing.assert_allclose(M, np.diag(m), rtol=1e-12)
        np.testing.assert_allclose(f, m * a, rtol=1e-12)


def test_lula_velocity_cap_and_damping_are_their_formulas():
    cap = lula.VelocityCap()
    qd = np.array([0.0, 2.4, -2.6, 3.2, -3.99, 4.5, 1.0])
    M, f = ev(cap, np.zeros(7), qd)
    excess = np.maximum(np.abs(qd) - 2.5, 0)
    rho = np.minimum(excess, 0.999 * 1.5) / 1.5
    m = 100 * rho**2 / (1 - rho**2)
    np.testing.assert_allclose(np.diag(M), m)
    np.testing.assert_allclose(f, m * (-1000 * excess * np.sign(qd)))
    assert M[0, 0] == M[1, 1] == M[6, 6] == 0.0
    damping = lula.Damping()
    M, f = ev(damping, np.zeros(7), qd)
    np.testing.assert_allclose(M, 150 * np.eye(7))
    np.testing.assert_allclose(f, -50 * 30 * qd)


# --- properties shared by all -------------------------------------------------------------------------------


def all_leaves():
    """(leaf, node dimension, a state sampler) for every arm leaf of both families."""
    return [
        (leaves.PostureTarget(np.zeros(4)), 4),
        (leaves.JointLimitAvoidance(), 6),
        (leaves.VelocityCap(1.0, onset=0.5), 4),
        (leaves.AxisTarget([0, 1, 0]), 3),
        (lula.TargetAttractor(), 3),
        (lula.AxisTarget(), 3),
        (lula.AxisTarget(), 6),
        (lula.CSpaceTarget(np.zeros(4)), 4),
        (lula.JointLimits(), 6),
        (lula.VelocityCap(), 4),
        (lula.Damping(), 4),
    ]


@pytest.mark.parametrize(
    "leaf,dim", all_leaves(), ids=lambda v: repr(v)[:30] if not isinstance(v, int) else ""
)
def test_metrics_are_symmetric_psd_and_outputs_finite(leaf, dim):
    for x, xd in states(dim, seed=7, scale=0.3):
        for v in (xd, 3 * xd):  # also fast, into the velocity caps
            M, f = ev(leaf, x, v)
            assert M.shape == (dim, dim) and f.shape == (dim,)
            assert np.isfinite(M).all() and np.isfinite(f).all()
            np.testing.assert_allclose(M, M.T, atol=1e-9 * max(1.0, np.abs(M).max()))
            assert np.linalg.eigvalsh(M)[0] >= -1e-9 * max(1.0, np.abs(M).max())


@pytest.mark.parametrize("leaf", [leaves.JointLimitAvoidance(), lula.JointLimits()], ids=["rmpflow", "lula"])
def test_joint_limit_forces_are_finite_at_and_past_the_limits(leaf):
    x = np.array([0.0, -0.0, 1e-12, -1e-3, -0.1, -1.0, 1e-300])
    for v in (0.0, -10.0, 10.0, -1e3):
        M, f = ev(leaf, x, np.full(7, v))
        assert np.isfinite(M).all() and np.isfinite(f).all()
        assert np.all(np.diag(M) >= 0.0)
        if v <= 0:  # at rest or closing: every push is inwards
            assert np.all(f > 0.0)


@pytest.mark.parametrize("leaf", [leaves.VelocityCap(2.0), lula.VelocityCap()], ids=["rmpflow", "lula"])
def test_velocity_caps_are_finite_at_and_past_the_cap(leaf):
    for v in (4.0, 10.0, 1e4):  # at and past both caps
        M, f = ev(leaf, np.zeros(3), np.array([v, -v, 0.0]))
        assert np.isfinite(M).all() and np.isfinite(f).all()
        assert f[0] < 0 < f[1]  # brakes


@pytest.mark.parametrize(
    "leaf,dim,scale",
    [
        (leaves.PostureTarget(np.full(5, 0.3), threshold=None), 5, 1.0),
        (leaves.PostureTarget(np.full(5, 0.3), threshold=0.4), 5, 1.0),
        (leaves.JointLimitAvoidance(), 6, 0.2),
        (leaves.JointLimitAvoidance(length_scale=np.linspace(0.05, 0.2, 4), gain=3.0), 4, 0.2),
        (leaves.AxisTarget([1, 2, 3]), 3, 1.0),
    ],
)
def test_potential_gradient_is_the_gradient_of_the_potential(leaf, dim, scale):
    rng = np.random.default_rng(8)
    h = 1e-6
    for _ in range(10):
        x = scale * rng.normal(size=dim)
        x[np.abs(x) < 1e-3] += 1e-2  # JointLimitAvoidance is C¹ at 0 (its second derivative jumps)
        g = leaf.gradient(x)
        fd = np.array(
            [(leaf.potential(x + h * e) - leaf.potential(x - h * e)) / (2 * h) for e in np.eye(dim)]
        )
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7 * max(1.0, np.abs(g).max()))
        B, g1 = ev1(leaf, x)
        np.testing.assert_allclose(g1, g)
        np.testing.assert_allclose(B, leaf.metric(x))
        # The second-order force at rest is −∇Φ (no damping, no curvature at ẋ = 0).
        np.testing.assert_allclose(leaf.force(x), -g, rtol=1e-12, atol=1e-12)


def test_velocity_cap_has_zero_potential_and_lula_leaves_none():
    cap = leaves.VelocityCap(1.0)
    assert cap.potential(np.ones(3)) == 0.0 and not cap.gradient(np.ones(3)).any()
    for leaf, dim in all_leaves():
        if type(leaf).__module__.endswith("lula"):
            assert not leaf.has_potential
            with pytest.raises(NoPotentialError):
                ev1(leaf, np.zeros(dim))


def test_velocity_cap_follows_its_parameters_when_they_are_set():
    cap = leaves.VelocityCap([1.0, 2.0], onset=0.5)
    x, xd = np.zeros(2), np.array([0.6, 0.6])
    assert cap.evaluate(x, xd)[0][0] > 0 and cap.evaluate(x, xd)[0][1] == 0  # only joint 1 past its onset
    cap.onset = 0.7
    assert not cap.evaluate(x, xd)[0].any()
    cap.max_velocity = np.array([0.7, 0.7])
    assert (cap.evaluate(x, xd)[0] > 0).all()
    with pytest.raises(ValueError):  # set it whole, not in place, so that the leaf's cached onsets follow
        leaves.VelocityCap([1.0, 2.0]).max_velocity[0] = 3.0


def test_joint_limit_avoidance_is_a_gds_its_energy_is_conserved():
    """With no damping, ½ẋᵀG(x, ẋ)ẋ + Φ(x) is constant along ẍ = M⁻¹f (M = G + Ξ, ξ the curvature term)."""
    leaf = leaves.JointLimitAvoidance(length_scale=0.1, gain=5.0)
    tree = rt.Tree(1)
    tree.root.add(leaf)

    def energy(x, v):
        w, _ = leaf._weights(np.array([x]))
        u = leaf.epsilon + min(0.0, v) ** 2
        return 0.5 * float(w[0]) * u * v * v + leaf.potential(np.array([x]))

    def back_out(t, q, qd, res):
        return q[0] > 0.4 and qd[0] > 0

    traj = rt.rollout(tree, [0.4], [-2.0], dt=1e-3, steps=3000, method="rk4", stop=back_out)
    assert traj.stopped == "stop rule" and traj.q.min() > 0.0  # bounced off the wall, back to the start
    E = np.array([energy(q[0], v[0]) for q, v in zip(traj.q, traj.qd)])
    np.testing.assert_allclose(E, E[0], rtol=1e-6)


def test_velocity_cap_only_removes_energy():
    cap = leaves.VelocityCap(1.0, onset=0.3)
    tree = rt.Tree(2)
    tree.root.add(cap)
    traj = rt.rollout(tree, [0, 0], [1.5, -0.9], dt=1e-3, steps=2000, method="rk4")
    speeds = np.abs(traj.qd)
    assert np.all(np.diff(speeds, axis=0) <= 1e-12)  # it never speeds a joint up
    assert speeds[-1].max() < 0.5


# --- rollouts ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "cap",
    [leaves.VelocityCap([1.0, 0.5, 2.0]), lula.VelocityCap([1.0, 0.5, 2.0], region=[0.4, 0.2, 0.8])],
    ids=["rmpflow", "lula"],
)
def test_velocity_cap_limits_the_speed_of_a_strong_cspace_pull(cap):
    def pulled():
        tree = rt.Tree(3)
        goal = tree.root.add(maps.Affine(np.eye(3), -np.array([3.0, -3.0, 3.0])))
        goal.add(leaves.Quadratic(stiffness=20.0, metric=1.0, damping=0.5))
        return tree

    free = pulled()
    assert np.abs(rt.rollout(free, np.zeros(3), dt=0.002, steps=1000).qd).max() > 10  # it would race
    tree = pulled()
    tree.root.add(cap)
    traj = rt.rollout(tree, np.zeros(3), dt=0.002, steps=1000)
    peak = np.abs(traj.qd).max(axis=0)
    assert np.all(peak <= 1.02 * np.array([1.0, 0.5, 2.0])), peak
    assert np.all(peak >= 0.5 * np.array([1.0, 0.5, 2.0]))  # and it is a cap, not a brake


@pytest.fixture(scope="module")
def planar3():
    return rt.robots.load("planar3")


@pytest.mark.parametrize("family", ["rmpflow", "lula"])
def test_joint_limit_leaf_keeps_a_cspace_rollout_inside(family, planar3):
    """A posture 1 rad past the limits (upper and lower, alternately), starting at the speed limit towards
    them: the limit leaf alone keeps every joint inside at every step, and brings it to rest near the limit."""
    robot = planar3
    tree = rt.Tree(robot.dof)
    towards = np.where(np.arange(robot.dof) % 2 == 0, 1.0, -1.0)
    beyond = np.where(towards > 0, robot.upper + 1.0, robot.lower - 1.0)
    if family == "rmpflow":  # a saturating pull of 10 rad/s² with a terminal speed of 2 rad/s
        tree.root.add(leaves.PostureTarget(beyond, weight=1.0, gain=20.0, damping=5.0, threshold=0.5))
        tree.root.add(maps.JointLimitGaps(robot)).add(leaves.JointLimitAvoidance())
        seconds = 5.0
    else:  # Lula's c-space target, and its limits with a 0.01 rad buffer; slower to settle
        tree.root.add(lula.CSpaceTarget(beyond))
        tree.root.add(maps.JointLimitGaps(robot, buffer=0.01)).add(lula.JointLimits())
        seconds = 12.0
    q0 = 0.5 * (robot.lower + robot.upper)
    dt = 1 / 240  # Lula's velocity gate (0.01 rad/s) is a near-switch: it wants its ≥ 200 Hz steps
    traj = rt.rollout(tree, q0, towards * robot.velocity_limit, dt=dt, steps=int(seconds / dt))
    gaps = np.minimum(traj.q - robot.lower, robot.upper - traj.q)
    assert gaps.min() > 0.0
    assert np.all(gaps[-1] < 0.1)  # pushed close to the limit and held off it
    assert np.abs(traj.qd[-1]).max() < 0.05


# --- parameters and printing -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make",
    [
        lambda: leaves.PostureTarget([0, 0], weight=0),
        lambda: leaves.PostureTarget([0, 0], gain=-1),
        lambda: leaves.JointLimitAvoidance(length_scale=0),
        lambda: leaves.JointLimitAvoidance(length_scale=[0.1, -0.1]),
        lambda: leaves.JointLimitAvoidance(epsilon=-1),
        lambda: leaves.VelocityCap(0.0),
        lambda: leaves.VelocityCap(1.0, onset=1.0),
        lambda: leaves.AxisTarget(weight=-1),
        lambda: lula.TargetAttractor(min_alpha=2.0),
        lambda: lula.TargetAttractor(eps=0.0),
        lambda: lula.CSpaceTarget([0, 0], robust_threshold=0),
        lambda: lula.JointLimits(length_scale=-1),
        lambda: lula.VelocityCap(max_velocity=1.0, region=2.0),
        lambda: lula.Damping(kd=-1),
    ],
)
def test_bad_parameters_are_refused(make):
    with pytest.raises(ParameterError):
        make()


def test_zero_targets_are_refused_and_targets_are_settable():
    with pytest.raises(ShapeError):
        leaves.AxisTarget([0, 0, 0])
    with pytest.raises(ShapeError):
        lula.AxisTarget([0, 0, 0])
    posture = leaves.PostureTarget(np.zeros(3))
    posture.target = [1, 2, 3]
    np.testing.assert_allclose(posture.gradient(np.array([1.0, 2, 3])), 0.0)
    with pytest.raises(ShapeError):
        posture.target = [1, 2]
    cspace = lula.CSpaceTarget(np.zeros(2))
    cspace.target = [0.5, 0.5]
    np.testing.assert_allclose(cspace.force(np.array([0.5, 0.5])), 0.0)


def test_reprs_read_like_declarations():
    assert repr(leaves.PostureTarget(np.zeros(2), name="posture")).startswith("PostureTarget(weight=0.1")
    assert "'posture'" in repr(leaves.PostureTarget(np.zeros(2), name="posture"))
    assert "max_velocity=[1.0, 2.0]" in repr(leaves.VelocityCap([1.0, 2.0]))
    assert repr(lula.TargetAttractor()).startswith("lula.TargetAttractor(kp=30, kd=85, eps=0.075")
    assert "target=[0.0, 1.0, 0.0]" in repr(leaves.AxisTarget([0, 3, 0]))
