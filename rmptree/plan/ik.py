"""Goal configurations for a task-space goal: collision-free inverse kinematics by the tree itself.

The tree is the reach tree the arm will run (:func:`~rmptree.presets.reach`: the pose target, the posture,
the joint limits and the obstacle avoidance), descended to first order from several seeds (seed Section 5):
at each q its natural gradient (``tree.natural_gradient(q)``) gives the metric A, the potential's gradient
g and the direction v = −A⁺g, and the step is

    q ← clip(q + λv),  λ = λ₀·2⁻ⁱ for the first i = 0, 1, … with ψ(q + λv) < ψ(q),  λ₀ = min(1, ε/‖v‖)

(a backtracking line search on the tree's potential ψ, since the leaves' gains make the natural gradient's
length no Newton step; ε = ``step`` rad caps a step). A descent stops when the pose is within a quarter of
the tolerances, when no step lowers ψ, or after ``max_steps``. A result is kept when its pose error is within
the tolerances and its collision meshes are clear (``checker``, a :class:`~rmptree.ContactChecker`: the
contact judge, not the spheres the tree avoids with); the avoidance leaves make the descent keep off the
obstacles on the way, which the spheres alone could not promise.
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
) -> list[IKSolution]:
    """Collision-free configurations reaching the tree's goal (``tree.errors(q)`` within ``tolerance`` m and
    ``angle_tolerance`` rad, the meshes' clearance above ``min_clearance`` m), descending from each of
    ``seeds`` (S, dof) in turn until ``count`` are found; returns them (accepted only, in seed order).

    Raises :class:`~rmptree.plan.errors.NoIKSolutionError` when no seed gives one, with the best attempt
    (the least pose error, then the largest clearance): its configuration, errors and clearance, so a goal out
    of reach (a large error) and a goal in collision (a negative clearance) say which they are."""
    found: list[IKSolution] = []
    attempts: list[IKSolution] = []
    tight = (TIGHTEN * tolerance, TIGHTEN * angle_tolerance)

    def near(q) -> bool:
        e, a = tree.errors(q)
        return e <= tight[0] and (a is None or a <= tight[1])

    for index, seed in enumerate(np.atleast_2d(np.asarray(seeds, dtype=float))):
        q, steps = descend(tree, seed, step=step, max_steps=max_steps, stop=near)
        error, angle = tree.errors(q)
        report = checker.check(q)
        accepted = (
            error <= tolerance
            and (angle is None or angle <= angle_tolerance)
            and report.clearance > min_clearance
        )
        solution = IKSolution(
            q, error, angle, report.clearance, report.link, report.obstacle, index, steps, accepted
        )
        attempts.append(solution)
        if accepted:
            found.append(solution)
            if len(found) >= count:
                break
    if found:
        return found
    best = min(attempts, key=lambda s: (round(s.error, 3), -s.clearance))
    angle = "" if best.angle is None else f", {best.angle:.3f} rad"
    pair = "" if best.link is None else f" ({best.link} / {best.obstacle})"
    raise NoIKSolutionError(
        f"no IK solution: no collision-free configuration within {1000 * tolerance:.0f} mm"
        f"{'' if best.angle is None else f' and {angle_tolerance:g} rad'} of the goal from {len(attempts)} seeds; "
        f"the best attempt is {1000 * best.error:.1f} mm{angle} from it with a mesh clearance of "
        f"{1000 * best.clearance:.1f} mm{pair}",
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
