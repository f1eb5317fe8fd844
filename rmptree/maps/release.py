"""Obstacle distances let go near a reference configuration: the guided tree's ``obstacles`` node, whose
reference is its goal configuration.

A goal configuration q_g that is free on the collision meshes may still have collision spheres near or into
an obstacle (the Panda's spheres stand 10-15 mm out of its meshes: MotionBenchMaker's cage grasps put link 6's
spheres 2-11 mm into a bar). The avoidance then holds the arm 1-3 cm short of a goal that the planner reached.
With a reference q_r (q_g below), each (sphere i, obstacle o) pair is let go by what q_r needs, where sphere i
is near its own place at q_r:

    y_k = d_k + b_k·s(u_i),   b_k = max(0, c − d_io(q_g)),   u_i = ‖c_i(q) − c_i(q_g)‖,
    s(u) = (1 − u²/ρ²)² for u < ρ (0 beyond)

d_k = sd_o(c_i) − r_i (m) as in :class:`~rmptree.maps.ObstacleDistances`, c_i the sphere's centre, c the
``clearance`` (m) the avoidance leaves a sphere at without holding it back, ρ the ``radius`` (m) of the
release around each sphere's goal place. At q_g every pair reads y ≥ c; a sphere farther than ρ from its goal
place is avoided as by ObstacleDistances. The release is local in space, not in joint space: a sphere is let
go only where it is within ρ of where the planned, mesh-checked goal has it, so (sd being 1-Lipschitz) only
where its distance is within ρ of the goal's (a gate on ‖q − q_g‖ let a hand sphere 2 cm into a shelf's leg
elsewhere). The guided tree releases at its goal only: released at the path's point at its progress as well,
so that the arm would follow a path that runs 1 cm from obstacles, 20 of the 700 MotionBenchMaker runs touched
(0.1-1.9 mm: a pair at 1 cm on the path is let go to −1 cm). With g_i = c_i − c_i(q_g), v_i = J_i q̇,
a_i = (J̇q̇)_i and k = s'(u)/u = −4(1 − u²/ρ²)/ρ²:

    J_k = J_d,k + b_k·k·g_iᵀJ_i,   J̇q̇_k = J̇q̇_d,k + b_k·(k·(g_iᵀa_i + ‖v_i‖²) + 8(g_iᵀv_i)²/ρ⁴),
    ẏ_k = ḋ_k + b_k·k·g_iᵀv_i.
"""

from __future__ import annotations

import numpy as np

from .._validate import positive, vector
from .obstacles import ObstacleDistances

CLEARANCE = 0.02  # m: the avoidance's barrier is weak from here on (it holds a reach 1-3 cm short nearer)
RADIUS = 0.05  # m: the release's reach around each sphere's place at the goal configuration


class ReleasedDistances(ObstacleDistances):
    """:class:`~rmptree.maps.ObstacleDistances` let go near a reference configuration (see the module
    docstring): :meth:`release_at` sets it (q_g of the docstring) and the pairs' b_k; until then (or after
    ``release_at(None)``) it is ObstacleDistances."""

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
        self.clearance = positive(clearance, "ReleasedDistances.clearance")
        self.radius = positive(radius, "ReleasedDistances.radius")
        self.reference: np.ndarray | None = None  # q_g (dof,) rad
        self.release = np.zeros((len(self.radii), 0))  # b (spheres, obstacles) m
        self.reference_centres = np.zeros((3, 0))  # c_i(q_g) (3, spheres) m
        self._probe: ObstacleDistances | None = None  # the pairs within the clearance at q_g

    def release_at(self, reference) -> np.ndarray:
        """Let the pairs go near ``reference`` (dof,) rad, each by what it needs there (the module's b); None
        ends the release. Returns b (spheres, obstacles) m, one row per sphere, a column per world obstacle."""
        self.release = np.zeros((len(self.radii), len(self.world)))
        if reference is None:
            self.reference = None
            return self.release
        q = vector(reference, "ReleasedDistances reference", self.robot.dof)
        if self._probe is None or self._probe.world is not self.world:
            self._probe = ObstacleDistances(
                self.robot, self.world, influence=self.clearance, spheres=self._sphere_set
            )
        zero = np.zeros_like(q)
        st = self.robot.kinematics(q, zero)
        d = self._probe.evaluate_from(st, q, zero)[0]
        np.maximum.at(self.release, self._probe.pairs, self.clearance - d)
        self.reference_centres = self.spheres.columns(st)[1][0].copy()
        self.reference = q
        return self.release

    def evaluate_from(self, st, q, qd):
        d, J, a, rate = super().evaluate_from(st, q, qd)
        if self.reference is None or not len(d) or not self.release.shape[1]:
            return d, J, a, rate
        spheres, obstacles = self.pairs
        known = obstacles < self.release.shape[1]  # an obstacle added since: not let go
        b = np.where(known, self.release[spheres, np.minimum(obstacles, self.release.shape[1] - 1)], 0.0)
        if not b.any():
            return d, J, a, rate
        k = np.flatnonzero(b)
        i = spheres[k]
        Jc, Y = self.columns  # this evaluation's (3, N, dof), (3, 3, N): positions, velocities, J̇q̇
        g = Y[0][:, i] - self.reference_centres[:, i]  # (3, K')
        rho2 = self.radius**2
        z = np.einsum("ck,ck->k", g, g) / rho2
        near = z < 1.0
        if not near.any():
            return d, J, a, rate
        k, i, g, z = k[near], i[near], g[:, near], z[near]
        v, acc = Y[1][:, i], Y[2][:, i]
        slope = -4.0 * (1.0 - z) / rho2  # s'(u)/u
        gv = np.einsum("ck,ck->k", g, v)
        curvature = (
            slope * (np.einsum("ck,ck->k", g, acc) + np.einsum("ck,ck->k", v, v)) + 8.0 * gv**2 / rho2**2
        )
        bk = b[k]
        d, J, a, rate = d.copy(), J.copy(), a.copy(), rate.copy()
        d[k] += bk * (1.0 - z) ** 2
        J[k] += (bk * slope)[:, None] * np.einsum("ck,ckj->kj", g, Jc[:, i, :])
        a[k] += bk * curvature
        rate[k] += bk * slope * gv
        return d, J, a, rate

    def __repr__(self) -> str:
        state = "released" if self.reference is not None else "not released"
        return (
            f"ReleasedDistances({self.robot.name}, {len(self.world)} obstacles, influence={self.influence:g}, "
            f"clearance={self.clearance:g}, radius={self.radius:g}, {state})"
        )

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot, tiny_world

        robot, world = tiny_robot(), tiny_world(rng)
        # Every pair active, each let go (a clearance beyond every pair's distance), and a radius beyond the
        # spheres' reach, so the release acts wherever the check evaluates it.
        m = cls(robot, world, influence=50.0, clearance=40.0, radius=20.0)
        m.release_at(rng.normal(size=robot.dof) * 0.3)
        return m, robot.dof
