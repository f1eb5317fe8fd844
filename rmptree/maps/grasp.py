"""The hand's obstacle distances of a grasp, let go by a margin near the goal (``reach(..., grasp=name)``'s
``grasp`` node; :mod:`rmptree.presets.grasp` builds it): the barrier keeps the hand's spheres off the
grasped obstacle on the way in and lets them overlap it by the margin at the goal, under their bulge out of
the meshes."""

from __future__ import annotations

import numpy as np

from .._validate import positive
from .generic import Affine
from .kinematics import FramePosition
from .obstacles import ObstacleDistances


class GraspDistances(ObstacleDistances):
    """The hand's sphere-to-obstacle distances, let go by a margin in the last part of the approach:
    R^dof → R^K over the pairs with d_k < ``influence`` (as :class:`~rmptree.maps.ObstacleDistances`, whose
    ``pairs``, ``world`` and ``spheres`` it has), each

        y_k = d_k + b·s(e),   d_k = sd_o(c_i) − r_i,   e = ‖p(q) − p_goal‖,   s(e) = (1 − e²/ρ²)² for e < ρ
                                                                               (0 beyond)

    with p the end-effector frame's position (m), ``margin`` b (m) and ``approach`` ρ (m): far from the goal
    y = d (the spheres are kept off the obstacle), at the goal y = d + b (they may overlap it by b). s is
    C¹ (s'(0) = s(ρ) = s'(ρ) = 0), and with g = p − p_goal, k = s'(e)/e = −4(1 − e²/ρ²)/ρ² (finite at e = 0):

        J_k = J_d,k + b·k·gᵀJ_p,   J̇q̇_k = J̇q̇_d,k + b·(k·(gᵀ(J̇q̇)_p + ‖ṗ‖²) + 8(gᵀṗ)²/ρ⁴),
        ẏ_k = ḋ_k + b·k·gᵀṗ.

    ``goal`` is the map x ↦ x − p_goal (``Affine(I, −p_goal)``) that ``ReachTree.set_target`` moves.
    """

    def __init__(self, robot, world, influence, spheres, frame: str, goal, margin: float, approach: float):
        super().__init__(robot, world, influence=influence, spheres=spheres)
        self.frame = frame
        self.ee = FramePosition(robot, frame)
        self.goal = (
            Affine(np.eye(3), -np.asarray(goal, dtype=float)) if not isinstance(goal, Affine) else goal
        )
        self.margin = positive(margin, "GraspDistances.margin", allow_zero=True)
        self.approach = positive(approach, "GraspDistances.approach")

    def shift(self, st, q, qd) -> tuple[float, np.ndarray, float, float]:
        """(b·s, its Jacobian (dof,), its J̇q̇, its rate): the margin let go at this state (see the class)."""
        p, Jp, ap, vp = self.ee.evaluate_from(st, q, qd)
        g = p + self.goal.b  # p − p_goal
        e2, rho2 = float(g @ g), self.approach**2
        if e2 >= rho2 or self.margin == 0.0:
            return 0.0, np.zeros(self.robot.dof), 0.0, 0.0
        b, z2 = self.margin, e2 / rho2
        k = -4.0 * (1.0 - z2) / rho2  # s'(e)/e
        gv = float(g @ vp)
        curvature = k * (float(g @ ap) + float(vp @ vp)) + 8.0 * gv * gv / rho2**2
        return b * (1.0 - z2) ** 2, b * k * (g @ Jp), b * curvature, b * k * gv

    def evaluate_from(self, st, q, qd):
        d, J, a, rate = super().evaluate_from(st, q, qd)
        if not len(d):
            return d, J, a, rate
        y, Jy, ay, ry = self.shift(st, q, qd)
        return d + y, J + Jy, a + ay, rate + ry

    def __repr__(self) -> str:
        return (
            f"GraspDistances({self.robot.name}, {len(self.world)} obstacles, influence={self.influence:g}, "
            f"margin={self.margin:g}, approach={self.approach:g})"
        )

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot, tiny_world

        robot, world = tiny_robot(), tiny_world(rng)
        # Every pair active (a fixed output for the check), and an approach radius beyond the arm's reach, so
        # the margin is being let go (0 < e < ρ) wherever the check's configurations put the tip.
        goal = rng.normal(size=3) * 0.3 + [0.3, 0.0, 0.4]
        return cls(robot, world, 50.0, robot.spheres, "tip", goal, margin=0.05, approach=3.0), 4
