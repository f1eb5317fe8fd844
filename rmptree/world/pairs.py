"""The robot's hot path: the (sphere, obstacle) pairs within reach of a set of collision spheres, with
everything the obstacle map needs from them in one pass (:class:`SpherePairQuery`, owned by
:class:`~rmptree.maps.ObstacleDistances`).

The obstacles with a compiled formula (spheres, boxes, capsules, cylinders, planes, and any rounded box,
:mod:`rmptree.world.primitives`) are evaluated by one kernel that also gives the curvature term and the
pairs' Jacobian rows, so a world of those costs one call whatever its mix; every other kind costs one
vectorised call of its ``pair_terms``. The candidate pairs are kept between
queries while they are sure to hold every pair within reach (a Verlet list, ``SKIN``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .._jit import In1, In2, In3, Ints, Out2, OutInts, contiguous, f8, i8, kernel
from ..errors import ShapeError
from ._numeric import dot, pairs_of, reduce_max, reduce_sum
from .errors import WorldError
from .packing import COARSE_FROM, PRUNE_SLACK, REACH_CAP, PackedKind
from .primitives import pair as primitive_pair
from .rounded import pair as rounded_pair

if TYPE_CHECKING:
    from .packing import Packing
    from .world import World

# m: the sphere pairs are searched with this much more reach, then kept while no sphere has moved farther: the
# search is skipped at most steps of a control loop (a sphere moves ~2 mm a step at 1 m/s and 500 Hz).
SKIN = 0.03
_SKIN_PER_AXIS = SKIN / 3**0.5  # a move within it on every axis is within SKIN


class SpherePairs(NamedTuple):
    """The (sphere, obstacle) pairs within reach, grouped by obstacle kind (the compiled kinds first, then
    each other kind in order of first appearance in the world), then obstacle, then sphere. The float
    fields are views of one block (7, M), so that dropping pairs is one take. The index arrays may be the
    kept candidates' own (read-only: copy them to edit)."""

    sphere: np.ndarray  # (M,) int, row of the spheres
    obstacle: np.ndarray  # (M,) int, index of the obstacle in the world
    distance: np.ndarray  # (M,) [m] sphere surface to obstacle, d = sd(x) − r, negative when overlapping
    normal: np.ndarray  # (3, M) unit ∇ₓsd at the centre, component-major
    curvature: np.ndarray  # (M,) [1/s²] uᵀ(∇n)u for the centre's velocity u relative to the obstacle
    rate: np.ndarray  # (M,) [m/s] ḋ = nᵀu
    acceleration: np.ndarray  # (M,) [m/s²] d̈ = nᵀa + uᵀ(∇n)u (the obstacle's own acceleration left out)


_EMPTY = np.zeros((7, 0))
NO_PAIRS = SpherePairs(
    np.zeros(0, dtype=np.intp),
    np.zeros(0, dtype=np.intp),
    _EMPTY[0],
    _EMPTY[1:4],
    _EMPTY[4],
    _EMPTY[5],
    _EMPTY[6],
)
for _field in NO_PAIRS:
    _field.flags.writeable = False


class _Run(NamedTuple):
    """Candidate (sphere, obstacle) pairs on obstacles of one kind."""

    kind: PackedKind | None  # None for the obstacles with a compiled formula
    slots: np.ndarray  # (M,) the obstacles' slots
    spheres: np.ndarray  # (M,) the spheres
    params: object  # the obstacles' packed parameters: the kernel's columns (16, M), or a kind's rows
    radii: np.ndarray  # (M,) the spheres' radii
    pairs: np.ndarray  # (2, M) the spheres, and the obstacles' indices in the world: one take keeps both
    codes: np.ndarray | None  # (M,) the compiled kernel's kind codes (None: the kind's own pair_terms)


class SpherePairQuery:
    """The (sphere, obstacle) pairs of N spheres of radii r (N,) [m] whose surface distance
    d = sd(x_i) − r_i is below ``influence`` m [m], and their terms: :meth:`query`.

    Pruning: by bounding spheres grown by each sphere's own radius (‖x_i − c‖ ≥ ρ + m + r_i implies d ≥ m),
    as one matrix product of per-obstacle rows and per-sphere columns; in worlds of more than 300 obstacles a
    first O(K) pass keeps the obstacles within reach of all the spheres.

    **Reuse rule (a Verlet list).** The candidate pairs are found with ``SKIN`` (3 cm) more reach, m + SKIN,
    and kept, with the obstacles' parameters and the spheres' radii gathered for them, while

    - the world is unchanged (its ``version`` is the one they were found at: no obstacle added, removed,
      moved or reshaped), and
    - no sphere centre has moved farther than SKIN from where it was when they were found (checked per axis
      against SKIN/√3, a little stricter),

    since ‖x_i − c‖ ≤ ρ + m + r_i then gives ‖x_i⁰ − c‖ ≤ ρ + m + SKIN + r_i: every pair within reach is
    among them. Otherwise they are found again. Only the candidates are reused; every query evaluates the
    pairs anew. ``searches`` counts the searches made.
    """

    def __init__(self, world: World, radii, influence: float):
        try:
            r, m = np.array(radii, dtype=float), float(influence)
        except (TypeError, ValueError) as exc:
            raise WorldError(f"SpherePairQuery: radii and influence must be numbers, got {exc}") from exc
        if r.ndim != 1:
            raise ShapeError(f"SpherePairQuery: radii must be a vector (N,), got shape {r.shape}")
        if r.size and not (np.isfinite(r).all() and r.min() >= 0.0):
            raise WorldError(f"SpherePairQuery: radii must be finite and ≥ 0 m, got {r}")
        if not (0.0 <= m < np.inf):
            raise WorldError(f"SpherePairQuery: influence must be a finite distance ≥ 0 m, got {influence!r}")
        self.world, self.radii, self.influence = world, r, m
        self._shape = (3, 3, len(r))  # of the input, component-major
        self.searches = 0
        # The columns [x, ‖x‖², 1, r, r²] of the pruning product; the constant rows written once.
        self._columns = np.empty((7, len(r)))
        self._columns[4], self._columns[5], self._columns[6] = 1.0, r, r * r
        self._version = None  # the world's version when the candidates were found
        self._found_at: np.ndarray | None = None  # (3, N) the centres then
        self._runs: list[_Run] = []

    def __repr__(self) -> str:
        return f"SpherePairQuery({len(self.radii)} spheres, {len(self.world)} obstacles, influence={self.influence:g})"

    def query(self, xv: np.ndarray, jacobians: np.ndarray | None = None):
        """The pairs within reach of spheres with centres, velocities and accelerations ``xv`` (3, 3, N)
        [m, m/s, m/s²], component-major (xv[0] the centres as columns; finite, as the caller checks), with
        every term the obstacle map needs in one pass per kind of obstacle (``Obstacle.pair_terms``; spheres,
        boxes and capsules together, :func:`rmptree.world.rounded.pair`).

        The velocity relative to the obstacle is that of its material point at x_i, u = v_i − v_o −
        ω × (x_i − p): nᵀu is ḋ (the same as at the witness point, as ω × (d n) ⊥ n) and uᵀ(∇n)u the normal's
        rate along it.

        With ``jacobians`` (3, N, dof), the spheres' Jacobians component-major, the answer is (pairs, rows)
        with rows (M, dof) = nᵀJ_i, each pair's distance Jacobian (for the rounded boxes from the same
        compiled loop).
        """
        if xv.shape != self._shape:
            raise ShapeError(
                f"SpherePairQuery.query: expected centres, velocities, accelerations {self._shape}, got {xv.shape}"
            )
        if jacobians is not None and jacobians.shape[:2] != (3, self._shape[2]):
            raise ShapeError(
                f"SpherePairQuery.query: expected Jacobians (3, {self._shape[2]}, dof), got {jacobians.shape}"
            )
        packing = self.world.packed()
        runs = self.candidates(packing, xv[0]) if packing.count and xv.shape[2] else []
        if not runs:
            return NO_PAIRS if jacobians is None else (NO_PAIRS, np.zeros((0, jacobians.shape[2])))
        parts = [self._pairs(packing, run, xv, jacobians) for run in runs]
        if len(parts) == 1:  # one kind (or only rounded boxes): no concatenation
            sphere, obstacle, block, rows = parts[0]
        else:
            sphere, obstacle = np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
            block = np.concatenate([p[2] for p in parts], axis=1)
            rows = None if jacobians is None else np.concatenate([p[3] for p in parts])
        # The rows of the block, named: [d, n (3), uᵀ(∇n)u, ḋ, d̈]
        pairs = SpherePairs(sphere, obstacle, block[0], block[1:4], block[4], block[5], block[6])
        return pairs if jacobians is None else (pairs, rows)

    def candidates(self, packing: Packing, x: np.ndarray) -> list[_Run]:
        """The candidate pairs of the spheres at x (3, N), as runs by obstacle kind: kept (see the class
        docstring; the test costs three numpy calls, the search and the gathers about a dozen) or found."""
        version = self.world.version
        if version == self._version:
            moved = x - self._found_at
            if reduce_max(np.abs(moved, out=moved), axis=None) <= _SKIN_PER_AXIS:
                return self._runs
        m = self.influence + SKIN
        lhs = packing.sphere_pruning(m)
        rhs = self._columns
        rhs[:3] = x
        reduce_sum(x * x, axis=0, out=rhs[3])
        radii = self.radii
        if packing.count > COARSE_FROM:  # first the obstacles within reach of all the spheres
            cx = (x.min(axis=1) + x.max(axis=1)) / 2.0
            dx = x - cx[:, None]
            rx = float(np.sqrt(reduce_max(reduce_sum(dx * dx, axis=0)))) + float(radii.max())
            dc = packing.bounding_center - cx
            reach = np.clip(packing.bounding_radius + m, 0.0, REACH_CAP)
            cand = np.flatnonzero(dot(dc, dc) <= ((reach + rx) * (1.0 + PRUNE_SLACK)) ** 2)
            kk, ii = pairs_of(lhs.take(cand, axis=0) @ rhs <= 0.0)
            slots = cand.take(kk)
        else:
            slots, ii = pairs_of(lhs @ rhs <= 0.0)  # slots ascending: one run of pairs per kind
        runs = []
        if len(ii):
            C = packing.compiled_end
            spans = [(None, 0, int(np.searchsorted(slots, C)) if C < packing.count else len(ii))]
            if C < packing.count:
                bounds = np.searchsorted(slots, packing.kind_starts).tolist()
                spans += [
                    (kind, a, b)
                    for kind, a, b in zip(packing.kinds, bounds[:-1], bounds[1:])
                    if kind.start >= C
                ]
            for kind, a, b in spans:
                if a == b:
                    continue
                sl, pi = slots[a:b], ii[a:b]
                codes = None
                if kind is None:  # the compiled formulas, all kinds in one loop
                    params, codes = packing.compiled_columns.take(sl, axis=1), packing.compiled_codes.take(sl)
                else:
                    params = kind.parameters_of(sl - kind.start)
                obstacle = sl if packing.in_world_order else packing.world_of_slot.take(sl)
                pairs = np.stack([pi, obstacle])
                run = _Run(kind, sl, pairs[0], params, radii.take(pi), pairs, codes)
                kept = [run.slots, run.pairs, run.radii]
                kept += [params, codes] if codes is not None else list(params.values())
                for array in kept:
                    array.flags.writeable = False  # kept between calls, and handed out as they are
                runs.append(run)
        self._version, self._found_at, self._runs = version, x.copy(), runs
        self.searches += 1
        return runs

    @staticmethod
    def obstacle_velocities(packing: Packing, run: _Run, xv: np.ndarray) -> np.ndarray:
        """(3, M) C-contiguous: the velocity of each candidate's obstacle at its sphere's centre, v + ω × (x − p)."""
        sl = run.slots
        vo = packing.velocity.take(sl, axis=0)
        if packing.spinning:
            lever = xv[0].T.take(run.spheres, axis=0) - packing.position.take(sl, axis=0)
            vo += np.cross(packing.angular_velocity.take(sl, axis=0), lever)
        return np.ascontiguousarray(vo.T)

    def _pairs(self, packing: Packing, run: _Run, xv: np.ndarray, jacobians: np.ndarray | None):
        """(pairs' spheres, obstacles, block (7, M), Jacobian rows (M, dof) or None) of the pairs of one run
        of candidates whose surface distance is below the influence; see :meth:`query`."""
        kind, pi = run.kind, run.spheres
        vo = self.obstacle_velocities(packing, run, xv) if packing.moving else _STILL
        if run.codes is not None:  # one compiled loop: the terms, the pairs within reach, their Jacobian rows
            xv = np.ascontiguousarray(xv)  # (the kernel's arrays are C-contiguous; ours already are)
            M = len(pi)
            keep, block = np.empty(M, dtype=np.int64), np.empty((7, M))
            rows = np.empty((M, 0 if jacobians is None else jacobians.shape[2]))
            jac = _NO_JACOBIANS if jacobians is None else jacobians
            K = near_pairs(
                xv, jac, pi, run.params, run.codes, run.radii, self.influence, vo, keep, block, rows
            )
            if K < M:
                pairs = run.pairs.take(keep[:K], axis=1)
                return pairs[0], pairs[1], block[:, :K], None if jacobians is None else rows[:K]
            return pi, run.pairs[1], block, None if jacobians is None else rows
        xu = xv.take(pi, axis=2)  # (3, 3, M): the pairs' centres, velocities (made relative), accelerations
        if packing.moving:
            xu[1] -= vo
        x, u = xu[0].T, xu[1].T
        d, n, curvature = kind.cls.pair_terms(x, run.params, u)
        block = np.empty((7, len(pi)))
        block[0], block[1:4], block[4], block[5] = d, n.T, curvature, dot(n, u)
        block[6] = dot(n, xu[2].T) + curvature
        d = block[0]
        d -= run.radii
        keep = (d < self.influence).nonzero()[
            0
        ]  # not the pairs in the skin, nor those the bounds let through
        pairs, block = run.pairs.take(keep, axis=1), block.take(keep, axis=1)
        rows = None
        if jacobians is not None:
            rows = reduce_sum(jacobians.take(pairs[0], axis=1) * block[1:4, :, None], axis=0)
        return pairs[0], pairs[1], block, rows


_STILL = np.zeros((3, 0))  # obstacles at rest: no velocity to subtract


_NO_JACOBIANS = np.zeros((3, 0, 0))


@kernel(contiguous(i8(In3, In3, Ints, In2, Ints, In1, f8, In2, OutInts, Out2, Out2)))  # callers' arrays are C
def near_pairs(xv, jacobians, spheres, cols, codes, radii, influence, vo, keep, block, rows):
    """The candidate pairs (sphere ``spheres[m]``, obstacle m of ``cols`` of kind ``codes[m]``) whose surface
    distance d = sd − r_m is below ``influence`` [m]: their candidate indices into ``keep``, their terms into
    ``block`` (7, ·) (:func:`rmptree.world.primitives.pair`, d with the radius taken off) and, when
    ``jacobians`` (3, N, dof) has columns, their rows nᵀJ_i into ``rows``; ``vo`` (3, M) the obstacles'
    velocities at the centres ((3, 0): at rest). Returns how many pairs are kept."""
    kept = 0
    dof = jacobians.shape[2]
    moving = vo.shape[1] > 0
    v = np.empty(3)
    for m in range(spheres.shape[0]):
        i = spheres[m]
        for c in range(3):
            v[c] = xv[1, c, i] - vo[c, m] if moving else xv[1, c, i]
        if codes[m] == 0:  # a rounded box, the common kind: its formula without the dispatch
            terms = rounded_pair(xv[0, :, i], v, xv[2, :, i], cols, m)
        else:
            terms = primitive_pair(xv[0, :, i], v, xv[2, :, i], cols, m, codes[m])
        d = terms[0] - radii[m]
        if d < influence:
            keep[kept] = m
            block[0, kept] = d
            for k in range(1, 7):
                block[k, kept] = terms[k]
            n0, n1, n2 = terms[1], terms[2], terms[3]
            for k in range(dof):
                rows[kept, k] = n0 * jacobians[0, i, k] + n1 * jacobians[1, i, k] + n2 * jacobians[2, i, k]
            kept += 1
    return kept
