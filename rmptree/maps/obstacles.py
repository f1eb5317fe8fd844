"""Distances from a robot's collision spheres to the obstacles of a World, for the pairs that matter."""

from __future__ import annotations

import numpy as np

from .._validate import positive
from ..errors import ShapeError
from ..layout import Compiled, Layout, MapKind
from ..world.pairs import SpherePairQuery
from .kinematics import LinkSpheres, PairDistances

OBSTACLES = Layout(MapKind.OBSTACLES, floats="influence")


class ObstacleDistances(PairDistances):
    """Sphere-surface-to-obstacle distances d_k = sd_o(c_i) − r_i (m) for the (sphere i, obstacle o) pairs with
    d_k < ``influence``: R^dof → R^K, where K is the number of such pairs at this evaluation (a node of varying
    dimension: its leaves must act elementwise, like ``CollisionAvoidance``). Cost grows with the pairs that
    matter, not with spheres × obstacles (the world prunes far pairs by bounding spheres, and keeps the
    candidates between evaluations while the spheres stay within ``rmptree.world.SKIN``, 3 cm, of where
    they were found: ``pair_query``, a :class:`~rmptree.world.SpherePairQuery` built from ``world``,
    ``radii`` and ``influence`` at construction).

    With n the obstacle's outward normal at the sphere centre c and v_w the velocity of the obstacle's
    material point at c (v + ω × (c − p)): J_k = nᵀ J_c (1 × dof), ḋ = nᵀ(ċ − v_w) (the obstacle's own motion
    enters through ``evaluate_with_rate``), and J̇q̇ = nᵀ(J̇q̇)_c + ṅᵀ(ċ − v_w), where ṅ = ∇n·(ċ − v_w) (the
    distance field's curvature) comes from each shape's exact formula (a mesh's from a central difference of
    its normal, ~1e-8 relative); the obstacle's own acceleration is left out. One pass computes all of it,
    one vectorised kernel for spheres, boxes and capsules together and one per other kind
    (``SpherePairQuery.query``). ``pairs`` holds the last evaluation's (sphere, obstacle) indices, so leaves
    and recordings can say which pair each coordinate is. Compiled: the pairs' terms by
    ``rmptree.world.pairs.near_pairs``, the candidates from ``pair_query``.
    """

    compiled = Compiled(OBSTACLES)

    def __init__(self, robot, world, influence: float = 0.3, spheres=None, name: str | None = None):
        from ..world import World

        super().__init__(robot)
        if not isinstance(world, World):
            raise ShapeError(f"ObstacleDistances needs an rmptree World, got {type(world).__name__}")
        self.spheres = LinkSpheres(robot, spheres)
        self.radii = self.spheres.radii
        self._world, self._influence = world, positive(influence, "ObstacleDistances.influence")
        self._query()
        self._no_pairs(name)

    def _query(self) -> None:
        # The pairs within reach, from the world's query; it keeps its candidates between evaluations.
        self.pair_query = SpherePairQuery(self._world, self.radii, self._influence)

    @property
    def world(self):
        """The :class:`~rmptree.World` avoided; setting another one builds a new pair query."""
        return self._world

    @world.setter
    def world(self, value) -> None:
        from ..world import World

        if not isinstance(value, World):
            raise ShapeError(f"ObstacleDistances.world must be an rmptree World, got {type(value).__name__}")
        self._world = value
        self._query()

    @property
    def influence(self) -> float:
        """m: the pairs closer than this are the map's coordinates; setting it builds a new pair query."""
        return self._influence

    @influence.setter
    def influence(self, value) -> None:
        self._influence = positive(value, "ObstacleDistances.influence")
        self._query()
        self.version += 1

    def evaluate_from(self, st, q, qd):
        """(d, J, J̇q̇, ḋ): the map's value, Jacobian, curvature term and velocity ḋ = nᵀ(ċ − v_w), which
        includes the obstacles' motion (the tree takes it in place of J q̇)."""
        Jc, Y = self.spheres.columns(st)  # (3, N, dof) and centres, velocities, J̇q̇: a sphere a column
        near, J = self.pair_query.query(Y, Jc)  # d̈ at q̈ = 0 is the map's J̇q̇; J the rows nᵀJ_c
        self.pairs = (near.sphere, near.obstacle)
        self.columns = (Jc, Y)  # the spheres' columns of this evaluation, for subclasses
        return near.distance, J, near.acceleration, near.rate

    def __repr__(self) -> str:
        return (
            f"ObstacleDistances({self.robot.name}, {len(self.world)} obstacles, influence={self.influence:g})"
        )

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot
        from ..world import Box, Capsule, Sphere, World

        world = World(
            [
                Sphere(rng.normal(size=3) * 0.3 + [0.4, 0, 0.6], 0.1),
                Box([0.2, 0.5, 0.3], [0.2, 0.3, 0.25], rotation=_rotation(rng)),
                Capsule([-0.4, 0.1, 0.2], [-0.3, -0.3, 0.5], 0.07),
            ]
        )
        return cls(tiny_robot(), world, influence=50.0), 4  # every pair active: a fixed output for the check


def _rotation(rng) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q
