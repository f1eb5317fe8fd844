"""Seeded reaching scenarios for the Panda: ``scenario("reach-3", seed)`` is the same scenario on every machine.

Suites (positions in m, world frame, the Panda's base at the origin, the start at ``robot.q0``):

- ``reach-3``: RMP2's reaching benchmark. The goal and 3 balls of radius U[0.05, 0.10] are sampled uniformly
  in the volume of a half torus: angle θ ~ U[−π/2, π/2] about the z axis, tube angle ψ ~ U[−π, π), tube
  radius r ~ U[0, 0.3], kept with probability (R + r cos ψ)/(R + 0.3) · r/0.3 (uniform in volume), point
  ((R + r cos ψ) cos θ, (R + r cos ψ) sin θ, 0.5 + r sin ψ), R = 0.5. The goal lies ≥ 0.5 m from the
  initial end-effector and ≥ 5 cm outside every obstacle; every obstacle lies ≥ 0.1 m from every collision
  sphere at the start. 1800 steps of 1/80 s (22.5 s); success within 1 cm.
- ``reach-10``: the same with 10 obstacles, each a ball (radius U[0.05, 0.10]) or a box (sides U[0.08, 0.2],
  turned by a random yaw) with equal odds.
- ``moving``: the goal as in reach-3; 3 balls cross the workspace on straight lines at U[0.25, 0.5] m/s,
  each through a point of the half torus at a time U[0.5, 3] s, heading in a random horizontal direction
  tilted by up to ±0.3 rad. At the start they lie ≥ 0.1 m from every collision sphere, and over the whole
  horizon ≥ 0.1 m from the spheres of the base links (panda_link0, panda_link1), which cannot dodge; their
  lines pass ≥ 5 cm from the goal. The run goes on after the goal is reached, until every ball has passed
  (``Scenario.hold``), so a hit on an arm that waits at the goal counts.
- ``shelf``: a shelf of 7 boxes (3 boards, 2 sides, a back, a divider: 4 compartments of 0.38 × 0.28 m,
  0.3 m deep) with its opening 0.5-0.6 m from the base, turned by U[−0.35, 0.35] rad about z; the goal lies
  in a random compartment, 5-25 cm behind the opening, 6-10 cm above the compartment's floor. The task
  passes through an approach point 12 cm in front of the opening (``Scenario.approach``): the target is
  the approach point until the end-effector is within 2 cm of it, then the goal.
- ``shelf-direct``: the same shelves and goals with no approach point (the straight reach into the shelf).
"""

from __future__ import annotations

import functools
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .errors import BenchmarkError

DT = 1 / 80  # s: one control step
STEPS = 1800  # control steps: the horizon, 22.5 s
TOLERANCE = 0.01  # m: the end-effector counts as at the goal within this distance
GOAL_DISTANCE = 0.5  # m: the goal lies at least this far from the initial end-effector (reach-3 and kin)
GOAL_MARGIN = 0.05  # m: and at least this far outside every obstacle
START_CLEARANCE = 0.1  # m: every obstacle at least this far from every collision sphere at the start
APPROACH_RADIUS = 0.02  # m: the approach point counts as passed within this distance
ANGLE_TOLERANCE = 0.1  # rad: a full-pose goal's orientation counts as reached within this angle

TORUS_MAJOR, TORUS_MINOR, TORUS_HEIGHT = 0.5, 0.3, 0.5  # m: RMP2's half torus
_MAX_TRIES = 10_000  # rejection-sampling draws per point before the suite is declared impossible


@dataclass(frozen=True)
class ObstacleSpec:
    """One obstacle of a scenario, as plain numbers: ``kind`` "sphere" (``radius`` m) or "box" (``size`` (3,)
    full sides m, ``yaw`` rad about z); ``position`` (3,) m at t = 0 and ``velocity`` (3,) m/s, constant (a
    straight line; zero for a fixed obstacle)."""

    kind: str
    position: tuple[float, float, float]
    radius: float = 0.0
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def moving(self) -> bool:
        return any(v != 0.0 for v in self.velocity)

    def build(self, name: str):
        """The obstacle as a :mod:`rmptree.world` shape (a fresh one), with its trajectory if it moves."""
        from ...world import Box, Sphere

        p0, v = np.array(self.position), np.array(self.velocity)
        trajectory = _line(p0, v) if self.moving else None
        if self.kind == "sphere":
            return Sphere(p0, self.radius, name=name, velocity=v, trajectory=trajectory)
        return Box(p0, self.size, _yaw(self.yaw), name=name, velocity=v, trajectory=trajectory)

    def to_dict(self) -> dict:
        out = {"kind": self.kind, "position": list(self.position)}
        if self.kind == "sphere":
            out["radius"] = self.radius
        else:
            out.update(size=list(self.size), yaw=self.yaw)
        if self.moving:
            out["velocity"] = list(self.velocity)
        return out


def _line(p0: np.ndarray, v: np.ndarray) -> Callable:
    """t → (p0 + v t, v): an obstacle's ``trajectory`` along a straight line."""

    def at(t: float):
        return p0 + v * t, v

    return at


def _yaw(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Scenario:
    """One reaching task: the ``goal`` (3,) m for the end-effector, the obstacles, an optional ``approach``
    point (3,) m to pass through first, the step ``dt`` (s), the horizon ``steps``, the ``tolerance`` (m),
    and ``hold`` (s): how long the run goes on at least, also after the goal is reached (0: it ends there).
    ``world()`` builds a fresh :class:`~rmptree.World` each call, so runs never share obstacles.

    A full-pose goal adds ``orientation`` (the goal rotation, 9 numbers row-major): the goal is then reached
    within ``tolerance`` and ``angle_tolerance`` (rad, the angle of R_goalᵀR). ``start`` is the start
    configuration (None: the robot's q0), ``goal_configuration`` one that reaches the goal (methods that can
    use it may). A scenario read from a planning scene (``scene_path``, MotionBenchMaker's) builds its world
    from the file, without the obstacles in ``removed`` (the object to grasp); ``problem`` names it
    ("family/NNNN") and ``invalid`` says why it cannot be run fairly (a start or goal touching the scene), or
    is None. ``stall`` (s): a run that makes no progress for that long stops (None: it runs to the
    horizon). ``grasp`` names an obstacle the goal grasps (kept in the scene), for methods that approach a
    grasp."""

    suite: str
    seed: int
    goal: tuple[float, float, float]
    obstacles: tuple[ObstacleSpec, ...]
    approach: tuple[float, float, float] | None = None
    dt: float = DT
    steps: int = STEPS
    tolerance: float = TOLERANCE
    hold: float = 0.0
    robot: str = "panda"
    names: tuple[str, ...] = field(default=())
    orientation: tuple[float, ...] | None = None
    angle_tolerance: float = ANGLE_TOLERANCE
    start: tuple[float, ...] | None = None
    goal_configuration: tuple[float, ...] | None = None
    scene_path: str | None = None
    removed: tuple[str, ...] = ()
    problem: str | None = None
    invalid: str | None = None
    stall: float | None = None
    grasp: str | None = None

    def world(self):
        from ...world import World

        if self.scene_path is not None:
            from ...interop.moveit import load_scene

            world = load_scene(self.scene_path)
            for name in self.removed:
                world.remove(name)
            return world
        names = self.names or tuple(f"{o.kind}_{i}" for i, o in enumerate(self.obstacles))
        return World([o.build(n) for o, n in zip(self.obstacles, names)])

    @property
    def goal_pose(self) -> np.ndarray | None:
        """T_world_goal (4, 4) for a full-pose goal, else None."""
        if self.orientation is None:
            return None
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = np.reshape(self.orientation, (3, 3)), self.goal
        return T

    @property
    def horizon(self) -> float:
        """s: the time of the last step."""
        return self.steps * self.dt

    def to_dict(self) -> dict:
        out = {
            "suite": self.suite,
            "seed": self.seed,
            "goal": list(self.goal),
            "approach": None if self.approach is None else list(self.approach),
            "obstacles": [o.to_dict() for o in self.obstacles],
            "dt": self.dt,
            "steps": self.steps,
            "tolerance": self.tolerance,
            "hold": self.hold,
        }
        if self.orientation is not None:
            out.update(orientation=list(self.orientation), angle_tolerance=self.angle_tolerance)
        for key in ("start", "goal_configuration", "scene_path", "problem", "invalid", "grasp"):
            if getattr(self, key) is not None:
                value = getattr(self, key)
                out[key] = list(value) if isinstance(value, tuple) else value
        if self.removed:
            out["removed"] = list(self.removed)
        return out

    def __repr__(self) -> str:
        goal = ", ".join(f"{v:.3f}" for v in self.goal)
        return f"Scenario({self.suite!r}, seed={self.seed}, goal=[{goal}], {len(self.obstacles)} obstacles)"


# --- the robot's geometry at the start ---------------------------------------------------------------------


# The links whose spheres cannot move away from an obstacle (the base, and the first link turning about z).
FIXED_LINKS = {"panda": ("panda_link0", "panda_link1")}


@dataclass(frozen=True)
class _Start:
    ee: np.ndarray  # (3,) m: the end-effector at q0
    centers: np.ndarray  # (N, 3) m: the collision spheres' centres at q0
    radii: np.ndarray  # (N,) m
    fixed: np.ndarray  # (N,) bool: spheres on links that cannot move away (the base)


@functools.lru_cache(maxsize=4)
def robot(name: str = "panda"):
    """The catalogue robot, loaded once per process (every run of a process shares it)."""
    from ... import robots

    return robots.load(name)


@functools.lru_cache(maxsize=4)
def _start(name: str = "panda") -> _Start:
    from ...maps import LinkSpheres

    bot = robot(name)
    spheres = LinkSpheres(bot)
    centers = spheres.value(bot.q0).reshape(-1, 3)
    fixed = np.array([link in FIXED_LINKS.get(name, ()) for link in spheres.links])
    ee = bot.frame_pose(bot.ee_frame, bot.q0)[:3, 3].copy()
    return _Start(ee, centers, spheres.radii.copy(), fixed)


def _clearance(spec: ObstacleSpec, points: np.ndarray, radii: np.ndarray, t: float = 0.0) -> float:
    """The smallest surface-to-surface distance (m) between the obstacle at time t and spheres."""
    o = spec.build("probe")
    if spec.moving:
        o.update(t)
    d, _ = o.signed_distance(points)
    return float(np.min(d - radii)) if len(points) else math.inf


# --- samplers ----------------------------------------------------------------------------------------------


def torus_point(rng: np.random.Generator) -> np.ndarray:
    """A point uniform in the volume of RMP2's half torus (module docstring)."""
    R, a = TORUS_MAJOR, TORUS_MINOR
    for _ in range(_MAX_TRIES):
        theta = rng.uniform(-math.pi / 2, math.pi / 2)
        psi = rng.uniform(-math.pi, math.pi)
        r = rng.uniform(0.0, a)
        if rng.uniform() < (R + r * math.cos(psi)) / (R + a) * r / a:
            ring = R + r * math.cos(psi)
            return np.array(
                [ring * math.cos(theta), ring * math.sin(theta), TORUS_HEIGHT + r * math.sin(psi)]
            )
    raise BenchmarkError("torus_point: no sample accepted")  # pragma: no cover (probability ~0)


def _goal(rng, start: _Start) -> np.ndarray:
    for _ in range(_MAX_TRIES):
        goal = torus_point(rng)
        if np.linalg.norm(goal - start.ee) >= GOAL_DISTANCE:
            return goal
    raise BenchmarkError("no goal far enough from the start")  # pragma: no cover


def _obstacle(rng, kinds: tuple[str, ...]) -> ObstacleSpec:
    kind = kinds[0] if len(kinds) == 1 else kinds[int(rng.integers(len(kinds)))]
    p = tuple(float(v) for v in torus_point(rng))
    if kind == "sphere":
        return ObstacleSpec("sphere", p, radius=float(rng.uniform(0.05, 0.10)))
    size = tuple(float(v) for v in rng.uniform(0.08, 0.2, size=3))
    return ObstacleSpec("box", p, size=size, yaw=float(rng.uniform(-math.pi, math.pi)))


def _clear_at_start(spec: ObstacleSpec, goal: np.ndarray, start: _Start) -> bool:
    if _clearance(spec, start.centers, start.radii) < START_CLEARANCE:
        return False
    return _clearance(spec, goal[None], np.zeros(1)) >= GOAL_MARGIN


def _static(suite: str, seed: int, rng, n: int, kinds: tuple[str, ...]) -> Scenario:
    start = _start()
    goal = _goal(rng, start)
    obstacles = []
    for _ in range(n):
        for _ in range(_MAX_TRIES):
            spec = _obstacle(rng, kinds)
            if _clear_at_start(spec, goal, start):
                obstacles.append(spec)
                break
        else:  # pragma: no cover
            raise BenchmarkError(f"{suite} seed {seed}: no obstacle clear of the start")
    return Scenario(suite, seed, tuple(float(v) for v in goal), tuple(obstacles))


def reach_3(seed: int, rng) -> Scenario:
    return _static("reach-3", seed, rng, 3, ("sphere",))


def reach_10(seed: int, rng) -> Scenario:
    return _static("reach-10", seed, rng, 10, ("sphere", "box"))


MOVING_SPEED = (0.25, 0.5)  # m/s
MOVING_CROSSING = (0.5, 3.0)  # s: when a ball passes its point of the torus
MOVING_PAST = 0.8  # m: the run holds until every ball is this far past its crossing point


def moving(seed: int, rng) -> Scenario:
    start = _start()
    goal = _goal(rng, start)
    times = np.arange(0.0, STEPS * DT + 1e-9, 0.05)
    base_c, base_r = start.centers[start.fixed], start.radii[start.fixed]
    obstacles, hold = [], 0.0
    for _ in range(3):
        for _ in range(_MAX_TRIES):
            cross = torus_point(rng)
            radius = float(rng.uniform(0.05, 0.10))
            speed = float(rng.uniform(*MOVING_SPEED))
            heading, tilt = rng.uniform(-math.pi, math.pi), rng.uniform(-0.3, 0.3)
            u = np.array(
                [math.cos(tilt) * math.cos(heading), math.cos(tilt) * math.sin(heading), math.sin(tilt)]
            )
            t_cross = float(rng.uniform(*MOVING_CROSSING))
            v = speed * u
            spec = ObstacleSpec(
                "sphere", tuple(float(x) for x in cross - v * t_cross), radius, velocity=tuple(v)
            )
            if _clearance(spec, start.centers, start.radii) < START_CLEARANCE:
                continue
            path = spec.position + np.outer(times, v)  # the centre over the horizon
            to_base = np.linalg.norm(path[:, None, :] - base_c[None], axis=2) - base_r - radius
            if to_base.min() < START_CLEARANCE:
                continue
            if (np.linalg.norm(path - goal, axis=1) - radius).min() < GOAL_MARGIN:
                continue
            obstacles.append(spec)
            hold = max(hold, t_cross + MOVING_PAST / speed)
            break
        else:  # pragma: no cover
            raise BenchmarkError(f"moving seed {seed}: no crossing clear of the start")
    return Scenario(
        "moving", seed, tuple(float(v) for v in goal), tuple(obstacles), hold=min(hold, STEPS * DT)
    )


# The shelf (m), in its own frame: x from the opening (0) to the back, y across, z up from the floor.
SHELF_DEPTH, SHELF_WIDTH, SHELF_BOARD = 0.3, 0.8, 0.02
SHELF_BOARDS = (0.05, 0.35, 0.65)  # board heights
SHELF_GOAL_DEPTH = (0.05, 0.25)  # m behind the opening (the back is at 0.3)
SHELF_GOAL_HEIGHT = (0.06, 0.10)  # m above the compartment's floor (the hand hangs above the point)
SHELF_GOAL_SIDE = 0.04  # m: at most this far off the compartment's middle, across
SHELF_APPROACH = 0.12  # m: the approach point in front of the opening
_SHELF_NAMES = ("board_0", "board_1", "board_2", "side_left", "side_right", "back", "divider")


def _shelf_boxes() -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre, size) of the 7 boxes in the shelf frame."""
    mid, h = SHELF_DEPTH / 2, 0.35
    boxes = [
        (np.array([mid, 0.0, z]), np.array([SHELF_DEPTH, SHELF_WIDTH, SHELF_BOARD])) for z in SHELF_BOARDS
    ]
    boxes += [
        (np.array([mid, 0.4, h]), np.array([SHELF_DEPTH, SHELF_BOARD, 0.62])),
        (np.array([mid, -0.4, h]), np.array([SHELF_DEPTH, SHELF_BOARD, 0.62])),
        (np.array([SHELF_DEPTH + SHELF_BOARD / 2, 0.0, h]), np.array([SHELF_BOARD, SHELF_WIDTH, 0.62])),
        (np.array([mid, 0.0, h]), np.array([SHELF_DEPTH, SHELF_BOARD, 0.6])),
    ]
    return boxes


def _shelf(suite: str, seed: int, rng, approach: bool) -> Scenario:
    start = _start()
    for _ in range(_MAX_TRIES):
        front, yaw = rng.uniform(0.5, 0.6), rng.uniform(-0.35, 0.35)
        R = _yaw(yaw)
        origin = R @ np.array([front, 0.0, 0.0])
        specs = tuple(
            ObstacleSpec(
                "box", tuple(float(v) for v in origin + R @ c), size=tuple(float(v) for v in s), yaw=yaw
            )
            for c, s in _shelf_boxes()
        )
        if min(_clearance(s, start.centers, start.radii) for s in specs) >= START_CLEARANCE:
            break
    else:  # pragma: no cover
        raise BenchmarkError(f"{suite} seed {seed}: no shelf clear of the start")
    cell = int(rng.integers(4))
    side = (0.2 if cell % 2 == 0 else -0.2) + rng.uniform(-SHELF_GOAL_SIDE, SHELF_GOAL_SIDE)
    floor = SHELF_BOARDS[cell // 2] + SHELF_BOARD / 2
    local = np.array([rng.uniform(*SHELF_GOAL_DEPTH), side, floor + rng.uniform(*SHELF_GOAL_HEIGHT)])
    goal = origin + R @ local
    via = origin + R @ np.array([-SHELF_APPROACH, local[1], local[2]]) if approach else None
    return Scenario(
        suite,
        seed,
        tuple(float(v) for v in goal),
        specs,
        approach=None if via is None else tuple(float(v) for v in via),
        names=_SHELF_NAMES,
    )


def shelf(seed: int, rng) -> Scenario:
    return _shelf("shelf", seed, rng, approach=True)


def shelf_direct(seed: int, rng) -> Scenario:
    return _shelf("shelf-direct", seed, rng, approach=False)


@dataclass(frozen=True)
class Suite:
    """A named scenario generator: ``make(seed, rng) -> Scenario``, rng drawn from (seed, ``stream``): suites of
    one stream (shelf, shelf-direct) see the same random numbers, so the same shelves and goals."""

    name: str
    make: Callable = field(repr=False)
    description: str = ""
    stream: str = ""


SUITES: dict[str, Suite] = {
    s.name: s
    for s in (
        Suite("reach-3", reach_3, "RMP2's benchmark: 3 balls on a half torus"),
        Suite("reach-10", reach_10, "10 balls and boxes on the half torus"),
        Suite("moving", moving, "3 balls crossing the workspace at up to 0.5 m/s"),
        Suite("shelf", shelf, "goals inside a shelf, through a point in front of the opening"),
        Suite("shelf-direct", shelf_direct, "goals inside a shelf, reached straight", stream="shelf"),
    )
}


def get_suite(name: str) -> Suite:
    """The suite called ``name``; BenchmarkError listing the suites otherwise."""
    if name not in SUITES:
        raise BenchmarkError(f"unknown suite {name!r}; the suites are: {', '.join(SUITES)}")
    return SUITES[name]


def _seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise BenchmarkError(f"a scenario seed must be an integer >= 0, got {seed!r}")
    return int(seed)


def scenario(suite: str, seed: int) -> Scenario:
    """Scenario ``seed`` of ``suite``: drawn from its own random stream (the seed and the suite's name), so
    it is the same whatever else was drawn before, in this process or another."""
    s, seed = get_suite(suite), _seed(seed)
    rng = np.random.default_rng([seed, zlib.crc32((s.stream or s.name).encode())])
    return s.make(seed, rng)


def scenarios(suite: str, n: int, first_seed: int = 0) -> list[Scenario]:
    """Scenarios ``first_seed`` … ``first_seed + n − 1`` of ``suite``."""
    get_suite(suite)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise BenchmarkError(f"the number of scenarios must be an integer >= 1, got {n!r}")
    first = _seed(first_seed)
    return [scenario(suite, first + i) for i in range(int(n))]


def start_clearance(sc: Scenario) -> float:
    """The smallest distance (m) between an obstacle and a collision sphere at the start (t = 0, q0)."""
    start = _start(sc.robot)
    return min((_clearance(o, start.centers, start.radii) for o in sc.obstacles), default=math.inf)


def goal_clearance(sc: Scenario) -> float:
    """The smallest distance (m) between the goal and an obstacle's surface at t = 0."""
    goal = np.array(sc.goal)[None]
    return min((_clearance(o, goal, np.zeros(1)) for o in sc.obstacles), default=math.inf)


def start_ee(name: str = "panda") -> np.ndarray:
    """The end-effector's position (3,) m at the robot's q0."""
    return _start(name).ee.copy()
