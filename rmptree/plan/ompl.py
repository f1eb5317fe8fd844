"""Planning a path in configuration space with OMPL (the Open Motion Planning Library, package ``ompl``).

:func:`plan` sets up OMPL's geometric planning on the robot's joint space (a ``RealVectorStateSpace`` with the
joint limits as bounds), with the validity of :mod:`~rmptree.plan.validity` (the robot's collision spheres
against the World with a margin, funnels at the ends decided on the meshes): a state validity checker, and a
motion validator that checks the states of a motion in batches. It runs the planner (RRT-Connect by
default, any planner of OMPL's Python bindings by name: :func:`planner_names`), OMPL's simplification (its
vertex reduction; OMPL's whole ``simplifySolution`` took 0.2-1.6 s on MotionBenchMaker's paths with a Python
validity checker, most of the planning time), then rmptree's own batched shortcuts and smoothing (validated
corner cutting, :mod:`~rmptree.plan.smoothing`), and returns a :class:`PlanResult`. Failing to find a path in time is a
result (``success`` False, ``status`` says why), not an exception; bad input raises the errors of
:mod:`~rmptree.plan.errors`.

When the straight segment from start to goal is a valid motion the path is that segment, found without OMPL
(``status`` "direct"): any planner's path would simplify to it.

OMPL is optional: ``pip install 'rmptree[plan]'``. Without it :func:`plan` raises
:class:`~rmptree.plan.errors.OmplMissingError`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .._validate import vector
from ..errors import LimitError
from .approach import retreat
from .errors import (
    GoalInCollisionError,
    OmplMissingError,
    StartInCollisionError,
    TimeLimitError,
    UnknownPlannerError,
)
from .path import ConfigurationPath
from .smoothing import round_corners, shortcut
from .validity import FunnelValidity, StateValidity

DEFAULT_PLANNER = "RRTConnect"


def load_ompl():
    """OMPL's (base, geometric, util) modules, its log quietened to errors; OmplMissingError without it."""
    try:
        from ompl import base, geometric, util
    except ImportError as exc:
        raise OmplMissingError(
            "rmptree.plan needs OMPL, the Open Motion Planning Library: pip install 'rmptree[plan]' "
            f"(or pip install 'ompl>=2.0'); importing it failed: {exc}"
        ) from None
    util.setLogLevel(util.LogLevel.LOG_ERROR)
    return base, geometric, util


def planner_names() -> tuple[str, ...]:
    """The geometric planners OMPL's Python bindings offer (names for ``plan(planner=...)``)."""
    base, geometric, _ = load_ompl()
    names = []
    for name in dir(geometric):
        cls = getattr(geometric, name)
        if isinstance(cls, type) and issubclass(cls, base.Planner) and cls is not base.Planner:
            names.append(name)
    return tuple(sorted(names))


def check_time_limit(time_limit, what: str = "plan: time_limit") -> float:
    """``time_limit`` as a positive finite float (s), else TimeLimitError naming ``what``."""
    try:
        t = float(time_limit)
    except (TypeError, ValueError):
        raise TimeLimitError(f"{what} must be a number of seconds, got {time_limit!r}") from None
    if not (t > 0 and math.isfinite(t)):
        raise TimeLimitError(f"{what} must be a positive number of seconds, got {time_limit!r}")
    return t


def check_planner(name: str) -> str:
    """``name`` if OMPL has a geometric planner of that name, else UnknownPlannerError listing them."""
    names = planner_names()
    if name not in names:
        raise UnknownPlannerError(
            f"plan: OMPL has no geometric planner {name!r}; its Python bindings offer: {', '.join(names)}",
            names,
        )
    return name


@dataclass
class PlanResult:
    """What :func:`plan` found.

    - ``success``: a collision-free path from start to goal was found (and ``path`` holds it)
    - ``path``: the :class:`~rmptree.plan.path.ConfigurationPath` after simplification and smoothing,
      or None; ``raw`` (K, dof): the planner's own vertices before them (None when it found nothing)
    - ``status``: "direct" (the straight segment is free), OMPL's status ("Exact solution", "Timeout",
      "Approximate solution" — not accepted — ...)
    - ``planner``: the planner's name; ``margin`` m: the sphere margin planned with
    - ``planning_time`` s: the whole call's wall time (set-up, solve, simplification, smoothing);
      ``solve_time``, ``simplify_time``, ``smooth_time`` s its parts
    - ``states_checked``: configurations whose validity was computed (the batched checks count every state)
    """

    success: bool
    path: ConfigurationPath | None
    status: str
    planner: str
    planning_time: float
    solve_time: float = 0.0
    simplify_time: float = 0.0
    smooth_time: float = 0.0
    states_checked: int = 0
    margin: float = 0.0
    raw: np.ndarray | None = field(default=None, repr=False)

    def summary(self) -> str:
        """One line: the outcome, the path's length and vertices, the time."""
        if not self.success:
            return f"no path ({self.status}) by {self.planner} in {self.planning_time:.3f} s"
        return (
            f"path of {self.path.length:.2f} rad, {len(self.path)} vertices ({self.status}, {self.planner}) in "
            f"{self.planning_time:.3f} s"
        )


def validity_for(robot, world, *, margin=0.01, resolution=0.02, checker=None, endpoints=(), funnel=0.1):
    """The validity :func:`plan` uses: a :class:`~rmptree.plan.validity.FunnelValidity` (funnels at
    ``endpoints``, decided on ``checker``'s meshes) when a checker is given, else a plain
    :class:`~rmptree.plan.validity.StateValidity`."""
    if checker is None:
        return StateValidity(robot, world, margin, resolution)
    return FunnelValidity(
        robot, world, margin, resolution, checker=checker, endpoints=endpoints, funnel=funnel
    )


def refuse_collisions(validity, start: np.ndarray, goal: np.ndarray) -> None:
    """StartInCollisionError / GoalInCollisionError when an end is invalid, naming the link and obstacle (on
    the meshes when the validity has a checker, else the deepest sphere pair)."""
    for which, q, error in (("start", start, StartInCollisionError), ("goal", goal, GoalInCollisionError)):
        if validity.valid(q):
            continue
        checker = getattr(validity, "checker", None)
        if checker is not None:
            report = checker.check(q)
            link, obstacle, clearance = report.link, report.obstacle, report.clearance
            where = "its collision meshes touch" if report.in_contact else "its collision meshes come within"
        else:
            hit = validity.collision(q)
            link, obstacle, clearance = hit.link, hit.obstacle, hit.clearance
            where = f"its spheres come within the {1000 * validity.margin:.0f} mm margin of"
        raise error(
            f"plan: the {which} configuration is in collision ({where} the obstacle): {link} / {obstacle}, "
            f"clearance {1000 * clearance:.1f} mm; planning refused",
            which,
            link,
            obstacle,
            clearance,
        )


def plan(
    robot,
    world,
    start,
    goal,
    *,
    planner: str = DEFAULT_PLANNER,
    time_limit: float = 1.0,
    margin: float = 0.01,
    resolution: float = 0.02,
    checker=None,
    funnel: float = 0.1,
    simplify: bool = True,
    smooth: bool = True,
    seed: int | None = 0,
    validity=None,
    planner_range: float | None = None,
    approach: float = 0.0,
    frame: str | None = None,
    axis: str = "z",
) -> PlanResult:
    """A collision-free path for ``robot`` from configuration ``start`` to ``goal`` (dof,) among ``world``.

    - ``planner``: an OMPL geometric planner's name (:func:`planner_names`; default RRT-Connect)
    - ``time_limit`` s: for the solve (the simplification and smoothing after it take ~0.05-0.3 s more)
    - ``margin`` m: the clearance each collision sphere keeps at the planned states; ``resolution`` m: the
      largest move of any sphere between two checked states of a motion (see :mod:`.validity`)
    - ``checker``: a :class:`~rmptree.ContactChecker` for the funnels at the start and goal (within ``funnel`` m
      of sphere travel of them a state the spheres refuse is decided on the meshes); None: spheres only
    - ``simplify``: OMPL's vertex reduction (``PathSimplifier.reduceVertices``), then rmptree's batched
      random shortcuts; ``smooth``: rmptree's validated corner cutting after it (:mod:`.smoothing`)
    - ``approach`` m: plan to the pre-grasp, ``frame`` (default the robot's ``ee_frame``) backed out of the
      goal by up to this along its −``axis``, and end with that straight retreat reversed (see
      :mod:`~rmptree.plan.approach`); 0 plans to the goal itself
    - ``seed``: OMPL's random seed, set before each solve, so the same call gives the same path whatever was
      planned before it in the process (None leaves OMPL's generators as they are);
      ``validity``: a validity object to use instead of one built from the arguments above;
      ``planner_range``: rad, the planner's step (``setRange``, for the planners that have one)

    Returns a :class:`PlanResult`: a path, or ``success`` False with the planner's status when none was
    found in time. Raises TimeLimitError (time_limit ≤ 0), UnknownPlannerError, OmplMissingError,
    LimitError (an end outside the joint limits), StartInCollisionError / GoalInCollisionError.
    """
    began = time.perf_counter()
    time_limit = check_time_limit(time_limit)
    base, geometric, util = load_ompl()
    check_planner(planner)
    start = vector(start, "plan start", robot.dof)
    goal = vector(goal, "plan goal", robot.dof)
    for which, q in (("start", start), ("goal", goal)):
        try:
            robot.check_within_limits(q, f"the {which} configuration")
        except LimitError as exc:
            raise LimitError(f"plan: {exc}") from None
    if validity is None:
        validity = validity_for(
            robot,
            world,
            margin=margin,
            resolution=resolution,
            checker=checker,
            endpoints=(start, goal),
            funnel=funnel,
        )
    checked = validity.checks
    refuse_collisions(validity, start, goal)

    def finish(success, path, status, raw=None, solve=0.0, simplify_time=0.0, smooth_time=0.0):
        return PlanResult(
            success,
            path,
            status,
            planner,
            time.perf_counter() - began,
            solve,
            simplify_time,
            smooth_time,
            validity.checks - checked,
            validity.margin,
            raw,
        )

    if validity.motion_valid(start, goal):
        return finish(True, ConfigurationPath(np.stack([start, goal])), "direct", np.stack([start, goal]))
    tail = np.zeros((0, robot.dof))  # the approach, pre-grasp first, the goal last
    target = goal
    if approach > 0:
        states = retreat(robot, goal, validity, frame=frame, axis=axis, distance=approach)
        if len(states) > 1:
            tail, target = states[::-1], states[-1]
            if validity.motion_valid(start, target):
                vertices = np.concatenate([start[None], tail])
                return finish(True, ConfigurationPath(vertices), "direct", vertices)

    _seed(util, seed)
    setup = _setup(base, geometric, robot, validity, planner, start, target, planner_range)
    solved = time.perf_counter()
    status = setup.solve(time_limit)
    solve_time = time.perf_counter() - solved
    text = str(status)
    if not setup.haveExactSolutionPath():
        return finish(False, None, text, solve=solve_time)
    raw = np.concatenate([_vertices(setup.getSolutionPath(), robot.dof), tail[1:]])
    simplify_time = 0.0
    vertices = raw
    if simplify:
        t0 = time.perf_counter()
        solution = setup.getSolutionPath()
        geometric.PathSimplifier(setup.getSpaceInformation()).reduceVertices(solution)
        vertices = shortcut(np.concatenate([_vertices(solution, robot.dof), tail[1:]]), validity, rng=seed)
        simplify_time = time.perf_counter() - t0
    smooth_time = 0.0
    if smooth:
        t0 = time.perf_counter()
        vertices = round_corners(vertices, validity)
        smooth_time = time.perf_counter() - t0
    vertices[0], vertices[-1] = start, goal
    return finish(True, ConfigurationPath(vertices), text, raw, solve_time, simplify_time, smooth_time)


def _seed(util, seed) -> None:
    """Seed the generator of OMPL's generators' seeds: the planner and sampler made next draw from it."""
    if seed is None:
        return
    # OMPL logs an error when reseeding after its first draw, yet reseeds: the new planner's sequence then
    # depends on the seed alone (checked in the tests), which is what a benchmark needs.
    util.setLogLevel(util.LogLevel.LOG_NONE)
    try:
        util.RNG.setSeed(int(seed) + 1)  # OMPL refuses seed 0
    finally:
        util.setLogLevel(util.LogLevel.LOG_ERROR)


def _setup(base, geometric, robot, validity, planner: str, start, goal, planner_range=None):
    """OMPL's SimpleSetup over the joint box, with the batched validity and the named planner."""
    space = base.RealVectorStateSpace(robot.dof)
    bounds = base.RealVectorBounds(robot.dof)
    for i in range(robot.dof):
        bounds.setLow(i, float(robot.lower[i]))
        bounds.setHigh(i, float(robot.upper[i]))
    space.setBounds(bounds)
    setup = geometric.SimpleSetup(space)
    info = setup.getSpaceInformation()
    dof = robot.dof

    def state_valid(state) -> bool:
        return validity.valid(np.fromiter((state[i] for i in range(dof)), float, dof))

    setup.setStateValidityChecker(state_valid)
    info.setMotionValidator(_motion_validator(base, info, validity, dof))
    s, g = space.allocState(), space.allocState()
    for i in range(dof):
        s[i], g[i] = float(start[i]), float(goal[i])
    setup.setStartAndGoalStates(s, g)
    algorithm = getattr(geometric, planner)(info)
    if planner_range is not None and hasattr(algorithm, "setRange"):
        algorithm.setRange(float(planner_range))
    setup.setPlanner(algorithm)
    setup.setup()
    return setup


def _motion_validator(base, info, validity, dof: int):
    """An OMPL MotionValidator whose checkMotion checks the segment's states in one batch."""

    class BatchedMotionValidator(base.MotionValidator):
        def checkMotion(self, s1, s2, *last_valid):
            a = np.fromiter((s1[i] for i in range(dof)), float, dof)
            b = np.fromiter((s2[i] for i in range(dof)), float, dof)
            return validity.motion_valid(a, b)

    return BatchedMotionValidator(info)


def _vertices(path, dof: int) -> np.ndarray:
    """An OMPL PathGeometric's states as an array (K, dof)."""
    return np.array([[path.getState(k)[i] for i in range(dof)] for k in range(path.getStateCount())])
