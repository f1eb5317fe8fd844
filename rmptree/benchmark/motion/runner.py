"""Runs scenarios × methods, in this process, in worker processes or on a Ray cluster, with the same figures.

Each run builds its scenario from (suite, seed) and its method's tree from the factory in the process that
runs it, so a record depends only on (suite, seed, method): figures are identical whatever the worker count
or backend (the wall time aside). A run:

- targets the approach point first when the scenario has one (until the end-effector is within
  ``APPROACH_RADIUS`` of it), then the goal;
- checks contact on the robot's collision meshes against the world after every step
  (:class:`~rmptree.ContactChecker`, the check independent of the collision spheres the leaves see) and stops
  at the first contact;
- stops when the end-effector is within the tolerance of the goal and the scenario's ``hold`` time has passed,
  or at the horizon.

Record (one per scenario and method, JSON-ready): ``method``, ``suite``, ``seed``, ``success`` (reached within
the tolerance before the horizon, and no contact), ``collision`` (a contact), ``reached``, ``time_to_goal``
(s, first time within the tolerance, None if never), ``min_clearance`` (m, the meshes' smallest clearance over
the run, negative when penetrating), ``path_length`` (m, the end-effector's), ``final_error`` (m, to the goal at
the last step), ``duration`` (s simulated), ``steps``, ``stopped`` ("goal", "contact", "horizon" or "error"),
``first_contact`` ({time, link, obstacle, depth} or None), ``error`` (the exception's message when the method
raised, else None), ``wall_time`` and ``cpu_time`` (s; the two fields that differ between identical runs).

Executable motion: a tree runs through the command stage at the robot's control rate (``rollout(...,
execute=True)``: the limit-aware resolve, then the jerk-limited command stage), a first-order method through
its own velocity steps; either way the record measures the positions the run went through at every control
cycle or sub-step (≥ 1 kHz for the Panda), by finite differences, against the robot's limits: ``max_velocity_ratio``,
``max_acceleration_ratio``, ``max_jerk_ratio`` (largest |value|/limit over joints and time), ``executable``
(all three ≤ 1, to ``EXECUTABLE_TOLERANCE``), and ``guard_steps`` (sub-steps at which the rollout's clamp to the
limits acted). With ``limits=False`` trees run without the joint limits (no limit-aware resolve, no command
stage; positions and speeds clamped), for comparison; the ratios are measured all the same.

In MuJoCo (``sim="mujoco"``, ``rmptree bench reach --sim mujoco``; the optional extra ``sim``): each tree drives
the robot by computed torque in MuJoCo (:func:`rmptree.sim.simulate`) instead of :func:`~rmptree.rollout`, with
the same step, horizon and stop rules, the same mesh contact check, through the command stage at the
control rate (``execute=True``; with ``limits=False`` without it): q and q̇ are MuJoCo's, the executable-motion
ratios those of the simulated positions at every control cycle, and ``guard_steps`` the cycles that ended
with a joint beyond a limit (nothing clamps). The record adds ``sim`` ("mujoco"), ``sim_collision`` (MuJoCo
reported a robot–obstacle contact; the run stops there and fails), ``sim_contacts`` (the physics steps with
one), ``first_sim_contact`` ({time, link, geom, obstacle, depth} or None), ``max_torque_ratio`` (the largest
demanded |τ|/effort limit; > 1: clipped), ``clipped_cycles``, ``rms_qdd_error`` and ``max_qdd_error``
(rad/s², realised − commanded q̈), ``reference_resets``; ``success`` also needs no MuJoCo contact. First-order
methods are refused (MuJoCo's torques come from a q̈).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...controller import Controller, WithoutLimits
from ...rollout import Cycles
from .errors import BackendError, BenchmarkError
from .methods import DEFAULT_METHODS, METHODS, Method, VelocityPolicy, get_method
from .suites import APPROACH_RADIUS, Scenario, get_suite, robot, scenario

BACKENDS = ("processes", "ray")
SIMULATORS = ("mujoco",)  # run(..., sim=...): None runs the kinematic rollout
SIM_FIELDS = (
    "sim_collision",
    "sim_contacts",
    "first_sim_contact",
    "max_torque_ratio",
    "clipped_cycles",
    "rms_qdd_error",
    "max_qdd_error",
    "reference_resets",
)
# A ratio within this of 1 is at the limit, not past it (the finite differences' round-off on limits met
# exactly).
EXECUTABLE_TOLERANCE = 1e-6
STALL_PROGRESS = 1e-3  # m (and 10x in rad): less progress than this over a scenario's ``stall`` time stops it
SAVE_EVERY = 5.0  # s of wall time between rewrites of the partial JSON


@dataclass
class Run:
    """One run's time series (T rows): ``t`` (s), ``q`` (T, dof), ``ee`` (T, 3) m, ``error`` (T,) m to the
    goal, ``clearance`` (T,) m (the collision meshes' clearance), and its ``record``."""

    t: np.ndarray
    q: np.ndarray
    ee: np.ndarray
    error: np.ndarray
    clearance: np.ndarray
    record: dict


_CHECKERS: dict = {}


def _checker(bot, world):
    """A ContactChecker for this world. The robot's convex pieces (~60 ms to build) are kept per process and
    robot; only the world changes between runs (the checker rebuilds obstacle geometry when the world's
    obstacles change)."""
    from ...contact_check import ContactChecker

    checker = _CHECKERS.get(id(bot))
    if checker is None or checker.robot is not bot:
        checker = _CHECKERS[id(bot)] = ContactChecker(bot, world)
    checker.world = world
    return checker


def _finite(x):
    """A JSON-safe float: None for NaN and infinities."""
    return float(x) if x is not None and math.isfinite(x) else None


class _Task:
    """The target sequence and stop rule shared by both integrators: the goal is reached within the
    scenario's tolerance (m) and, for a full-pose goal, its ``angle_tolerance`` (rad); with ``stall`` (s), a
    run whose errors have not come down by STALL_PROGRESS (m, or 10x that in rad) over that long stops."""

    def __init__(self, sc: Scenario, policy, ee):
        self.sc, self.policy, self.ee = sc, policy, ee
        self.goal = np.array(sc.goal)
        self.rotation = None if sc.orientation is None else np.reshape(sc.orientation, (3, 3))
        self.via = None if sc.approach is None else np.array(sc.approach)
        self.reached_at = None
        self.T, self.P, self.E, self.A = [], [], [], []
        # (t, best error, best angle, travelled) for the stall rule; travelled (rad) is a guided tree's progress
        # along its paths (``policy.guidance.travelled``): a run that follows a path around an obstacle gets on
        # while its errors do not come down
        self._best: list[tuple[float, float, float, float]] = []

    def errors(self, q) -> tuple[np.ndarray, float, float | None]:
        """(position (3,), its error m, the angle error rad or None) at q."""
        p, R = self.ee.pose(q)
        angle = None if self.rotation is None else rotation_angle(self.rotation.T @ R)
        return p, float(np.linalg.norm(p - self.goal)), angle

    def stop(self, t, q):
        p, err, angle = self.errors(q)
        self.T.append(t), self.P.append(p), self.E.append(err), self.A.append(angle)
        if self.via is not None and np.linalg.norm(p - self.via) <= APPROACH_RADIUS:
            self.via = None
            self.policy.set_target(self.goal if self.rotation is None else self.sc.goal_pose)
        at_goal = err <= self.sc.tolerance and (angle is None or angle <= self.sc.angle_tolerance)
        if self.via is None and self.reached_at is None and at_goal:
            self.reached_at = t
        if self.reached_at is not None and t >= self.sc.hold - 1e-9:
            return "goal"
        if self.sc.stall is not None and self.reached_at is None and self._stalled(t, err, angle or 0.0):
            return "stalled"
        return None

    def _stalled(self, t: float, err: float, angle: float) -> bool:
        best = self._best
        if best:
            err, angle = min(err, best[-1][1]), min(angle, best[-1][2])
        guidance = self.policy.guidance
        travelled = 0.0 if guidance is None else float(guidance.travelled)
        best.append((t, err, angle, travelled))
        old = next((b for b in reversed(best) if b[0] <= t - self.sc.stall), None)
        if old is None:
            return False
        return (
            old[1] - err < STALL_PROGRESS
            and old[2] - angle < 10.0 * STALL_PROGRESS
            and travelled - old[3] < 10.0 * STALL_PROGRESS
        )


def rotation_angle(R: np.ndarray) -> float:
    """The angle (rad) of a rotation matrix, arccos((tr R − 1)/2)."""
    return float(np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)))


def _second_order(sc, tree, q0, checker, task, on_step, limits: bool):
    from ...limits import Limits
    from ...rollout import rollout

    bot = checker.robot
    substeps = None
    if limits:
        box, execute = bot.limits, True
    else:  # without the limits: no limit-aware resolve (the tree's own off too), positions clamped,
        # integrated at the control rate (or finer) so that the measured ratios are those of a 1 kHz command
        tree = WithoutLimits(tree)
        box, execute = Limits(bot.lower, bot.upper, bot.velocity_limit, tuple(bot.joint_names)), False
        substeps = max(tree.substeps_for(sc.dt), _control_cycles(bot, sc.dt))
    traj = rollout(
        tree,
        q0,
        dt=sc.dt,
        steps=sc.steps,
        stop=lambda t, q, qd, res: task.stop(t, q),
        on_step=on_step,
        contact=checker,
        stop_on_contact=True,
        limits=box,
        execute=execute,
        substeps=substeps,
    )
    return traj.q, traj.contact_clearance, traj.first_contact, traj.stopped, traj.cycles, traj.guard_steps


def _simulated(sc, tree, q0, checker, world, task, on_step, limits: bool):
    """The tree driving the robot in MuJoCo (:func:`rmptree.sim.simulate`) with the rollout's step, horizon,
    stop rule and mesh check, through the command stage (``limits=False``: without it, nor the limit-aware
    resolve); returns the rollout's six values and the record's MuJoCo fields."""
    from ...sim import simulate

    traj = simulate(
        tree if limits else WithoutLimits(tree),
        q0,
        dt=sc.dt,
        steps=sc.steps,
        robot=checker.robot,
        world=world,
        stop=lambda t, q, qd, res: task.stop(t, q),
        on_step=on_step,
        contact=checker,
        stop_on_contact=True,
        limits="auto" if limits else None,
        execute=bool(limits),
    )
    first = traj.first_sim_contact
    fields = dict(
        sim_collision=bool(traj.sim_contact_steps > 0 or traj.sim_contacts.max(initial=0) > 0),
        sim_contacts=int(traj.sim_contact_steps),
        first_sim_contact=None
        if first is None
        else {
            "time": float(first.time),
            "link": first.link,
            "geom": first.geom,
            "obstacle": first.obstacle,
            "depth": float(first.depth),
        },
        max_torque_ratio=_finite(traj.max_torque_ratio),
        clipped_cycles=int(traj.clipped_cycles),
        rms_qdd_error=_finite(traj.rms_qdd_error),
        max_qdd_error=_finite(traj.max_qdd_error),
        reference_resets=int(traj.reference_resets),
    )
    rows = (traj.q, traj.contact_clearance, traj.first_contact, traj.stopped, traj.cycles, traj.guard_steps)
    return rows, fields


def _first_order(sc, policy: VelocityPolicy, q0, checker, world, task, on_step):
    from ...contact_check import Contact

    bot = policy.robot
    lower, upper = bot.lower, bot.upper
    n = max(1, int(policy.substeps_for(sc.dt)), _control_cycles(bot, sc.dt))  # velocity steps at ≥ 1 kHz
    h = sc.dt / n
    q = np.clip(np.array(q0, dtype=float), lower, upper)
    Q, C, fine = [], [], [q.copy()]
    first, stopped = None, "steps"
    for k in range(sc.steps + 1):
        t = k * sc.dt
        world.update(t)
        v = policy.velocity(q)
        report = checker.check(q)
        Q.append(q.copy()), C.append(report.clearance)
        if on_step is not None:
            on_step(k, t, q, v, None)
        if report.in_contact:
            first = Contact(t, report.link, report.obstacle, report.depth)
            stopped = "contact"
            break
        why = task.stop(t, q)
        if why:
            stopped = why
            break
        if k == sc.steps:
            break
        for s in range(n):
            if s:
                world.update(t + s * h)
                v = policy.velocity(q)
            q = np.clip(q + h * v, lower, upper)
            fine.append(q.copy())
    return np.array(Q), np.array(C, dtype=float), first, stopped, Cycles(h, np.array(fine)), 0


def run_one(
    sc: Scenario, method: Method, on_step=None, recorder=None, limits: bool = True, sim: str | None = None
) -> Run:
    """Run ``method`` on ``sc``; an error inside the method becomes a record with ``error`` set (and the rows
    computed so far are lost). ``on_step(k, t, q, qd, result)`` sees every step (result None for first order);
    ``recorder`` a :class:`~rmptree.record.Recorder` to draw the run into; ``limits`` False runs a tree as
    before the joint limits; ``sim`` "mujoco" runs a tree in MuJoCo (see the module docstring)."""
    from .methods import FrameKinematics

    sim = check_sim(sim)
    start, cpu = time.perf_counter(), time.process_time()
    bot = robot(sc.robot)
    record = {"method": method.name, "suite": sc.suite, "seed": sc.seed}
    if sim is not None:
        record["sim"] = sim
    sim_fields = dict.fromkeys(SIM_FIELDS) if sim is not None else {}
    if sc.problem is not None:
        record.update(problem=sc.problem, family=sc.problem.split("/")[0], removed=list(sc.removed))
    if sc.invalid is not None:  # not run: left out of the rates, with the reason
        record.update(_failed(sc, None, None), **sim_fields, invalid=sc.invalid, wall_time=0.0, cpu_time=0.0)
        empty = np.zeros((0,))
        return Run(empty, np.zeros((0, bot.dof)), np.zeros((0, 3)), empty, empty, record)
    world = sc.world()
    q0 = bot.q0 if sc.start is None else np.array(sc.start)
    if sc.approach is not None:
        target = np.array(sc.approach)
    else:
        target = np.array(sc.goal) if sc.orientation is None else sc.goal_pose
    try:
        policy = method.make(bot, target, world, sc)
        checker = _checker(bot, world)
        task = _Task(sc, policy, FrameKinematics(bot))
        step = on_step
        if recorder is not None:
            step = _recording(recorder, world, policy, bot, task, checker, on_step)
        if isinstance(policy, VelocityPolicy):
            if sim is not None:
                raise BenchmarkError(
                    f"method {method.name!r} is first order (a VelocityPolicy): {sim} drives torques from a "
                    "tree's q̈, so it runs second-order methods only"
                )
            Q, C, first, stopped, cycles, guard = _first_order(sc, policy, q0, checker, world, task, step)
        elif isinstance(policy, Controller) and sim is not None:
            rows, sim_fields = _simulated(sc, policy, q0, checker, world, task, step, limits)
            Q, C, first, stopped, cycles, guard = rows
        elif isinstance(policy, Controller):
            Q, C, first, stopped, cycles, guard = _second_order(sc, policy, q0, checker, task, step, limits)
        else:
            raise BenchmarkError(
                f"method {method.name!r}: the factory returned {type(policy).__name__}, neither a tree (an "
                "rmptree Controller) nor a VelocityPolicy (velocity)"
            )
    except Exception as exc:  # the method's own failure: recorded, the benchmark goes on
        record.update(
            _failed(sc, f"{type(exc).__name__}: {exc}", traceback.format_exc(limit=4)), **sim_fields
        )
        record.update(wall_time=time.perf_counter() - start, cpu_time=time.process_time() - cpu)
        empty = np.zeros((0,))
        return Run(empty, np.zeros((0, bot.dof)), np.zeros((0, 3)), empty, empty, record)
    # A step ending in contact stops before the task measured it: measure it here.
    if len(task.P) < len(Q):
        p, err, angle = task.errors(Q[-1])
        task.T.append((len(Q) - 1) * sc.dt), task.P.append(p), task.E.append(err), task.A.append(angle)
    T, P, E = np.array(task.T), np.array(task.P).reshape(-1, 3), np.array(task.E)
    collision = first is not None
    reached = task.reached_at is not None
    stopped = {"steps": "horizon", "stop rule": "goal"}.get(stopped, stopped)
    record.update(
        success=bool(reached and not collision and not sim_fields.get("sim_collision")),
        collision=bool(collision),
        reached=bool(reached),
        time_to_goal=None if task.reached_at is None else round(float(task.reached_at), 9),
        min_clearance=_finite(float(np.min(C))) if len(C) else None,
        path_length=float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))),
        final_error=float(E[-1]),
        final_angle_error=task.A[-1],
        duration=round(float(T[-1]), 9),
        steps=int(len(Q) - 1),
        stopped=stopped,
        first_contact=None
        if first is None
        else {"time": first.time, "link": first.link, "obstacle": first.obstacle, "depth": first.depth},
        **_motion(bot, cycles, guard),
        **sim_fields,
        **_guidance(policy),
        error=None,
        wall_time=time.perf_counter() - start,
        cpu_time=time.process_time() - cpu,
    )
    return Run(T, Q, P, E, C, record)


def _guidance(policy) -> dict:
    """A guided tree's fields (``presets.reach(plan=True)``): ``planning_time`` (s, IK and planning),
    ``guidance`` (its status: "following", or "reactive" when planning failed), ``guidance_reason``, ``plans``
    and ``replans``; none for other methods."""
    guidance = policy.guidance
    if guidance is None:
        return {}
    return dict(
        planning_time=float(guidance.planning_time),
        guidance=guidance.status,
        guidance_reason=guidance.reason,
        plans=len(guidance.plans),
        replans=int(guidance.replans),
    )


def _control_cycles(bot, dt: float) -> int:
    """The control cycles in a step of dt s at the robot's control rate (1 kHz when unknown)."""
    return math.ceil(dt * (bot.control_rate or 1000.0) - 1e-9)


def _motion(bot, cycles, guard: int) -> dict:
    """The executable-motion fields of a record (see the module docstring)."""
    ratios = bot.limits.ratios(cycles.q, cycles.period)
    known = [v for v in ratios.values() if v is not None]
    return dict(
        max_velocity_ratio=ratios["velocity"],
        max_acceleration_ratio=ratios["acceleration"],
        max_jerk_ratio=ratios["jerk"],
        executable=bool(len(known) == 3 and max(known) <= 1.0 + EXECUTABLE_TOLERANCE),
        guard_steps=int(guard),
    )


def _failed(sc: Scenario, message: str | None, trace: str | None) -> dict:
    return dict(
        success=False,
        collision=False,
        reached=False,
        time_to_goal=None,
        min_clearance=None,
        path_length=None,
        final_error=None,
        final_angle_error=None,
        duration=None,
        steps=0,
        stopped="error" if message is not None else "invalid",
        first_contact=None,
        max_velocity_ratio=None,
        max_acceleration_ratio=None,
        max_jerk_ratio=None,
        executable=False,
        guard_steps=0,
        error=message,
        traceback=trace,
    )


def _recording(rec, world, policy, bot, task, checker, on_step):
    """An on_step drawing the run: the world, the robot, the tree (for trees), the error and clearance."""
    tree = None if isinstance(policy, VelocityPolicy) else policy
    log = rec.world_logger(world, tree, robot=bot)

    def step(k, t, q, qd, result):
        log(k, t, q, qd, result)
        if rec.due(k):
            err = float(np.linalg.norm(task.ee.position(q) - task.goal))
            rec.scalars({"position_error": err, "clearance": checker.check(q).clearance}, prefix="plots")
        if on_step is not None:
            on_step(k, t, q, qd, result)

    return step


# --- running many ------------------------------------------------------------------------------------------


def _job(sc: Scenario, method: Method, limits: bool = True, sim: str | None = None) -> dict:
    """One run of a scenario by a method, where it executes (a worker process, a Ray task): its record."""
    return run_one(sc, method, limits=limits, sim=sim).record


def _init_worker() -> None:
    os.environ.setdefault("RERUN_ANALYTICS", "0")


class Progress:
    """A plain-text progress bar on stderr: scenarios finished (all their methods), runs, elapsed, ETA; redrawn
    in place on a terminal, a line per tenth otherwise."""

    def __init__(self, label: str, scenarios: int, methods: int, stream=None, width: int = 30):
        self.label, self.scenarios, self.methods = label, scenarios, methods
        self.total = scenarios * methods
        self.stream = sys.stderr if stream is None else stream
        self.width, self.done, self.failed = width, 0, 0
        self.per_seed: dict[int, int] = {}
        self.start = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._shown = -1

    def update(self, record: dict) -> None:
        self.done += 1
        self.failed += record.get("error") is not None
        self.per_seed[record["seed"]] = self.per_seed.get(record["seed"], 0) + 1
        finished = sum(v == self.methods for v in self.per_seed.values())
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        fill = round(self.width * self.done / self.total)
        bar = "#" * fill + "-" * (self.width - fill)
        errors = f", {self.failed} failed" if self.failed else ""
        line = (
            f"{self.label} [{bar}] {finished}/{self.scenarios} scenarios ({self.done}/{self.total} runs{errors}) "
            f"{elapsed:.0f} s, eta {eta:.0f} s"
        )
        tenth = 10 * self.done // self.total
        if self.tty:
            self.stream.write("\r" + line + ("\n" if self.done == self.total else ""))
        elif tenth != self._shown:
            self.stream.write(line + "\n")
        self._shown = tenth
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self.done < self.total:
            self.stream.write("\n")
            self.stream.flush()


def check_workers(workers) -> int:
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise BenchmarkError(f"workers must be an integer >= 1, got {workers!r}")
    cores = os.cpu_count() or 1
    if workers > cores:
        raise BenchmarkError(
            f"--workers {workers} is more than this machine's {cores} cores; use at most {cores} "
            "(or --backend ray for a cluster)"
        )
    return int(workers)


def check_sim(sim) -> str | None:
    """The simulator's name (None or "none": the kinematic rollout), or BenchmarkError listing them."""
    if sim is None or sim == "none":
        return None
    if sim not in SIMULATORS:
        raise BenchmarkError(f"unknown simulator {sim!r}; the simulators are: none, {', '.join(SIMULATORS)}")
    return sim


def _check_simulator(sim: str, methods: list[Method]) -> None:
    """BenchmarkError before anything runs: MuJoCo missing (naming the extra), or a first-order method."""
    from ...sim.backend import mujoco
    from ...sim.errors import MissingSimulatorError

    first = [m.name for m in methods if m.order == 1]
    if first:
        trees = [name for name, m in METHODS.items() if m.order == 2]
        raise BenchmarkError(
            f"--sim {sim} runs second-order methods only (MuJoCo's torques come from a tree's q̈); "
            f"{', '.join(first)} {'is' if len(first) == 1 else 'are'} first order: leave "
            f"{'it' if len(first) == 1 else 'them'} out of the methods (second order: {', '.join(trees)})"
        )
    try:
        mujoco()
    except MissingSimulatorError as exc:
        raise BenchmarkError(f"--sim {sim}: {exc}") from None


def resolve_methods(methods) -> list[Method]:
    names = DEFAULT_METHODS if methods is None else methods
    if isinstance(names, str):
        names = [m.strip() for m in names.split(",") if m.strip()]
    out = [m if isinstance(m, Method) else get_method(m) for m in names]
    if not out:
        raise BenchmarkError("give at least one method")
    seen = [m.name for m in out]
    if len(set(seen)) != len(seen):
        raise BenchmarkError(f"a method is listed twice: {seen}")
    return out


class Results:
    """The records so far, written to ``path`` as JSON (``scenarios``: one record per scenario and method,
    sorted by method then seed; ``complete``: whether every run finished) every ``SAVE_EVERY`` s and at the end,
    also when the run is interrupted or a backend fails."""

    def __init__(self, path: Path | None, meta: dict, methods: list[str]):
        self.path, self.meta, self.methods = path, meta, methods
        self.records: list[dict] = []
        self._saved = time.perf_counter()

    def add(self, record: dict) -> None:
        self.records.append(record)
        if self.path is not None and time.perf_counter() - self._saved >= SAVE_EVERY:
            self.save(complete=False)

    def sorted(self) -> list[dict]:
        order = {m: i for i, m in enumerate(self.methods)}
        return sorted(self.records, key=lambda r: (order.get(r["method"], len(order)), r["seed"]))

    def save(self, complete: bool, note: str | None = None) -> Path | None:
        self._saved = time.perf_counter()
        if self.path is None:
            return None
        doc = dict(self.meta, complete=complete, runs=len(self.records), scenarios=self.sorted())
        if note:
            doc["interrupted"] = note
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
        tmp.replace(self.path)
        return self.path


def run(
    suite: str,
    scenarios: int,
    methods=None,
    *,
    workers: int = 1,
    backend: str = "processes",
    address: str | None = None,
    first_seed: int = 0,
    json_path: str | Path | None = None,
    progress: bool = True,
    limits: bool = True,
    sim: str | None = None,
) -> list[dict]:
    """Run ``scenarios`` scenarios of ``suite`` (seeds ``first_seed`` …), or the given list of
    :class:`~rmptree.benchmark.motion.suites.Scenario` (``suite`` then only names them, e.g. "mbm"), with each
    method (names, default all the built-in ones) and return the records sorted by method and seed; with
    ``json_path`` they are also written there as they come in (see :class:`Results`).

    ``workers``: processes on this machine (1 runs here; at most ``os.cpu_count()``); ``backend="ray"`` sends
    the runs to Ray (``ray.init(address)``; None starts a local instance with ``workers`` CPUs). ``limits``
    False runs the trees without the joint limits (no limit-aware resolve, no command stage). ``sim``
    "mujoco" runs each tree in MuJoCo (the module docstring; the extra ``sim``); first-order methods are
    refused then.

    Raises BenchmarkError for bad input before anything runs, and BackendError when the workers fail; a
    KeyboardInterrupt is passed on. In each case the records computed so far are in the JSON first
    (``complete`` false), and the error's ``partial`` names it."""
    methods = resolve_methods(methods)
    sim = check_sim(sim)
    if isinstance(scenarios, (list, tuple)):  # given scenarios (e.g. MotionBenchMaker's problems)
        items = list(scenarios)
        if not items or not all(isinstance(sc, Scenario) for sc in items):
            raise BenchmarkError("give at least one scenario (a list of benchmark Scenario)")
        name = suite
    else:
        if isinstance(scenarios, bool) or not isinstance(scenarios, (int, np.integer)) or scenarios < 1:
            raise BenchmarkError(f"the number of scenarios must be an integer >= 1, got {scenarios!r}")
        name = get_suite(suite).name
    if backend not in BACKENDS:
        raise BenchmarkError(f"unknown backend {backend!r}; the backends are: {', '.join(BACKENDS)}")
    if backend == "processes":
        workers = check_workers(workers)
    elif isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise BenchmarkError(f"workers must be an integer >= 1, got {workers!r}")
    if isinstance(first_seed, bool) or not isinstance(first_seed, (int, np.integer)) or first_seed < 0:
        raise BenchmarkError(f"the first seed must be an integer >= 0, got {first_seed!r}")
    if sim is not None:
        _check_simulator(sim, methods)
    if not isinstance(scenarios, (list, tuple)):
        items = [scenario(name, seed) for seed in range(int(first_seed), int(first_seed) + int(scenarios))]
    seeds = [sc.seed for sc in items]
    jobs = [(sc, m, bool(limits), sim) for sc in items for m in methods]
    meta = dict(
        suite=name,
        methods=[m.name for m in methods],
        seeds=[seeds[0], seeds[-1]],
        backend=backend,
        workers=int(workers),
        limits=bool(limits),
    )
    if sim is not None:
        meta["sim"] = sim
    results = Results(None if json_path is None else Path(json_path), meta, [m.name for m in methods])
    bar = Progress(name, len(seeds), len(methods)) if progress else None

    def done(record: dict) -> None:
        results.add(record)
        if bar is not None:
            bar.update(record)

    try:
        if backend == "ray":
            _run_ray(jobs, workers, address, done)
        elif workers == 1:
            for job in jobs:
                done(_job(*job))
        else:
            _run_processes(jobs, workers, done)
    except BaseException as exc:
        if bar is not None:
            bar.close()
        note = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        path = results.save(complete=False, note=note) if results.records else None
        if isinstance(exc, BenchmarkError):
            exc.partial = path
        raise
    results.save(complete=True)
    return results.sorted()


def _run_processes(jobs, workers: int, done) -> None:
    import multiprocessing
    import pickle
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    for _, m, _, _ in jobs[: len({job[1].name for job in jobs})]:
        try:
            pickle.dumps(m)
        except Exception as exc:
            raise BenchmarkError(
                f"method {m.name!r} cannot be sent to worker processes ({exc}); define its factory as a "
                "module-level function, or run with workers=1"
            ) from None
    # spawn: a fresh interpreter per worker (no inherited locks or threads); it imports rmptree once.
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_init_worker)
    try:
        pending = {pool.submit(_job, *job) for job in jobs}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                try:
                    done(future.result())
                except BrokenProcessPool as exc:
                    raise BackendError(
                        f"a worker process died ({exc}); the runs finished so far are kept"
                    ) from exc
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _run_ray(jobs, workers: int, address: str | None, done) -> None:
    try:
        import ray
    except ImportError:
        raise BenchmarkError(
            "--backend ray needs Ray: pip install 'rmptree[ray]' (or pip install ray)"
        ) from None
    started = not ray.is_initialized()
    if started:
        if address:
            _reachable(address)
        try:
            if address:
                ray.init(address=address, log_to_driver=False, logging_level="ERROR")
            else:
                ray.init(
                    num_cpus=workers, include_dashboard=False, log_to_driver=False, logging_level="ERROR"
                )
        except Exception as exc:  # ConnectionError, RuntimeError, ValueError: a cluster that does not answer
            raise BackendError(
                f"no Ray cluster answers at {address!r}: {type(exc).__name__}: {exc}"
            ) from None
    try:
        remote = ray.remote(num_cpus=1)(_job)
        pending = [remote.remote(*job) for job in jobs]
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            try:
                done(ray.get(finished[0]))
            except ray.exceptions.RayError as exc:
                raise BackendError(f"a Ray worker failed: {exc}") from exc
    finally:
        if started:
            ray.shutdown()


CONNECT_TIMEOUT = 5.0  # s: how long a Ray address may take to accept a TCP connection


def _reachable(address: str) -> None:
    """BackendError unless ``host:port`` (or ``ray://host:port``) accepts a TCP connection within
    CONNECT_TIMEOUT: ray.init itself retries a silent address for minutes. Other forms ("auto") go to Ray."""
    import socket

    hostport = address.split("://", 1)[1] if "://" in address else address
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT):
            pass
    except OSError as exc:
        raise BackendError(
            f"no Ray cluster answers at {address!r} ({type(exc).__name__}: {exc}); start one with `ray start "
            "--head` and pass its address, or leave --address out to start a local instance"
        ) from None
