"""Integrating a tree in time: second-order rollouts of ``resolve`` and first-order descents of the natural
gradient (seed Section 2.2's step and stop rules)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ._validate import positive, root_state
from .contact_check import Contact
from .errors import NoPotentialError, ParameterError, RmpTreeError
from .limits import Limits
from .running import (
    Reached,
    RowJudge,
    command_stage,
    contact_checker,
    control_period,
    controller_of,
    moving_worlds,
    resolver,
    run_limits,
    stop_and_goal,
    whole,
)

__all__ = ["Cycles", "Descent", "Reached", "Trajectory", "descend", "rollout"]

_METHODS = ("euler", "rk4")


@dataclass(frozen=True)
class Cycles:
    """The positions ``q`` (C, n) a run went through, one every ``period`` s (its integration sub-steps, or
    its control cycles when executed), the first at the start."""

    period: float
    q: np.ndarray


@dataclass(frozen=True)
class Trajectory:
    """A second-order rollout: ``t`` (T,), ``q``, ``qd``, ``qdd`` (T, n); row k is the state at t[k] and the
    acceleration the tree resolved there. ``stopped`` says why it ended ("steps", or the user rule's word).

    With limits: ``position_limited`` and ``velocity_limited`` (T, n) say which joints the rollout clamped on
    the way into each row (a limit that binds is a limit the tree's leaves did not keep on their own);
    ``clearance`` (T,) is the user's clearance function at each row (NaN without one).

    With a contact check (``rollout(..., contact=...)``): ``contact_clearance`` (T,) [m] the collision meshes'
    clearance at each row (negative when penetrating), ``min_clearance`` [m] its minimum over the run,
    ``first_contact`` the first row in contact as a :class:`~rmptree.contact_check.Contact` (or None), and
    ``start_in_collision`` whether row 0 was already in contact, ``contact_excluded`` the pairs the checker
    does not judge (the base on its table, :class:`~rmptree.contact_check.ContactChecker`). Without one, all are None.

    Executed (``rollout(..., execute=True)``): ``qdd`` stays the tree's acceleration at each row and
    ``executed_qdd`` (T, n) is the command stage's.
    ``cycles`` holds the positions at every sub-step or control cycle (for :meth:`ratios`), ``guard_steps``
    the sub-steps at which the clamp to the limits acted: with a limit-aware tree it never should (a defect).

    Goals: ``reached_at`` (s) the first row within the goal's tolerance (a tree with a ``target``, as
    ``presets.reach`` trees have; see :class:`Reached`), None if none was or the tree has no goal;
    ``reached`` says whether it was.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    stopped: str
    singular_steps: int = 0
    position_limited: np.ndarray | None = None
    velocity_limited: np.ndarray | None = None
    clearance: np.ndarray | None = None
    limits: Limits | None = field(default=None, repr=False)
    contact_clearance: np.ndarray | None = None
    min_clearance: float | None = None
    first_contact: Contact | None = None
    start_in_collision: bool | None = None
    executed_qdd: np.ndarray | None = None
    cycles: Cycles | None = field(default=None, repr=False)
    guard_steps: int = 0
    reached_at: float | None = None
    contact_excluded: dict | None = field(default=None, repr=False)

    @property
    def reached(self) -> bool:
        """Whether the run reached its goal (``reached_at`` is the first row's time; see :class:`Reached`)."""
        return self.reached_at is not None

    def __len__(self) -> int:
        return len(self.t)

    def ratios(self) -> dict[str, float | None]:
        """The largest |value| / limit over joints and time of the velocity, acceleration and jerk of the
        positions the run went through at every integration sub-step or control cycle (``cycles``), by
        finite differences: ≤ 1 for each means a real arm with these limits accepts the motion. None where a
        limit is unknown (or the run has no limits)."""
        if self.limits is None or self.cycles is None:
            return {"velocity": None, "acceleration": None, "jerk": None}
        return self.limits.ratios(self.cycles.q, self.cycles.period)

    def contact_summary(self) -> str:
        """One line on the mesh contact check: the minimum clearance and the first contact (or why there is
        nothing to say)."""
        if self.min_clearance is None:
            return "  no contact check (rollout(..., contact=...))"
        line = f"  mesh clearance: min {100 * self.min_clearance:.1f} cm; "
        if self.contact_excluded:
            pairs = ", ".join(
                f"{link} / {obstacle} ({why.split(':')[0]})"
                for (link, obstacle), why in self.contact_excluded.items()
            )
            line = line[:-2] + f" (not judged: {pairs}); "
        c = self.first_contact
        if c is None:
            return line + "no contact"
        start = " (the start was already in collision)" if self.start_in_collision else ""
        return (
            line + f"CONTACT at {c.time:.2f} s: {c.link} / {c.obstacle}, {1000 * c.depth:.1f} mm deep{start}"
        )

    def limit_events(self) -> list[tuple[float, str, str]]:
        """Every (time, joint, "position" or "velocity") where a limit bound."""
        events = []
        for kind, arr in (("position", self.position_limited), ("velocity", self.velocity_limited)):
            if arr is None:
                continue
            for k, i in zip(*np.nonzero(arr)):
                name = self.limits.names[i] if self.limits is not None and self.limits.names else f"q[{i}]"
                events.append((float(self.t[k]), name, kind))
        return sorted(events)


@dataclass(frozen=True)
class Descent:
    """A first-order descent: ``q`` (T, n) the path, ``potential`` (T,), ``step_norm`` (T,) = ‖v‖ at each
    point
    (v the natural-gradient or plain-gradient direction), ``converged`` when ‖v‖ ≤ tol stopped it."""

    q: np.ndarray
    potential: np.ndarray
    step_norm: np.ndarray
    converged: bool
    iterations: int
    directions: np.ndarray = field(repr=False, default=None)


def _check_method(method: str) -> str:
    if method not in _METHODS:
        raise ParameterError(f"method must be one of {_METHODS}, got {method!r}")
    return method


def rollout(
    tree,
    q0,
    qd0=None,
    dt: float = 0.01,
    steps: int = 100,
    *,
    method: str = "euler",
    substeps: int | None = None,
    stop: Callable | None = None,
    on_step: Callable | None = None,
    limits="auto",
    clearance: Callable | None = None,
    contact=None,
    stop_on_contact: bool = False,
    execute=False,
) -> Trajectory:
    """Integrate q̈ = tree.resolve(q, q̇).qdd from (q0, q̇0) for ``steps`` steps of ``dt`` seconds; ``tree`` is
    any :class:`~rmptree.Controller` (a Tree, a ``presets.reach`` tree, one of your own).

    ``method``: "euler" (semi-implicit: q̇ += h·q̈, then q += h·q̇) or "rk4" (classical Runge-Kutta on (q, q̇)).
    Each step is split into ``substeps`` integration sub-steps of h = dt/substeps (Lula integrates at
    ≥ 200 Hz; by default, the tree's ``substeps_for(dt)``: 1 unless its ``max_step`` asks for more, as the
    Lula family's does); the trajectory keeps one row per step. ``stop(t, q, qd, result)`` may return a truthy value
    (a reason string, or True) to end early, or be "reached" (:class:`Reached`: stop at the goal);
    ``on_step(k, t, q, qd, result)`` runs after every recorded step (e.g. a Rerun recorder);
    ``clearance(q) -> float`` is recorded per step.

    ``limits``: "auto" (the tree's robot, ``find_robot()``: its ``robot`` or the one robot its maps are on), a
    Robot, a :class:`Limits`, or None. With acceleration limits (every catalogue robot's), each resolve is the
    limit-aware one over the sub-step
    (``tree.resolve(q, qd, limits=..., dt=h)``, the tree's own ``limits`` if it has them): positions,
    velocities and accelerations stay within the limits by braking in time, not by clamping. After every
    sub-step, positions are still clamped into their limits (the velocity into the limit is zeroed) and
    speeds to their caps, as a last guard: where that acts, the trajectory reports it (``position_limited``,
    ``velocity_limited``, ``guard_steps``), a defect of a limit-aware tree. A start outside the position
    limits raises :class:`~rmptree.errors.LimitError`.

    ``execute``: True (or a :class:`~rmptree.command_stage.CommandStage`) passes every control cycle through the
    command stage (a jerk-limited tracker, :mod:`rmptree.command_stage`): each step of ``dt`` is split into cycles
    of at most the robot's control period (1 ms when its ``control_rate`` is unknown, and no longer than the tree's
    ``max_step``), each resolved at the executed state, and the returned ``q``, ``qd`` are the executed ones,
    within velocity, acceleration and jerk limits; ``executed_qdd`` is the command's acceleration (``qdd``
    the tree's). Needs ``method="euler"`` and limits with acceleration and jerk.

    ``contact``: a :class:`~rmptree.contact_check.ContactChecker`, True (one built from the tree's ``robot`` and
    ``world`` at each call, ~0.2 s: pass a checker to reuse one), or None. After every recorded step, the
    robot's collision meshes are checked against the world (see :mod:`rmptree.contact_check`); the trajectory
    reports the clearance per row and the first contact. A start in collision is reported
    (``start_in_collision``, a first contact at t = 0), not raised. ``stop_on_contact`` ends the run at the
    first row in contact, with ``stopped="contact"``.

    Moving worlds: every World the rollout can see (the tree's ``worlds()``, its ``world`` and those of maps
    such as ``ObstacleDistances``; the contact checker's) is moved to ``world.update(t)`` before each resolve
    at time t, sub-steps and Runge-Kutta stages included, so obstacles with a ``trajectory`` follow it.

    If the tree raises an rmptree error mid-run, the error propagates with the rows computed so far attached
    as ``error.trajectory``.
    """
    _check_method(method)
    tree = controller_of(tree, "rollout")
    dt = positive(dt, "rollout dt")
    box = run_limits(limits, tree.find_robot(), tree.dim, "rollout")
    stage = _command_stage(tree, execute, box, dt, method)
    if stage is not None:
        substeps = round(dt / stage.period)
    elif substeps is None:
        substeps = tree.substeps_for(dt)
    steps, substeps = whole(steps, "steps", "rollout"), whole(substeps, "substeps", "rollout")
    if steps < 0 or substeps < 1:
        raise ParameterError(
            f"rollout needs steps >= 0 and substeps >= 1, got steps={steps}, substeps={substeps}"
        )
    q = root_state(q0, "q0", tree.dim).copy()
    qd = np.zeros_like(q) if qd0 is None else root_state(qd0, "qd0", tree.dim).copy()
    checker = contact_checker(contact, tree.find_robot(), tree.world, "rollout")
    if stop_on_contact and checker is None:
        raise ParameterError(
            "rollout: stop_on_contact=True needs a contact check (contact=True or a ContactChecker)"
        )
    if checker is not None and checker.robot.dof != q.size:
        raise ParameterError(
            f"rollout: the contact checker's robot has {checker.robot.dof} joints, the tree's root {q.size}"
        )
    worlds = moving_worlds(tree, checker)
    stop, goal = stop_and_goal(tree, stop, "rollout")
    reached_at: float | None = None
    if box is not None:
        _check_start(box, q)
    h = dt / int(substeps)
    resolve = resolver(tree, box, h)
    if stage is not None:
        stage.reset(q, qd)
    ts, Q, QD, QDD, EQ, PL, VL, CL, fine = [], [], [], [], [], [], [], [], [q.copy()]
    judge = RowJudge(checker, stop, stop_on_contact)
    singular = guard = 0
    reason = "steps"
    t = 0.0
    hit_p = hit_v = np.zeros(q.size, dtype=bool)

    def move(time: float) -> None:
        for world in worlds:
            world.update(time)

    def result(why):
        n = q.size
        mc = np.array(judge.clearances, dtype=float) if checker is not None else None
        return Trajectory(
            np.array(ts),
            np.array(Q).reshape(-1, n),
            np.array(QD).reshape(-1, n),
            np.array(QDD).reshape(-1, n),
            why,
            singular,
            np.array(PL).reshape(-1, n) if box is not None else None,
            np.array(VL).reshape(-1, n) if box is not None else None,
            np.array(CL, dtype=float),
            box,
            mc,
            (float(mc.min()) if mc.size else None) if mc is not None else None,
            judge.first,
            judge.start_hit,
            np.array(EQ).reshape(-1, n) if stage is not None else None,
            Cycles(h, np.array(fine).reshape(-1, n)),
            guard,
            reached_at,
            dict(checker.excluded) if checker is not None else None,
        )

    try:
        for k in range(int(steps) + 1):
            move(t)
            res = resolve(q, qd)
            ts.append(t), Q.append(q.copy()), QD.append(qd.copy()), QDD.append(res.qdd)
            if stage is not None:
                EQ.append(stage.qdd.copy())
                res.executed_qdd = EQ[-1]
            PL.append(hit_p), VL.append(hit_v)
            CL.append(clearance(q) if clearance is not None else math.nan)
            singular += bool(res.singular)
            if goal is not None and reached_at is None and goal.within(q):
                reached_at = t
            touched = judge.contact(k, t, q)
            if on_step is not None:
                on_step(k, t, q, qd, res)
            why = judge.end(touched, t, q, qd, res)
            if why:
                reason = why
                break
            if k == int(steps):
                break
            hit_p = hit_v = np.zeros(q.size, dtype=bool)
            for s in range(int(substeps)):
                acc = res.qdd if s == 0 else None
                if stage is None:
                    q, qd = _step(resolve, q, qd, h, method, acc, t + s * h, move if worlds else None)
                else:
                    if acc is None:
                        move(t + s * h)
                        acc = resolve(q, qd).qdd
                    command = stage.step(acc)
                    q, qd = command.q, command.qd
                if box is not None:
                    q, qd, bp, bv = _clamp(box, q, qd)
                    guard += bool(bp.any() or bv.any())
                    hit_p, hit_v = hit_p | bp, hit_v | bv
                    if stage is not None and (bp.any() or bv.any()):
                        stage.reset(q, qd, stage.qdd)
                fine.append(q.copy())
            t += dt
    except RmpTreeError as exc:
        exc.trajectory = result("error")
        raise
    return result(reason)


def _command_stage(tree, execute, box: Limits | None, dt: float, method: str):
    """The command stage of ``rollout(..., execute=...)``, or None; its period divides dt."""
    from .command_stage import CommandStage

    if execute is False or execute is None:
        return None
    if method != "euler":
        raise ParameterError(
            "rollout(execute=...): the command stage integrates the motion itself; use method='euler'"
        )
    if isinstance(execute, CommandStage):
        cycles = dt / execute.period
        if abs(cycles - round(cycles)) > 1e-9 * cycles or round(cycles) < 1:
            raise ParameterError(
                f"rollout(execute=stage): dt = {dt:g} s is not a whole number of the stage's periods "
                f"({execute.period:g} s)"
            )
        return execute
    return command_stage(execute, box, control_period(tree.robot, tree, dt)[0], "rollout")


def _check_start(box: Limits, q: np.ndarray) -> None:
    from .errors import LimitError

    bad = np.flatnonzero((q < box.lower - 1e-9) | (q > box.upper + 1e-9))
    if bad.size:
        names = box.names or tuple(f"q[{i}]" for i in range(q.size))
        raise LimitError(
            "rollout start is outside the joint limits at "
            + ", ".join(
                f"{names[i]} ({q[i]:.4f} not in [{box.lower[i]:.4f}, {box.upper[i]:.4f}])" for i in bad
            )
        )


def _clamp(box: Limits, q, qd):
    """Clamp positions into [lower, upper] (zeroing the velocity that points out) and speeds to the caps."""
    low, high = q < box.lower, q > box.upper
    bound_p = low | high
    if bound_p.any():
        q = np.clip(q, box.lower, box.upper)
        qd = np.where((low & (qd < 0)) | (high & (qd > 0)), 0.0, qd)
    bound_v = np.abs(qd) > box.velocity
    if bound_v.any():
        qd = np.clip(qd, -box.velocity, box.velocity)
    return q, qd, bound_p, bound_v


def _step(resolve, q, qd, h, method, acc=None, t: float = 0.0, move: Callable | None = None):
    """One integration step of h from time t with ``resolve(q, q̇)``; ``move(time)`` (if given) moves the
    worlds before each resolve."""
    if acc is None and move is not None:
        move(t)
    if method == "euler":
        qdd = resolve(q, qd).qdd if acc is None else acc
        qd = qd + h * qdd
        return q + h * qd, qd
    a1 = resolve(q, qd).qdd if acc is None else acc
    v1 = qd
    v2 = qd + 0.5 * h * a1
    if move is not None:
        move(t + 0.5 * h)
    a2 = resolve(q + 0.5 * h * v1, v2).qdd
    v3 = qd + 0.5 * h * a2
    a3 = resolve(q + 0.5 * h * v2, v3).qdd
    v4 = qd + h * a3
    if move is not None:
        move(t + h)
    a4 = resolve(q + h * v3, v4).qdd
    return q + h / 6 * (v1 + 2 * v2 + 2 * v3 + v4), qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


def descend(
    tree,
    q0,
    *,
    step: float = 0.05,
    tol: float = 1e-4,
    max_steps: int = 1000,
    method: str = "euler",
    metric: str = "natural",
    norm: str = "euclidean",
    callback: Callable | None = None,
) -> Descent:
    """Follow the steepest-descent direction of the tree's potential from q0 (seed Sections 2.2, 4.2, 5).

    Direction v = −A⁺g (``metric="natural"``, the natural gradient) or v = −g (``metric="euclidean"``, the
    plain parametric gradient of Section 5). Step rule ε_t = ε·min(1, 1/‖v‖) (steps of length ≤ ε), stop when
    ‖v‖ ≤ tol. ``method`` "euler" takes q += ε_t v; "rk4" integrates the same normalised field with one
    Runge-Kutta step of size ε (seed footnote 3). ``callback(k, q, result)`` runs at every point.

    ``norm`` measures ‖v‖ for the step and stop rules: "euclidean" (the seed's rule, in the root's own
    coordinates) or "metric" (‖v‖_A = √(vᵀAv), the length the tree's metric gives the step, e.g. its length in
    x when A = JᵀJ), which makes step sizes and ``tol`` independent of how the root is parameterised.
    The recorded potential is NaN when a leaf has a gradient but no potential.
    """
    _check_method(method)
    if metric not in ("natural", "euclidean"):
        raise ParameterError(f"metric must be 'natural' or 'euclidean', got {metric!r}")
    if norm not in ("euclidean", "metric"):
        raise ParameterError(f"norm must be 'euclidean' or 'metric', got {norm!r}")
    eps = positive(step, "descend step")
    tol = positive(tol, "descend tol", allow_zero=True)

    def field_at(q):
        res = tree.natural_gradient(q)
        v = res.direction if metric == "natural" else -res.gradient
        return v, res

    def length(v, res):
        if norm == "metric":
            return math.sqrt(max(0.0, float(v @ res.metric @ v)))
        return float(np.linalg.norm(v))

    def scaled(v, res):
        size = length(v, res)
        return v * min(1.0, 1.0 / size) if size > 0 else v

    def potential(res):
        try:
            return res.potential
        except NoPotentialError:
            return math.nan

    q = root_state(q0, "q0", tree.dim).copy()
    path, pots, norms, dirs = [], [], [], []
    converged = False
    k = 0
    for k in range(int(max_steps) + 1):
        v, res = field_at(q)
        size = length(v, res)
        path.append(q.copy()), pots.append(potential(res)), norms.append(size), dirs.append(v)
        if callback is not None:
            callback(k, q, res)
        if size <= tol:
            converged = True
            break
        if k == int(max_steps):
            break
        if method == "euler":
            q = q + eps * scaled(v, res)
        else:
            k1 = scaled(v, res)
            k2 = scaled(*field_at(q + 0.5 * eps * k1))
            k3 = scaled(*field_at(q + 0.5 * eps * k2))
            k4 = scaled(*field_at(q + eps * k3))
            q = q + eps / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return Descent(np.array(path), np.array(pots), np.array(norms), converged, k, np.array(dirs))
