"""Recording a robot's world: the obstacles drawn as shapes (moving ones followed step by step, added and removed
ones appearing and disappearing), the robot's collision spheres coloured by their clearance, and the pushing
forces of :class:`~rmptree.maps.ObstacleDistances` nodes as arrows at the spheres they push.

Entity layout: ``world/<obstacle name>`` each obstacle, its shape in its own frame and its pose as a
``Transform3D``; ``world/robot/spheres`` (the robot's collision spheres, see :meth:`RobotMixin.log_robot`) take
per-step colours; ``tree/<leaf path>/force`` the arrows of each leaf on an ObstacleDistances node, coloured as
the leaf's weight series (``tree/<leaf path>/weight``, logged by :meth:`Recorder.log_step`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..world.solid import solid_of, unsupported
from .columns import Block, time_indexes
from .errors import RecorderError
from .geometry import PALETTE, quaternion_xyzw, quaternions_xyzw

CLEARANCE_SCALE = 0.15  # [m] sphere clearance drawn green from here on (red at contact, orange halfway)
_RED, _ORANGE, _GREEN = np.array([[220, 40, 40], [255, 150, 20], [50, 185, 70]], dtype=float)
_STILL_COLOR = (130, 150, 180)  # obstacles without a trajectory
_MOVING_COLOR = (180, 120, 215)  # obstacles with one
# A frame without arrows: origins (0, 3), lengths (0,), obstacle slots (0,), obstacles [].
_NO_ARROWS = (np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=np.intp), [])
_PLANE_THICKNESS = 0.004  # [m] the slab drawn behind a plane (the solid side)


def clearance_colors(clearance, scale: float = CLEARANCE_SCALE) -> np.ndarray:
    """RGBA colours (N, 4) uint8 of clearances (N,) [m]: red at ≤ 0 (touching or inside), orange at scale/2,
    green at ≥ ``scale``, linear in between."""
    t = np.clip(np.asarray(clearance, dtype=float) / scale, 0.0, 1.0)[:, None]
    low = _RED + (2.0 * t) * (_ORANGE - _RED)
    high = _ORANGE + (2.0 * t - 1.0) * (_GREEN - _ORANGE)
    rgb = np.where(t < 0.5, low, high)
    out = np.full((len(t), 4), 255, dtype=np.uint8)
    out[:, :3] = np.rint(rgb)
    return out


def _packed(rgba: np.ndarray) -> np.ndarray:
    """RGBA uint8 (N, 4) as rerun's packed 0xRRGGBBAA uint32 (N,): a cheaper column than N arrays of 4."""
    c = rgba.astype(np.uint32)
    return (c[:, 0] << 24) | (c[:, 1] << 16) | (c[:, 2] << 8) | c[:, 3]


def _shape_archetype(rr, obstacle, s, color, label: str, plane_size: float):
    """The obstacle's solid ``s`` (``Obstacle.solid()``) in its own frame, the frame that ``position`` and
    ``rotation`` place; a mesh is drawn as its triangles (its convex hull, for a mesh that is not
    watertight)."""
    solid = dict(colors=[color], fill_mode="solid", labels=[label])
    if s.type == "sphere":
        return [rr.Ellipsoids3D(half_sizes=[[s.size[0]] * 3], **solid)]
    if s.type == "box":
        return [rr.Boxes3D(half_sizes=[np.asarray(s.size) / 2.0], **solid)]
    if s.type == "capsule":
        radius, length = s.size  # along its own z, from −L to L
        return [
            rr.Capsules3D(lengths=[length], radii=[radius], translations=[[0.0, 0.0, -length / 2.0]], **solid)
        ]
    if s.type == "cylinder":
        return [rr.Cylinders3D(lengths=[s.size[1]], radii=[s.size[0]], **solid)]
    if s.type == "plane":  # a square slab on the solid side (its own z is the normal)
        h = _PLANE_THICKNESS / 2.0
        return [
            rr.Boxes3D(
                half_sizes=[[plane_size / 2.0, plane_size / 2.0, h]], centers=[[0.0, 0.0, -h]], **solid
            )
        ]
    if s.type != "mesh":
        raise unsupported(obstacle, s, "log_world", RecorderError)
    mesh = s.mesh
    centre = mesh.bounds.mean(axis=0)
    return [
        rr.Mesh3D(
            vertex_positions=mesh.vertices,
            triangle_indices=mesh.faces,
            vertex_normals=mesh.vertex_normals,
            albedo_factor=color,
        ),
        rr.Points3D([centre], radii=0.002, colors=[color], labels=[label]),  # Mesh3D has no label
    ]


class _PoseBlock(Block):
    """Per recorded frame, the (entity, p, R) of each obstacle that moved since the frame before; sent per
    entity, over the frames where it moved, as Transform3D columns (quaternions batched when sent)."""

    __slots__ = ()

    def flush(self, rr) -> None:
        if not self.rows:
            return
        per: dict[str, tuple[list, list, list]] = {}
        for k, (moved,) in enumerate(self.rows):
            for entity, p, R in moved:
                e = per.setdefault(entity, ([], [], []))
                e[0].append(k), e[1].append(p), e[2].append(R)
        steps, times = np.asarray(self.steps, dtype=np.int64), np.asarray(self.times)
        for entity, (ks, P, R) in per.items():
            indexes = time_indexes(rr, steps[ks], times[ks])
            self.send(entity, indexes, (np.array(P), np.array(R)))
        self.steps, self.times, self.rows = [], [], []


@dataclass
class _WorldView:
    """What a recorder keeps about a world it draws: where, and per obstacle drawn (by id) its entity and the
    snapshot last drawn (a new snapshot is a change: a new pose or a new shape, told apart by identity)."""

    world: object
    path: str
    alpha: int
    plane_size: float
    block: _PoseBlock
    members: tuple = ()
    drawn: dict = field(default_factory=dict)  # id(obstacle) → [entity, ObstacleSnapshot]


class WorldMixin:
    """The :class:`~rmptree.record.Recorder` methods that draw a world of obstacles, the robot's clearance to it
    and the avoidance forces."""

    # --- obstacles ----------------------------------------------------------------------------------------
    def log_world(self, world, path: str = "world", *, alpha: float = 0.4, plane_size: float = 2.0) -> None:
        """Draw every obstacle of ``world`` at ``<path>/<name>``, its name as label, as its solid
        (``Obstacle.solid()``): a sphere as an ellipsoid, a box as a box, a capsule as a capsule, a cylinder as
        a cylinder, a plane as a square slab of ``plane_size`` m on its solid side (half as opaque), a mesh as
        its triangles; translucent (``alpha``
        0-1), obstacles with a trajectory in violet, the others in grey-blue. Each shape is in the obstacle's
        frame, placed by a ``Transform3D`` on the same entity.

        Then call :meth:`log_world_state` at every recorded step: it logs the poses of the obstacles that moved,
        draws the ones added and clears the ones removed. Drawn at the current step (step 0 if no time was set),
        not as static data: rerun cannot clear static data, so a removed obstacle would stay on screen.
        An obstacle whose entity would be a drawn robot's (named "robot") is drawn at ``<path>/obstacle_<name>``.
        """
        self._check_open()
        if not (0.0 <= alpha <= 1.0):
            raise RecorderError(f"log_world: alpha must be in [0, 1], got {alpha!r}")
        path = path.strip("/")
        view = self._worlds.get(path)
        if view is not None and view.world is world:
            return
        if self.step is None:
            self.set_time(0, 0.0)
        if view is not None:  # another world drawn here before: send its poses, clear its obstacles
            self._blocks.pop(("world", path)).flush(self._rr)
            for entity, *_ in view.drawn.values():
                self.rec.log(entity, self._rr.Clear(recursive=True))
        rec = self.rec

        def send(entity, indexes, poses):
            P, R = poses
            columns = self._rr.Transform3D.columns(translation=P, quaternion=quaternions_xyzw(R))
            rec.send_columns(entity, indexes=indexes, columns=columns)

        block = _PoseBlock([0], send)
        view = self._worlds[path] = _WorldView(world, path, round(255 * alpha), float(plane_size), block)
        self._blocks[("world", path)] = block
        self._sync_members(view, world.obstacles)

    def _world_view(self, world, path: str | None) -> _WorldView:
        if path is not None:
            view = self._worlds.get(path.strip("/"))
        elif world is None:
            view = next(iter(self._worlds.values())) if len(self._worlds) == 1 else None
        else:
            view = next((v for v in self._worlds.values() if v.world is world), None)
        if view is None or (world is not None and view.world is not world):
            raise RecorderError(f"call log_world(world) first (drawn worlds: {list(self._worlds) or 'none'})")
        return view

    def _obstacle_entity(self, view: _WorldView, name: str) -> str:
        entity = f"{view.path}/{self._rr.escape_entity_path_part(name)}"
        if any(p == entity or p.startswith(entity + "/") for p in self._robots):
            entity = f"{view.path}/{self._rr.escape_entity_path_part('obstacle_' + name)}"
        return entity

    def _draw_obstacle(self, view: _WorldView, obstacle) -> None:
        rr = self._rr
        entity = self._obstacle_entity(view, obstacle.name)
        self._draw_shape(view, obstacle, entity)
        snap = obstacle.snapshot()
        self.rec.log(
            entity, rr.Transform3D(translation=snap.position, quaternion=quaternion_xyzw(snap.rotation))
        )
        view.drawn[id(obstacle)] = [entity, snap]

    def _draw_shape(self, view: _WorldView, obstacle, entity: str) -> None:
        s = solid_of(obstacle, "log_world", RecorderError)
        alpha = view.alpha // 2 if s.type == "plane" else view.alpha  # a floor should not hide the rest
        color = (*(_MOVING_COLOR if obstacle.trajectory is not None else _STILL_COLOR), alpha)
        for archetype in _shape_archetype(self._rr, obstacle, s, color, obstacle.name, view.plane_size):
            self.rec.log(entity, archetype)

    def _sync_members(self, view: _WorldView, members: tuple) -> None:
        present = {id(o) for o in members}
        for key in [k for k in view.drawn if k not in present]:
            self.rec.log(view.drawn.pop(key)[0], self._rr.Clear(recursive=True))
        for obstacle in members:
            if id(obstacle) not in view.drawn:
                self._draw_obstacle(view, obstacle)
        view.members = members

    def log_world_state(self, world=None, *, path: str | None = None) -> int:
        """The world at the current step: the pose (``Transform3D`` on ``<path>/<name>``) of each obstacle that
        moved since the last call (a trajectory's ``world.update(t)``, a setter, ``set_positions``), the shape of
        each obstacle whose size changed, new obstacles drawn and removed ones cleared (``rr.Clear``).
        ``world`` defaults to the one drawn by :meth:`log_world`. Poses are buffered and sent as columns (a
        change of membership or shape costs a log call per obstacle concerned).
        Returns the number of obstacles that moved.
        """
        self._check_open()
        view = self._world_view(world, path)
        world = view.world
        members = world.obstacles
        if members != view.members:
            self._sync_members(view, members)
        drawn = view.drawn
        moved = []
        for obstacle in members:
            d = drawn[id(obstacle)]
            snap = obstacle.snapshot()
            last = d[1]
            if snap is last:  # the same object until the obstacle changes
                continue
            d[1] = snap
            p, R = snap.position, snap.rotation  # replaced, never written into, when the obstacle moves
            if p is not last.position or R is not last.rotation:
                moved.append((d[0], p, R))
            if snap.shape is not last.shape:  # the same object until a shape parameter changes
                self._draw_shape(view, obstacle, d[0])  # the new shape, from this step on
        if moved:
            self._append(view.block, [moved])
        return len(moved)

    # --- the ObstacleDistances nodes ----------------------------------------------------------------------
    def _obstacle_nodes(self, terms, tree) -> list[tuple]:
        """The tree's ObstacleDistances nodes with leaves, each as (node, the term indexes of its leaves),
        kept per (leaf paths, tree)."""
        from ..maps.obstacles import ObstacleDistances

        key = (self._paths, id(tree))
        cached = self._obstacle_plan
        if cached is not None and cached[0] == key:
            return cached[1]
        index: dict[str, list[int]] = {}
        for i, term in enumerate(terms):
            index.setdefault(term.path.rpartition("/")[0], []).append(i)
        nodes = [
            (n, index[n.path])
            for n in tree.nodes()
            if isinstance(n.map, ObstacleDistances) and n.path in index
        ]
        self._obstacle_plan = (key, nodes)
        return nodes

    @staticmethod
    def _pairs(node, terms, indexes) -> tuple | None:
        """(spheres (K,), obstacles (K,), distances (K,)) of a node's active pairs, from the node's last
        evaluation, or None when that evaluation is not the one of these terms (another number of pairs)."""
        i, o = node.map.pairs
        d = terms[indexes[0]].x
        return (i, o, d) if d.shape == i.shape else None

    # --- the robot's clearance ----------------------------------------------------------------------------
    def log_clearance(
        self,
        robot,
        q,
        qd=None,
        *,
        world=None,
        result=None,
        scale: float = CLEARANCE_SCALE,
        path: str | None = None,
    ) -> np.ndarray:
        """Colour the robot's collision spheres (``<robot path>/spheres``) by their clearance at q: each
        sphere's smallest surface distance to the world, min over obstacles of sd(c) − r (m), red at ≤ 0
        (touching or inside), orange at ``scale``/2, green from ``scale`` on (:func:`clearance_colors`).

        With the step's ``result``, the distances come from the tree when it has an ObstacleDistances node
        over this robot's spheres and world with ``influence`` ≥ ``scale`` (the pairs it kept are all the
        pairs nearer than that): no second world query. Otherwise the world is asked
        (``world.signed_distance(centres, max_distance=scale + largest radius)``).

        The robot must be drawn with ``log_robot(robot, sphere_color=None)`` (:meth:`world_logger` does so): a
        fixed sphere colour is static data, which per-step colours cannot override. ``world`` defaults to the
        one drawn by :meth:`log_world`. Buffered; returns the clearances (N,) (``scale`` for spheres farther).
        """
        self._check_open()
        view = self._view(robot, path)
        if view.spheres is None:
            return np.zeros(0)
        world = self._world_view(world, None).world if world is None else world
        if self.step is None:
            self.set_time(0, 0.0)
        j, offsets, radii = view.spheres
        clearance = np.full(len(radii), float(scale))
        pairs = self._tree_pairs(result, robot, view, world, scale) if result is not None else None
        if pairs is not None:
            i, _, d = pairs
        else:
            q = np.asarray(q, dtype=float)
            state = robot.state(q, np.zeros_like(q) if qd is None else np.asarray(qd, dtype=float))
            centres = state.p[j] + np.einsum("nij,nj->ni", state.R[j], offsets)
            near = world.signed_distance(centres, max_distance=scale + float(radii.max()))
            i, d = near.point, near.distance - radii[near.point]
        np.minimum.at(clearance, i, d)
        block = self._blocks.get(("clearance", view.path))
        if block is None:
            if view.spheres_colored:
                warnings.warn(
                    f"log_clearance: the spheres of {view.path} were drawn with a fixed colour, which hides the "
                    "clearance colours; draw the robot with log_robot(robot, sphere_color=None)",
                    stacklevel=2,
                )
            block = self._blocks[("clearance", view.path)] = Block([0], self._clearance_send(view, scale))
        self._append(block, [clearance])
        return clearance

    def _tree_pairs(self, result, robot, view, world, scale: float) -> tuple | None:
        """The active pairs of an ObstacleDistances node of the tree that covers this robot's spheres in this
        world out to at least ``scale``, for this result; None without one."""
        tree = self._tree
        if tree is None:
            return None
        terms = self._terms(result)
        nodes = self._obstacle_nodes(terms, tree)
        key = (self._obstacle_plan[0], view.path, id(world), scale)
        covering = self._covering.get(key)
        if covering is None:
            _, offsets, radii = view.spheres
            covering = self._covering[key] = [
                (node, indexes)
                for node, indexes in nodes
                if node.map.world is world
                and node.map.robot is robot
                and node.map.influence >= scale
                and node.map.radii.shape == radii.shape
                and np.array_equal(node.map.radii, radii)
                and np.allclose(node.map.spheres.offsets[:, :, 0], offsets)
            ]
        for node, indexes in covering:
            pairs = self._pairs(node, terms, indexes)
            if pairs is not None:
                return pairs
        return None

    def _clearance_send(self, view, scale: float) -> Callable:
        rr, rec, entity = self._rr, self.rec, f"{view.path}/spheres"

        def send(_, indexes, items):
            C = np.stack(items)  # (frames, N)
            colors = _packed(clearance_colors(C.ravel(), scale))
            columns = rr.Ellipsoids3D.columns(colors=colors).partition(lengths=[C.shape[1]] * len(C))
            rec.send_columns(entity, indexes=indexes, columns=columns)

        return send

    # --- avoidance forces ---------------------------------------------------------------------------------
    def log_avoidance(
        self,
        result,
        tree=None,
        *,
        force_scale: float = 0.02,
        threshold: float = 1e-3,
        entity: str = "tree",
    ) -> int:
        """The pushing forces of each :class:`~rmptree.maps.ObstacleDistances` node of the tree: for each leaf
        on such a node, at ``tree/<leaf path>/force``, one arrow per active (sphere, obstacle) pair whose leaf
        force on the distance pushes (f > ``threshold``), from the sphere's centre along the obstacle's outward
        normal there, of length force_scale·log(1 + f) (m; forces span decades, as for the task-space arrows).
        Frames without a pushing pair have no arrows. Colours are the leaves' (as their weight series).

        The pairs are the node's ``pairs`` (its last evaluation: the one that made ``result`` when called from
        a rollout's ``on_step``); a node whose pairs do not match the result's forces is skipped. The normals
        are evaluated when the rows are sent, batched over the frames, on the obstacles as they were at the step.
        ``tree`` defaults to the one given to :meth:`log_tree`. Buffered; returns the number of arrows drawn.
        """
        from ..results import NaturalGradient

        self._check_open()
        tree = tree if tree is not None else self._tree
        if tree is None:
            raise RecorderError("log_avoidance needs the tree: pass it, or call log_tree(tree) first")
        terms = self._terms(result)
        nodes = self._obstacle_nodes(terms, tree)
        if not nodes:
            return 0
        block = self._avoidance_block(terms, nodes, force_scale, entity)
        sign = -1.0 if isinstance(result, NaturalGradient) else 1.0  # a first-order result holds gradients
        parts, count = [], 0
        for node, indexes in nodes:
            pairs = self._pairs(node, terms, indexes)
            forces = [terms[t].force if sign > 0 else -terms[t].force for t in indexes]
            push = [f > threshold for f in forces]
            pushing = push[0] if len(push) == 1 else np.logical_or.reduce(push)
            if pairs is None or not pushing.any():
                parts += [_NO_ARROWS] * len(indexes)
                continue
            i, o, _ = pairs
            sel = np.flatnonzero(pushing)
            m = node.map
            if node.parent is tree.root:
                x, xd = result.q, getattr(result, "qd", None)
            else:
                x, xd = result.states()[node.parent.path]
            state = m.robot.state(x, np.zeros_like(x) if xd is None else xd)
            centres = m.spheres.points(state)[i[sel]]
            # The obstacles as they are now (their shape arrays, never written into): the normals at the
            # centres are evaluated when the rows are sent, batched over the frames by kind of obstacle.
            on = o[sel]
            present = np.bincount(on) > 0  # which obstacles push (np.unique is 10x slower on a few ints)
            slots = (np.cumsum(present) - 1)[on]
            snaps = [(type(ob), ob.parameters()) for ob in (m.world[int(k)] for k in np.flatnonzero(present))]
            for f, p in zip(forces, push):
                keep = p[sel]
                length = force_scale * np.log1p(f[sel][keep])
                parts.append((centres[keep], length, slots[keep], snaps))
                count += len(length)
        self._append(block, parts)
        return count

    def _avoidance_block(self, terms, nodes, force_scale, entity) -> Block:
        key = ("avoidance", self._paths, tuple(id(n) for n, _ in nodes), force_scale, entity)
        block = self._blocks.get(key)
        if block is not None:
            return block
        rr, rec = self._rr, self.rec
        entities = []
        for _, indexes in nodes:
            for i in indexes:
                e = "/".join([entity, *terms[i].path.split("/"), "force"])
                self._style(e, rr.Arrows3D.from_fields(colors=[PALETTE[i % len(PALETTE)]], radii=0.003))
                entities.append(e)

        def send(e, indexes, items):
            # Per frame: arrow origins (m, 3), lengths (m,), each arrow's obstacle (slots into that frame's
            # [(kind, shape arrays)]). The normals: one batched evaluation per kind over all frames' arrows.
            origins = np.concatenate([it[0] for it in items])
            lengths = np.concatenate([it[1] for it in items])
            normals = np.zeros(origins.shape)
            kinds: dict[type, tuple[list, list]] = {}
            start = 0
            for centres, _, slots, snaps in items:
                for s, (cls, row) in enumerate(snaps):
                    where = start + np.flatnonzero(slots == s)
                    rows, cols = kinds.setdefault(cls, ([], []))
                    rows.append(where), cols.append((row, len(where)))
                start += len(centres)
            for cls, (rows, cols) in kinds.items():
                where = np.concatenate(rows)
                stacked = {
                    c: np.concatenate([np.repeat(np.asarray(r[c])[None], n, axis=0) for r, n in cols])
                    for c in cols[0][0]
                }
                normals[where] = cls.distance(origins[where], stacked)[1]
            columns = rr.Arrows3D.columns(origins=origins, vectors=normals * lengths[:, None]).partition(
                lengths=[len(it[0]) for it in items]
            )
            rec.send_columns(e, indexes=indexes, columns=columns)

        block = self._blocks[key] = Block(entities, send)
        return block

    # --- all of it, per step ------------------------------------------------------------------------------
    def world_logger(
        self,
        world=None,
        tree=None,
        *,
        robot=None,
        extra: Callable | None = None,
        path: str = "world",
        robot_path: str = "world/robot",
        clearance: float | None = CLEARANCE_SCALE,
        force_scale: float = 0.02,
        force_threshold: float = 1e-3,
        **geometry,
    ) -> Callable:
        """A rollout among obstacles recorded by one ``on_step``: logs the tree (if given), draws the world
        (:meth:`log_world`; default the tree's ``world``, as ``presets.reach(world=...)`` sets it) and the
        robot (``robot``, or the tree's: its ``robot`` attribute or its ObstacleDistances' robot; spheres left
        for the clearance colours), then on every recorded step (:meth:`step_logger`) runs :meth:`log_step` (the
        leaves' weights, the avoidance leaves' included), :meth:`log_robot_state`, :meth:`log_clearance`
        (``clearance``: its colour scale in m, None for none), :meth:`log_task_geometry` (keyword arguments
        ``geometry`` go to it), :meth:`log_avoidance`, :meth:`log_world_state`, :meth:`log_guidance` (a guided
        tree's plan, under ``<path>/plan``) and ``extra(k, t, q, qd, result)``.

        The world is drawn as it is when the step is logged, which is the world the step's resolve saw as long
        as obstacles move only ahead of a resolve (``world.update(t)`` before the resolve at t: after this
        logger in an ``on_step``, as below, or by the rollout itself). The last step, when ``every`` skipped it,
        is logged at close with the world as it is then.

        Cost: the arrows, the clearances (from the tree's distances) and the obstacle poses of each recorded
        step are buffered and sent as columns at close; record at display rate (``every``) to keep it a
        small part of the control step.

        >>> log = rec.world_logger(world, tree)
        >>> def on_step(k, t, q, qd, result):
        ...     log(k, t, q, qd, result)
        ...     world.update(t + dt)  # the world the next step resolves in
        >>> rt.rollout(tree, robot.q0, dt=dt, steps=n, on_step=on_step)
        """
        if tree is not None:
            self.log_tree(tree)
        tree = self._tree
        world = world if world is not None else tree.world if tree is not None else None
        if world is None:
            raise RecorderError(
                "world_logger needs a world: pass it, or a tree that has one (reach(world=...))"
            )
        robot = robot if robot is not None else _tree_robot(tree)
        self.log_world(world, path)
        robot_path = robot_path.strip("/")
        if robot is not None and (
            robot_path not in self._robots or self._robots[robot_path].robot is not robot
        ):
            if clearance is None:
                self.log_robot(robot, robot_path)
            else:
                self.log_robot(robot, robot_path, sphere_color=None)
        colour = clearance is not None and robot is not None and getattr(robot, "spheres", None) is not None

        def draw(k, t, q, qd, result):
            if robot is not None:
                self.log_robot_state(robot, q, qd, path=robot_path)
                if colour:
                    self.log_clearance(
                        robot, q, qd, world=world, result=result, scale=clearance, path=robot_path
                    )
            if self._tree is not None and result is not None:
                self.log_task_geometry(result, **geometry)
                self.log_avoidance(result, force_scale=force_scale, threshold=force_threshold)
            self.log_world_state(world, path=path)
            if self._tree is not None:  # a guided tree's plan (presets.reach(plan=True)); nothing for others
                self.log_guidance(self._tree, path=f"{path}/plan")
            if extra is not None:
                extra(k, t, q, qd, result)

        return self.step_logger(draw)


def _tree_robot(tree):
    """The robot of a tree (``find_robot()``: its ``robot``, or the one robot its maps are on), or None."""
    return None if tree is None else tree.find_robot()
