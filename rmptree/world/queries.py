"""Signed distances from many points to all the obstacles of a packed world: the dense table and the
sparse pairs within a reach (``World.signed_distance``).

The obstacles with a compiled formula are evaluated for all their (point, obstacle) pairs in one kernel call
(:mod:`rmptree.world.primitives`); every other kind in one vectorised call of its ``distance`` (no Python
loop per obstacle or per point, meshes excepted: fcl is called per pair).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from . import primitives
from ._numeric import dot, pairs_of
from .packing import COARSE_FROM, PRUNE_SLACK

if TYPE_CHECKING:
    from .packing import Packing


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
    """The (point, obstacle) pairs with d < max_distance, ordered by obstacle kind (the kinds with a compiled
    formula first, then the other kinds, each group in order of first appearance in the world), then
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


def surface_velocity(packing: Packing, w: np.ndarray, slot) -> np.ndarray:
    """v + ω × (w − p) for witness points w (..., 3) on the obstacles of ``slot`` (index or slice)."""
    if not packing.moving:
        return np.zeros(w.shape)
    v = np.broadcast_to(packing.velocity[slot], w.shape)
    if not packing.spinning:
        return v.copy()
    return v + np.cross(packing.angular_velocity[slot], w - packing.position[slot])


def dense(packing: Packing, x: np.ndarray) -> SignedDistance:
    """Every point x (N, 3) [m] (checked) against every obstacle: the N × K table, world order."""
    N, K = len(x), packing.count
    d, n = np.empty((N, K)), np.empty((N, K, 3))
    xb = x[:, None, :]
    C = packing.compiled_end
    if C:
        dc, nc = np.empty((N, C)), np.empty((N, C, 3))
        primitives.distances(x, packing.compiled_columns, packing.compiled_codes, dc, nc)
        d[:, :C], n[:, :C] = dc, nc
    for kind in packing.kinds:
        s0, s1 = kind.start, kind.end
        if s0 >= C and kind.single:
            d[:, s0], n[:, s0] = kind.cls.distance(x, kind.parameters_of(None))
        elif s0 >= C:
            d[:, s0:s1], n[:, s0:s1] = kind.cls.distance(xb, {c: a[None] for c, a in kind.columns.items()})
    if not packing.in_world_order:
        order = packing.slot_of_world
        d, n = np.take(d, order, axis=1), np.take(n, order, axis=1)
    w = np.empty(n.shape)
    for i in range(3):  # per component: broadcasting d over a last axis of 3 is ~3x slower
        np.multiply(n[..., i], d, out=w[..., i])
        np.subtract(xb[..., i], w[..., i], out=w[..., i])
    if packing.moving and not packing.in_world_order:
        v = surface_velocity(packing, w, packing.slot_of_world)
    else:
        v = surface_velocity(packing, w, slice(None))
    return SignedDistance(d, n, w, v)


def sparse(packing: Packing, x: np.ndarray, m: float) -> Proximity:
    """The pairs of points x (N, 3) [m] (checked) and obstacles with d < m [m] (a real or inf): pruned first
    by the obstacles' bounding spheres (‖x − c‖ ≥ ρ + m implies d ≥ m), then evaluated per kind."""
    if not len(x) or not packing.count:
        e = np.empty((0, 3))
        return Proximity(np.empty(0, np.intp), np.empty(0, np.intp), np.empty(0), e, e.copy(), e.copy())
    lhs, reach = packing.point_pruning(m)
    if packing.count > COARSE_FROM:
        # Coarse: the obstacles within reach of the points' bounding sphere (O(K)).
        cx = (x.min(axis=0) + x.max(axis=0)) / 2.0
        rx = np.sqrt(dot(x - cx, x - cx).max())
        dc = packing.bounding_center - cx
        cand = np.flatnonzero(dot(dc, dc) <= ((reach + rx) * (1.0 + PRUNE_SLACK)) ** 2)
        lhs = lhs.take(cand, axis=0)
    else:
        cand = None
    # Fine: ‖x − c‖² ≤ (ρ + m)² per (obstacle, point), as one product of [−2c, 1 − ε, (1 − ε)‖c‖² − (ρ + m)²]
    # and [x, ‖x‖², 1].
    rhs = np.empty((5, len(x)))
    rhs[:3] = x.T
    rhs[3] = dot(x, x)
    rhs[4] = 1.0
    kk, ii = pairs_of(lhs @ rhs <= 0.0)  # kk ascending: one run of pairs per kind
    slots = kk if cand is None else cand.take(kk)
    bounds = np.searchsorted(slots, packing.kind_starts).tolist()
    C = packing.compiled_end
    spans = [(None, 0, int(np.searchsorted(slots, C)))]
    spans += [(kind, a, b) for kind, a, b in zip(packing.kinds, bounds[:-1], bounds[1:]) if kind.start >= C]
    parts = []
    for kind, a, b in spans:
        if a == b:
            continue
        sl, pi = slots[a:b], ii[a:b]
        xp = x.take(pi, axis=0)
        if kind is None:  # the compiled formulas, every kind in one call
            block = np.empty((5, b - a))
            cols = packing.compiled_columns.take(sl, axis=1)
            primitives.pair_block(xp, np.zeros(xp.shape), cols, packing.compiled_codes.take(sl), block)
            d, n = block[0], block[1:4].T
        else:
            params = kind.parameters_of(sl - kind.start)
            d, n = kind.cls.distance(xp, params)
        keep = d < m
        if not keep.all():
            sl, pi, d, n = sl[keep], pi[keep], d[keep], n[keep]
        parts.append((pi, sl, d, n))
    if not parts:
        return sparse(packing, x[:0], m)
    if len(parts) == 1:
        ii, slots, d, n = parts[0]
        n = np.array(n)  # a plane's normals may be a broadcast view
    else:
        ii, slots, d, n = (np.concatenate(p) for p in zip(*parts))
    w = x[ii] - d[:, None] * n
    obstacle = slots if packing.in_world_order else packing.world_of_slot.take(slots)
    return Proximity(ii, obstacle, d, n, w, surface_velocity(packing, w, slots))
