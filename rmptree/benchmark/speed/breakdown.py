"""Two parts of one resolve (the robot's kinematics, the metric solve), timed through the tree's public
passes."""

from __future__ import annotations

from ...solve import solve_metric
from .timing import median_us


def resolve_breakdown(tree, robot, q, qd, spheres=None) -> dict[str, float]:
    """Two parts of one ``tree.resolve(q, qd)`` of the Panda reach tree, in µs (each a
    :func:`~rmptree.benchmark.speed.timing.median_us`): ``kinematics`` (the pinocchio call and the robot's kinematic
    state) and ``solve`` (the root's metric solve, q̈ = M⁺f). (``spheres`` is unused, kept for callers.)"""
    kin = median_us(lambda: robot.kinematics(q, qd))
    evaluation = tree.evaluate(q, qd, order=2)
    root = evaluation.pull.root
    M, f = root.matrix(), root.force
    solve = median_us(lambda: solve_metric(M, f, tree.rcond, tree.damping, evaluation.floor))
    return dict(kinematics=kin, solve=solve)
