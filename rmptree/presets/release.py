"""Obstacle distances that let a known goal configuration be reached: the guided tree's ``obstacles`` node.

A goal configuration q_g that is free on the collision meshes may still have collision spheres near or into
an obstacle (the Panda's spheres stand 10-15 mm out of its meshes: MotionBenchMaker's cage grasps put link 6's
spheres 2-11 mm into a bar). The avoidance then holds the arm 1-3 cm short of a goal that the planner reached.
Near q_g, each (sphere i, obstacle o) pair is let go by what q_g itself needs:

    y_k = d_k + b_k·s(u),   b_k = max(0, c − d_io(q_g)),   u = ‖q − q_g‖,   s(u) = (1 − u²/ρ²)² for u < ρ
                                                                             (0 beyond)

d_k = sd_o(c_i) − r_i (m) as in :class:`~rmptree.maps.ObstacleDistances`, c the ``clearance`` (m) the
avoidance leaves a sphere at without holding it back, ρ the ``radius`` (rad) of the release around q_g.
At q_g every pair reads y ≥ c; farther than ρ the map is ObstacleDistances. Only pairs that are closer than
c at q_g are let go, each by no more than q_g needs, and only near q_g, so a sphere comes as near an obstacle
as the planned, mesh-checked goal has it, not nearer. With g = q − q_g and k = s'(u)/u = −4(1 − u²/ρ²)/ρ²:

    J_k = J_d,k + b_k·k·gᵀ,   J̇q̇_k = J̇q̇_d,k + b_k·(k·‖q̇‖² + 8(gᵀq̇)²/ρ⁴),   ẏ_k = ḋ_k + b_k·k·gᵀq̇.
"""

from __future__ import annotations

import numpy as np

from .._validate import positive, vector
from ..maps import ObstacleDistances

CLEARANCE = 0.02  # m: the avoidance's barrier is weak from here on (it holds a reach 1-3 cm short nearer)
RADIUS = 0.4  # rad: the release's reach around the goal configuration


class GoalReleasedDistances(ObstacleDistances):
    """:class:`~rmptree.maps.ObstacleDistances` let go near a goal configuration (see the module docstring):
    :meth:`release_at` sets q_g and the pairs' b_k; until then (or after ``release_at(None)``) it is
    ObstacleDistances."""

    def __init__(
        self,
        robot,
        world,
        influence: float = 0.3,
        spheres=None,
        name: str | None = None,
        *,
        clearance: float = CLEARANCE,
        radius: float = RADIUS,
    ):
        super().__init__(robot, world, influence=influence, spheres=spheres, name=name)
        self._sphere_set = spheres if spheres is not None else robot.spheres
        self.clearance = positive(clearance, "GoalReleasedDistances.clearance")
        self.radius = positive(radius, "GoalReleasedDistances.radius")
        self.goal: np.ndarray | None = None
        self.release = np.zeros((len(self.radii), 0))  # b (spheres, obstacles) m

    def release_at(self, goal) -> np.ndarray:
        """Let the pairs go near ``goal`` (dof,) rad, each by what it needs there (the module's b); None ends
        the release. Returns b (spheres, obstacles) m, one row per sphere, a column per world obstacle."""
        n = len(self.world)
        self.release = np.zeros((len(self.radii), n))
        if goal is None:
            self.goal = None
            return self.release
        goal = vector(goal, "GoalReleasedDistances goal", self.robot.dof)
        probe = ObstacleDistances(self.robot, self.world, influence=self.clearance, spheres=self._sphere_set)
        d, *_ = probe.evaluate(goal, np.zeros_like(goal))
        spheres, obstacles = probe.pairs
        np.maximum.at(self.release, (spheres, obstacles), self.clearance - d)
        self.goal = goal
        return self.release

    def evaluate_from(self, st, q, qd):
        d, J, a, rate = super().evaluate_from(st, q, qd)
        if self.goal is None or not len(d):
            return d, J, a, rate
        g = np.asarray(q, dtype=float) - self.goal
        rho2 = self.radius**2
        z2 = float(g @ g) / rho2
        if z2 >= 1.0:
            return d, J, a, rate
        spheres, obstacles = self.pairs
        known = obstacles < self.release.shape[1]  # an obstacle added since: not let go
        b = np.where(known, self.release[spheres, np.minimum(obstacles, self.release.shape[1] - 1)], 0.0)
        if not b.any():
            return d, J, a, rate
        qd = np.asarray(qd, dtype=float)
        k = -4.0 * (1.0 - z2) / rho2  # s'(u)/u
        gv = float(g @ qd)
        curvature = k * float(qd @ qd) + 8.0 * gv * gv / rho2**2
        return (
            d + b * (1.0 - z2) ** 2,
            J + np.outer(b * k, g),
            a + b * curvature,
            rate + b * (k * gv),
        )

    def __repr__(self) -> str:
        state = "released" if self.goal is not None else "not released"
        return (
            f"GoalReleasedDistances({self.robot.name}, {len(self.world)} obstacles, influence={self.influence:g}, "
            f"clearance={self.clearance:g}, radius={self.radius:g}, {state})"
        )

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot
        from ..world import Box, Sphere, World

        robot = tiny_robot()
        world = World(
            [Sphere(rng.normal(size=3) * 0.3 + [0.4, 0, 0.6], 0.1), Box([0.2, 0.5, 0.3], [0.2, 0.3, 0.25])]
        )
        # Every pair active, each let go (a clearance beyond every pair's distance), and a radius beyond the
        # check's configurations, so the release acts wherever the check evaluates it.
        m = cls(robot, world, influence=50.0, clearance=40.0, radius=20.0)
        m.release_at(rng.normal(size=robot.dof) * 0.3)
        return m, robot.dof
