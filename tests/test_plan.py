"""rmptree.plan: planning with OMPL around obstacles (the Panda under a table), a planned path checked densely
on the meshes, the validity model's batched kinematics and motion checks, and the errors of bad input."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import rmptree as rt
from rmptree.errors import LimitError, ParameterError
from rmptree.plan import (
    ConfigurationPath,
    FunnelValidity,
    GoalInCollisionError,
    NoIKSolutionError,
    OmplMissingError,
    PlanningError,
    StartInCollisionError,
    StateValidity,
    TimeLimitError,
    UnknownPlannerError,
    goal_configurations,
    plan,
    planner_names,
    seeds_for,
)
from rmptree.plan.ompl import load_ompl
from rmptree.plan.smoothing import round_corners, shortcut
from rmptree.plan.validity import SphereKinematics
from rmptree.world import Box, Capsule, Cylinder, Plane, Sphere

pytest.importorskip("ompl")

# A table top 30 cm high in front of the Panda, the hand's goal under it, pointing forward (+x). The reactive
# tree stalls above the table; the straight segment in joint space goes through it.
TABLE = dict(center=[0.62, 0.0, 0.3], size=[0.3, 0.8, 0.03])
GOAL_POSE = np.array(
    [[0.0, 0.0, 1.0, 0.6], [0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.17], [0.0, 0.0, 0.0, 1.0]]
)
# A collision-free configuration reaching GOAL_POSE (the tree's own IK, goal_configurations, from seed 2).
GOAL = np.array([1.58, -1.657, -1.905, -2.361, 2.687, 2.291, 2.581])


@pytest.fixture(scope="module")
def robot():
    return rt.robots.load("panda")


def table_world():
    return rt.World([Box(TABLE["center"], TABLE["size"], name="table")])


# plan's default, and the guided tree's (presets.GuidanceSettings.planner).
PLANNERS = ("RRTConnect", "LBKPIECE1")


@pytest.fixture(scope="module", params=PLANNERS)
def planned(robot, request):
    world = table_world()
    checker = rt.ContactChecker(robot, world)
    options = dict(checker=checker, time_limit=2.0, planner=request.param)
    return world, checker, plan(robot, world, robot.q0, GOAL, **options), options


def test_ompl_offers_the_default_planners():
    names = planner_names()
    assert set(PLANNERS) <= set(names) and "PRM" in names
    assert rt.presets.GuidanceSettings().planner in PLANNERS  # so the tests over PLANNERS cover it


def test_plans_around_the_table(robot, planned):
    world, _, result, options = planned
    validity = StateValidity(robot, world)
    assert not validity.motion_valid(robot.q0, GOAL), "the straight segment should go through the table"
    assert result.success, result.summary()
    assert result.status != "direct" and result.planner == options["planner"]
    np.testing.assert_allclose(result.path.start, robot.q0)
    np.testing.assert_allclose(result.path.end, GOAL)
    assert 0 < result.planning_time and result.solve_time <= result.planning_time
    assert result.states_checked > 0 and result.raw is not None
    # The path is valid for the spheres between its ends (the funnels aside), and within the joint limits.
    assert np.all(result.path.vertices >= robot.lower - 1e-9) and np.all(
        result.path.vertices <= robot.upper + 1e-9
    )
    assert "path of" in result.summary()


def test_a_planned_path_is_contact_free_on_the_meshes(planned):
    _, checker, result, _ = planned
    dense = result.path.resampled(0.005)  # rad: a few mm of the hand's travel between checks
    clearances = np.array([checker.check(q).clearance for q in dense])
    assert len(dense) > 100
    assert clearances.min() > 0.0, f"the path touches: min mesh clearance {clearances.min():.4f} m"


def test_the_same_call_gives_the_same_path_whatever_was_planned_before(robot, planned):
    # OMPL seeds its generators once per process unless told again: plan reseeds before every solve, so a
    # benchmark's figures do not depend on which worker ran which problem.
    world, _, first, options = planned
    plan(robot, world, robot.q0, GOAL, **dict(options, seed=5))  # draws from OMPL's generators in between
    again = plan(robot, world, robot.q0, GOAL, **options)
    other = plan(robot, world, robot.q0, GOAL, **dict(options, seed=11))
    np.testing.assert_array_equal(again.raw, first.raw)
    assert other.raw.shape != first.raw.shape or not np.array_equal(other.raw, first.raw)


def test_a_free_straight_segment_is_the_path(robot):
    goal = np.array(robot.q0) + 0.3
    result = plan(robot, rt.World(), robot.q0, goal)
    assert result.success and result.status == "direct"
    assert len(result.path) == 2 and result.path.length == pytest.approx(0.3 * math.sqrt(7))


def test_no_path_in_time_is_a_result_not_an_exception(robot):
    # 1 µs: over before RRT-Connect's first step (the compiled validity finds this path in about 1 ms).
    result = plan(robot, table_world(), robot.q0, GOAL, time_limit=1e-6)
    assert not result.success and result.path is None
    assert result.status and result.status != "direct"
    assert result.summary().startswith("no path")


@pytest.mark.parametrize("limit", [0, -1.0, float("nan"), float("inf"), "soon"])
def test_time_limit_must_be_a_positive_number(robot, limit):
    with pytest.raises(TimeLimitError, match="time_limit") as info:
        plan(robot, table_world(), robot.q0, GOAL, time_limit=limit)
    assert isinstance(info.value, ParameterError) and isinstance(info.value, PlanningError)


def test_an_unknown_planner_lists_the_planners(robot):
    with pytest.raises(UnknownPlannerError, match="RRTConnect") as info:
        plan(robot, table_world(), robot.q0, GOAL, planner="RRTFast")
    assert "RRTFast" in str(info.value) and "RRTConnect" in info.value.names
    assert isinstance(info.value, ValueError)


def test_a_start_in_collision_names_the_link_and_the_obstacle(robot):
    hand = robot.frame_pose("panda_hand", robot.q0)[:3, 3]
    world = rt.World([Sphere(hand, 0.05, name="ball")])
    with pytest.raises(StartInCollisionError, match="refused") as info:
        plan(robot, world, robot.q0, GOAL)
    error = info.value
    assert error.which == "start" and error.obstacle == "ball" and error.clearance < 0
    assert error.link.startswith("panda_") and error.link in str(error) and "ball" in str(error)


def test_a_goal_in_collision_is_refused_naming_the_pair(robot):
    hand = robot.frame_pose("panda_hand", GOAL)[:3, 3]
    world = rt.World([Sphere(hand, 0.04, name="ball")])
    with pytest.raises(GoalInCollisionError) as info:
        plan(robot, world, robot.q0, GOAL)
    assert info.value.which == "goal" and info.value.obstacle == "ball"


def test_an_end_outside_the_joint_limits_is_refused(robot):
    goal = GOAL.copy()
    goal[3] = 0.5  # panda_joint4's upper limit is -0.07 rad
    with pytest.raises(LimitError, match="panda_joint4"):
        plan(robot, table_world(), robot.q0, goal)


def test_an_unreachable_goal_has_no_ik_solution(robot):
    world = table_world()
    with pytest.warns(rt.errors.UnreachableTargetWarning):
        tree = rt.presets.reach(robot, [2.5, 0.0, 0.5], world=world)  # beyond the arm's reach
    with pytest.raises(NoIKSolutionError, match="no IK solution") as info:
        goal_configurations(tree, seeds_for(robot, count=2), rt.ContactChecker(robot, world), max_steps=40)
    error = info.value
    assert error.error > 1.0 and error.best is not None and math.isfinite(error.clearance)
    assert "clearance" in str(error)


def test_ik_finds_a_collision_free_goal_configuration(robot):
    world = table_world()
    tree = rt.presets.reach(robot, GOAL_POSE, world=world)
    checker = rt.ContactChecker(robot, world)
    solution = goal_configurations(tree, [GOAL + 0.05], checker)[0]  # a seed near a solution
    assert solution.accepted and solution.error <= 0.005 and solution.angle <= 0.05
    assert checker.check(solution.q).clearance > 0


def test_without_ompl_planning_names_the_extra(robot, monkeypatch):
    monkeypatch.setitem(sys.modules, "ompl", None)  # ``import ompl`` now raises ImportError
    with pytest.raises(OmplMissingError, match=r"rmptree\[plan\]") as info:
        load_ompl()
    assert isinstance(info.value, ImportError)
    with pytest.raises(OmplMissingError):
        plan(robot, table_world(), robot.q0, GOAL)
    with pytest.raises(OmplMissingError):
        rt.presets.reach(robot, GOAL_POSE, world=table_world(), plan=True)


# --- the validity model --------------------------------------------------------------------------------------


def test_batched_sphere_centres_match_the_robot(robot):
    spheres = SphereKinematics(robot)
    rng = np.random.default_rng(0)
    Q = rng.uniform(robot.lower, robot.upper, size=(6, robot.dof))
    centres = spheres.centres(Q)
    link_spheres = rt.maps.LinkSpheres(robot)
    for q, C in zip(Q, centres):
        np.testing.assert_allclose(C, link_spheres.value(q).reshape(-1, 3), atol=1e-12)
    # The lever bound holds: no centre moves farther than Σ R_j |Δq_j| along a short segment.
    a, b = Q[0], Q[0] + 0.05 * rng.normal(size=robot.dof)
    moved = np.linalg.norm(spheres.centres(b) - spheres.centres(a), axis=1).max()
    assert moved <= spheres.sweep(a, b) + 1e-12


def test_the_batched_motion_check_agrees_with_checking_every_state(robot):
    world = table_world()
    validity = StateValidity(robot, world)
    rng = np.random.default_rng(1)
    outcomes = []
    for _ in range(30):
        a = rng.uniform(robot.lower, robot.upper)
        b = np.clip(a + rng.normal(scale=0.6, size=robot.dof), robot.lower, robot.upper)
        dense = bool(validity.valid_many(validity.motion_states(a, b)).all())
        assert validity.motion_valid(a, b) == dense
        outcomes.append(dense)
    assert any(outcomes) and not all(outcomes), "the segments should include free and blocked ones"


def test_the_funnel_decides_near_an_end_on_the_meshes(robot):
    world = table_world()
    checker = rt.ContactChecker(robot, world)
    clearance = StateValidity(robot, world).clearances(GOAL[None], reach=0.5)[0]
    margin = clearance + 0.01  # a margin the goal configuration's spheres do not keep
    plain = StateValidity(robot, world, margin=margin)
    funnel = FunnelValidity(robot, world, margin=margin, checker=checker, endpoints=[GOAL])
    assert not plain.valid(GOAL) and funnel.valid(GOAL)
    far = np.array(robot.q0)
    assert funnel.valid(far) == plain.valid(far)


def mixed_world():
    """Every kind the compiled kernels evaluate, turned, around the Panda's workspace (a rotated cage of
    boxes as MotionBenchMaker's, a cylinder, a sphere, a capsule, a floor plane)."""
    c, s = math.cos(0.3), math.sin(0.3)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]) @ turn
    return rt.World(
        [
            Box([0.55, 0.0, 0.3], [0.3, 0.8, 0.03], rotation=turn, name="shelf"),
            Box([0.45, -0.35, 0.5], [0.6, 0.04, 0.6], rotation=tilt, name="wall"),
            Cylinder([0.4, 0.3, 0.45], 0.05, 0.3, rotation=tilt, name="can"),
            Sphere([0.3, 0.0, 0.75], 0.08, name="ball"),
            Capsule([0.6, -0.2, 0.1], [0.6, 0.2, 0.15], 0.04, name="bar"),
            Plane([0.0, 0.0, -0.05], [0.0, 0.0, 1.0], name="floor"),
        ]
    )


def test_compiled_kinematics_match_pinocchio(robot):
    kernels = pytest.importorskip("rmptree.plan.validity_kernels")
    pin = pytest.importorskip("pinocchio")
    spheres = SphereKinematics(robot)
    layout, order = kernels.kinematics(spheres)
    rng = np.random.default_rng(3)
    Q = rng.uniform(robot.lower, robot.upper, size=(20, robot.dof))
    data = robot.model.createData()
    T = np.empty((spheres.njoints, 3, 4))
    centres = kernels.centres_many(Q, layout[0], layout[1])
    offsets = np.hstack([spheres.offsets, np.ones((len(spheres.offsets), 1))])
    for q, C in zip(Q, centres):
        pin.forwardKinematics(robot.model, data, q)
        kernels.joint_frames(q, layout[0], T)
        for j in range(spheres.njoints):
            np.testing.assert_allclose(T[j], data.oMi[j].homogeneous[:3], atol=1e-12)
        poses = np.array([data.oMi[int(j)].homogeneous for j in spheres.joints])
        expected = np.einsum("nij,nj->ni", poses[:, :3], offsets)
        np.testing.assert_allclose(C, expected[order], atol=1e-12)


@pytest.mark.parametrize("world", [mixed_world, table_world], ids=["mixed", "table"])
def test_compiled_validity_answers_equal_the_numpy_ones(robot, world):
    pytest.importorskip("numba")
    world = world()
    compiled = StateValidity(robot, world, compiled=True)
    numpy_ = StateValidity(robot, world, compiled=False)
    assert compiled.uses_kernels and not numpy_.uses_kernels
    rng = np.random.default_rng(4)
    Q = rng.uniform(robot.lower - 0.05, robot.upper + 0.05, size=(400, robot.dof))  # some beyond the limits
    valid = compiled.valid_many(Q)
    np.testing.assert_array_equal(valid, numpy_.valid_many(Q))
    assert 0.1 < valid.mean() < 0.9, "the states should include valid and invalid ones"
    assert [compiled.valid(q) for q in Q[:20]] == [numpy_.valid(q) for q in Q[:20]]
    for reach in (0.0, 0.1, 0.5):
        np.testing.assert_allclose(compiled.clearances(Q, reach), numpy_.clearances(Q, reach), atol=1e-12)
    inside = rng.uniform(robot.lower, robot.upper, size=(150, robot.dof))
    ends = np.clip(inside + rng.normal(scale=0.5, size=inside.shape), robot.lower, robot.upper)
    moves = [compiled.motion_valid(a, b) for a, b in zip(inside, ends)]
    assert moves == [numpy_.motion_valid(a, b) for a, b in zip(inside, ends)]
    assert any(moves) and not all(moves)
    # An obstacle that moves is checked where it is now.
    world[0].position = world[0].position + np.array([0.0, 0.0, 0.2])
    np.testing.assert_array_equal(compiled.valid_many(Q), numpy_.valid_many(Q))


def test_compiled_funnels_decide_as_the_numpy_ones(robot):
    pytest.importorskip("numba")
    world = table_world()
    checker = rt.ContactChecker(robot, world)
    margin = StateValidity(robot, world).clearances(GOAL[None], reach=0.5)[0] + 0.01  # GOAL's spheres fail it
    made = [
        FunnelValidity(robot, world, margin=margin, checker=checker, endpoints=[GOAL], compiled=flag)
        for flag in (True, False)
    ]
    rng = np.random.default_rng(5)
    near = GOAL + rng.normal(scale=0.02, size=(12, robot.dof))
    answers = [v.valid_many(near) for v in made]
    np.testing.assert_array_equal(*answers)
    assert made[0].valid(GOAL) and made[1].valid(GOAL)
    segments = [(GOAL, GOAL + rng.normal(scale=s, size=robot.dof)) for s in (0.01, 0.05, 0.3, 0.3, 1.0)]
    assert [made[0].motion_valid(a, b) for a, b in segments] == [
        made[1].motion_valid(a, b) for a, b in segments
    ]


def test_kinds_the_kernels_do_not_evaluate_stay_on_numpy(robot):
    pytest.importorskip("numba")

    class Crate(Box):  # a kind of the user's with a distance of its own
        @classmethod
        def distance(cls, x, params):
            return Box.distance(x, params)

    class Carton(Box):  # one that keeps the Box's formula: compiled
        pass

    assert StateValidity(robot, rt.World([Carton(TABLE["center"], TABLE["size"])])).uses_kernels
    world = rt.World([Crate(TABLE["center"], TABLE["size"], name="crate")])
    validity = StateValidity(robot, world)
    assert not validity.uses_kernels
    assert not validity.motion_valid(robot.q0, GOAL)
    world.remove("crate")
    world.add(Box(TABLE["center"], TABLE["size"], name="table"))
    assert validity.uses_kernels and not validity.motion_valid(robot.q0, GOAL)


def test_smoothing_keeps_the_path_valid_and_no_longer(robot, planned):
    world, _, result, _ = planned
    validity = StateValidity(robot, world)
    raw = result.raw
    short = shortcut(raw, validity, rng=0)
    round_ = round_corners(short, validity)
    assert ConfigurationPath(short).length <= ConfigurationPath(raw).length + 1e-9
    assert ConfigurationPath(round_).length <= ConfigurationPath(short).length + 1e-9
    np.testing.assert_allclose(round_[0], raw[0]), np.testing.assert_allclose(round_[-1], raw[-1])


def test_a_configuration_path_by_arc_length():
    path = ConfigurationPath([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [1.0, 2.0]])  # the repeated vertex is one
    assert len(path) == 3 and path.length == pytest.approx(3.0)
    np.testing.assert_allclose(path.point(1.5), [1.0, 0.5])
    np.testing.assert_allclose(path.points([-1.0, 9.0]), [[0.0, 0.0], [1.0, 2.0]])  # clipped to [0, S]
    s, d = path.project([0.5, 0.3])
    assert s == pytest.approx(0.5) and d == pytest.approx(0.3)
    s, d = path.project([2.0, 1.0], lo=0.0, hi=0.8)  # the nearest point within [lo, hi]
    assert s == pytest.approx(0.8)
    dense = path.resampled(0.25)
    assert len(dense) == 1 + 4 + 8 and np.all(np.linalg.norm(np.diff(dense, axis=0), axis=1) <= 0.25 + 1e-12)
    np.testing.assert_allclose(path.samples(3), [[0.0, 0.0], [1.0, 0.5], [1.0, 2.0]])
