"""Goal configurations for a task-space goal: collision-free inverse kinematics.

1. **The tree's own descent from the given seeds** (the start, ``robot.q0``, a few random ones): the reach
   tree the arm will run (the pose target, the posture, the joint limits and the obstacle avoidance)
   descended to first order (seed Section 5): at each q its natural gradient (``tree.natural_gradient(q)``)
   gives the direction v = −A⁺g, and the step is

       q ← clip(q + λv),  λ = λ₀·2⁻ⁱ for the first i = 0, 1, … with ψ(q + λv) < ψ(q),  λ₀ = min(1, ε/‖v‖)

   (a backtracking line search on the tree's potential ψ; ε = ``step`` rad caps a step), until the pose is
   reached with the collision spheres clear. The posture and the avoidance make its answer one the tree
   follows well: near the posture, off the obstacles.
2. **Many seeds, compiled** (:mod:`~rmptree.plan.ik_kernels`), when no given seed is accepted: damped least
   squares on the frame's pose from ``restarts`` uniform random seeds, in batches, the joint limits kept by
   clipping (random restarts, as TRAC-IK restarts its solver). A 7-joint arm's solutions of one pose form a
   one-dimensional family; the restarts spread over it, so a goal whose free solutions are few (a grasp in a
   cage) is found by drawing enough of them rather than by descending harder from a few. The seeds that
   reach the pose are ordered by their collision spheres' clearance (compiled,
   :class:`~rmptree.plan.StateValidity`), then those away from the joint limits, then the nearest to the
   first seed, and the meshes decide in that order (``checker``, a :class:`~rmptree.ContactChecker`).
3. When none is accepted, the best that reached the pose but touched are polished by the descent of 1.

A robot whose joints are not all revolute or prismatic takes 1 alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import NoIKSolutionError

STEP = 0.3  # rad: the longest step of a descent
BACKTRACKS = 8  # halvings of the step before a descent gives up
TIGHTEN = 0.25  # a descent stops within this share of the tolerances (the kept result has room to spare)


@dataclass(frozen=True)
class IKSolution:
    """One descent's result: ``q`` (dof,) rad, its position ``error`` [m], orientation ``angle`` [rad] (None
    for a position goal), mesh ``clearance`` [m] with the closest ``link`` and ``obstacle``, the ``seed``'s
    index, the ``steps`` taken, and whether it is ``accepted`` (within the tolerances, meshes clear)."""

    q: np.ndarray
    error: float
    angle: float | None
    clearance: float
    link: str | None
    obstacle: str | None
    seed: int
    steps: int
    accepted: bool


def descend(tree, q0, *, step: float = STEP, max_steps: int = 200, stop=None) -> tuple[np.ndarray, int]:
    """(q, steps): the line-searched natural-gradient descent of the tree's potential from q0 (module
    docstring), within the robot's joint limits; ``stop(q)`` ends it early when true."""
    robot = tree.robot
    q = np.clip(np.asarray(q0, dtype=float), robot.lower, robot.upper)
    res = tree.natural_gradient(q)
    k = 0
    for k in range(1, int(max_steps) + 1):
        if stop is not None and stop(q):
            return q, k - 1
        v = res.direction
        size = float(np.linalg.norm(v))
        if not math.isfinite(size) or size < 1e-12:
            return q, k - 1
        lam = min(1.0, step / size)
        psi = res.potential
        for _ in range(BACKTRACKS):
            trial = np.clip(q + lam * v, robot.lower, robot.upper)
            nxt = tree.natural_gradient(trial)
            if nxt.potential < psi:
                q, res = trial, nxt
                break
            lam *= 0.5
        else:
            return q, k - 1  # no step lowers the potential: a minimum, local or not
    return q, k


SPREAD = 64  # random seeds per compiled batch
# The compiled solver's damping λ, step cap [rad], iterations and orientation weight w [m/rad]
DAMPING, MAX_STEP, ITERATIONS, WEIGHT = 0.05, 0.3, 100, 0.3
# (m, rad): the compiled solver iterates to this precision (a few more iterations than the tolerances need:
# the tree then starts at its goal, not a few millimetres off it); a seed counts as reached within the
# tolerances' TIGHTEN share
PRECISION = (1e-4, 1e-3)
# rad (m for a prismatic joint): a solution with a joint closer than this to a limit is taken only when no
# other is found within EXTRA_BATCHES more batches (the tree's joint-limit leaf would push it off the pose)
LIMIT_MARGIN, EXTRA_BATCHES = 0.05, 2
# m: a configuration whose spheres overlap an obstacle by more than this is not given to the mesh check (the
# spheres stand 10-15 mm out of the Panda's meshes)
SPHERE_SLACK = 0.02
POLISH = 6  # seeds that reached the pose but touched, polished by the tree's descent when none is accepted


def goal_configurations(
    tree,
    seeds,
    checker,
    *,
    tolerance: float = 0.005,
    angle_tolerance: float = 0.05,
    count: int = 1,
    min_clearance: float = 0.0,
    max_steps: int = 200,
    step: float = STEP,
    restarts: int = 0,
    rng=None,
) -> list[IKSolution]:
    """Collision-free configurations reaching the tree's goal (``tree.errors(q)`` within ``tolerance`` m and
    ``angle_tolerance`` rad, the meshes' clearance above ``min_clearance`` m), from ``seeds`` (S, dof) and
    then up to ``restarts`` random seeds (``rng``: a numpy Generator or a seed, default 0), until ``count``
    are found (module docstring); returns them, the nearest to the first seed first.

    Raises :class:`~rmptree.plan.errors.NoIKSolutionError` when no seed gives one, with how many seeds were
    tried, how many reached the pose, and the best attempt (the least pose error, then the largest
    clearance): its configuration, errors and clearance, so a goal out of reach (a large error) and a goal in
    collision (a negative clearance) say which they are."""
    from ..joints import joint_table

    robot = tree.robot
    seeds = np.atleast_2d(np.asarray(seeds, dtype=float))
    judge = _Judge(tree, checker, tolerance, angle_tolerance, min_clearance)
    frames = joint_table(robot)
    for index, seed in enumerate(seeds):  # first the tree's own descent from the given seeds
        judge.polish(seed, index, step, max_steps)
        if len(judge.found) >= count:
            return judge.result(count, len(seeds), seeds[0])
    if frames is None:  # joints the compiled solver does not take: the given seeds are all
        return judge.result(count, len(seeds), seeds[0])
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(0 if rng is None else rng)
    solver = _Solver(robot, tree, frames, tolerance, angle_tolerance)
    batches = [_uniform(robot, rng, SPREAD) for _ in range(-(-int(restarts) // SPREAD))]
    tried, closest = len(seeds), (math.inf, None, -1)  # the seed that came nearest the pose, for a report
    for b, batch in enumerate(batches):  # then random restarts, compiled, in batches
        judge.batch = b
        Q, errors, reached = solver.solve(batch)
        judge.judge(Q[reached], tried + np.flatnonzero(reached), seeds[0])
        k = int(np.argmin(errors))
        if errors[k] < closest[0]:
            closest = (float(errors[k]), Q[k], tried + k)
        tried += len(batch)
        roomy = sum(judge.roomy(s.q) for s in judge.found)
        if roomy >= count or (len(judge.found) >= count and b >= judge.first_found + EXTRA_BATCHES):
            return judge.result(count, tried, seeds[0])
    if not judge.attempts and closest[1] is not None:  # none reached the pose: polish the nearest, to report
        judge.polish(closest[1], closest[2], step, max_steps)
    for q, index in judge.touching(POLISH):
        judge.polish(q, index, step, max_steps)
        if len(judge.found) >= count:
            break
    return judge.result(count, tried, seeds[0])


def _uniform(robot, rng, n: int) -> np.ndarray:
    lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return rng.uniform(lower, upper, size=(n, robot.dof))


class _Solver:
    """The compiled damped least squares of the tree's frame goal (:func:`~rmptree.plan.ik_kernels.solve`)."""

    def __init__(self, robot, tree, frames, tolerance: float, angle_tolerance: float):
        from . import ik_kernels

        self.kernels, self.frames, self.robot = ik_kernels, frames, robot
        joint, R, p = robot.frame_on_joint(tree.frame)
        self.joint, self.offset = joint, np.ascontiguousarray(np.hstack([R, p[:, None]]))
        self.goal = np.asarray(tree.target, dtype=float)
        axes = tree.orientation or {}
        self.axes = np.array([["xyz".index(k), *t] for k, t in axes.items()], dtype=float).reshape(-1, 4)
        self.tight = (TIGHTEN * tolerance, TIGHTEN * angle_tolerance)
        self.params = np.array([*PRECISION, ITERATIONS, DAMPING, MAX_STEP, WEIGHT])
        self.lower, self.upper = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)

    def solve(self, seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(the configurations reached (B, dof), their position errors (B,) m, which reached the pose (B,))."""
        Q = np.ascontiguousarray(seeds, dtype=float)
        out, errors = np.empty(Q.shape), np.empty((len(Q), 3))
        self.kernels.solve(
            Q,
            self.frames,
            self.joint,
            self.offset,
            self.goal,
            self.axes,
            self.lower,
            self.upper,
            self.params,
            out,
            errors,
        )
        return out, errors[:, 0], (errors[:, 0] <= self.tight[0]) & (errors[:, 1] <= self.tight[1])


class _Judge:
    """Judges candidate configurations (the tree's errors, the spheres, the meshes) and keeps the attempts."""

    def __init__(self, tree, checker, tolerance: float, angle_tolerance: float, min_clearance: float):
        from .validity import StateValidity

        self.tree, self.checker = tree, checker
        self.tolerance, self.angle_tolerance, self.min_clearance = tolerance, angle_tolerance, min_clearance
        self.spheres = StateValidity(tree.robot, checker.world, margin=0.0)
        self.found: list[IKSolution] = []
        self.attempts: list[IKSolution] = []
        self.reached = 0
        self.first_found = 1 << 30  # the batch of the first accepted solution
        self.batch = 0
        robot = tree.robot
        self.lower, self.upper = np.asarray(robot.lower), np.asarray(robot.upper)

    def roomy(self, q: np.ndarray) -> bool:
        """Whether every joint of q is at least LIMIT_MARGIN inside its limits."""
        return bool((np.minimum(q - self.lower, self.upper - q) >= LIMIT_MARGIN).all())

    def check(self, q: np.ndarray, index: int, steps: int) -> IKSolution:
        error, angle = self.tree.errors(q)
        report = self.checker.check(q)
        accepted = (
            error <= self.tolerance
            and (angle is None or angle <= self.angle_tolerance)
            and report.clearance > self.min_clearance
        )
        solution = IKSolution(
            q, error, angle, report.clearance, report.link, report.obstacle, index, steps, accepted
        )
        self.attempts.append(solution)
        if accepted:
            self.found.append(solution)
            self.first_found = min(self.first_found, self.batch)
        return solution

    def judge(self, Q: np.ndarray, indices: np.ndarray, first: np.ndarray) -> None:
        """Mesh-check the configurations Q that reached the pose, in order of their spheres' clearance, until
        one is accepted; among several with the spheres clear, the nearest to ``first`` goes first."""
        if not len(Q):
            return
        self.reached += len(Q)
        clear = self.spheres.clearances(Q, reach=0.05)
        near = np.abs(Q - first).sum(axis=1)
        cramped = np.array([not self.roomy(q) for q in Q])
        # the spheres clear first, then those away from the limits, then the nearest
        order = np.lexsort((near, cramped, -np.minimum(clear, 0.0)))
        for rank, k in enumerate(order):
            if clear[k] < -SPHERE_SLACK and (rank or any(a.error <= self.tolerance for a in self.attempts)):
                return  # the meshes lie within the spheres: these touch too (one is judged, to report it)
            if self.check(Q[k], int(indices[k]), 0).accepted:
                return

    def touching(self, n: int) -> list:
        """The ``n`` attempts within the pose tolerances with the largest mesh clearance (they touched)."""
        close = [a for a in self.attempts if a.error <= self.tolerance and not a.accepted]
        close.sort(key=lambda a: -a.clearance)
        return [(a.q, a.seed) for a in close[:n]]

    def polish(self, q, index: int, step: float, max_steps: int) -> IKSolution:
        tight = (TIGHTEN * self.tolerance, TIGHTEN * self.angle_tolerance)

        def near(x) -> bool:  # at the pose with the spheres clear (a seed at the pose but touching goes on)
            e, a = self.tree.errors(x)
            if not (e <= tight[0] and (a is None or a <= tight[1])):
                return False
            return bool(self.spheres.clearances(x[None], reach=0.05)[0] > 0.0)

        q, steps = descend(self.tree, q, step=step, max_steps=max_steps, stop=near)
        return self.check(q, index, steps)

    def result(self, count: int, tried: int, first: np.ndarray) -> list[IKSolution]:
        if self.found:
            ranked = sorted(self.found, key=lambda s: (not self.roomy(s.q), float(np.abs(s.q - first).sum())))
            return ranked[:count]
        attempts = self.attempts
        if not attempts:
            raise NoIKSolutionError(
                f"no IK solution: none of {tried} seeds reached the goal within {1000 * self.tolerance:.0f} mm"
                f"{'' if self.tree.orientation is None else f' and {self.angle_tolerance:g} rad'}",
                best=None,
            )
        best = min(attempts, key=lambda s: (round(s.error, 3), -s.clearance))
        angle = "" if best.angle is None else f", {best.angle:.3f} rad"
        pair = "" if best.link is None else f" ({best.link} / {best.obstacle})"
        why = "its meshes touch" if best.clearance <= self.min_clearance else "it is not at the pose"
        raise NoIKSolutionError(
            f"no IK solution: no collision-free configuration within {1000 * self.tolerance:.0f} mm"
            f"{'' if best.angle is None else f' and {self.angle_tolerance:g} rad'} of the goal from {tried} "
            f"seeds ({self.reached} reached the pose); the best attempt is {1000 * best.error:.1f} mm{angle} "
            f"from it with a mesh clearance of {1000 * best.clearance:.1f} mm{pair}: {why}",
            best=best.q,
            error=best.error,
            angle=best.angle,
            clearance=best.clearance,
            link=best.link,
            obstacle=best.obstacle,
        )


def seeds_for(robot, first=(), count: int = 8, rng=None) -> np.ndarray:
    """Seeds for :func:`goal_configurations`: ``first`` (configurations to try first, e.g. the start and a
    given goal configuration, clipped into the joint limits), then ``robot.q0``, then uniform random
    configurations within the limits (``rng``: a numpy Generator or a seed; default seed 0), ``count`` in all."""
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(0 if rng is None else rng)
    lower, upper = robot.lower, robot.upper
    rows = [np.clip(np.asarray(q, dtype=float), lower, upper) for q in first]
    rows.append(np.asarray(robot.q0, dtype=float))
    finite_lower = np.where(np.isfinite(lower), lower, -np.pi)
    finite_upper = np.where(np.isfinite(upper), upper, np.pi)
    while len(rows) < count:
        rows.append(rng.uniform(finite_lower, finite_upper))
    return np.array(rows[: max(count, 1)])
