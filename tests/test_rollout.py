"""Rollouts and descents: integration accuracy, stop rules, the seed step rule, partial runs kept."""

import numpy as np
import pytest

import rmptree as rt
from rmptree.errors import NonFiniteError, ParameterError


def oscillator(k=4.0):
    """q̈ = −k q: a unit-metric quadratic leaf on the root."""
    tree = rt.Tree(1)
    tree.root.add(rt.leaves.Quadratic(stiffness=k))
    return tree


@pytest.mark.parametrize("method, tol", [("euler", 5e-2), ("rk4", 1e-6)])
def test_rollout_follows_the_harmonic_oscillator(method, tol):
    traj = rt.rollout(oscillator(), [1.0], [0.0], dt=0.01, steps=300, method=method)
    assert traj.q.shape == (301, 1) and traj.t[-1] == pytest.approx(3.0)
    exact = np.cos(2.0 * traj.t)
    assert np.abs(traj.q[:, 0] - exact).max() < tol
    np.testing.assert_allclose(traj.qdd[:, 0], -4.0 * traj.q[:, 0])


def test_rk4_is_more_accurate_than_euler_and_substeps_help():
    errs = {}
    for method, sub in (("euler", 1), ("euler", 4), ("rk4", 1)):
        traj = rt.rollout(oscillator(), [1.0], None, dt=0.02, steps=100, method=method, substeps=sub)
        errs[method, sub] = np.abs(traj.q[:, 0] - np.cos(2.0 * traj.t)).max()
    assert errs["rk4", 1] < errs["euler", 4] < errs["euler", 1]


def test_rollout_stops_on_a_user_rule():
    traj = rt.rollout(
        oscillator(),
        [1.0],
        [0.0],
        dt=0.01,
        steps=1000,
        stop=lambda t, q, qd, res: "crossed" if q[0] < 0 else None,
    )
    assert traj.stopped == "crossed" and traj.q[-1, 0] < 0 <= traj.q[-2, 0]
    assert len(traj) < 100


def test_rollout_calls_on_step_for_every_recorded_row():
    seen = []
    rt.rollout(oscillator(), [1.0], [0.0], dt=0.1, steps=5, on_step=lambda k, t, q, qd, res: seen.append(k))
    assert seen == list(range(6))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the NaN is the point
def test_an_error_mid_rollout_keeps_the_rows_computed_so_far():
    tree = rt.Tree(1)
    tree.root.add(rt.leaves.Quadratic(stiffness=1.0))
    # A user leaf that breaks below q = 0.5: its NaN is caught where it leaves the user's code.
    broken = rt.leaves.Function(force=lambda x, xd: np.sqrt(x - 0.5), name="broken")
    tree.root.add(broken)
    with pytest.raises(NonFiniteError, match="broken") as info:
        rt.rollout(tree, [1.0], [-1.0], dt=0.05, steps=100)
    partial = info.value.trajectory
    assert partial.stopped == "error" and len(partial) >= 5
    assert np.isfinite(partial.q).all() and partial.q[:, 0].min() >= 0.5


def test_rollout_validates_its_arguments():
    with pytest.raises(ParameterError):
        rt.rollout(oscillator(), [1.0], dt=0.0)
    with pytest.raises(ParameterError):
        rt.rollout(oscillator(), [1.0], method="leapfrog")
    with pytest.raises(rt.errors.ShapeError):
        rt.rollout(oscillator(), [1.0, 2.0])


def test_descend_uses_the_seed_step_rule_and_stops():
    tree = rt.Tree(2)
    tree.root.add(rt.leaves.Quadratic(stiffness=np.diag([1.0, 10.0])))
    d = tree.descend([3.0, 1.0], step=0.1, tol=1e-6, max_steps=5000)
    assert d.converged and d.step_norm[-1] <= 1e-6
    steps = np.linalg.norm(np.diff(d.q, axis=0), axis=1)
    assert steps.max() <= 0.1 + 1e-12  # ε_t = ε·min(1, 1/‖v‖): steps never longer than ε
    np.testing.assert_allclose(steps, 0.1 * np.minimum(1.0, d.step_norm[:-1]), rtol=1e-12)
    assert np.all(np.diff(d.potential) <= 1e-12)
    np.testing.assert_allclose(d.q[-1], [0.0, 0.0], atol=1e-5)


def test_descend_natural_and_euclidean_differ_on_an_anisotropic_metric():
    tree = rt.Tree(2)
    tree.root.add(rt.leaves.Quadratic(stiffness=np.diag([1.0, 10.0])))  # metric I: natural step = −Kq
    tree2 = rt.Tree(2)
    tree2.root.add(rt.leaves.Quadratic(stiffness=np.diag([1.0, 10.0]), metric=np.diag([1.0, 10.0])))
    nat = tree2.descend([3.0, 1.0], step=0.01, tol=1e-4, max_steps=20)
    euc = tree2.descend([3.0, 1.0], step=0.01, tol=1e-4, max_steps=20, metric="euclidean")
    # Under the metric K the natural gradient of ½qᵀKq is −q: a straight line to the origin.
    direction = nat.q[-1] - nat.q[0]
    assert abs(direction[0] / direction[1] - 3.0) < 1e-9
    assert abs((euc.q[-1] - euc.q[0])[0] / (euc.q[-1] - euc.q[0])[1] - 3.0) > 1.0


def test_descend_rk4_reaches_the_same_minimum():
    tree = rt.Tree(2)
    tree.root.add(rt.leaves.Quadratic(stiffness=np.diag([1.0, 3.0])))
    d = tree.descend([1.0, 1.0], step=0.05, tol=1e-6, method="rk4", max_steps=5000)
    assert d.converged
    np.testing.assert_allclose(d.q[-1], [0.0, 0.0], atol=1e-5)


def test_descend_metric_norm_makes_steps_independent_of_the_root_scale():
    # The same bowl in x, with the root q = x/3: under norm="metric" the task-space steps are identical.
    def tree_for(scale):
        tree = rt.Tree(2)
        node = tree.root.add(rt.maps.Affine(scale * np.eye(2)))
        node.add(rt.leaves.Function(gradient=lambda x: x - np.array([1.0, 2.0])))
        return tree

    a = tree_for(1.0).descend([0.0, 0.0], step=0.05, max_steps=30, norm="metric")
    b = tree_for(3.0).descend([0.0, 0.0], step=0.05, max_steps=30, norm="metric")
    np.testing.assert_allclose(a.q, 3.0 * b.q, atol=1e-12)
    assert np.isnan(a.potential).all()  # a gradient-only leaf: no potential to record, no error
    c = tree_for(3.0).descend([0.0, 0.0], step=0.05, max_steps=30)
    assert np.abs(a.q[-1] - 3.0 * c.q[-1]).max() > 0.1


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_rollout_moves_the_world_of_the_trees_maps_before_each_resolve(method):
    from rmptree._tiny import tiny_robot
    from rmptree.world import Sphere

    robot = tiny_robot()
    asked = []

    def path(t):
        asked.append(t)
        return np.array([1.0 + t, 0.0, 0.5]), np.array([1.0, 0.0, 0.0])

    world = rt.World([Sphere([1.0, 0.0, 0.5], 0.05, name="ball", trajectory=path)])
    tree = rt.Tree(robot.dof)
    tree.root.add(rt.maps.ObstacleDistances(robot, world, influence=2.0)).add(rt.leaves.CollisionAvoidance())
    tree.root.add(rt.leaves.Damper(w=1.0))
    seen = []

    def on_step(k, t, q, qd, res):
        seen.append(world["ball"].position[0] - 1.0)

    traj = rt.rollout(tree, robot.q0, dt=0.1, steps=3, method=method, substeps=2, on_step=on_step)
    np.testing.assert_allclose(seen, traj.t, atol=1e-12)  # each row resolved in the world of its time
    # every sub-step (and Runge-Kutta stage) in the world of its own time
    stages = [0.0, 0.05] if method == "euler" else [0.0, 0.025, 0.05, 0.075]
    expected = sorted({round(k * 0.1 + s, 9) for k in range(4) for s in stages if k * 0.1 + s <= 0.3 + 1e-9})
    assert sorted({round(t, 9) for t in asked}) == expected
    assert traj.contact_clearance is None and traj.first_contact is None and traj.start_in_collision is None


def test_rollout_contact_needs_a_checker_or_a_world():
    with pytest.raises(ParameterError, match="ContactChecker"):
        rt.rollout(oscillator(), [1.0], steps=2, contact="yes")
    with pytest.raises(ParameterError, match="robot"):
        rt.rollout(oscillator(), [1.0], steps=2, contact=True)
    with pytest.raises(ParameterError, match="stop_on_contact"):
        rt.rollout(oscillator(), [1.0], steps=2, stop_on_contact=True)
