"""Motion a real arm can execute: joint limits as robot data, the limit-aware resolve (the feasible acceleration
closest to the tree's in its metric), the jerk-limited command stage, and rollouts that respect them."""

from __future__ import annotations

import daqp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rmptree as rt
from rmptree.errors import LimitError
from rmptree.feasible import project, step_bounds
from rmptree.world import Sphere, World

FRANKA_A = [15, 7.5, 10, 12.5, 15, 20, 20]
FRANKA_J = [7500, 3750, 5000, 6250, 7500, 10000, 10000]


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


# --- limits as robot data -----------------------------------------------------------------------------------


def test_catalogue_robots_carry_their_limits(panda):
    np.testing.assert_allclose(panda.velocity_limit, [2.175] * 4 + [2.61] * 3)
    np.testing.assert_allclose(panda.acceleration_limit, FRANKA_A)
    np.testing.assert_allclose(panda.jerk_limit, FRANKA_J)
    assert panda.control_rate == 1000
    for name in rt.robots.names():
        robot = rt.robots.load(name, spheres=False)
        limits = robot.limits
        assert limits.acceleration is not None and limits.jerk is not None and robot.control_rate > 0
        assert limits.names == tuple(robot.joint_names)


def test_from_urdf_takes_acceleration_and_jerk_or_leaves_them_unset(tmp_path):
    from rmptree._tiny import TINY_URDF

    urdf = tmp_path / "tiny.urdf"
    urdf.write_text(TINY_URDF)
    bare = rt.Robot.from_urdf(urdf)
    assert bare.acceleration_limit is None and bare.jerk_limit is None and bare.control_rate is None
    names = bare.joint_names
    robot = rt.Robot.from_urdf(
        urdf, acceleration_limit=5.0, jerk_limit={n: 100.0 + i for i, n in enumerate(names)}
    )
    np.testing.assert_allclose(robot.acceleration_limit, 5.0)
    np.testing.assert_allclose(robot.jerk_limit, 100.0 + np.arange(len(names)))
    with pytest.raises(LimitError, match="acceleration_limit"):
        rt.presets.reach(bare, limits=True)
    assert rt.presets.reach(bare).limits is None  # "auto": off, as the robot has no acceleration limits


@pytest.mark.parametrize(
    "value, message",
    [
        ([1.0, 2.0], r"one value per joint \(4"),
        ([1.0, -2.0, 1.0, 1.0], r"joint 'j2' has -2"),
        ([1.0, 0.0, 1.0, 1.0], r"joint 'j2' has 0"),
        ([1.0, 1.0, float("nan"), 1.0], r"joint 'j3' has nan"),
        ({"j1": 1.0}, r"missing \['j2', 'j3', 'j4'\]"),
        ("fast", "expected numbers"),
    ],
)
def test_bad_limits_name_the_joint(value, message):
    names = ("j1", "j2", "j3", "j4")
    with pytest.raises(LimitError, match=message):
        rt.Limits(np.zeros(4), np.ones(4), np.ones(4), names, acceleration=value)


def test_lower_above_upper_is_refused_naming_the_joint():
    with pytest.raises(LimitError, match=r"lower above upper at b \(2 > 1\)"):
        rt.Limits([0.0, 2.0], [1.0, 1.0], [1.0, 1.0], ("a", "b"))


# --- the limit-aware resolve ----------------------------------------------------------------------------------


def random_problem(rng, n=7):
    A = rng.normal(size=(n, n))
    M = A @ A.T + 0.1 * np.eye(n)
    limits = rt.Limits(
        -np.full(n, 2.0),
        np.full(n, 2.0),
        rng.uniform(1, 3, n),
        acceleration=rng.uniform(5, 20, n),
        jerk=rng.uniform(1000, 8000, n),
    )
    q, qd = rng.uniform(-2.0, 2.0, n), rng.uniform(-1.0, 1.0, n) * limits.velocity
    return M, limits, q, qd


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_projection_is_the_metric_nearest_feasible_acceleration_kkt(seed):
    rng = np.random.default_rng(seed)
    M, limits, q, qd = random_problem(rng)
    bounds = step_bounds(limits, q, qd, 1e-3)
    star = rng.normal(size=7) * 30
    x, active, solved = project(M, star, bounds)
    lo, hi = bounds.lower, bounds.upper
    assert (x >= lo).all() and (x <= hi).all() and np.isfinite(x).all()
    # KKT: the gradient M(x − q̈*) = −λ, λᵢ ≥ 0 only at an upper bound, ≤ 0 only at a lower one, 0 inside.
    grad = M @ (x - star)
    scale = 1e-7 * max(1.0, np.abs(M @ star).max())
    at_upper, at_lower = np.isclose(x, hi, atol=1e-9), np.isclose(x, lo, atol=1e-9)
    inside = ~at_upper & ~at_lower
    assert np.abs(grad[inside]).max(initial=0.0) < scale
    assert (grad[at_upper & ~at_lower] <= scale).all() and (grad[at_lower & ~at_upper] >= -scale).all()
    assert {b.index for b in active} <= set(np.flatnonzero(~inside))
    # The same problem by DAQP's own check of optimality: the objective cannot be lowered within the box.
    y, *_ = daqp.solve(M, -(M @ star), np.zeros((0, 7)), hi.copy(), lo.copy(), np.zeros(7, dtype=np.int32))
    value = lambda z: 0.5 * (z - star) @ M @ (z - star)  # noqa: E731
    assert value(x) <= value(np.clip(y, lo, hi)) + 1e-9 * max(1.0, value(x))


def test_with_inactive_bounds_the_result_is_exactly_the_rmp_acceleration(panda):
    tree = rt.presets.reach(panda, [0.5, 0.2, 0.4])
    q = panda.q0 + 0.05
    plain = rt.presets.reach(panda, [0.5, 0.2, 0.4], limits=False).resolve(q, np.zeros(7))
    res = tree.resolve(q, 0.3 * np.ones(7) * 0.0, dt=1e-3)
    if not res.active:
        assert res.qdd is res.unconstrained_qdd and np.array_equal(res.qdd, plain.qdd)
    # Nearer the goal the RMP acceleration is small: inside the box, exactly M⁺f.
    near = tree.resolve(q, np.zeros(7), limits=panda.limits, dt=1e-3)
    tree.set_target(panda.frame_pose(panda.ee_frame, q)[:3, 3] + [0.01, 0, 0])
    near = tree.resolve(q, np.zeros(7))
    assert near.active == () and np.array_equal(near.qdd, near.unconstrained_qdd)


def test_limits_false_resolves_one_call_without_them(panda):
    tree = rt.presets.reach(panda, [0.5, 0.2, 0.4])
    q, qd = panda.q0, np.zeros(7)
    limited = tree.resolve(q, qd)
    assert limited.active  # far from the goal the attractor asks more than the Panda's accelerations
    free = tree.resolve(q, qd, limits=False)
    assert free.active == () and np.array_equal(free.qdd, limited.unconstrained_qdd)
    assert tree.resolve(q, qd).active == limited.active  # the tree's own limits are untouched
    with pytest.raises(LimitError, match="must be an rmptree Limits"):
        tree.resolve(q, qd, limits=True)


def test_an_acceleration_over_the_limit_is_bent_least_where_the_metric_weighs_most(panda):
    tree = rt.presets.reach(panda, [0.5, 0.2, 0.4])
    res = tree.resolve(panda.q0, np.zeros(7))  # at rest far from the goal: joint 2 asks more than 7.5 rad/s²
    assert any(b.kind == "acceleration" and b.joint == "panda_joint2" for b in res.active)
    assert np.all(np.abs(res.qdd) <= panda.acceleration_limit + 1e-9)
    assert np.abs(res.unconstrained_qdd[1]) > panda.acceleration_limit[1]
    # In the metric, the projection is closer to q̈* than the plain clip.
    d = lambda x: (x - res.unconstrained_qdd) @ res.metric @ (x - res.unconstrained_qdd)  # noqa: E731
    clip = np.clip(res.unconstrained_qdd, res.bounds.lower, res.bounds.upper)
    assert d(res.qdd) <= d(clip) + 1e-12


def test_a_joint_running_at_its_limit_brakes_in_time_and_never_crosses_it(panda):
    # A tree that pulls joint 1 hard past its upper limit, started at full speed towards it.
    tree = rt.Tree(panda.dof)
    target = panda.upper + 1.0
    tree.root.add(rt.leaves.PostureTarget(target, weight=1.0, gain=400.0, damping=0.0, threshold=None))
    tree.root.add(rt.leaves.Damper(w=0.01, eta=0.0))
    qd0 = np.zeros(7)
    qd0[0] = panda.velocity_limit[0]
    q0 = panda.q0.copy()
    q0[0] = panda.upper[0] - 0.3
    traj = rt.rollout(tree, q0, qd0, dt=1e-3, steps=600, limits=panda)
    assert traj.guard_steps == 0  # never clamped: braked
    assert (traj.q <= panda.upper + 1e-12).all()
    ratios = traj.ratios()
    assert ratios["velocity"] <= 1 + 1e-9 and ratios["acceleration"] <= 1 + 1e-6
    assert traj.q[-1, 0] == pytest.approx(panda.upper[0], abs=1e-3)  # it comes to rest at the limit


def test_a_state_outside_its_limits_is_braked_back_not_nan(panda):
    limits = panda.limits
    q = panda.q0.copy()
    q[3] = panda.upper[3] + 0.05  # beyond a position limit
    qd = np.zeros(7)
    qd[0] = 3 * panda.velocity_limit[0]  # far faster than the limit
    tree = rt.presets.reach(panda, [0.5, 0.2, 0.4])
    res = tree.resolve(q, qd, dt=1e-3)
    assert np.isfinite(res.qdd).all()
    conflicted = {b.joint for b in res.active if b.conflict}
    assert "panda_joint1" in conflicted and res.qdd[0] == pytest.approx(-limits.acceleration[0])
    assert res.qdd[3] < 0  # back towards the inside


def test_bad_limit_arguments_are_refused(panda):
    tree = rt.presets.reach(panda, [0.5, 0.2, 0.4])
    with pytest.raises(LimitError, match="positive number of seconds"):
        tree.resolve(panda.q0, np.zeros(7), dt=0.0)
    with pytest.raises(LimitError, match="for 3 joints"):
        tree.resolve(panda.q0, np.zeros(7), limits=rt.robots.load("planar3", spheres=False).limits)
    no_acc = rt.Limits(panda.lower, panda.upper, panda.velocity_limit, tuple(panda.joint_names))
    with pytest.raises(LimitError, match="needs acceleration limits"):
        tree.resolve(panda.q0, np.zeros(7), limits=no_acc)


# --- the command stage --------------------------------------------------------------------------------------


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_command_stage_keeps_velocity_acceleration_and_jerk(seed):
    rng = np.random.default_rng(seed)
    _, limits, _, _ = random_problem(rng)
    stage = rt.CommandStage(limits, 1e-3)
    stage.reset(np.zeros(7), 0.5 * limits.velocity * rng.uniform(-1, 1, 7))
    Q = [stage.q.copy()]
    for k in range(300):  # targets that jump, beyond the limits, every 20 cycles
        if k % 20 == 0:
            target = rng.normal(size=7) * 3 * limits.acceleration
        Q.append(stage.step(target).q.copy())
    ratios = limits.ratios(np.array(Q), 1e-3)
    assert max(ratios.values()) <= 1 + 1e-6


def test_an_executed_rollout_respects_every_limit_at_any_sampling(panda):
    world = World([Sphere([0.45, 0.0, 0.45], 0.06)])
    tree = rt.presets.reach(panda, [0.5, 0.25, 0.35], world=world)
    traj = rt.rollout(tree, panda.q0, dt=1 / 80, steps=160, execute=True)
    assert traj.executed_qdd.shape == traj.qdd.shape and traj.guard_steps == 0
    assert tree.errors(traj.q[-1])[0] < 0.01
    cycles = traj.cycles
    for every in (1, 2, 5):  # finite differences at ~1, 2 and 5 ms
        ratios = panda.limits.ratios(cycles.q[::every], every * cycles.period)
        assert max(ratios.values()) <= 1.01, (every, ratios)
    # Without execute: velocity and acceleration, not jerk.
    plain = rt.rollout(tree, panda.q0, dt=1 / 80, steps=160)
    ratios = plain.ratios()
    assert ratios["velocity"] <= 1.01 and ratios["acceleration"] <= 1.01 and plain.guard_steps == 0


def test_execute_refuses_what_it_cannot_do(panda):
    tree = rt.presets.reach(panda, [0.5, 0.2, 0.4])
    with pytest.raises(rt.errors.ParameterError, match="method='euler'"):
        rt.rollout(tree, panda.q0, dt=0.01, steps=2, execute=True, method="rk4")
    with pytest.raises(rt.errors.ParameterError, match="whole number"):
        rt.rollout(tree, panda.q0, dt=0.0105, steps=2, execute=rt.CommandStage(panda.limits, 1e-3))
    with pytest.raises(LimitError, match="positive number of seconds"):
        rt.CommandStage(panda.limits, -1e-3)
    no_jerk = rt.Limits(
        panda.lower, panda.upper, panda.velocity_limit, tuple(panda.joint_names), acceleration=1.0
    )
    with pytest.raises(LimitError, match="jerk"):
        rt.CommandStage(no_jerk, 1e-3)


def test_benchmark_records_measure_executable_motion():
    from rmptree.benchmark import runner, suites
    from rmptree.benchmark.motion.methods import get_method

    sc = suites.scenario("reach-3", 0)
    executed = runner.run_one(sc, get_method("rmpflow")).record
    before = runner.run_one(sc, get_method("rmpflow"), limits=False).record
    assert executed["executable"] and executed["success"]
    assert (
        max(executed[k] for k in ("max_velocity_ratio", "max_acceleration_ratio", "max_jerk_ratio"))
        <= 1 + 1e-6
    )
    assert before["max_acceleration_ratio"] > 1 and not before["executable"]  # the problem the limits solve


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_fast_feasibility_test_agrees_with_the_box(seed):
    from rmptree.feasible import StepBox

    rng = np.random.default_rng(seed)
    _, limits, q, qd = random_problem(rng)
    q[0] = limits.upper[0] + 0.01  # one joint past its limit, to see conflicts too
    box = StepBox(limits, 1e-3)
    raw = box.raw(q, qd)
    bounds = box.bounds(raw, qd)
    for scale in (0.1, 1.0, 10.0):
        x = rng.normal(size=7) * scale
        inside = bool((x >= bounds.lower).all() and (x <= bounds.upper).all() and not bounds.conflict.any())
        assert box.contains(raw, x) == inside
    middle = 0.5 * (bounds.lower + bounds.upper)
    assert box.contains(raw, middle) == (not bounds.conflict.any())
    # The box is each limit's own bound's minimum.
    parts = np.min(np.stack(box.parts(q, qd)), axis=0)
    np.testing.assert_allclose(parts, raw, rtol=1e-12, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_compiled_box_qp_is_daqps_minimiser_and_names_the_same_bounds(seed):
    """rmptree.boxqp's active-set method against DAQP on random strictly convex box QPs (fixed coordinates,
    l = u, included): the same minimiser, its KKT signs, and every coordinate strictly between its bounds free."""
    from rmptree.boxqp import box_qp

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 13))
    A = rng.normal(size=(n, n))
    M = A @ A.T + rng.uniform(1e-3, 1.0) * np.eye(n)
    star = rng.normal(size=n) * 30
    lo, hi = -rng.uniform(0, 20, n), rng.uniform(0, 20, n)
    if rng.random() < 0.3:
        k = rng.integers(n)
        lo[k] = hi[k] = rng.normal()
    x, sides, iterations = box_qp(M, star, lo, hi)
    assert 0 <= iterations <= 10 * n + 10 and (x >= lo).all() and (x <= hi).all()
    y, *_ = daqp.solve(M, -(M @ star), np.zeros((0, n)), hi.copy(), lo.copy(), np.zeros(n, dtype=np.int32))
    np.testing.assert_allclose(x, np.clip(y, lo, hi), atol=1e-7 * max(1.0, np.abs(star).max()))
    grad = M @ (x - star)
    scale = 1e-9 * max(1.0, np.abs(M).max() * np.abs(star).max())
    free = (sides == 0) & (lo < hi)
    assert np.abs(grad[free]).max(initial=0.0) < scale
    assert (grad[(sides > 0) & (lo < hi)] <= scale).all() and (grad[(sides < 0) & (lo < hi)] >= -scale).all()
    assert (x[sides > 0] == hi[sides > 0]).all() and (x[sides < 0] == lo[sides < 0]).all()


def test_the_box_qp_refuses_shapes_that_disagree():
    from rmptree.boxqp import box_qp
    from rmptree.errors import ShapeError

    with pytest.raises(ShapeError, match="do not agree"):
        box_qp(np.eye(3), np.zeros(4), np.zeros(4), np.ones(4))
