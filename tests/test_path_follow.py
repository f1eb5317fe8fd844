"""Following a planned path: the PathError map (its progress never goes back), the PathAttractor leaf, the Gated
leaf and its blend, and the guided reach tree (presets.reach(plan=True)) under rollout: it reaches what the
reactive tree does not, within the limits; it replans when pushed off its path or blocked, up to its cap; it
falls back to the reactive tree when planning fails; its recording shows the plan."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rmptree as rt
from rmptree import guidance
from rmptree.errors import ParameterError, ShapeError
from rmptree.guidance import Gated, PathAttractor, PathError, blend
from rmptree.maps import registered_maps
from rmptree.plan import ConfigurationPath, StateValidity
from rmptree.world import Box, Sphere

# The scene of tests/test_plan.py: a table top in front of the Panda, the hand's goal under it.
TABLE = dict(center=[0.62, 0.0, 0.3], size=[0.3, 0.8, 0.03])
GOAL_POSE = np.array(
    [[0.0, 0.0, 1.0, 0.6], [0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.17], [0.0, 0.0, 0.0, 1.0]]
)
GOAL = np.array([1.58, -1.657, -1.905, -2.361, 2.687, 2.291, 2.581])
DT = 1 / 80  # s


def table_world():
    return rt.World([Box(TABLE["center"], TABLE["size"], name="table")])


def under_the_table(robot, world=None, family="rmpflow", **options):
    """The guided tree from q0 to GOAL under the table (planned at construction), ``options`` its settings."""
    world = table_world() if world is None else world
    return rt.presets.reach(
        robot,
        GOAL_POSE,
        world=world,
        family=family,
        plan=True,
        start=robot.q0,
        goal_configuration=GOAL,
        plan_options=options,
    )


@pytest.fixture(scope="module")
def robot():
    return rt.robots.load("panda")


def straight(n=3, length=2.0):
    return ConfigurationPath(np.array([np.zeros(n), np.r_[length, np.zeros(n - 1)]]))


# --- the map ------------------------------------------------------------------------------------------------


def test_path_error_is_registered_for_the_jacobian_check():
    assert PathError in registered_maps()
    rng = np.random.default_rng(3)
    m, n = PathError.example(rng)
    assert rt.check_map(m, rng.normal(size=n), rng.normal(size=n)).ok


def test_path_error_pulls_towards_a_point_a_look_ahead_beyond_the_progress():
    path = straight()
    m = PathError(path, lookahead=0.3)
    q = np.array([0.5, 0.1, 0.0])
    y, J, a = m.evaluate(q, np.ones(3))
    np.testing.assert_allclose(y, q - [0.3, 0.0, 0.0])
    np.testing.assert_array_equal(J, np.eye(3)), np.testing.assert_array_equal(a, 0.0)
    m.progress = 1.9  # σ = min(s + L, S): the end of the path
    np.testing.assert_allclose(m.value(q), q - path.end)
    assert m.remaining == pytest.approx(0.1)


def test_progress_never_goes_back():
    m = PathError(straight(), lookahead=0.3)  # its window: 3 look-aheads, 0.9 rad
    s, d = m.advance([0.6, 0.2, 0.0])
    assert s == pytest.approx(0.6) and d == pytest.approx(0.2)
    s, _ = m.advance([0.2, 0.0, 0.0])  # the robot pushed back along the path
    assert s == pytest.approx(0.6)
    s, _ = m.advance([1.9, 0.0, 0.0])  # beyond the window: as far as it reaches
    assert s == pytest.approx(1.5)
    version = m.version
    m.advance([1.7, 0.0, 0.0])
    assert m.progress == pytest.approx(1.7) and m.version > version  # a parameter change, counted


def test_progress_does_not_jump_where_the_path_passes_near_itself():
    # A hairpin: out along x and back 5 cm beside itself. Near the start the far leg is closer than the window.
    path = ConfigurationPath([[0.0, 0.0], [2.0, 0.0], [2.0, 0.05], [0.0, 0.05]])
    m = PathError(path, lookahead=0.2, window=0.6)
    s, _ = m.advance([0.1, 0.04])  # nearer the return leg (s ≈ 3.95) than the outward one
    assert s == pytest.approx(0.1)


def test_a_new_path_resets_the_progress_and_must_fit():
    m = PathError(straight(), lookahead=0.3)
    m.advance([1.0, 0.0, 0.0])
    m.path = straight(length=3.0)
    assert m.progress == 0.0 and m.remaining == pytest.approx(3.0)
    with pytest.raises(ShapeError, match="joints"):
        m.path = straight(n=4)
    with pytest.raises(ParameterError, match="ConfigurationPath"):
        m.path = np.zeros((2, 3))


# --- the leaves ---------------------------------------------------------------------------------------------


def test_the_path_attractor_saturates_and_descends_its_potential():
    leaf = PathAttractor(weight=2.0, gain=30.0, damping=5.0, threshold=0.2)
    y, yd = np.array([0.3, -0.4, 0.0]), np.array([0.1, 0.0, -0.2])
    M, f = leaf.evaluate(y, yd)
    r = np.linalg.norm(y)
    np.testing.assert_allclose(M, 2.0 * np.ones(3))
    np.testing.assert_allclose(f, -2.0 * 30.0 * y / math.sqrt(1 + r**2 / 0.04) - 2.0 * 5.0 * yd)
    far = leaf.force(100.0 * y)  # at rest, far away: the pull saturates at w·k·θ
    assert np.linalg.norm(far) == pytest.approx(2.0 * 30.0 * 0.2, rel=1e-3)
    h = 1e-6
    numeric = [(leaf.potential(y + h * e) - leaf.potential(y - h * e)) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(leaf.gradient(y), numeric, rtol=1e-6)
    leaf.weight = 0.0
    M, f = leaf.evaluate(y, yd)
    assert not np.any(M) and not np.any(f)
    with pytest.raises(ParameterError):
        leaf.weight = -1.0


def test_a_gate_scales_a_leaf_and_forwards_its_target():
    inner = rt.leaves.AxisTarget([0.0, 0.0, 1.0], weight=3.0, gain=40.0, damping=12.0)
    gated = Gated(inner, 0.25)
    x, xd = np.array([0.0, 1.0, 0.0]), np.array([0.1, 0.0, 0.0])
    (M, f), (Mi, fi) = gated.evaluate(x, xd), inner.evaluate(x, xd)
    np.testing.assert_allclose(M, 0.25 * np.asarray(Mi)), np.testing.assert_allclose(f, 0.25 * fi)
    assert gated.potential(x) == pytest.approx(0.25 * inner.potential(x))
    gated.gate = 0.0
    assert not np.any(gated.evaluate(x, xd)[1])
    gated.target = [1.0, 0.0, 0.0]
    np.testing.assert_allclose(inner.target, [1.0, 0.0, 0.0])
    for bad in (1.5, -0.1, "half"):
        with pytest.raises(ParameterError, match="gate"):
            gated.gate = bad
    with pytest.raises(ParameterError, match="Leaf"):
        Gated("not a leaf")


def test_the_blend_hands_over_over_the_last_stretch():
    assert blend(1.0, 0.3) == 0.0 and blend(0.3, 0.3) == 0.0
    assert blend(0.0, 0.3) == 1.0 and blend(0.15, 0.3) == pytest.approx(0.5)
    values = [blend(r, 0.3) for r in np.linspace(0.3, 0.0, 31)]
    assert all(b >= a for a, b in zip(values, values[1:]))  # monotone as the end comes nearer
    assert blend(0.5, 0.0) == 1.0  # no blend length: the pose target is always on


# --- the guided tree ----------------------------------------------------------------------------------------


def at_goal(tree):
    def stop(t, q, qd, res):
        error, angle = tree.errors(q)
        return "goal" if error <= 0.01 and angle <= 0.1 else None

    return stop


def test_the_guided_tree_reaches_under_the_table_within_the_limits(robot):
    world = table_world()
    tree = under_the_table(robot, world)
    assert tree.guidance.status == "following" and tree.guidance.goal_source == "given"
    assert "path" in tree.nodes_by_name and all(g.gate == 0.0 for g in tree.gated)
    assert isinstance(tree.leaves_by_name["target"], Gated) and "plan=following" in repr(tree)
    travelled = []
    traj = rt.rollout(
        tree,
        robot.q0,
        dt=DT,
        steps=round(10.0 / DT),
        execute=True,
        contact=True,
        stop=at_goal(tree),
        on_step=lambda k, t, q, qd, res: travelled.append(tree.guidance.travelled),
    )
    assert traj.stopped == "goal", tree.guidance.summary()
    assert traj.first_contact is None and traj.min_clearance > 0.0
    assert max(traj.ratios().values()) <= 1.0 + 1e-6  # executable: velocity, acceleration, jerk
    assert all(b >= a for a, b in zip(travelled, travelled[1:]))
    assert tree.gated[0].gate > 0.5 and tree.guidance.replans == 0


def test_the_lula_tree_follows_its_path_under_the_table_too(robot):
    tree = under_the_table(robot, family="lula")
    assert tree.path_leaf.weight == guidance.PATH_WEIGHTS["lula"]
    traj = rt.rollout(
        tree, robot.q0, dt=DT, steps=round(10.0 / DT), execute=True, contact=True, stop=at_goal(tree)
    )
    assert traj.stopped == "goal", tree.guidance.summary()
    assert traj.first_contact is None and max(traj.ratios().values()) <= 1.0 + 1e-6


def test_the_reactive_tree_stalls_above_the_table(robot):
    tree = rt.presets.reach(robot, GOAL_POSE, world=table_world())
    traj = rt.rollout(tree, robot.q0, dt=DT, steps=round(4.0 / DT), stop=at_goal(tree))
    assert traj.stopped != "goal" and tree.errors(traj.q[-1])[0] > 0.1


def test_without_a_start_it_plans_at_the_first_resolve_with_its_own_ik(robot):
    tree = rt.presets.reach(robot, GOAL_POSE, world=table_world(), plan=True)
    assert tree.guidance.status == "waiting"
    tree.resolve(robot.q0, np.zeros(robot.dof))
    guidance = tree.guidance
    assert guidance.status == "following" and guidance.goal_source == "ik"
    assert tree.errors(guidance.goal_configuration)[0] <= 0.005
    assert guidance.path is not None and guidance.planning_time >= guidance.ik_time > 0


def test_planning_failure_falls_back_to_the_reactive_tree(robot):
    with pytest.warns(rt.errors.UnreachableTargetWarning):
        tree = rt.presets.reach(robot, [2.5, 0.0, 0.4], world=table_world(), plan=True, start=robot.q0)
    guidance = tree.guidance
    assert guidance.status == "reactive" and "no IK solution" in guidance.reason
    assert tree.path_leaf.weight == 0.0 and all(g.gate == 1.0 for g in tree.gated)
    assert np.all(np.isfinite(tree.resolve(robot.q0, np.zeros(robot.dof)).qdd))


def test_a_start_in_collision_is_reported_not_raised(robot):
    hand = robot.frame_pose("panda_hand", robot.q0)[:3, 3]
    world = rt.World([Sphere(hand, 0.05, name="ball")])
    tree = under_the_table(robot, world)
    assert tree.guidance.status == "reactive"
    assert "start" in tree.guidance.reason and "ball" in tree.guidance.reason


def test_it_replans_when_pushed_off_its_corridor_up_to_its_cap(robot):
    options = {"replans": 1, "corridor": 0.3}
    tree = under_the_table(robot, **options)
    zero = np.zeros(robot.dof)
    pushed = np.array(robot.q0, dtype=float)
    pushed[0] -= 0.6  # joint 1 turned away from the path
    tree.resolve(pushed, zero)
    guidance = tree.guidance
    assert guidance.replans == 1 and len(guidance.plans) == 2
    assert any("corridor" in text for _, text in guidance.events)
    np.testing.assert_allclose(guidance.path.start, pushed)
    pushed[0] += 1.2  # the other way: beyond the cap now, so the reactive tree takes over
    tree.resolve(pushed, zero)
    assert guidance.replans == 1 and any(text.startswith("replan cap") for _, text in guidance.events)
    assert guidance.status == "reactive" and guidance.reason.startswith("replan cap (1) reached")
    assert tree.path_leaf.weight == 0.0 and all(gated.gate == 1.0 for gated in tree.gated)


def test_a_replan_from_the_same_place_draws_a_new_path(robot):
    # Plans are reproducible (OMPL reseeded before each), so a replan from where a path left the arm must move
    # the seed on, or it would plan that same path again.
    tree = under_the_table(robot)
    tree.plan_from(robot.q0)
    first, again = tree.guidance.plans
    assert first.status != "direct" and again.success
    assert first.raw.shape != again.raw.shape or not np.allclose(first.raw, again.raw)


def test_it_slows_down_where_the_path_runs_near_an_obstacle(robot):
    # The path goes under the table: its damping rises as the next two look-aheads come within 4 cm of it.
    tree = under_the_table(robot)
    settings, path = tree.settings, tree.guidance.path
    arc = np.linspace(0.0, path.length, 200)
    clearance = StateValidity(robot, table_world(), margin=0.0).clearances(path.points(arc))
    near = arc[np.argmin(clearance)]
    assert clearance.min() < settings.slow_within  # the point of the test: a stretch near the table
    open_space = arc[(clearance > settings.slow_within) & (arc + 2 * settings.lookahead < near)]
    assert len(open_space)  # and one far from it before
    dampings = []
    for s in (open_space[0], near):
        q = path.point(s)
        tree.path_error.progress = s
        tree.update_guidance(q)
        dampings.append(tree.path_leaf.damping)
    slowest = settings.damping / settings.slowest
    assert dampings[0] == pytest.approx(settings.damping)
    assert settings.damping < dampings[1] <= slowest + 1e-9
    c = max(0.0, clearance.min())  # the damping d/v at the nearest point, v = φ + (1 − φ)·c/c_s
    v = settings.slowest + (1 - settings.slowest) * c / settings.slow_within
    assert dampings[1] == pytest.approx(settings.damping / v, rel=0.15)  # sampled every 0.05 rad, not here


def test_it_replans_when_an_obstacle_moves_onto_the_path(robot):
    world = table_world()
    ball = world.add(Sphere([0.0, 0.0, -3.0], 0.06, name="ball"))  # far away, under the floor
    options = {"check_every": 0.0}
    tree = under_the_table(robot, world, **options)
    zero = np.zeros(robot.dof)
    world.update(0.0)
    tree.resolve(robot.q0, zero)  # the first look at the world
    ahead = tree.guidance.path.point(0.6)
    ball.position = robot.frame_pose("panda_hand", ahead)[:3, 3]  # onto the hand's way, 0.6 rad ahead
    world.update(0.05)
    tree.resolve(robot.q0, zero)
    assert tree.guidance.replans == 1
    assert any("obstacle moved onto the path" in text for _, text in tree.guidance.events)


def test_bad_planning_arguments_are_refused(robot):
    world = table_world()
    with pytest.raises(ParameterError, match="plan=True"):
        rt.presets.reach(robot, GOAL_POSE, world=world, start=robot.q0)
    with pytest.raises(ParameterError, match="time_limit"):
        rt.presets.reach(robot, GOAL_POSE, world=world, plan=True, plan_options={"speed": 2})
    with pytest.raises(ParameterError, match="plan must be"):
        rt.presets.reach(robot, GOAL_POSE, world=world, plan="sometimes")
    with pytest.raises(rt.plan.TimeLimitError):
        rt.presets.reach(robot, GOAL_POSE, world=world, plan=True, plan_options={"time_limit": 0})
    with pytest.raises(rt.plan.UnknownPlannerError, match="RRTConnect"):
        rt.presets.reach(robot, GOAL_POSE, world=world, plan=True, plan_options={"planner": "Dijkstra"})
    with pytest.raises(ShapeError, match="goal_configuration"):
        rt.presets.reach(robot, GOAL_POSE, world=world, plan=True, goal_configuration=[0.0, 1.0])
    with pytest.raises(ParameterError, match="slowest"):
        rt.presets.reach(robot, GOAL_POSE, world=world, plan=True, plan_options={"slowest": 0.0})
    with pytest.raises(ParameterError, match="slow_within"):
        rt.presets.reach(robot, GOAL_POSE, world=world, plan=True, plan_options={"slow_within": -0.01})


def test_set_target_plans_again_with_ik(robot):
    tree = under_the_table(robot)
    pose = robot.frame_pose(robot.ee_frame, robot.q0)
    pose[:3, 3] += [0.05, 0.0, 0.0]  # 5 cm ahead of the hand at the start, the hand turned the same way
    tree.set_target(pose)
    assert tree.guidance.status == "waiting" and tree.path_leaf.weight == 0.0  # reactive until it plans
    tree.resolve(robot.q0, np.zeros(robot.dof))
    guidance = tree.guidance
    assert guidance.status == "following" and guidance.goal_source == "ik"
    assert len(guidance.plans) == 2 and guidance.plans[-1].status == "direct"


def test_the_recording_shows_the_plan(robot, tmp_path):
    from rerun.chunk import RrdReader

    world = table_world()
    tree = under_the_table(robot, world)
    out = tmp_path / "guided.rrd"
    with rt.Recorder(out, every=4) as rec:
        rt.rollout(tree, robot.q0, dt=DT, steps=12, on_step=rec.world_logger(world, tree))
    entities = {chunk.entity_path for chunk in RrdReader(out).store().stream()}
    for entity in (
        "/world/plan/trace",
        "/world/plan/ghosts",
        "/world/plan/events",
        "/plots/guidance/progress",
    ):
        assert entity in entities, entity
    assert "/tree/root/path/path/weight" in entities


def test_it_replans_when_held_short_of_the_goal_at_the_paths_end(robot):
    world = table_world()
    tree = under_the_table(robot, world)
    zero = np.zeros(robot.dof)
    for t in np.linspace(0.0, 1.0, 40):  # along the path to its end
        world.update(float(t))
        tree.resolve(tree.path_error.path.point(t * tree.path_error.path.length), zero)
    guidance = tree.guidance
    assert guidance.remaining <= tree.settings.blend and guidance.replans == 0
    held = GOAL + np.r_[0.0, 0.15, np.zeros(robot.dof - 2)]  # the shoulder turned 0.15 rad: the hand cm off
    assert tree.errors(held)[0] > 0.02
    for t in np.arange(1.0, 4.0, 0.05):  # held there, the pose error not coming down
        world.update(float(t))
        tree.resolve(held, zero)
        if guidance.replans:
            break
    assert guidance.replans == 1 and t - 1.0 >= tree.settings.stall - 0.1
    assert any("at the path's end" in text for _, text in guidance.events)
    np.testing.assert_allclose(guidance.path.start, held)


@pytest.mark.parametrize("tight_planner", ["LBKPIECE1", None])
def test_a_failed_first_attempt_plans_again_at_the_tight_margin_with_its_planner(
    robot, monkeypatch, tight_planner
):
    from rmptree.guidance import tree as guided

    calls, real = [], guided.plan

    def spy(*args, **options):
        calls.append(options)
        if len(calls) == 1:
            options = dict(options, time_limit=1e-4)  # s: too short to find the way round the table
        return real(*args, **options)

    monkeypatch.setattr(guided, "plan", spy)
    settings = {"tight_planner": tight_planner, "first_time_limit": 0.3}
    tree = under_the_table(robot, **settings)
    second = tight_planner or "RRTConnect"
    assert [c["planner"] for c in calls] == ["RRTConnect", second]
    assert calls[1]["margin"] == 0.0 < calls[0]["margin"]
    assert calls[0]["time_limit"] == 0.3 < calls[1]["time_limit"] == 1.4  # first_time_limit, time_limit
    assert [p.success for p in tree.guidance.plans] == [False, True]
    assert tree.guidance.status == "following" and tree.guidance.plans[-1].planner == second


def test_an_unknown_tight_planner_or_a_bad_first_time_limit_is_refused(robot):
    with pytest.raises(rt.plan.UnknownPlannerError, match="LBKPIECE1"):
        rt.presets.GuidanceSettings.of({"tight_planner": "Dijkstra"})
    with pytest.raises(rt.plan.TimeLimitError, match="first_time_limit"):
        rt.presets.GuidanceSettings.of({"first_time_limit": 0.0})


def test_the_guidance_names_stay_where_users_reach_them():
    from rmptree.presets.grasp import GraspDistances
    from rmptree.presets.release import ReleasedDistances

    for name in ("PathError", "PathAttractor", "Gated", "blend"):
        assert getattr(rt.plan, name) is getattr(guidance, name) and name in rt.plan.__all__
    for name in ("GuidedReachTree", "GuidanceSettings", "Guidance"):
        assert getattr(rt.presets, name) is getattr(guidance, name) and name in rt.presets.__all__
    assert ReleasedDistances is rt.maps.ReleasedDistances and GraspDistances is rt.maps.GraspDistances
    with pytest.raises(AttributeError, match="no attribute 'Guided'"):
        getattr(rt.presets, "Guided")  # noqa: B009 (the lazy names leave others unknown)
    with pytest.raises(AttributeError, match="no attribute 'follow_path'"):
        getattr(rt.plan, "follow_path")  # noqa: B009
