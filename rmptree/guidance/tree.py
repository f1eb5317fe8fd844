"""GuidedReachTree: the reach tree with global guidance, ``reach(robot, target, world=world, plan=True)``.

A reactive tree stalls where an obstacle blocks the straight way to the goal (a local minimum of its
potential). The guided tree keeps every leaf of :func:`~rmptree.presets.reach` and adds one branch that
follows a collision-free path planned by OMPL (:mod:`rmptree.plan`):

    root (q)
    ├── ... the reach tree's parts; its pose target and posture leaves ("target", "axis_z", "axis_x",
    │       "posture") each Gated by g
    └── path: PathError(γ, s, L) → path: PathAttractor (weight w)

**When it plans.** Once, from the configuration it first meets: at construction when ``start`` is given
(``reach(..., plan=True, start=q0)``; the benchmark does this), else at the first ``resolve`` (or
``natural_gradient``), from that q. ``plan=True`` always plans: the planner itself answers with the straight
segment when that is free (``PlanResult.status`` "direct", found in milliseconds without OMPL), and the tree
follows that segment like any other path. The goal configuration is ``goal_configuration`` when given (a
scenario's, e.g. MotionBenchMaker's), else collision-free IK (:func:`~rmptree.plan.goal_configurations`:
the RMPflow reach tree's first-order descent from ``ik_seeds`` seeds, the current q, ``robot.q0`` and random
ones; when none is accepted, up to ``ik_restarts`` random seeds through a compiled damped least squares,
judged by the spheres and then the meshes). A plan that fails in ``time_limit`` (``first_time_limit`` if
set) is tried again at ``tight_margin`` with ``tight_planner`` (LBKPIECE1: narrow passages), then to the
pre-grasp ``approach`` m back along the frame's axis (:mod:`rmptree.plan.approach`).

**Following.** Before each resolve the progress s moves to q's projection on the path (never back,
:meth:`~rmptree.guidance.PathError.advance`; only once q has moved ``MOVE`` since the last time), the gate of the
pose and posture leaves is g = h((B − (S − s))/B) (off while more than B = ``blend`` rad of path remain, on at
the end, :func:`~rmptree.guidance.blend`) and the path leaf's weight is w·(1 − g·(1 − ``end_weight``)): the pose
target takes over over the path's last B (the path stands in for the posture until then: its end is a goal
configuration). The path leaf's damping slows the arm where the path runs near the obstacles: d/v, v = φ +
(1 − φ)·min(1, c/c_s), c the smallest sphere clearance of the path's next 2L (sampled every CLEARANCE_STEP
rad when the path is taken up), φ = ``slowest``, c_s = ``slow_within`` (the speed along the path is v times
the open-space one). Avoidance, joint limits, the velocity cap and the limit-aware resolve act all the way, as in
the reactive tree. The path leaf's weight w is the family's (``PATH_WEIGHTS``: the Lula leaves weigh 10²-10⁴
times the RMPflow ones).

**Replanning**, from the current q to the same goal configuration, at most ``replans`` times: when q is more
than ``corridor`` rad from the path's point at s (pushed off the path), when the world changed
(``world.version``) and the next ``horizon`` rad of the path are no longer free (a moving obstacle; checked
every ``check_every`` s of the world's time), when the progress has not moved for ``stall`` s before the end,
and when the arm is held farther than AT_GOAL from the goal for ``stall`` s on the path's end. The next such
trigger after the last replan hands over to the reactive tree, as a failed plan does: the paths did not get
the arm there, and the reactive tree may, from where they left it. ``set_target`` moves the goal: the next
resolve finds a new goal configuration by IK and plans again (the replan count starts afresh).

**Failure** to plan (no path in time, the start or goal in collision, no IK solution) is no exception: the tree
falls back to the reactive tree (path leaf silent, gates 1) and ``guidance.status`` is "reactive" with the
reason in ``guidance.reason``; a failed replan keeps the last path. ``tree.guidance``
(:class:`~rmptree.guidance.Guidance`) records every plan, replan and event.

A plan is made inside the resolve that needs it and takes its wall time (IK ~0.1-1 s, planning up to two
``time_limit``): simulated time stands still meanwhile. On a real arm plan before the loop starts (``start=``).
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from .._validate import vector
from ..contact_check import ContactChecker
from ..errors import ParameterError, UnreachableTargetWarning
from ..maps.release import ReleasedDistances
from ..plan.errors import PlanningError
from ..plan.ik import goal_configurations, seeds_for
from ..plan.ompl import PlanResult, plan
from ..plan.path import ConfigurationPath
from ..plan.validity import StateValidity
from ..presets.families import RMPflowFamily
from ..presets.parts import Branch, ReachRequest
from ..presets.reach_tree import ReachTree
from ..world import World
from .follow import Gated, PathAttractor, PathError, blend
from .settings import Guidance, GuidanceSettings

# The path leaf's weight w by family (GuidanceSettings.weight None): the RMPflow leaves' metrics are ~0.1-30,
# the Lula ones' 50-10⁴ (the posture's 50 with the damping's inertia 100, the obstacles' up to 10⁴ within
# 0.5 m), so the Lula tree needs a path weight of the obstacles' order to follow a path in; the RMPflow
# obstacle leaf weighs ~9 within 2-3 cm of an obstacle, so a path that runs that close needs w above 1 not
# to stall. Another family gets 1. The values are the measured choice (docs/benchmarks.md, Guidance parameters).
PATH_WEIGHTS = {"rmpflow": 3.0, "lula": 10000.0}
# The leaves the gate holds off until the path's end: the path stands in for the pose target and the posture.
GATED_LEAVES = ("target", "axis_z", "axis_x", "axis_y", "posture")
STILL = 0.01  # rad of progress: less than this over ``stall`` s is no progress
# rad: the guidance advances when q has moved this far since it last did (a projection costs more than a
# resolve; at 1 kHz and 1 rad/s every fifth resolve), a lag of the progress far below the look-ahead
MOVE = 0.005
CLOSING = 0.005  # m: at the path's end the position error must come down by this within ``stall`` s
AT_GOAL = 0.02  # m: closer than this, the path's end is the pose target's to finish
CLEARANCE_STEP = 0.05  # rad of arc length between the path's clearance samples (the look-ahead's sixth)


class GuidedReachTree(ReachTree):
    """A :class:`~rmptree.presets.ReachTree` that plans a path with OMPL and follows it as one more leaf (see
    the module docstring). ``guidance`` (:class:`Guidance`) records what it did, ``settings``
    (:class:`GuidanceSettings`) how; ``path_error`` and ``path_leaf`` are the path branch's map and leaf;
    ``gated`` the pose target's and the posture's leaves, each a :class:`~rmptree.guidance.Gated`; ``plan_world``
    the World planned in (the tree's, less a grasped obstacle). Built by ``reach(...,
    plan=True)``, which calls :meth:`guide` once the reach tree's parts are in."""

    def guide(self, *, start=None, goal_configuration=None, checker=None, options=None) -> None:
        """Gate the pose leaves, add the path branch and, with ``start`` (dof,) rad, plan now.

        ``goal_configuration`` (dof,) rad: the configuration to plan to (None: IK at planning time);
        ``checker``: a :class:`~rmptree.ContactChecker` of the robot and the world to reuse (one is built
        otherwise); ``options``: {setting: value} (:class:`GuidanceSettings`)."""
        self.settings = GuidanceSettings.of(options)
        self.guidance = Guidance()
        robot = self.robot
        if goal_configuration is not None:  # clipped into the limits (MotionBenchMaker's may be 0.03 rad out)
            goal_configuration = vector(goal_configuration, "reach goal_configuration", robot.dof)
            goal_configuration = np.clip(goal_configuration, robot.lower, robot.upper)
        self._given_goal = goal_configuration
        world = self.world if self.world is not None else World()
        # The world planned in: the tree's, less the obstacle the hand grasps (its approach is the grasp).
        self.plan_world = world if self.grasp is None else World([o for o in world if o.name != self.grasp])
        if checker is not None and not isinstance(checker, ContactChecker):
            raise ParameterError(f"reach(plan=True): checker must be a ContactChecker, got {checker!r}")
        self._checker = checker
        self._blocked = StateValidity(robot, self.plan_world, margin=0.0)
        self.gated: list[Gated] = []
        for name in GATED_LEAVES:
            if name in self.leaves_by_name:
                self.gated.append(self._gate_leaf(name))
        s = self.settings
        self.path_weight = PATH_WEIGHTS.get(self.family, 1.0) if s.weight is None else float(s.weight)
        self.path_error = PathError(ConfigurationPath(np.asarray(robot.q0, dtype=float)[None]), s.lookahead)
        self.path_leaf = PathAttractor(0.0, s.gain, s.damping, s.threshold)
        self.add_branch(Branch("path", self.path_leaf, (("path", self.path_error),)))
        self._pending = True  # plan at the next resolve
        self._watch: tuple[int, float] | None = None  # (world version, time) of the last blocked-path check
        self._moved: tuple[float, float] | None = None  # (time, progress) when the progress last moved
        self._closing: tuple[float, float] | None = None  # (time, error) when the pose error last came down
        self._done = 0.0  # the progress of the paths followed before this one (rad)
        self._advanced_at: np.ndarray | None = None  # the q of the last advance
        if start is not None:
            self.plan_from(vector(start, "reach start", robot.dof))

    def _gate_leaf(self, name: str) -> Gated:
        """Replace the leaf ``name`` on its node by a Gated wrapper of it, and return the wrapper."""
        leaf = self.leaves_by_name[name]
        gated = Gated(leaf, 1.0)
        for node in self.nodes():
            for i, item in enumerate(node.leaves):
                if item is leaf:
                    node.leaves[i] = gated
                    node.declared[node.declared.index(leaf)] = gated
        self.changed()
        self.leaves_by_name[name] = gated
        for axis, aligned in list(self._axis_leaves.items()):
            if aligned is leaf:
                self._axis_leaves[axis] = gated
        return gated

    # --- the solves ---------------------------------------------------------------------------------------
    def resolve(self, q, qd, *, limits=None, dt=None):
        """The reach tree's resolve, after the guidance has planned (the first time) and advanced the
        progress to q (see the module docstring)."""
        self.update_guidance(q)
        return super().resolve(q, qd, limits=limits, dt=dt)

    def natural_gradient(self, q):
        """The reach tree's natural gradient, after the guidance has advanced to q."""
        self.update_guidance(q)
        return super().natural_gradient(q)

    def set_target(self, position, orientation=None) -> None:
        """Move the goal (as :meth:`ReachTree.set_target`); the next resolve plans to it afresh (IK for its
        goal configuration: a given one was for the old goal)."""
        super().set_target(position, orientation)
        if self.guidance is not None:  # the old path leads to the old goal: reactive until the new plan
            self._given_goal = None
            self._pending = True
            guidance = self.guidance
            guidance.replans, guidance.status, guidance.goal_configuration = 0, "waiting", None
            self._release_at(None)
            self.path_leaf.weight = 0.0
            self._gate(1.0)

    # --- planning -----------------------------------------------------------------------------------------
    def _now(self) -> float | None:
        world = self.world
        return None if world is None else world.time

    def _event(self, text: str) -> None:
        self.guidance.events.append((self._now(), text))

    def checker(self) -> ContactChecker:
        """The contact checker of the robot and the planning world (built at the first use)."""
        if self._checker is None:
            self._checker = ContactChecker(self.robot, self.plan_world)
        elif self._checker.world is not self.plan_world:
            self._checker.world = self.plan_world
        return self._checker

    def goal_for(self, q) -> np.ndarray:
        """The goal configuration: the given one, else collision-free IK from q and more seeds (raises
        NoIKSolutionError when there is none)."""
        if self._given_goal is not None:
            self.guidance.goal_source = "given"
            return self._given_goal
        began = time.perf_counter()
        try:
            tree = self._ik_tree()
            seeds = seeds_for(self.robot, [q], count=max(1, self.settings.ik_seeds), rng=0)
            solution = goal_configurations(
                tree, seeds, self.checker(), count=1, restarts=self.settings.ik_restarts, rng=0
            )[0]
        finally:
            self.guidance.ik_time += time.perf_counter() - began
        self.guidance.goal_source = "ik"
        return solution.q

    def _ik_tree(self) -> ReachTree:
        """The RMPflow reach tree of this goal (target, orientation, posture, joint limits, obstacles) whose
        first-order descent is the IK."""
        family = RMPflowFamily()
        request = ReachRequest(
            robot=self.robot,
            frame=self.frame,
            position=self.target,
            axes=self.orientation or {},
            posture=np.asarray(self.robot.q0, dtype=float),
            joint_limit_buffer=None,
            world=self.plan_world if len(self.plan_world) else None,
            influence=family.obstacle_influence if len(self.plan_world) else None,
            params={},
        )
        parts = ["target", "orientation", "posture", "joint_limits"] + (
            ["obstacles"] if request.world else []
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UnreachableTargetWarning)  # said once, for this tree
            tree = ReachTree(self.robot, family, self.frame, self.target)
        for part in parts:
            for branch in family.build(part, request):
                tree.add_branch(branch)
        return tree

    def plan_from(self, q) -> bool:
        """Plan from q (dof,) to the goal configuration and follow the path; on failure fall back to the
        reactive tree. Returns whether a path is followed."""
        began = time.perf_counter()
        guidance, s = self.guidance, self.settings
        self._pending = False
        q = np.clip(vector(q, "plan start", self.robot.dof), self.robot.lower, self.robot.upper)
        try:
            goal = guidance.goal_configuration
            if goal is None:
                goal = guidance.goal_configuration = self.goal_for(q)
                self._release_at(goal)
            # A replan from where the last path left the arm must not draw that path again: the seed moves on.
            seed = None if s.seed is None else s.seed + len(guidance.plans)
            options = dict(
                planner=s.planner, time_limit=s.time_limit, margin=s.margin, funnel=s.funnel, seed=seed
            )
            first = options if s.first_time_limit is None else dict(options, time_limit=s.first_time_limit)
            result = plan(self.robot, self.plan_world, q, goal, checker=self.checker(), **first)
            if not result.success and s.tight_margin is not None and s.tight_margin < s.margin:
                tight = dict(options, margin=s.tight_margin, planner=s.tight_planner or s.planner)
                result = self._attempt(result, f"planning at margin {s.tight_margin:g} m", q, goal, **tight)
            if not result.success and s.approach > 0:
                result = self._attempt(
                    result, "planning to the pre-grasp", q, goal, approach=s.approach, **options
                )
        except PlanningError as exc:
            guidance.planning_time += time.perf_counter() - began
            return self._fail(str(exc))
        guidance.planning_time += time.perf_counter() - began
        guidance.plans.append(result)
        if not result.success:
            return self._fail(f"no path found ({result.status}, {result.planning_time:.2f} s)")
        self._follow(result)
        return True

    def _attempt(self, failed: PlanResult, what: str, q, goal, **options) -> PlanResult:
        """One more attempt after ``failed`` (kept in the guidance's plans, with an event saying ``what``)."""
        self.guidance.plans.append(failed)
        self._event(f"no path ({failed.status}) in {failed.planning_time:.2f} s: {what}")
        return plan(self.robot, self.plan_world, q, goal, checker=self.checker(), **options)

    def _release_at(self, reference) -> None:
        """Let the obstacle distances go near ``reference`` (:class:`~rmptree.maps.ReleasedDistances`): the goal
        configuration, or the path's point at the progress while it is followed."""
        for node in self.nodes():
            if isinstance(node.map, ReleasedDistances):
                node.map.release_at(reference)

    def _follow(self, result: PlanResult) -> None:
        guidance = self.guidance
        guidance.travelled = self._done = self._done + guidance.progress
        self.path_error.path = result.path
        self.path_leaf.weight = self.path_weight
        guidance.status, guidance.reason = "following", None
        guidance.progress, guidance.remaining = 0.0, result.path.length
        self._moved = self._advanced_at = self._closing = None
        path = result.path
        arc = np.append(np.arange(0.0, path.length, CLEARANCE_STEP), path.length)
        reach = max(self.settings.slow_within, 1e-3)
        self._clearance = (arc, self._blocked.clearances(path.points(arc), reach=reach))
        self._event(result.summary())
        self._set_gates()
        self._set_speed(0.0)

    def _fail(self, reason: str) -> bool:
        """Planning failed: keep following the old path if there is one (a failed replan), else go reactive."""
        guidance = self.guidance
        self._event(f"planning failed: {reason}")
        if guidance.status == "following":
            return False
        self._go_reactive(reason)
        return False

    def _go_reactive(self, reason: str) -> None:
        """The reactive tree alone from here: the path leaf silent, the gates 1, the release kept at the goal."""
        guidance = self.guidance
        guidance.status, guidance.reason = "reactive", reason
        self._release_at(guidance.goal_configuration)  # None when no goal configuration was found
        self.path_leaf.weight = 0.0
        self._gate(1.0)

    def _replan(self, q, why: str) -> None:
        guidance = self.guidance
        if guidance.replans >= self.settings.replans:  # the paths did not get the arm there: let the tree try
            reason = f"replan cap ({self.settings.replans}) reached; {why}"
            self._event(f"{reason}: reactive from here")
            self._go_reactive(reason)
            return
        guidance.replans += 1
        self._event(f"replan {guidance.replans}: {why}")
        self.plan_from(q)

    # --- following ----------------------------------------------------------------------------------------
    def update_guidance(self, q) -> None:
        """Plan if no plan was made yet, then advance the progress to q, replan when needed (see the module
        docstring) and set the gates."""
        q = np.asarray(q, dtype=float)
        if self._pending:
            self.plan_from(q)
        guidance = self.guidance
        if guidance.status != "following":
            return
        settings = self.settings
        last = self._advanced_at
        step = None if last is None else q - last
        if step is None or float(step @ step) >= MOVE**2:  # else a resolve at (almost) the same q: 1 kHz
            self._advanced_at = np.array(q, dtype=float)
            s, d = self.path_error.advance(q)
            guidance.progress, guidance.remaining = s, self.path_error.remaining
            guidance.travelled = self._done + s
            self._set_gates()
            self._set_speed(s)
            if d > settings.corridor:
                self._replan(q, f"{d:.2f} rad from the path, beyond its corridor of {settings.corridor:g}")
                return
        if self._path_blocked(guidance.progress):
            self._replan(q, "an obstacle moved onto the path")
        elif self._stalled(guidance.progress):
            self._replan(q, f"no progress along the path for {settings.stall:g} s")
        elif self._stuck_at_end(q):
            self._replan(
                q,
                f"held {100 * self._closing[1]:.0f} cm from the goal at the path's end for {settings.stall:g} s",
            )

    def _set_gates(self) -> None:
        settings = self.settings
        g = blend(self.path_error.remaining, settings.blend)
        if not self.gated or self.gated[0].gate != g:
            self._gate(g)
            self.path_leaf.weight = self.path_weight * (1.0 - g * (1.0 - settings.end_weight))

    def _gate(self, g: float) -> None:
        """Set the gate g ∈ [0, 1] of the gated leaves (and the guidance's record of it)."""
        for gated in self.gated:
            gated.gate = g
        self.guidance.gate = g

    def _set_speed(self, s: float) -> None:
        """The path leaf's damping by the path's smallest sphere clearance over [s, s + 2L] (module docstring)."""
        settings = self.settings
        scale = 1.0
        if settings.slow_within > 0:
            arc, clearance = self._clearance
            lo, hi = np.searchsorted(arc, (s, s + 2.0 * settings.lookahead))
            c = float(clearance[lo : hi + 1].min()) if lo < len(arc) else float(clearance[-1])
            slowest = settings.slowest
            scale = slowest + (1.0 - slowest) * min(1.0, max(0.0, c / settings.slow_within))
        self.path_leaf.damping = settings.damping / scale

    def _path_blocked(self, s: float) -> bool:
        """Whether the world changed since the last check (at most every ``check_every`` s) and the path's
        next ``horizon`` rad (short of its last ``blend``, where the pose target takes over) are no longer free
        for the spheres."""
        world = self.plan_world
        now = self._now()
        if now is None or not len(world):
            return False
        if self._watch is None:
            self._watch = (world.version, now)
            return False
        version, then = self._watch
        if version == world.version or now - then < self.settings.check_every:
            return False
        self._watch = (world.version, now)
        path = self.path_error.path  # its last ``blend`` left out: the goal may sit closer than the spheres
        ahead = min(path.length - self.settings.blend, s + self.settings.horizon)
        if ahead <= s:
            return False
        arc = np.append(path.arc[(path.arc > s) & (path.arc < ahead)], ahead)
        return not self._blocked.path_valid(np.vstack([path.point(s), path.points(arc)]))

    def _stuck_at_end(self, q) -> bool:
        """Whether, on the path's last ``blend`` (the pose target in charge), the position error has not come
        down by CLOSING for ``stall`` s while farther than AT_GOAL from the goal: the arm caught on an obstacle
        beside the path's end (shelf-direct/57, 30 cm from a goal inside the shelf) plans again from there."""
        now = self._now()
        if now is None or self.path_error.remaining > self.settings.blend:
            return False
        error = self.errors(q)[0]
        closing = error <= AT_GOAL or self._closing is None or error < self._closing[1] - CLOSING
        self._closing, held = self._held(self._closing, now, error, closing)
        return held

    def _stalled(self, s: float) -> bool:
        """Whether the progress has not moved by STILL for ``stall`` s of the world's time, before the end."""
        now = self._now()
        if now is None or self.path_error.remaining <= self.settings.blend:
            return False
        moving = self._moved is None or s - self._moved[1] >= STILL
        self._moved, held = self._held(self._moved, now, s, moving)
        return held

    def _held(self, mark, now: float, value: float, moving: bool):
        """(mark, held): ``mark`` (time, value) is where a quantity last moved on; it is moved to (now, value)
        when the quantity is ``moving`` or has been held for ``stall`` s (held True: a trigger, then a fresh
        count)."""
        if moving:
            return (now, value), False
        if now - mark[0] >= self.settings.stall:
            return (now, value), True
        return mark, False

    # --- printing -----------------------------------------------------------------------------------------
    def _summary(self) -> str:
        base = super()._summary()
        guidance = self.guidance
        return base if guidance is None else f"{base[:-1]}, plan={guidance.status})"
