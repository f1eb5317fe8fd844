"""A robot's tree drawn in task space: each leaf's force and metric at the frame (position, point, axis or
pose) it acts on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..results import NaturalGradient
from .columns import Block
from .errors import RecorderError
from .geometry import PALETTE, compress, ellipsoid_fields


@dataclass
class _Anchor:
    """Where one leaf of a robot's tree is drawn: its term's ``index``, the anchor node's path and ``kind``
    ("position", "point", "axis", "pose"), the nodes between the anchor and the leaf whose Jacobians pull
    the leaf back (empty when they are offsets), and for axes and poses the frame's ``robot``, its ``joint``
    and its origin's ``offset`` in that joint's frame."""

    index: int
    kind: str
    anchor: str
    chain: list
    robot: object = None
    joint: int = 0
    offset: np.ndarray | None = None
    entity: str = ""


def _anchor_kind(node) -> str | None:
    from ..maps.generic import Select
    from ..maps.kinematics import FrameAxis, FramePose, FramePosition, LinkSpheres

    m = node.map
    if isinstance(m, FramePosition):
        return "position"
    if isinstance(m, FrameAxis):
        return "axis"
    if isinstance(m, FramePose):
        return "pose"
    if (
        isinstance(m, Select)
        and node.parent is not None
        and isinstance(node.parent.map, (LinkSpheres, FramePosition))
        and m.indices.size == 3
        and m.indices[0] % 3 == 0
        and np.array_equal(m.indices, m.indices[0] + np.arange(3))
    ):
        return "point"
    return None


def _node_states(result, tree, paths=None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The nodes' (x, ẋ) by path (all, or those of ``paths``): a result keeps them (``states()``); for
    anything else the maps are evaluated again at q with q̇ = 0."""
    if hasattr(result, "states"):
        return result.states(paths)
    out = {}
    for node in tree.nodes():
        if node.parent is None:
            out[node.path] = (result.q, np.zeros_like(result.q))
        else:
            x, xd = out[node.parent.path]
            y, J, _ = node.map.evaluate(x, xd)
            out[node.path] = (y, J @ xd)
    return out


def _task_anchors(terms, tree) -> list[_Anchor]:
    """For each leaf term, the nearest node above it (or its own) that is a place in the world."""
    nodes = {node.path: node for node in tree.nodes()}
    anchors = []
    for i, term in enumerate(terms):
        node = nodes.get(term.path.rsplit("/", 1)[0])
        chain = []
        while node is not None and node.map is not None:
            kind = _anchor_kind(node)
            if kind is not None:
                if all(n.map.identity_jacobian for n in chain):
                    chain = []
                dim = 6 if kind == "pose" else 3
                if not chain and np.shape(term.metric) != (dim, dim):
                    break  # an offset chain that changes the dimension: nothing sensible to draw
                anchor = _Anchor(i, kind, node.path, chain)
                if kind in ("axis", "pose"):
                    anchor.robot = node.map.robot
                    anchor.joint, _, anchor.offset = anchor.robot.frame_on_joint(node.map.frame)
                anchors.append(anchor)
                break
            chain.insert(0, node)
            node = node.parent
    return anchors


class TaskGeometryMixin:
    """The :class:`~rmptree.record.Recorder` methods that draw a robot's tree in task space."""

    def log_task_geometry(
        self,
        result,
        tree=None,
        *,
        force_scale: float = 0.05,
        metric_scale: float = 0.015,
        axis_length: float = 0.1,
        entity: str = "tree",
    ) -> int:
        """Each leaf of a robot's tree drawn where it acts: for a leaf below a frame's position
        (:class:`~rmptree.maps.FramePosition`, or 3 coordinates Selected from a points map such as
        LinkSpheres), at that point; below a :class:`~rmptree.maps.FrameAxis`, at the axis tip
        (frame origin + ``axis_length``·axis); below a :class:`~rmptree.maps.FramePose`, its position part at
        the frame. ``tree/<leaf path>/force``: an arrow along the leaf's force seen in that space, of length
        force_scale·log(1 + ‖f‖) (m); ``tree/<leaf path>/metric``: an ellipsoid of semi-axes
        metric_scale·log(1 + λᵢ) (m) along the metric's eigenvectors.

        Maps between the frame's node and the leaf (an Affine offset, a distance) are pulled back through
        their Jacobians: Jᵀf and JᵀMJ (the curvature term J̇ẋ is left out of the picture). Leaves on the root
        or on joint-space maps have no place in the world and are not drawn here (their weights are plotted).
        ``tree`` defaults to the one given to :meth:`log_tree`. Buffered; returns the number of leaves drawn.
        """
        self._check_open()
        tree = tree if tree is not None else self._tree
        if tree is None:
            raise RecorderError("log_task_geometry needs the tree: pass it, or call log_tree(tree) first")
        terms = self._terms(result)
        block, anchors = self._task_block(terms, tree, force_scale, metric_scale, axis_length, entity)
        if not anchors:
            return 0
        states = _node_states(result, tree, self._task_plan[4])
        # A first-order result's leaves hold gradients: draw the descent direction −∇ψ.
        sign = -1.0 if isinstance(result, NaturalGradient) else 1.0
        q = result.q
        qd = result.qd if hasattr(result, "qd") else np.zeros_like(q)
        parts = []
        for a in anchors:
            term = terms[a.index]
            M, f = term.metric, term.force
            if a.chain:
                J = None
                for node in a.chain:
                    x, xd = states[node.parent.path]
                    Jc = node.map.evaluate(x, xd)[1]
                    J = Jc if J is None else Jc @ J
                M, f = J.T @ M @ J, J.T @ f
            if a.kind == "pose":
                M, f = M[:3, :3], f[:3]
            parts += (states[a.anchor][0][:3], f if sign > 0 else -f, M.ravel())
        # One row (a copy) of every anchor's value, force and metric; and the kinematic state of each robot
        # with a frame axis or pose anchor (made afresh per (q, q̇)), from which frame origins are computed
        # when sent.
        robots = self._task_plan[3]
        self._append(block, [(np.concatenate(parts), [robot.state(q, qd) for robot in robots])])
        return len(anchors)

    def _task_block(self, terms, tree, force_scale, metric_scale, axis_length, entity):
        paths = self._paths
        key = (paths, id(tree), force_scale, metric_scale, axis_length, entity)
        if self._task_plan is not None and self._task_plan[0] == key:
            return self._task_plan[1], self._task_plan[2]
        anchors = _task_anchors(terms, tree)
        robots = list({id(a.robot): a.robot for a in anchors if a.robot is not None}.values())
        rr, rec = self._rr, self.rec
        for a in anchors:
            base = "/".join([entity, *terms[a.index].path.split("/")])
            color = PALETTE[a.index % len(PALETTE)]
            self._style(f"{base}/force", rr.Arrows3D.from_fields(colors=[color], radii=0.006))
            self._style(f"{base}/metric", rr.Ellipsoids3D.from_fields(colors=[color], line_radii=0.0015))
            a.entity = base

        def send(_, indexes, items):
            frames = len(items)
            A = np.stack([row for row, _ in items]).reshape(frames, len(anchors), 15)  # value, force, metric
            origins, f = A[:, :, :3].copy(), A[:, :, 3:6]
            for i, a in enumerate(anchors):
                if a.robot is not None:  # the frame's origin from the kept states (+ the axis, for an axis)
                    r = robots.index(a.robot)
                    R = np.stack([states[r].R[a.joint] for _, states in items])
                    p = np.stack([states[r].p[a.joint] for _, states in items])
                    frame = p + R @ a.offset
                    origins[:, i] = frame + axis_length * origins[:, i] if a.kind == "axis" else frame
            norm = np.linalg.norm(f, axis=2, keepdims=True)
            vectors = np.where(
                norm > 0, f * (force_scale * compress(norm) / np.where(norm > 0, norm, 1.0)), 0.0
            )
            half, quats = ellipsoid_fields(A[:, :, 6:], metric_scale)  # all anchors and frames at once
            half, quats = half.reshape(frames, -1, 3), quats.reshape(frames, -1, 4)
            for i, a in enumerate(anchors):
                columns = rr.Arrows3D.columns(origins=origins[:, i], vectors=vectors[:, i])
                rec.send_columns(f"{a.entity}/force", indexes=indexes, columns=columns)
                columns = rr.Ellipsoids3D.columns(
                    centers=origins[:, i], half_sizes=half[:, i], quaternions=quats[:, i]
                )
                rec.send_columns(f"{a.entity}/metric", indexes=indexes, columns=columns)

        block = self._blocks[("task", *key)] = Block([0], send)
        needed = {a.anchor for a in anchors} | {node.parent.path for a in anchors for node in a.chain}
        self._task_plan = (key, block, anchors, robots, needed)
        return block, anchors
