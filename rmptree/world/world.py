"""The World: a list of obstacles with names, their motion, and batched signed distances from many points to
all of them.

What lives where: membership, names and motion here; the obstacles packed by kind, and kept up to date, in
:mod:`~rmptree.world.packing`; the dense and sparse point queries in :mod:`~rmptree.world.queries`; the
robot's sphere-pair query, with its Verlet list, in :mod:`~rmptree.world.pairs`. A World is its obstacles'
listener: each change of an obstacle marks its packed rows for rewriting and increments :attr:`World.version`,
which tells cached queries (the sphere pairs) that what they found no longer holds.

Cost: a query prunes by bounding spheres in one matrix product and evaluates the compiled kinds in one
kernel call, so ``max_distance`` keeps large worlds cheap; ``set_positions`` moves every obstacle in a few
vectorised writes, where setters and ``update(t)`` pay a Python call per obstacle.
"""

from __future__ import annotations

import numpy as np

from . import queries
from .checks import LIMIT, as_points
from .errors import UnknownObstacleError, WorldError
from .obstacle import Obstacle
from .packing import Packing
from .queries import Proximity, SignedDistance


class World:
    """Obstacles (``Sphere``, ``Box``, ``Capsule``, ``Cylinder``, ``Plane``, ``Mesh``, or a kind of your own,
    see :class:`~rmptree.world.Obstacle`) and their signed distances. Move obstacles by setting their pose
    between steps, or give them ``trajectory=`` and call :meth:`update`. ``world[i]``, ``world["name"]``,
    ``len(world)``, iteration and ``in`` work as for a list.

    ``version`` (int) is incremented by every change that can change a distance: an obstacle added or
    removed, moved, turned, given a velocity or reshaped (by a setter, ``update`` or ``set_positions``).
    """

    def __init__(self, obstacles=()):
        if isinstance(obstacles, Obstacle):  # World(Sphere(...)): one obstacle is a world of one
            obstacles = (obstacles,)
        elif not hasattr(obstacles, "__iter__"):
            raise WorldError(f"World: expected an obstacle or a list of obstacles, got {obstacles!r}")
        self._obstacles: list[Obstacle] = []
        self._packing: Packing | None = None  # built at the first query after a change of membership
        self.version = 0
        self.time: float | None = None  # the t of the last update(t)
        self._timed: list[Obstacle] | None = None  # the obstacles with a trajectory (``update``)
        for obstacle in obstacles:
            self.add(obstacle)

    # -- membership ------------------------------------------------------------------------------------------

    def add(self, *obstacles: Obstacle) -> Obstacle:
        """Add obstacles (the last one is returned). One without a name gets ``<kind>_<i>``, i counting that
        kind in this world; names must be unique within a world."""
        for obstacle in obstacles:
            if not isinstance(obstacle, Obstacle):
                raise WorldError(f"World.add: expected an obstacle (Sphere, Box, ...), got {obstacle!r}")
            if any(o is obstacle for o in self._obstacles):
                raise WorldError(f"World.add: {obstacle!r} is already in this world")
            names = self.names
            if obstacle.name is None:
                i = sum(type(o) is type(obstacle) for o in self._obstacles)
                while f"{obstacle.kind}_{i}" in names:
                    i += 1
                obstacle.name = f"{obstacle.kind}_{i}"
            elif obstacle.name in names:
                raise WorldError(f"World.add: the name {obstacle.name!r} is taken (names: {names})")
            self._obstacles.append(obstacle)
            obstacle.attach(self)
            self._membership_changed()
        return obstacle

    def remove(self, key) -> Obstacle:
        """Remove an obstacle (given itself, its name or its index) and return it."""
        obstacle = key if isinstance(key, Obstacle) else self[key]
        for i, o in enumerate(self._obstacles):
            if o is obstacle:
                del self._obstacles[i]
                obstacle.detach(self)
                self._membership_changed()
                return obstacle
        raise UnknownObstacleError(f"World.remove: {obstacle!r} is not in this world (names: {self.names})")

    def _membership_changed(self) -> None:
        self._packing = self._timed = None
        self.version += 1

    @property
    def names(self) -> list[str]:
        """The obstacles' names, in world order."""
        return [o.name for o in self._obstacles]

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        return tuple(self._obstacles)

    def index(self, key) -> int:
        """The world index of an obstacle, given its name or itself."""
        for i, o in enumerate(self._obstacles):
            if o is key or o.name == key:
                return i
        raise UnknownObstacleError(f"World: no obstacle {key!r} (names: {self.names})")

    def __getitem__(self, key) -> Obstacle:
        if isinstance(key, int | np.integer):
            try:
                return self._obstacles[key]
            except IndexError:
                raise UnknownObstacleError(
                    f"World: no obstacle at index {key} ({len(self)} obstacles)"
                ) from None
        return self._obstacles[self.index(key)]

    def __len__(self) -> int:
        return len(self._obstacles)

    def __iter__(self):
        return iter(tuple(self._obstacles))

    def __contains__(self, key) -> bool:
        return any(o is key or o.name == key for o in self._obstacles)

    def __repr__(self) -> str:
        if not self._obstacles:
            return "World([])"
        return "World([\n" + "".join(f"    {o!r},\n" for o in self._obstacles) + "])"

    # -- as the obstacles' listener --------------------------------------------------------------------------

    def on_obstacle_changed(self, obstacle: Obstacle) -> None:
        """Called by an obstacle of this world after it changed: its packed rows are rewritten at the next
        query, and ``version`` moves on."""
        self.version += 1
        if self._packing is not None:
            self._packing.mark(obstacle)

    def on_trajectory_changed(self, obstacle: Obstacle) -> None:
        """Called by an obstacle of this world when its trajectory is set."""
        self._timed = None  # the list of obstacles with trajectories, made again at the next update

    # -- motion ----------------------------------------------------------------------------------------------

    def update(self, t: float) -> None:
        """Move every obstacle that has a trajectory to ``trajectory(t)`` (t [s]). A bad trajectory raises
        TrajectoryError naming the obstacle; the obstacles already moved stay moved, the rest keep their
        last valid state."""
        try:
            t = float(t)
        except (TypeError, ValueError) as exc:
            raise WorldError(f"World.update: t must be a number, got {t!r}") from exc
        if not np.isfinite(t):
            raise WorldError(f"World.update: t must be finite, got {t}")
        timed = self._timed
        if timed is None:  # kept until membership or a trajectory changes: static obstacles cost nothing here
            timed = self._timed = [o for o in self._obstacles if o.trajectory is not None]
        for obstacle in timed:
            obstacle.update(t)
        self.time = t

    def set_positions(self, positions, velocities=None) -> None:
        """Move every obstacle at once (as from a perception loop): ``positions`` (K, 3) [m], each obstacle's
        ``position`` in world order, and optionally ``velocities`` (K, 3) [m/s]; rotations and shapes are
        kept. One vectorised check and write instead of K checked setter calls."""
        K = len(self._obstacles)
        P = self._batch(positions, "positions", K)
        V = None if velocities is None else self._batch(velocities, "velocities", K)
        if V is None:
            for o, p in zip(self._obstacles, P):
                o.set_state(p, source=self)
        else:
            for o, p, v in zip(self._obstacles, P, V):
                o.set_state(p, v, source=self)
        self.version += 1
        if self._packing is not None:
            self._packing.move(P, V)

    @staticmethod
    def _batch(value, what: str, K: int) -> np.ndarray:
        """``value`` as a checked (K, 3) array, read-only: its rows become the obstacles' own."""
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise WorldError(f"World.set_positions: {what} must be a ({K}, 3) array of numbers") from exc
        if arr.shape != (K, 3):
            raise WorldError(f"World.set_positions: {what} must have shape ({K}, 3), got {arr.shape}")
        if arr.size and not np.abs(arr).max() <= LIMIT:
            raise WorldError(f"World.set_positions: {what} contain NaN, infinity or values beyond ±{LIMIT:g}")
        arr.flags.writeable = False
        return arr

    # -- queries ---------------------------------------------------------------------------------------------

    def packed(self) -> Packing:
        """The obstacles packed by kind (:class:`~rmptree.world.packing.Packing`), up to date: built after a
        change of membership, the changed obstacles' rows rewritten. For the world's queries."""
        packing = self._packing
        if packing is None:
            packing = self._packing = Packing(self._obstacles)
        elif packing.pending:
            packing.sync()
        return packing

    def bounding_spheres(self) -> tuple[np.ndarray, np.ndarray]:
        """(centres (K, 3) [m], radii (K,) [m]) in world order; a plane's radius is inf."""
        packing = self.packed()
        order = packing.slot_of_world
        return packing.bounding_center[order].copy(), packing.bounding_radius[order].copy()

    def signed_distance(self, points, max_distance: float | None = None) -> SignedDistance | Proximity:
        """Signed distances of points (N, 3) [m] to every obstacle: d < 0 inside, n = ∇ₓd unit.

        Without ``max_distance``: the dense :class:`SignedDistance` (N × K arrays, world order). With it
        (m [m], any real or inf): the sparse :class:`Proximity` of the pairs with d < m only; pairs are first
        pruned by the obstacles' bounding spheres (‖x − c‖ ≥ ρ + m implies d ≥ m), so far obstacles cost one
        multiply-add per pair. The time derivative of a distance is ḋ = nᵀ(ẋ − v_w): see ``rate``.
        """
        x = as_points(points)
        packing = self.packed()
        if max_distance is None:
            return queries.dense(packing, x)
        try:
            m = float(max_distance)
        except (TypeError, ValueError) as exc:
            raise WorldError(f"signed_distance: max_distance must be a number, got {max_distance!r}") from exc
        if np.isnan(m) or m == -np.inf:
            raise WorldError(f"signed_distance: max_distance must be a number or +inf, got {max_distance!r}")
        return queries.sparse(packing, x, m)
