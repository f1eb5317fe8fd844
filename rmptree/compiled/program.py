"""A tree's plan turned into the compiled kernel's tables (:mod:`rmptree.compiled.kernel`), and one call of it.

Each supported map and leaf class has a packer: the map's or leaf's parameters as the kernel reads them.
Maps' fixed parameters (an affine map's matrix, the points' offsets and masks) are packed once; an affine
offset or a distance's centre when the map's ``version`` moved; the leaves' parameters at every call (a dozen
floats each), so a gain or a target set between calls takes effect as in the Python passes.
"""

from __future__ import annotations

import math

import numpy as np

from .. import leaves as L
from .. import maps as mp
from ..maps.generic import Identity
from . import kernel as k

_NO_INTS = np.zeros(0, dtype=np.int64)
_NO_COLS = np.zeros((16, 0))
_NO_FLOATS = np.zeros(0)
_STILL = np.zeros((3, 0))
_NO_KINEMATICS = np.zeros((1, 1, 1))


class Unsupported(Exception):
    """A map or leaf (or a plan's shape) the compiled kernel does not evaluate."""


def compile_plan(tree, plan) -> CompiledPlan | None:
    """The compiled form of ``plan`` (a :class:`~rmptree.order.Plan` of ``tree``), or None when some part of
    it is not a built-in the kernel knows (the Python passes then run)."""
    try:
        return CompiledPlan(tree, plan)
    except Unsupported:
        return None


def _leaf_params(leaf, dim: int) -> list[float]:
    """The floats the kernel reads for ``leaf`` on a node of dimension ``dim`` (see the kernel's layout)."""
    t = type(leaf)
    if t is L.GoalAttractor:
        return [leaf.w_u, leaf.w_l, leaf.sigma, leaf.alpha, leaf.eta, leaf.gain, leaf.tol]
    if t is L.PostureTarget:
        w, theta = leaf.weight, math.inf if leaf.threshold is None else leaf.threshold
        return [w, w * leaf.gain, w * leaf.damping, theta, *leaf.target.tolist()]
    if t is L.ObstacleAvoidance:
        head = [leaf.soften, leaf.weight, leaf.cutoff, leaf.epsilon, leaf.gain, leaf.damping]
        return head + [leaf.brake or 0.0, leaf.lookahead, 0.0, 1.0, leaf.length_scale]
    if t is L.JointLimitAvoidance:
        ell = leaf.length_scales(dim).tolist()
        head = [leaf.soften, leaf.weight, math.inf, leaf.epsilon, leaf.gain, leaf.damping]
        return head + [0.0, 0.0, 0.0, float(len(ell)), *ell]
    if t is L.VelocityCap:
        return [leaf.weight, leaf.gain, *leaf.speeds(dim).reshape(-1).tolist()]
    if t is L.Damper:
        return [leaf.w, leaf.eta]
    if t is L.CollisionAvoidance:
        return [leaf.epsilon, leaf.alpha, leaf.eta]
    if t is L.AxisTarget:
        w = leaf.weight
        return [w, w * leaf.gain, w * leaf.damping, *leaf.target.tolist()]
    raise Unsupported(t.__name__)


_LEAF_KINDS = {
    L.GoalAttractor: k.GOAL,
    L.PostureTarget: k.POSTURE,
    L.ObstacleAvoidance: k.BARRIER,
    L.JointLimitAvoidance: k.BARRIER,
    L.VelocityCap: k.CAP,
    L.Damper: k.DAMPER,
    L.CollisionAvoidance: k.COLLISION,
    L.AxisTarget: k.AXIS_TARGET,
}
_POINT_MAPS = (mp.FramePosition, mp.LinkSpheres)


class CompiledPlan:
    """The tables of one plan and its buffers; :meth:`evaluate` runs both passes in one kernel call."""

    def __init__(self, tree, plan):
        if plan.groups:
            raise Unsupported("fused groups")
        nodes = plan.nodes
        self.n = n = tree.dim
        self.robot = None
        self.obstacles = None  # (node index, map) of the one node of obstacle pairs
        in_steps = {s.index for s in plan.steps}
        parents = {s.parent for s in plan.steps}
        steps, fixed, ints = [], [], []
        self._versioned = []  # (map, offset, last version): offsets and centres re-read after a change
        self._influences = []  # (self-distance map, offset of its influence)
        x_end, j_end, m_end = n, 0, n * n  # the root first: x at 0, its metric sum a matrix at 0
        table = {0: (0, 0, 0, k.MATRIX)}
        # Nodes of fixed dimension first, then self-distances (their capacity fixed: the candidate pairs), then
        # the one node of obstacle pairs, whose capacity (the candidates of this call) varies.
        ordered = [s for s in plan.steps if nodes[s.index].dim is not None or type(s.map) is mp.SelfDistances]
        varying = [s for s in plan.steps if s not in ordered]
        if len(varying) > 1:
            raise Unsupported("more than one node of obstacle pairs")
        for step in ordered + varying:
            i, p, m = step.index, step.parent, step.map
            pdim = nodes[p].dim
            t = type(m)
            po = len(fixed)
            io = len(ints)
            if m.reads_kinematics:
                if p != 0 or (self.robot is not None and m.robot is not self.robot):
                    raise Unsupported("robot maps below the root, or of two robots")
                self.robot = m.robot
            if t in _POINT_MAPS:
                kind, dim = k.POINTS, m.output_dim
                offsets, masks = m.table()
                fixed += offsets.reshape(-1).tolist() + masks.reshape(-1).tolist()
                ints += m.joints.tolist()
            elif t is mp.Affine or t is mp.JointLimitGaps or t is Identity:
                kind, dim = k.AFFINE, nodes[i].dim
                A = np.eye(dim) if t is Identity else m.A
                b = np.zeros(dim) if t is Identity else m.b
                fixed += A.reshape(-1).tolist() + b.tolist()
                if t is mp.Affine:
                    self._versioned.append([m, po + A.size, -1])
            elif t is mp.ObstacleDistances:
                if step.index not in (s.index for s in varying):
                    raise Unsupported("obstacles on a node of fixed dimension")
                kind, dim = k.OBSTACLES, 0
                fixed += [m.influence]
                self.obstacles = (i, m)
            elif t is mp.SelfDistances:
                offsets, masks = m.spheres.table()
                ci, cj = m.candidate_pairs
                kind, dim = k.SELF, len(ci)  # dim: the capacity; the kernel gives the pairs kept
                fixed += offsets.reshape(-1).tolist() + masks.reshape(-1).tolist() + m.rsum.tolist()
                self._influences.append((m, len(fixed)))  # re-read at every call, like the leaves
                fixed += [m.influence]
                ints += (
                    [len(m.spheres.joints), len(ci)] + m.spheres.joints.tolist() + ci.tolist() + cj.tolist()
                )
            elif t is mp.FrameAxis:
                kind, dim = k.AXIS, 3
                fixed += m.joint_axis.tolist() + m.mask.tolist()
                ints += [m.joint]
            elif t is mp.Distance:
                kind, dim = k.DISTANCE, 1
                fixed += m.center.tolist() + [m.radius]
                self._versioned.append([m, po, -1])
            else:
                raise Unsupported(t.__name__)
            form = k.MATRIX if i in parents else k.DIAGONAL
            if form == k.MATRIX and kind in (k.SELF, k.OBSTACLES):
                raise Unsupported("a node below pairs")
            if kind == k.OBSTACLES:
                table[i] = (x_end, j_end, m_end, form)  # last: its capacity varies per call
            else:
                table[i] = (x_end, j_end, m_end, form)
                x_end, j_end, m_end = (
                    x_end + dim,
                    j_end + dim * pdim,
                    m_end + (dim * dim if form == k.MATRIX else dim),
                )
            steps.append([kind, p, i, dim, pdim, po, io, int(m.is_linear)])
        if self.obstacles is not None and self.obstacles[0] in parents:
            raise Unsupported("a node below the obstacle pairs")
        self._fixed_end = len(fixed)
        self.ends = (x_end, j_end, m_end)
        leaves, self._leaves = [], []
        offset = self._fixed_end
        for _, i, leaf in plan.own_leaves:
            kind = _LEAF_KINDS.get(type(leaf))
            if kind is None or (i != 0 and i not in in_steps):
                raise Unsupported(type(leaf).__name__)
            dim = nodes[i].dim
            if dim is None and kind not in (k.BARRIER, k.DAMPER, k.COLLISION):
                raise Unsupported(f"{type(leaf).__name__} on pairs")
            size = len(_leaf_params(leaf, dim if dim is not None else 1))
            leaves.append([kind, i, offset])
            self._leaves.append((leaf, dim, offset, size))
            offset += size
        self.fp = np.zeros(offset)
        self.fp[: self._fixed_end] = fixed
        self.ip = np.array(ints, dtype=np.int64)
        self.steps = np.array(steps, dtype=np.int64).reshape(-1, 8)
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
        from ..robot import KinematicState
        from .kinematics import joint_table, robot_state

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
        """Write the current parameters into the float table; False when one changed size (re-plan)."""
        fp = self.fp
        for entry in self._versioned:
            m, offset, seen = entry
            if m.version != seen:
                values = m.b.tolist() if type(m) is mp.Affine else m.center.tolist() + [m.radius]
                fp[offset : offset + len(values)] = values
                entry[2] = m.version
        if self.obstacles is not None:
            fp[self.steps[-1, 5]] = self.obstacles[1].influence
        for m, offset in self._influences:
            fp[offset] = m.influence
        values = []
        for leaf, dim, _, size in self._leaves:
            part = _leaf_params(leaf, dim if dim is not None else 1)
            if len(part) != size:  # a target or a speed vector of another length: re-plan (Python passes)
                return False
            values += part
        fp[self._fixed_end :] = values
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
