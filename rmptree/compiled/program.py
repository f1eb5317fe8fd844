"""A tree's plan turned into the compiled kernel's tables (:mod:`rmptree.compiled.kernel`), and one call of it.

Every map and leaf class whose formula is a compiled kernel declares it (its ``compiled``, a
:class:`~rmptree.layout.Compiled`); the plan packs each term's parameters by that declaration. Maps'
parameters (an affine map's matrix, the points' anchors and masks) are packed once, and again when the map's
``version`` moved (an affine offset, a distance's centre, an influence set between calls); the leaves' at
every call (a dozen floats each), so a gain or a target set between calls takes effect as in the Python
passes. A tree with a part the kernel does not evaluate gets a :class:`NotCompiled` naming each such part and
why.
"""

from __future__ import annotations

import numpy as np

from ..layout import MapKind, Packed, flat, python_reason
from ..maps.base import VERSION
from . import kernel as k
from .kernel import DIAGONAL, MATRIX

_NO_INTS = np.zeros(0, dtype=np.int64)
_NO_COLS = np.zeros((16, 0))
_NO_FLOATS = np.zeros(0)
_STILL = np.zeros((3, 0))
_NO_KINEMATICS = np.zeros((1, 1, 1))


class NotCompiled:
    """Why a tree takes the Python passes: ``reasons``, (path, part, why) of each node's map or leaf that
    keeps it off the compiled plan (``part`` the node or the leaf, or the fused group). False as a truth
    value, like a missing plan; printed, it lists the reasons."""

    def __init__(self, reasons: list[tuple[str, object, str]]):
        self.reasons = tuple(reasons)

    def __bool__(self) -> bool:
        return False

    def __str__(self) -> str:
        lines = [f"{path}: {why}" for path, _, why in self.reasons]
        return "the Python passes, not the compiled plan:\n  " + "\n  ".join(lines)

    def __repr__(self) -> str:
        return f"NotCompiled({'; '.join(f'{path}: {why}' for path, _, why in self.reasons)})"


def compile_plan(tree, plan) -> CompiledPlan | NotCompiled:
    """The compiled form of ``plan`` (a :class:`~rmptree.order.Plan` of ``tree``), or a :class:`NotCompiled`
    naming the parts the kernel does not evaluate (the Python passes then run)."""
    reasons = python_parts(plan)
    return NotCompiled(reasons) if reasons else CompiledPlan(tree, plan)


def python_parts(plan) -> list[tuple[str, object, str]]:
    """(path, node or leaf, why) of every part of ``plan`` that keeps it off the compiled plan."""
    nodes, paths, out = plan.nodes, plan.paths, []

    def note(i: int, why: str) -> None:
        out.append((paths[id(nodes[i])], nodes[i], why))

    for p, group in plan.groups:  # the tree's choice, not a part: print(tree) leaves it unmarked
        kind = type(group.members[0].map).__name__
        why = f"{len(group.members)} alike {kind} children fused into one batch (fuse=True), not compiled"
        out.append((paths[id(nodes[p])], group, why))
    robot, pairs = None, []
    for step in plan.steps:
        m, i = step.map, step.index
        why = python_reason(m)
        if why is not None:
            note(i, why)
            continue
        kind = type(m).compiled.layout.kind
        if m.reads_kinematics:
            if step.parent != 0:
                note(
                    i, "a robot map below the root (the compiled plan reads the kinematics at the root only)"
                )
            elif robot is not None and m.robot is not robot:
                note(i, f"a map of a second robot, {m.robot.name} (the compiled plan takes one)")
            robot = robot or m.robot
        if kind == MapKind.OBSTACLES:
            pairs.append(i)
            if len(pairs) > 1:
                note(i, "a second node of obstacle pairs (the compiled plan takes one)")
    for pos, i, leaf in plan.own_leaves:
        why = python_reason(leaf)
        if why is None and i in plan.varying and not type(leaf).compiled.layout.elementwise:
            why = f"{type(leaf).__name__} is not elementwise, and its node's dimension varies (pairs)"
        if why is not None:
            out.append((plan.leaf_paths[pos], leaf, why))
    return out


def _label(obj, path: str) -> str:
    return f"{type(obj).__name__} at {path}"


def _directory(packed: Packed, ints: list, values_at: int, constants_at: int) -> int:
    """Append a term's directory (each parameter's start and end, in its layout's order) and its ints to
    ``ints``, its values being at ``values_at`` in the float table and its constants at ``constants_at``;
    returns the directory's offset in ``ip``."""
    at = len(ints)
    base = {"values": values_at, "constants": constants_at, "ints": at + 2 * len(packed.names)}
    for name in packed.names:
        table, start, end = packed.spans[name]
        ints += [base[table] + start, base[table] + end]
    ints += packed.ints
    return at


class CompiledPlan:
    """The tables of one plan and its buffers; :meth:`evaluate` runs both passes in one kernel call."""

    def __init__(self, tree, plan):
        nodes = plan.nodes
        self.n = n = tree.dim
        self.robot = None
        self.obstacles = None  # (node index, map) of the one node of obstacle pairs
        parents = {s.parent for s in plan.steps}
        steps, fixed, ints = [], [], []
        self._maps = []  # [map, offset of its read values in fp, count, last version]: re-read after a change
        x_end, j_end, m_end = n, 0, n * n  # the root first: x at 0, its metric sum a matrix at 0
        table = {0: (0, 0, 0, MATRIX)}
        # Nodes of fixed dimension (and capacity: a robot's own sphere pairs) first, then the one node of
        # obstacle pairs, whose capacity (the candidates of this call) varies.
        kinds = {s.index: type(s.map).compiled.layout.kind for s in plan.steps}
        varying = [s for s in plan.steps if kinds[s.index] == MapKind.OBSTACLES]
        ordered = [s for s in plan.steps if s not in varying]
        for step in ordered + varying:
            i, p, m = step.index, step.parent, step.map
            kind = kinds[i]
            if m.reads_kinematics:
                self.robot = m.robot
            packed = Packed(type(m).compiled, m, nodes[i].dim, _label(m, plan.paths[id(nodes[i])]))
            at = _directory(packed, ints, len(fixed), len(fixed) + len(packed.values))
            self._maps.append([m, len(fixed), len(packed.values), m.version])
            fixed += packed.values + packed.constants
            if kind == MapKind.OBSTACLES:
                self.obstacles = (i, m)
                dim = 0  # its capacity varies: its rows come last
            elif kind == MapKind.SELF:
                dim = packed.size("rsum")  # the candidates (the kernel keeps those within reach)
            else:
                dim = nodes[i].dim
            pdim = nodes[p].dim
            form = MATRIX if i in parents else DIAGONAL
            table[i] = (x_end, j_end, m_end, form)
            x_end, j_end = x_end + dim, j_end + dim * pdim
            m_end += dim * dim if form == MATRIX else dim
            steps.append([kind, p, i, dim, pdim, at, int(m.is_linear)])
        self._map_list = [s.map for s in plan.steps]
        self._versions = sum(map(VERSION, self._map_list))
        self.ends = (x_end, j_end, m_end)
        # The leaves: their constants with the maps' parameters, the values they read after them (at every call).
        packs = [
            (i, leaf, Packed(type(leaf).compiled, leaf, nodes[i].dim, _label(leaf, plan.leaf_paths[pos])))
            for pos, i, leaf in plan.own_leaves
        ]
        constants = []
        for _, _, packed in packs:
            constants.append(len(fixed))
            fixed += packed.constants
        self._fixed_end = offset = len(fixed)
        leaves, self._leaves = [], []
        for (i, leaf, packed), at_constants in zip(packs, constants):
            at = _directory(packed, ints, offset, at_constants)
            term = type(leaf).compiled
            offset += len(packed.values)
            leaves.append([term.layout.kind, i, at])
            self._leaves.append((leaf, term.read, term.vectors, offset - self._fixed_end))
        self._packs = [(leaf, nodes[i].dim, packed.label) for i, leaf, packed in packs]
        self.fp = np.zeros(offset)
        self.fp[: self._fixed_end] = fixed
        self.ip = np.array(ints, dtype=np.int64)
        self.steps = np.array(steps, dtype=np.int64).reshape(-1, 7)
        self.leaves = np.array(leaves, dtype=np.int64).reshape(-1, 3)
        self.nodes = np.zeros((len(nodes), 4), dtype=np.int64)
        for i, row in table.items():
            self.nodes[i] = row
        self.dims = np.zeros(len(nodes), dtype=np.int64)
        self._capacity = -1
        self._grow(0)

    def _state(self, q: np.ndarray, qd: np.ndarray):
        """The robot's kinematic state at (q, q̇): from the compiled kinematics (``rmptree.compiled.kinematics``,
        pinocchio's to 1e-14) into buffers kept by this plan, or ``Robot.kinematics`` for a robot of other
        joints."""
        from ..joints import joint_table
        from ..robot import KinematicState
        from .kinematics import robot_state

        frames = self.joint_frames(joint_table)
        if frames is None:
            return self.robot.kinematics(q, qd)
        if not hasattr(self, "_kin"):
            nj, dof = self.robot.model.njoints, self.robot.dof
            self._kin = tuple(
                np.empty(shape)
                for shape in ((nj, 4, 4), (6, dof), (6, dof), (nj, 12), (nj, 6, 4), (4, 3, dof))
            )
        T, J, dJ, sums, BcV, K = self._kin
        robot_state(q, qd, frames, self.robot.support, T, J, dJ, sums, BcV, K)
        return KinematicState(T, sums, BcV, K.reshape(4, -1))

    def joint_frames(self, make):
        """The robot's joint table for the batch kernel (``make(robot)``, kept), or None."""
        if not hasattr(self, "_frames"):
            self._frames = make(self.robot)
        return self._frames

    def _grow(self, capacity: int) -> None:
        """Buffers for ``capacity`` candidate pairs on the obstacle node (its rows come last)."""
        if capacity <= self._capacity:
            return
        x_end, j_end, m_end = self.ends
        dof = self.robot.dof if self.robot is not None else 0
        self.xs, self.xds, self.As = (
            np.empty(x_end + capacity),
            np.empty(x_end + capacity),
            np.empty(x_end + capacity),
        )
        self.acc_f = np.empty(x_end + capacity)
        self.Js, self.acc_M = np.empty(j_end + capacity * dof), np.empty(m_end + capacity)
        self.keep = np.empty(capacity, dtype=np.int64)
        self._capacity = capacity

    def pack(self) -> bool:
        """Write the current parameters into the float table: the maps' after a change of their ``version``,
        the leaves' always; False when one changed size (the Python passes run)."""
        fp = self.fp
        versions = sum(map(VERSION, self._map_list))
        if versions != self._versions:
            for entry in self._maps:
                m, offset, count, seen = entry
                if m.version != seen:
                    values = type(m).compiled.values(m)
                    if len(values) != count:
                        return False
                    fp[offset : offset + count] = values
                    entry[3] = m.version
            self._versions = versions
        values = []
        for leaf, read, vectors, end in self._leaves:
            if not vectors:
                values += read(leaf)
                continue
            got = read(leaf)
            values += got[:-vectors]
            for v in got[-vectors:]:  # the common kinds first: a vector, a number
                if type(v) is np.ndarray:
                    values += v.tolist() if v.ndim == 1 else v.ravel().tolist()
                elif type(v) is float:
                    values.append(v)
                else:
                    values += flat(v)
            if len(values) != end:  # a target or a speed vector of another length
                return False
        try:
            fp[self._fixed_end :] = values
        except (TypeError, ValueError):  # a parameter set to what is not a number: name it
            for leaf, dim, label in self._packs:
                Packed(type(leaf).compiled, leaf, dim, label)
            raise
        return True

    def evaluate(self, q: np.ndarray, qd: np.ndarray):
        """(M (n, n), f (n,), λ) at (q, q̇), or None when this call needs the Python passes (obstacles of
        other kinds near the arm, a parameter whose size changed)."""
        if not self.pack():
            return None
        robot = self.robot
        if robot is not None:
            st = self._state(q, qd)
            T, K3, BcV = st.T, st.K.reshape(4, 3, robot.dof), st.BcV
        else:
            T = K3 = BcV = _NO_KINEMATICS
        Jc = Y = _NO_KINEMATICS
        cand, cols, codes, radii, vo, pairs = _NO_INTS, _NO_COLS, _NO_INTS, _NO_FLOATS, _STILL, None
        if self.obstacles is not None:
            node, omap = self.obstacles
            Jc, Y = omap.spheres.columns(st)
            query = omap.pair_query
            packing = query.world.packed()
            runs = query.candidates(packing, Y[0]) if packing.count and Y.shape[2] else []
            if any(r.codes is None for r in runs):
                return None  # meshes or kinds of the user's within reach: their own pair terms, in Python
            if len(runs) == 1:
                run = runs[0]
                cand, cols, codes, radii, pairs = run.spheres, run.params, run.codes, run.radii, run.pairs
            elif runs:  # rounded boxes, cylinders and planes within reach: one candidate list
                cand, codes, radii = (
                    np.concatenate([getattr(r, f) for r in runs]) for f in ("spheres", "codes", "radii")
                )
                cols, pairs = np.hstack([r.params for r in runs]), np.hstack([r.pairs for r in runs])
            if runs and packing.moving:
                vo = np.hstack([query.obstacle_velocities(packing, r, Y) for r in runs])
            self._grow(len(cand))
        dims = self.dims
        floor = k.evaluate(
            self.steps,
            self.leaves,
            self.nodes,
            self.fp,
            self.ip,
            q,
            qd,
            T,
            K3,
            BcV,
            Jc,
            Y,
            cand,
            cols,
            codes,
            radii,
            vo,
            self.keep,
            dims,
            self.xs,
            self.xds,
            self.As,
            self.Js,
            self.acc_M,
            self.acc_f,
        )
        if self.obstacles is not None:
            kept = dims[node]
            if pairs is None:
                omap.pairs = (_NO_INTS, _NO_INTS)
            elif kept == len(cand):
                omap.pairs = (pairs[0], pairs[1])
            else:
                found = pairs.take(self.keep[:kept], axis=1)
                omap.pairs = (found[0], found[1])
        n = self.n
        return self.acc_M[: n * n].reshape(n, n).copy(), self.acc_f[:n].copy(), floor
