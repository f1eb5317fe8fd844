"""The breakdown of one resolve into its parts (the robot's kinematics, the sphere map, the leaves, the metric
solve), timed through the tree's public passes."""

from __future__ import annotations

from ..solve import solve_metric
from .timing import median_us


def resolve_breakdown(tree, robot, q, qd, spheres) -> dict[str, float]:
    """Where one ``tree.resolve(q, qd)`` of the Panda reach tree spends its time, in µs (each a
    :func:`~rmptree.bench.timing.median_us`): ``kinematics`` (the pinocchio call and the robot's kinematic
    state), ``spheres`` (the LinkSpheres map ``spheres`` from that state), ``leaves`` (every leaf's evaluate
    at its node's state) and ``solve`` (the root's metric solve, q̈ = M⁺f)."""
    kin = median_us(lambda: robot.kinematics(q, qd))
    state = robot.kinematics(q, qd)
    sph = median_us(lambda: spheres.evaluate_from(state, q, qd))
    evaluation = tree.evaluate(q, qd, order=2)
    xs, xds = evaluation.push.xs, evaluation.push.xds
    states = [(leaf, xs[i], xds[i]) for i, leaf in evaluation.plan.leaves]
    leaf_time = median_us(lambda: [leaf.evaluate(x, xd) for leaf, x, xd in states])
    root = evaluation.pull.root
    M, f = root.matrix(), root.force
    solve = median_us(lambda: solve_metric(M, f, tree.rcond, tree.damping, evaluation.floor))
    return dict(kinematics=kin, spheres=sph, leaves=leaf_time, solve=solve)
