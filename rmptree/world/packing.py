"""The World's obstacles packed by kind: the arrays every query reads, and their upkeep.

Obstacles are given slots, grouped by kind: first the kinds with a compiled formula (``Obstacle.kernel_row``:
spheres, boxes, capsules and other rounded boxes first, then cylinders, planes, in order of first appearance
in the world), then each other kind in order of first appearance. Per slot: the pose, velocities and
bounding sphere; per kind, the obstacles' :meth:`Obstacle.parameters` stacked into columns (a row each); for
the compiled kinds also the formulas' table (16, C) and codes (C,), a column each
(:mod:`rmptree.world.primitives`).

A :class:`Packing` is built once per membership (``World.add``/``remove`` drop it) and then rewritten only
for the obstacles marked as changed (:meth:`Packing.mark`) at the next :meth:`Packing.sync`; a batch move
(``World.set_positions``) rewrites the positions of all in a few vectorised writes (:meth:`Packing.move`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from . import primitives
from .errors import WorldError

if TYPE_CHECKING:
    from .obstacle import Obstacle

# Bounding-sphere pruning compares ‖x‖² − 2x·c + ‖c‖² (one matrix product) with (ρ + m)²; this relative slack
# covers the rounding of that expansion so that no pair within reach is ever dropped.
PRUNE_SLACK = 1e-12
# Obstacles: from here on, a first O(K) pass against the query points' bounding sphere pays off.
COARSE_FROM = 300
# A cap on pruning reaches: a plane's ρ is inf, and inf · 0 is NaN in the product; (1e150)² still exceeds any
# ‖x − c‖² of finite points.
REACH_CAP = 1e150


class PackedKind(NamedTuple):
    """The obstacles of one kind: slots ``start`` to ``end`` (exclusive), and their parameters stacked."""

    cls: type  # the obstacle class: its ``distance``/``pair_terms`` evaluate the columns
    start: int
    end: int
    columns: dict[str, np.ndarray]  # name → (count, ...) array, a row per obstacle in slot order
    single: bool = False  # one obstacle of a kind that is not stackable: evaluated with its own parameters

    def parameters_of(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """The parameters of the block's obstacles ``rows`` (M,) gathered (M, ...) for one vectorised call;
        a single obstacle's own parameters as they are (no leading axis, nothing copied)."""
        if self.single:
            return {c: col.reshape(col.shape[1:]) for c, col in self.columns.items()}
        return {c: col.take(rows, axis=0) for c, col in self.columns.items()}


class Packing:
    """The packed arrays of a list of obstacles (see the module docstring). Read by the queries; written
    only by its own methods.

    Attributes (K obstacles, slots in kind order; [m], [m/s], [rad/s]): ``count`` K; ``kinds`` the
    :class:`PackedKind` blocks and ``kind_starts`` (len(kinds) + 1,) their first slots, then K;
    ``compiled_end`` C, the slots [0, C) being the obstacles with a compiled formula, ``compiled_columns``
    (16, C) and ``compiled_codes`` (C,) their formulas' table and codes; ``world_of_slot`` (K,) and
    ``slot_of_world`` (K,) the two index maps, ``in_world_order`` True when they are the identity;
    ``position``, ``velocity``, ``angular_velocity``, ``bounding_center`` (K, 3) and ``bounding_radius``
    (K,) per slot; ``prune_rows`` (K, 5) [−2c (3), 1 − ε, (1 − ε)‖c‖²] the parts of the pruning products
    that the reach does not change; ``moving``/``spinning``: some obstacle has a velocity / an angular
    velocity; ``pending``: the obstacles marked since the last sync, by id.
    """

    def __init__(self, obstacles: Sequence[Obstacle]):
        by_kind: dict[type, list[int]] = {}
        for k, o in enumerate(obstacles):
            by_kind.setdefault(type(o), []).append(k)
        # The kinds with a compiled formula first, the rounded boxes leading: one table, one kernel call.
        codes = {}
        for cls, ks in by_kind.items():
            row = obstacles[ks[0]].kernel_row()
            codes[cls] = None if row is None else row[0]
        by_kind = dict(
            sorted(
                by_kind.items(),
                key=lambda item: (codes[item[0]] is None, codes[item[0]] != primitives.ROUNDED),
            )
        )
        self._obstacles = tuple(obstacles)  # in world order, as at the build
        K = self.count = len(obstacles)
        self.compiled_end = sum(len(ks) for cls, ks in by_kind.items() if codes[cls] is not None)
        self.compiled_columns = np.empty((primitives.WIDTH, self.compiled_end))  # the formulas' table
        self.compiled_codes = np.empty(self.compiled_end, dtype=np.int64)
        self.world_of_slot = np.array([k for ks in by_kind.values() for k in ks], dtype=np.intp)
        self.slot_of_world = np.argsort(self.world_of_slot)
        self.in_world_order = bool((self.world_of_slot == np.arange(K)).all())
        self.position, self.velocity, self.angular_velocity = (np.empty((K, 3)) for _ in range(3))
        self.bounding_center, self._bounding_offset = np.empty((K, 3)), np.empty((K, 3))
        self.bounding_radius = np.empty(K)
        self.prune_rows = np.empty((K, 5))
        self.prune_rows[:, 3] = 1.0 - PRUNE_SLACK
        self.kinds: list[PackedKind] = []
        self._where: dict[int, tuple[int, dict, int]] = {}  # id(obstacle) → (slot, its kind's columns, row)
        self._single: dict[int, bool] = {}  # id(obstacle) → packed on its own (a kind that is not stackable)
        start = 0
        # A kind whose parameters cannot be stacked (a point cloud's points) packs each obstacle on its own.
        blocks = []
        for cls, ks in by_kind.items():
            blocks += [(cls, ks)] if cls.stackable else [(cls, [k]) for k in ks]
        for cls, ks in blocks:
            sample = obstacles[ks[0]].parameters()
            columns = {c: np.empty((len(ks),) + v.shape, dtype=v.dtype) for c, v in sample.items()}
            self.kinds.append(PackedKind(cls, start, start + len(ks), columns, not cls.stackable))
            for row, k in enumerate(ks):
                self._where[id(obstacles[k])] = (start + row, columns, row)
                self._single[id(obstacles[k])] = not cls.stackable
            start += len(ks)
        self.kind_starts = np.array([kind.start for kind in self.kinds] + [K], dtype=np.intp)
        self._point_pruning: tuple | None = None  # (m, rows, reach) of the last sparse query, until a change
        self.pending: dict[int, Obstacle] = {}
        for o in obstacles:
            self._write(o)
        self._derive_flags()

    # -- upkeep ----------------------------------------------------------------------------------------------

    def mark(self, obstacle: Obstacle) -> None:
        """Rewrite this obstacle's rows at the next :meth:`sync`."""
        self.pending[id(obstacle)] = obstacle

    def sync(self) -> None:
        """Rewrite the rows of the obstacles marked since the last sync."""
        for o in self.pending.values():
            self._write(o)
        self.pending.clear()
        self._derive_flags()

    def move(self, positions: np.ndarray, velocities: np.ndarray | None) -> None:
        """Every obstacle's position (K, 3) [m] (and velocity (K, 3) [m/s] if given), in world order, as
        ``World.set_positions`` sets them: a few vectorised writes, rotations and shapes kept."""
        slots = self.slot_of_world
        self.position[slots] = positions
        if velocities is not None:
            self.velocity[slots] = velocities
        self.bounding_center = self.position + self._bounding_offset
        self.compiled_columns[0:3] = self.position[: self.compiled_end].T
        for kind in self.kinds:
            if "position" in kind.columns:
                kind.columns["position"][:] = self.position[kind.start : kind.end]
            else:  # a kind that names its position otherwise: rewrite its rows from the obstacles
                self.pending.update((id(o), o) for o in self._obstacles_of(kind))
        self.prune_rows[:, :3] = -2.0 * self.bounding_center
        self.prune_rows[:, 4] = (1.0 - PRUNE_SLACK) * np.einsum(
            "ki,ki->k", self.bounding_center, self.bounding_center
        )
        self._point_pruning = None
        self._derive_flags()

    def _obstacles_of(self, kind: PackedKind) -> list:
        return [self._obstacles[k] for k in self.world_of_slot[kind.start : kind.end]]

    def _write(self, o: Obstacle) -> None:
        slot, columns, row = self._where[id(o)]
        state = o.snapshot()
        if slot < self.compiled_end:
            packed = o.kernel_row()
            if packed is None:
                raise WorldError(
                    f"{o!r}: kernel_row() gave None, but every {type(o).__name__} must give a compiled formula "
                    "when the first one does"
                )
            self.compiled_codes[slot], self.compiled_columns[:, slot] = packed
        params = o.parameters()
        if row == 0 and self._single[id(o)]:  # its own block: its arrays may change shape (a new cloud)
            columns.update((c, np.empty((1,) + v.shape, dtype=v.dtype)) for c, v in params.items())
        try:
            if len(params) != len(columns):
                raise KeyError("the number of parameters")
            for c, v in params.items():
                columns[c][row] = v[()] if v.dtype == object else v
        except (KeyError, ValueError, AttributeError) as exc:  # a kind of the user's, inconsistent
            shapes = {c: np.shape(v) for c, v in params.items()}
            expected = {c: col.shape[1:] for c, col in columns.items()}
            raise WorldError(
                f"{o!r}: parameters() gave {shapes}, but every {type(o).__name__} must give the names and "
                f"shapes of the first one, {expected}"
            ) from exc
        self.position[slot], self.velocity[slot] = state.position, state.velocity
        self.angular_velocity[slot] = state.angular_velocity
        bc = o.bounding_center
        self.bounding_center[slot], self.bounding_radius[slot] = bc, o.bounding_radius
        self._bounding_offset[slot] = bc - state.position
        self.prune_rows[slot, :3] = -2.0 * bc
        self.prune_rows[slot, 4] = (1.0 - PRUNE_SLACK) * float(bc @ bc)
        self._point_pruning = None

    def _derive_flags(self) -> None:
        self.spinning = bool(self.angular_velocity.any())
        self.moving = self.spinning or bool(self.velocity.any())

    # -- what the queries derive -----------------------------------------------------------------------------

    def point_pruning(self, m: float) -> tuple[np.ndarray, np.ndarray]:
        """(rows (K, 5), reach (K,)) for points within m [m] of the obstacles: rows [−2c, 1 − ε,
        (1 − ε)‖c‖² − (ρ + m)²] whose product with the columns [x, ‖x‖², 1] is ≤ 0 when ‖x − c‖ ≤ ρ + m (up to
        the slack ε, towards keeping), and reach = min(ρ + m, REACH_CAP). Kept for the next query with this m,
        until an obstacle changes."""
        cached = self._point_pruning
        if cached is None or cached[0] != m:
            reach = np.clip(self.bounding_radius + m, 0.0, REACH_CAP)
            rows = self.prune_rows.copy()
            rows[:, 4] -= reach * reach
            cached = self._point_pruning = (m, rows, reach)
        return cached[1], cached[2]

    def sphere_pruning(self, m: float) -> np.ndarray:
        """Rows (K, 7) [−2c, 1 − ε, (1 − ε)‖c‖² − (ρ + m)², −2(ρ + m), −1] whose product with the columns
        [x, ‖x‖², 1, r, r²] of spheres (centre x, radius r) is ≤ 0 exactly when ‖x − c‖ ≤ ρ + m + r (up to
        the slack ε, towards keeping)."""
        reach = np.clip(self.bounding_radius + m, 0.0, REACH_CAP)
        rows = np.empty((self.count, 7))
        rows[:, :5] = self.prune_rows
        rows[:, 4] -= reach * reach
        rows[:, 5] = -2.0 * reach
        rows[:, 6] = -1.0
        return rows
