"""The World: obstacles packed by kind, and batched signed distances from many points to all of them.

A query evaluates each kind of obstacle for all its (point, obstacle) pairs in one vectorised call (no
Python loop per obstacle or per point, meshes excepted: fcl is called per pair). The packed arrays are
built once and then rewritten only for the obstacles that changed since the last query.

The robot's hot path, ``_sphere_pairs`` (``ObstacleDistances``), goes further: spheres, boxes and capsules
are one family (rounded boxes, :mod:`rmptree.world.rounded`) evaluated by one kernel, which also gives the
curvature term, so a world of those costs one call whatever its mix (~40 µs for ~70 pairs). Its candidate
pairs are searched with ``SKIN`` more reach and kept between calls while the world is unchanged and no sphere
has moved that far (a Verlet list): in a control loop the search is skipped at most steps.

Cost (50 points, spheres and boxes, 2-core machine, medians, ±30 %): with ``max_distance=0.3`` ~20–50 µs
for 10 obstacles, ~100 µs for 100, ~150 µs for 1000 mostly far ones (~350 µs if all are near); the dense
table ~70 µs for 10, ~250 µs for 100, ~3.5 ms for 1000. Moving one obstacle by a setter adds ~13 µs;
``set_positions`` moves 1000 in ~0.2 ms; ``update(t)`` costs ~8 µs per trajectory (a Python call each).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import NonFiniteError, ShapeError
from . import rounded
from .errors import UnknownObstacleError, WorldError
from .obstacle import LIMIT, Obstacle
from .shapes import _dot

# Bounding-sphere pruning compares ‖x‖² − 2x·c + ‖c‖² (one matrix product) with (ρ + m)²; this relative slack
# covers the rounding of that expansion so that no pair within reach is ever dropped.
_PRUNE_SLACK = 1e-12
_COARSE_FROM = 300  # obstacles: from here on, a first O(K) pass against the points' bounding sphere pays off
# m: the sphere pairs are searched with this much more reach, then kept while no sphere has moved farther: the
# search is skipped at most steps of a control loop (a sphere moves ~2 mm a step at 1 m/s and 500 Hz).
SKIN = 0.03
_SKIN_PER_AXIS = SKIN / 3**0.5  # a move within it on every axis is within SKIN


def as_points(points) -> np.ndarray:
    """Points as a float array (N, 3) (a single point (3,) becomes (1, 3)), finite and within ±1e100 m; else
    ShapeError or NonFiniteError."""
    try:
        x = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"points: expected an (N, 3) array of numbers, got {points!r}") from exc
    if x.shape == (3,):
        x = x[None]
    if x.ndim != 2 or x.shape[1] != 3:
        raise ShapeError(f"points: expected shape (N, 3), got {x.shape}")
    if x.size and not np.abs(x).max() <= LIMIT:  # one reduction: also False for NaN
        if not np.isfinite(x).all():
            raise NonFiniteError("points: contain NaN or infinity")
        raise ShapeError(f"points: coordinates beyond ±{LIMIT:g} m")
    return x


class SignedDistance(NamedTuple):
    """Every point against every obstacle (obstacles in world order)."""

    distance: np.ndarray  # (N, K) [m], negative inside
    normal: np.ndarray  # (N, K, 3) unit ∇ₓd, from the obstacle towards the point
    witness: np.ndarray  # (N, K, 3) [m] the closest surface point, x − d n
    velocity: np.ndarray  # (N, K, 3) [m/s] the obstacle's velocity at the witness point, v + ω × (w − p)

    def rate(self, point_velocities) -> np.ndarray:
        """ḋ (N, K) [m/s] = nᵀ(ẋ − v_w) for the points' velocities ẋ (N, 3)."""
        xd = np.asarray(point_velocities, dtype=float)
        return np.einsum("nkj,nkj->nk", self.normal, xd[:, None, :] - self.velocity)


class Proximity(NamedTuple):
    """The (point, obstacle) pairs with d < max_distance, ordered by obstacle kind (spheres, boxes and
    capsules first, then the other kinds, each group in order of first appearance in the world), then
    obstacle, then point."""

    point: np.ndarray  # (M,) int, row of the query points
    obstacle: np.ndarray  # (M,) int, index of the obstacle in the world
    distance: np.ndarray  # (M,) [m], negative inside
    normal: np.ndarray  # (M, 3) unit ∇ₓd, from the obstacle towards the point
    witness: np.ndarray  # (M, 3) [m] the closest surface point, x − d n
    velocity: np.ndarray  # (M, 3) [m/s] the obstacle's velocity at the witness point

    def rate(self, point_velocities) -> np.ndarray:
        """ḋ (M,) [m/s] = nᵀ(ẋ_point − v_w) for the points' velocities ẋ (N, 3)."""
        xd = np.asarray(point_velocities, dtype=float)
        return np.einsum("mj,mj->m", self.normal, xd[self.point] - self.velocity)


class SpherePairs(NamedTuple):
    """The (sphere, obstacle) pairs within reach (``World._sphere_pairs``), grouped by obstacle kind. The
    float quantities are the rows of one block, so that dropping pairs is one take; the properties are views
    of it."""

    sphere: np.ndarray  # (M,) int, row of the spheres
    obstacle: np.ndarray  # (M,) int, index of the obstacle in the world
    block: np.ndarray  # (7, M) [d, n (3), uᵀ(∇n)u, ḋ, d̈]

    @property
    def distance(self) -> np.ndarray:
        """(M,) [m] sphere surface to obstacle, sd(x) − r, negative when overlapping."""
        return self.block[0]

    @property
    def normal(self) -> np.ndarray:
        """(M, 3) unit ∇ₓsd at the centre (a transposed view)."""
        return self.block[1:4].T

    @property
    def curvature(self) -> np.ndarray:
        """(M,) uᵀ(∇n)u for the centre's velocity u relative to the obstacle."""
        return self.block[4]

    @property
    def rate(self) -> np.ndarray:
        """(M,) [m/s] ḋ = nᵀu."""
        return self.block[5]

    @property
    def acceleration(self) -> np.ndarray:
        """(M,) [m/s²] d̈ = nᵀa + uᵀ(∇n)u for the centre's acceleration a (the obstacle's own left out)."""
        return self.block[6]


_NO_PAIRS = SpherePairs(np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp), np.zeros((7, 0)))
for _a in _NO_PAIRS:
    _a.flags.writeable = False
_MAX = np.maximum.reduce
_SUM = np.add.reduce


class _Run(NamedTuple):
    """Candidate (sphere, obstacle) pairs on obstacles of one kind (``World._sphere_candidates``)."""

    kind: tuple | None  # the packed kind (class, start, end, pack), or None for the rounded boxes
    slots: np.ndarray  # (M,) the obstacles' slots
    spheres: np.ndarray  # (M,) the spheres
    params: object  # the obstacles' packed parameters: the kernel's columns (16, M), or a kind's rows
    radii: np.ndarray  # (M,) the spheres' radii
    pairs: np.ndarray  # (2, M) the spheres, and the obstacles' indices in the world: one take keeps both


def _pairs_of(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) of the True entries of a C-contiguous 2-D mask, row-major: np.nonzero on the flat
    view and one divmod, ~5x faster than np.nonzero's 2-D form on a mostly False (K, N) mask."""
    return np.divmod(mask.reshape(-1).nonzero()[0], mask.shape[1])


class World:
    """Obstacles (``Sphere``, ``Box``, ``Capsule``, ``Cylinder``, ``Plane``, ``Mesh``) and their signed
    distances. Move obstacles by setting their pose between steps, or give them ``trajectory=`` and call
    :meth:`update`. ``world[i]``, ``world["name"]``, ``len(world)``, iteration and ``in`` work as for a list.
    """

    def __init__(self, obstacles=()):
        self._obstacles: list[Obstacle] = []
        self._kinds = None  # packed arrays, built at the first query after a change of membership
        self._dirty: dict[int, Obstacle] = {}
        self._pruning = None  # ((query, max_distance), rows, ...) of the last sparse query, until a change
        self._columns = None  # (radii, columns) of the last sphere query (``_sphere_columns``)
        self._candidates = None  # (pruning rows, radii, centres, runs) of it (``_sphere_candidates``)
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
            obstacle._owners.append(self)
            self._kinds = self._timed = None
        return obstacle

    def remove(self, key) -> Obstacle:
        """Remove an obstacle (given itself, its name or its index) and return it."""
        obstacle = key if isinstance(key, Obstacle) else self[key]
        for i, o in enumerate(self._obstacles):
            if o is obstacle:
                del self._obstacles[i]
                obstacle._owners = [w for w in obstacle._owners if w is not self]
                self._kinds = self._timed = None
                return obstacle
        raise UnknownObstacleError(f"World.remove: {obstacle!r} is not in this world (names: {self.names})")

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
            timed = self._timed = [o for o in self._obstacles if o._trajectory is not None]
        for obstacle in timed:
            obstacle.update(t)
        self.time = t

    def set_positions(self, positions, velocities=None) -> None:
        """Move every obstacle at once (as from a perception loop): ``positions`` (K, 3) [m], each obstacle's
        ``position`` in world order, and optionally ``velocities`` (K, 3) [m/s]; rotations and shapes are
        kept. One vectorised write instead of K checked setter calls (~10 µs each)."""
        K = len(self._obstacles)
        P = self._batch(positions, "positions", K)
        V = None if velocities is None else self._batch(velocities, "velocities", K)
        for k, o in enumerate(self._obstacles):
            o._p = P[k]
            if V is not None:
                o._v = V[k]
            for world in o._owners:
                if world is not self:
                    world._touch(o)
        if self._kinds is None:
            return
        slots = self._slot_of_world
        self._pos[slots] = P
        if V is not None:
            self._vel[slots] = V
        self._bc = self._pos + self._bc_offset
        self._rounded_cols[0:3] = self._pos[: self._rounded_end].T
        for _, s0, s1, pack in self._kinds:
            pack["position"][:] = self._pos[s0:s1]
        self._derive()

    @staticmethod
    def _batch(value, what: str, K: int) -> np.ndarray:
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise WorldError(f"World.set_positions: {what} must be a ({K}, 3) array of numbers") from exc
        if arr.shape != (K, 3):
            raise WorldError(f"World.set_positions: {what} must have shape ({K}, 3), got {arr.shape}")
        if arr.size and not np.abs(arr).max() <= LIMIT:
            raise WorldError(f"World.set_positions: {what} contain NaN, infinity or values beyond ±{LIMIT:g}")
        return arr

    def _touch(self, obstacle: Obstacle) -> None:
        if self._kinds is not None:
            self._dirty[id(obstacle)] = obstacle

    # -- packing ---------------------------------------------------------------------------------------------

    def _build(self) -> None:
        by_kind: dict[type, list[int]] = {}
        for k, o in enumerate(self._obstacles):
            by_kind.setdefault(type(o), []).append(k)
        # The rounded-box kinds (spheres, boxes, capsules) first: one family, one kernel (``rounded``).
        by_kind = dict(sorted(by_kind.items(), key=lambda item: not hasattr(item[0], "_rounded")))
        K = len(self._obstacles)
        self._rounded_end = sum(len(ks) for cls, ks in by_kind.items() if hasattr(cls, "_rounded"))
        self._rounded_cols = np.empty((rounded.WIDTH, self._rounded_end))  # the kernel's table, a column each
        self._world_of_slot = np.array([k for ks in by_kind.values() for k in ks], dtype=np.intp)
        self._slot_of_world = np.argsort(self._world_of_slot)
        self._in_world_order = bool((self._world_of_slot == np.arange(K)).all())
        self._pos, self._vel, self._omega, self._bc, self._bc_offset = (np.empty((K, 3)) for _ in range(5))
        self._br = np.empty(K)
        # Per obstacle, the parts of the pruning product that max_distance does not change (see _sparse).
        self._prune_lhs = np.empty((K, 5))
        self._prune_lhs[:, 3] = 1.0 - _PRUNE_SLACK
        self._pruning = None
        self._kinds, self._where = [], {}
        start = 0
        for cls, ks in by_kind.items():
            sample = self._obstacles[ks[0]]._row()
            pack = {c: np.empty((len(ks),) + v.shape, dtype=v.dtype) for c, v in sample.items()}
            self._kinds.append((cls, start, start + len(ks), pack))
            for row, k in enumerate(ks):
                self._where[id(self._obstacles[k])] = (start + row, pack, row)
            start += len(ks)
        self._kind_starts = np.array([s0 for _, s0, _, _ in self._kinds] + [K], dtype=np.intp)
        for o in self._obstacles:
            self._write(o)
        self._dirty.clear()
        self._flags()

    def _write(self, o: Obstacle) -> None:
        slot, pack, row = self._where[id(o)]
        if slot < self._rounded_end:
            self._rounded_cols[:, slot] = rounded.row(o._p, o._R, *o._rounded())
        for c, v in o._row().items():
            pack[c][row] = v[()] if v.dtype == object else v
        self._pos[slot], self._vel[slot], self._omega[slot] = o._p, o._v, o._w
        bc = o.bounding_center
        self._bc[slot], self._br[slot], self._bc_offset[slot] = bc, o.bounding_radius, bc - o._p
        self._prune_lhs[slot, :3] = -2.0 * bc
        self._prune_lhs[slot, 4] = (1.0 - _PRUNE_SLACK) * float(bc @ bc)
        self._pruning = None

    def _derive(self) -> None:
        """The pruning product's rows from all bounding centres (after a vectorised move), and the flags."""
        self._prune_lhs[:, :3] = -2.0 * self._bc
        self._prune_lhs[:, 4] = (1.0 - _PRUNE_SLACK) * np.einsum("ki,ki->k", self._bc, self._bc)
        self._pruning = None
        self._flags()

    def _flags(self) -> None:
        self._spinning = bool(self._omega.any())
        self._moving = self._spinning or bool(self._vel.any())

    def _sync(self) -> None:
        if self._kinds is None:
            self._build()
        elif self._dirty:
            for o in self._dirty.values():
                self._write(o)
            self._dirty.clear()
            self._flags()

    def bounding_spheres(self) -> tuple[np.ndarray, np.ndarray]:
        """(centres (K, 3) [m], radii (K,) [m]) in world order; a plane's radius is inf."""
        self._sync()
        order = self._slot_of_world
        return self._bc[order].copy(), self._br[order].copy()

    # -- queries ---------------------------------------------------------------------------------------------

    def signed_distance(self, points, max_distance: float | None = None) -> SignedDistance | Proximity:
        """Signed distances of points (N, 3) [m] to every obstacle: d < 0 inside, n = ∇ₓd unit.

        Without ``max_distance``: the dense :class:`SignedDistance` (N × K arrays, world order). With it
        (m [m], any real or inf): the sparse :class:`Proximity` of the pairs with d < m only; pairs are first
        pruned by the obstacles' bounding spheres (‖x − c‖ ≥ ρ + m implies d ≥ m), so far obstacles cost one
        multiply-add per pair. The time derivative of a distance is ḋ = nᵀ(ẋ − v_w): see ``rate``.
        """
        x = as_points(points)
        self._sync()
        if max_distance is None:
            return self._dense(x)
        try:
            m = float(max_distance)
        except (TypeError, ValueError) as exc:
            raise WorldError(f"signed_distance: max_distance must be a number, got {max_distance!r}") from exc
        if np.isnan(m) or m == -np.inf:
            raise WorldError(f"signed_distance: max_distance must be a number or +inf, got {max_distance!r}")
        return self._sparse(x, m)

    def _sphere_pairs(self, xv: np.ndarray, radii: np.ndarray, m: float) -> SpherePairs:
        """The (sphere, obstacle) pairs whose surface distance d = sd(x_i) − r_i is below m [m], for spheres of
        radii r (N,) with centres, velocities and accelerations ``xv`` (3, 3, N) [m, m/s, m/s²]
        (component-major, checked finite by the caller): the hot path of ``ObstacleDistances``, everything it
        needs in one pass per kind of obstacle (``_pair_terms``; spheres, boxes and capsules together,
        ``rounded.terms``).

        Pairs are pruned by bounding spheres with each sphere's own radius (‖x_i − c‖ ≥ ρ + m + r_i implies
        d ≥ m); the candidates are found with ``SKIN`` more reach and kept while the world is unchanged and no
        sphere has moved farther than that from where they were found (a Verlet list), see
        :meth:`_sphere_candidates`. The velocity relative to the obstacle is that of its material point at
        x_i, u = v_i − v_o − ω × (x_i − p): nᵀu is ḋ (the same as at the witness point, as ω × (d n) ⊥ n) and
        uᵀ(∇n)u the normal's rate along it.
        """
        self._sync()
        if not xv.shape[2] or not self._obstacles:
            return _NO_PAIRS
        runs = self._sphere_candidates(xv[0], radii, m)
        if len(runs) == 1:  # one kind (or only rounded boxes): no concatenation
            pi, obstacle, block = self._pair_block(runs[0], xv, m)
        elif runs:
            parts = [self._pair_block(run, xv, m) for run in runs]
            pi, obstacle = np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
            block = np.concatenate([p[2] for p in parts], axis=1)
        else:
            return _NO_PAIRS
        return SpherePairs(pi, obstacle, block)

    def _sphere_candidates(self, x: np.ndarray, radii: np.ndarray, m: float) -> list[_Run]:
        """The candidate pairs of spheres at x (3, N) with radii r within reach m, as runs by obstacle kind.

        Found with the reach m + ``SKIN``, they hold every pair within m for as long as the world is unchanged
        (the same pruning rows) and no sphere is farther than ``SKIN`` from where it was when they were found:
        ‖x_i − c‖ ≤ ρ + m + r_i then gives ‖x_i⁰ − c‖ ≤ ρ + m + SKIN + r_i. So they are kept between calls
        and found again only then (the test costs three numpy calls, the search and the gathers about a dozen)."""
        lhs = self._sphere_pruning(m + SKIN)
        kept = self._candidates
        if kept is not None and kept[0] is lhs and kept[1] is radii:
            moved = x - kept[2]
            if _MAX(np.abs(moved, out=moved), axis=None) <= _SKIN_PER_AXIS:
                return kept[3]
        rhs = self._sphere_columns(x, radii)
        if len(self._obstacles) > _COARSE_FROM:  # first the obstacles within reach of all the spheres
            cx = (x.min(axis=1) + x.max(axis=1)) / 2.0
            dx = x - cx[:, None]
            rx = float(np.sqrt(_MAX(_SUM(dx * dx, axis=0)))) + float(radii.max())
            dc = self._bc - cx
            reach = np.clip(self._br + m + SKIN, 0.0, 1e150)
            cand = np.flatnonzero(_dot(dc, dc) <= ((reach + rx) * (1.0 + _PRUNE_SLACK)) ** 2)
            kk, ii = _pairs_of(lhs.take(cand, axis=0) @ rhs <= 0.0)
            slots = cand.take(kk)
        else:
            slots, ii = _pairs_of(lhs @ rhs <= 0.0)  # slots ascending: one run of pairs per kind
        runs = []
        if len(ii):
            F = self._rounded_end
            if F == len(self._obstacles):  # spheres, boxes and capsules only: one kernel for all pairs
                spans = [(None, 0, 0, len(ii))]
            else:
                bounds = np.searchsorted(slots, self._kind_starts).tolist()
                spans = [(None, 0, 0, int(np.searchsorted(slots, F)))]
                spans += [
                    (k, s0, a, b)
                    for k, s0, a, b in zip(self._kinds, self._kind_starts, bounds[:-1], bounds[1:])
                    if s0 >= F
                ]
            for kind, s0, a, b in spans:
                if a == b:
                    continue
                sl, pi = slots[a:b], ii[a:b]
                if kind is None:
                    params = self._rounded_cols.take(sl, axis=1)
                else:
                    params = {c: col.take(sl - s0, axis=0) for c, col in kind[3].items()}
                obstacle = sl if self._in_world_order else self._world_of_slot.take(sl)
                pairs = np.stack([pi, obstacle])
                run = _Run(kind, sl, pairs[0], params, radii.take(pi), pairs)
                for kept_array in (run.slots, run.pairs, run.radii, *(params.values() if kind else [params])):
                    kept_array.flags.writeable = False  # kept between calls, and handed out as they are
                runs.append(run)
        self._candidates = (lhs, radii, x.copy(), runs)
        return runs

    def _pair_block(self, run: _Run, xv: np.ndarray, m: float):
        """(pairs' spheres, obstacles, block (7, M)) of the pairs of one run of candidates whose surface
        distance is below m; see :meth:`_sphere_pairs`."""
        kind, sl, pi = run.kind, run.slots, run.spheres
        # (3, 3, M): the pairs' centres, velocities (made relative below) and accelerations
        xu = xv.take(pi, axis=2)
        if self._moving:
            vo = self._vel.take(sl, axis=0)
            if self._spinning:
                vo += np.cross(self._omega.take(sl, axis=0), xu[0].T - self._pos.take(sl, axis=0))
            xu[1] -= vo.T
        if kind is None:
            block = rounded.terms(xu, run.params)
        else:
            x, u = xu[0].T, xu[1].T
            d, n, curvature = kind[0]._pair_terms(x, run.params, u)
            block = np.empty((7, len(pi)))
            block[0], block[1:4], block[4], block[5] = d, n.T, curvature, _dot(n, u)
            block[6] = _dot(n, xu[2].T) + curvature
        d = block[0]
        d -= run.radii
        keep = (d < m).nonzero()[0]  # not the pairs in the skin, nor those the bounding spheres let through
        if len(keep) < len(d):
            pairs, block = run.pairs.take(keep, axis=1), block.take(keep, axis=1)
            return pairs[0], pairs[1], block
        return pi, run.pairs[1], block

    def _sphere_pruning(self, m: float) -> np.ndarray:
        """Rows (K, 7) [−2c, 1 − ε, (1 − ε)‖c‖² − (ρ + m)², −2(ρ + m), −1] whose product with the columns
        [x, ‖x‖², 1, r, r²] is ≤ 0 exactly when ‖x − c‖ ≤ ρ + m + r (up to the slack ε, towards keeping):
        kept for the next query with this m, until an obstacle changes."""
        cached = self._pruning
        if cached is not None and cached[0] == ("spheres", m):
            return cached[1]
        reach = np.clip(self._br + m, 0.0, 1e150)  # capped: a plane's ρ is inf, and inf · 0 is NaN
        lhs = np.empty((len(self._br), 7))
        lhs[:, :5] = self._prune_lhs
        lhs[:, 4] -= reach * reach
        lhs[:, 5] = -2.0 * reach
        lhs[:, 6] = -1.0
        self._pruning = (("spheres", m), lhs)
        return lhs

    def _sphere_columns(self, x: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """The columns (7, N) [x, ‖x‖², 1, r, r²] of :meth:`_sphere_pruning`'s product, for centres x (3, N);
        the constant rows are kept for the next query with the same radii."""
        cached = self._columns
        if cached is None or cached[0] is not radii:
            rhs = np.empty((7, len(radii)))
            rhs[4], rhs[5], rhs[6] = 1.0, radii, radii * radii
            self._columns = cached = (radii, rhs)
        rhs = cached[1]
        rhs[:3] = x
        _SUM(x * x, axis=0, out=rhs[3])
        return rhs

    def _velocity(self, w: np.ndarray, slot) -> np.ndarray:
        """v + ω × (w − p) for witness points w (..., 3) on the obstacles of ``slot`` (index or slice)."""
        if not self._moving:
            return np.zeros(w.shape)
        v = np.broadcast_to(self._vel[slot], w.shape)
        if not self._spinning:
            return v.copy()
        return v + np.cross(self._omega[slot], w - self._pos[slot])

    def _dense(self, x: np.ndarray) -> SignedDistance:
        N, K = len(x), len(self._obstacles)
        d, n = np.empty((N, K)), np.empty((N, K, 3))
        xb = x[:, None, :]
        for cls, s0, s1, pack in self._kinds:
            d[:, s0:s1], n[:, s0:s1] = cls._evaluate(xb, {c: a[None] for c, a in pack.items()})
        if not self._in_world_order:
            d, n = np.take(d, self._slot_of_world, axis=1), np.take(n, self._slot_of_world, axis=1)
        w = np.empty(n.shape)
        for i in range(3):  # per component: broadcasting d over a last axis of 3 is ~3x slower
            np.multiply(n[..., i], d, out=w[..., i])
            np.subtract(xb[..., i], w[..., i], out=w[..., i])
        if self._moving and not self._in_world_order:
            order = self._slot_of_world
            v = self._velocity(w, order)
        else:
            v = self._velocity(w, slice(None))
        return SignedDistance(d, n, w, v)

    def _sparse(self, x: np.ndarray, m: float) -> Proximity:
        if not len(x) or not self._obstacles:
            e = np.empty((0, 3))
            return Proximity(np.empty(0, np.intp), np.empty(0, np.intp), np.empty(0), e, e.copy(), e.copy())
        # (K,): d < m needs ‖x − c‖ < ρ + m. Capped, as an inf in the product below can turn into NaN (a plane's
        # ρ, or m = inf); (1e150)² still exceeds any ‖x − c‖² of finite points. Kept for the next query with
        # this m, until an obstacle changes.
        pruning = self._pruning
        if pruning is None or pruning[0] != ("points", m):
            reach = np.clip(self._br + m, 0.0, 1e150)
            lhs = self._prune_lhs.copy()
            lhs[:, 4] -= reach * reach
            pruning = self._pruning = (("points", m), lhs, reach)
        _, lhs, reach = pruning
        if len(self._obstacles) > _COARSE_FROM:
            # Coarse: the obstacles within reach of the points' bounding sphere (O(K)).
            cx = (x.min(axis=0) + x.max(axis=0)) / 2.0
            rx = np.sqrt(_dot(x - cx, x - cx).max())
            dc = self._bc - cx
            cand = np.flatnonzero(_dot(dc, dc) <= ((reach + rx) * (1.0 + _PRUNE_SLACK)) ** 2)
            lhs = lhs.take(cand, axis=0)
        else:
            cand = None
        # Fine: ‖x − c‖² ≤ (ρ + m)² per (obstacle, point), as one product of [−2c, 1 − ε, (1 − ε)‖c‖² − (ρ + m)²]
        # and [x, ‖x‖², 1].
        rhs = np.empty((5, len(x)))
        rhs[:3] = x.T
        rhs[3] = _dot(x, x)
        rhs[4] = 1.0
        kk, ii = _pairs_of(lhs @ rhs <= 0.0)  # kk ascending: one run of pairs per kind
        slots = kk if cand is None else cand.take(kk)
        bounds = np.searchsorted(slots, self._kind_starts).tolist()
        parts = []
        for (cls, s0, _, pack), a, b in zip(self._kinds, bounds[:-1], bounds[1:]):
            if a == b:
                continue
            sl, pi = slots[a:b], ii[a:b]
            rows = sl - s0
            d, n = cls._evaluate(x.take(pi, axis=0), {c: col.take(rows, axis=0) for c, col in pack.items()})
            keep = d < m
            if not keep.all():
                sl, pi, d, n = sl[keep], pi[keep], d[keep], n[keep]
            parts.append((pi, sl, d, n))
        if not parts:
            return self._sparse(x[:0], m)
        if len(parts) == 1:
            ii, slots, d, n = parts[0]
            n = np.array(n)  # a plane's normals may be a broadcast view
        else:
            ii, slots, d, n = (np.concatenate(p) for p in zip(*parts))
        w = x[ii] - d[:, None] * n
        obstacle = slots if self._in_world_order else self._world_of_slot.take(slots)
        return Proximity(ii, obstacle, d, n, w, self._velocity(w, slots))
