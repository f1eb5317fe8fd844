"""Recording a robot: its link meshes once, then at every recorded step the links' poses, its collision spheres
and its joints' distances to their limits; and targets."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ShapeError
from .columns import Block
from .errors import RecorderError
from .geometry import lift3, quaternions_xyzw
from .meshes import LinkMesh, link_meshes, rgba


@dataclass
class RobotView:
    """What a recorder keeps about one robot it draws: where, which links, and how to place them fast."""

    robot: object
    path: str
    links: list[str]
    joints: np.ndarray  # (L,) the joint each link is fixed to
    R_joint_link: np.ndarray  # (L, 3, 3)
    t_joint_link: np.ndarray  # (L, 3)
    spheres: tuple | None  # (joints (N,), offsets in the joint frames (N, 3), radii (N,)), or None
    limit_threshold: float
    limits_entity: str  # robot/limits for the robot at world/robot, robot/<name>/limits for one at .../<name>
    spheres_colored: bool = True  # a fixed colour for the spheres (static: per-step colours would not show)


class RobotMixin:
    """The :class:`~rmptree.record.Recorder` methods that draw robots (they use the recorder's stream,
    blocks and styles)."""

    def log_robot(
        self,
        robot,
        path: str = "world/robot",
        *,
        collision: bool = False,
        color=None,
        spheres: bool = True,
        sphere_color=(255, 140, 40, 255),
        axis_length: float = 0.08,
        limit_threshold: float = 0.05,
    ) -> dict[str, LinkMesh]:
        """Draw a robot once, statically: each link's mesh from the URDF (:func:`link_meshes`: visual, or
        collision when ``collision`` or when the link has no visual) at ``<path>/<link>/visual`` in the link's
        frame, the end-effector frame's axes (``axis_length`` m), and the style of its collision spheres.
        ``color`` (RGB or RGBA) overrides the URDF's colours. ``sphere_color=None`` leaves the spheres' colour
        to per-step data (:meth:`log_clearance` colours them by their distance to the world).

        Then call :meth:`log_robot_state` at every recorded step to move the links. Joint series
        (``state/q``) take the robot's joint names. ``limit_threshold`` (rad or m): a joint closer than this
        to a limit counts as an active limit in ``robot/limits/active``. Returns the meshes drawn.
        """
        self._check_open()
        rr = self._rr
        path = path.strip("/")
        meshes = link_meshes(robot, collision=collision)
        body = robot.link_names()
        links = [name for name in body if name in meshes] if meshes else list(body)
        if robot.ee_frame not in links:
            links.append(robot.ee_frame)
        for link in links:
            mesh = meshes.get(link)
            if mesh is None:
                continue
            colors = mesh.colors if color is None else np.tile(rgba(color), (len(mesh.vertices), 1))
            self.rec.log(
                f"{path}/{link}/{mesh.source}",
                rr.Mesh3D(
                    vertex_positions=mesh.vertices,
                    triangle_indices=mesh.triangles,
                    vertex_normals=mesh.normals,
                    vertex_colors=colors,
                ),
                static=True,
            )
        self.rec.log(f"{path}/{robot.ee_frame}", rr.TransformAxes3D(axis_length), static=True)
        placements = [robot.frame_on_joint(link) for link in links]
        sphere_set = None
        if spheres and getattr(robot, "spheres", None) is not None and len(robot.spheres) > 0:
            # Each centre as an offset in its link's joint frame (public Robot API only).
            fixed = [robot.frame_on_joint(link) for link in robot.spheres.links]
            offsets = np.array([t + R @ c for (_, R, t), c in zip(fixed, np.asarray(robot.spheres.centers))])
            radii = np.asarray(robot.spheres.radii, dtype=float)
            sphere_set = (np.array([j for j, _, _ in fixed], dtype=np.intp), offsets, radii)
            # Wireframe balls: the meshes stay visible through them (solid spheres would hide the arm).
            self._style(
                f"{path}/spheres",
                rr.Ellipsoids3D.from_fields(
                    half_sizes=np.repeat(radii[:, None], 3, axis=1),
                    colors=None if sphere_color is None else [rgba(sphere_color)],
                    fill_mode="majorwireframe",
                    line_radii=0.0008,
                ),
            )
        view = RobotView(
            robot,
            path,
            links,
            np.array([j for j, _, _ in placements], dtype=np.intp),
            np.array([R for _, R, _ in placements]),
            np.array([t for _, _, t in placements]),
            sphere_set,
            float(limit_threshold),
            "robot/limits" if path == "world/robot" else f"robot/{path.split('/')[-1]}/limits",
            sphere_color is not None,
        )
        self._robots[path] = view
        self._joint_names = list(robot.joint_names)
        self._robot_blocks(view)
        # Write the meshes (MBs) now: encoding them in rerun's background threads would compete with the run.
        self.rec.flush()
        return {link: meshes[link] for link in links if link in meshes}

    def robot_logger(
        self, robot, tree=None, *, extra: Callable | None = None, path: str = "world/robot", **geometry
    ) -> Callable:
        """A robot rollout's whole recording as one ``on_step``: logs the tree (if given) and draws the robot
        now, then on every recorded step (:meth:`step_logger`) runs :meth:`log_step`,
        :meth:`log_robot_state`, :meth:`log_task_geometry` (keyword arguments ``geometry`` go to it; skipped
        without a tree) and ``extra(k, t, q, qd, result)``.

        >>> rt.rollout(tree, robot.q0, dt=1 / 240, steps=960, on_step=rec.robot_logger(robot, tree))
        """
        if tree is not None:
            self.log_tree(tree)
        path = path.strip("/")
        if path not in self._robots or self._robots[path].robot is not robot:
            self.log_robot(robot, path)

        def draw(k, t, q, qd, result):
            self.log_robot_state(robot, q, qd, path=path)
            if self._tree is not None:
                self.log_task_geometry(result, **geometry)
            if extra is not None:
                extra(k, t, q, qd, result)

        return self.step_logger(draw)

    def _robot_blocks(self, view: RobotView) -> None:
        rr, rec, path, robot = self._rr, self.rec, view.path, view.robot
        names = robot.joint_names
        limits = view.limits_entity
        self._style(f"{limits}/margin", rr.SeriesLines(names=[f"{n} margin" for n in names]))
        self._style(f"{limits}/active", rr.SeriesLines(names=["active limits"], colors=[[214, 39, 40]]))
        lower, upper = robot.lower, robot.upper
        unbounded = (np.abs(lower) > 1e10) & (np.abs(upper) > 1e10)

        def send(_, indexes, items):
            # Per frame: (q, joint poses [R | p] (nj, 3, 4)); all the arithmetic is batched over the frames here.
            Q = np.stack([it[0] for it in items])
            RP = np.stack([it[1] for it in items])
            R, P = RP[..., :3], RP[..., 3]
            frames = len(items)
            Rj = R[:, view.joints]
            R_link = Rj @ view.R_joint_link
            p_link = P[:, view.joints] + np.einsum("flij,lj->fli", Rj, view.t_joint_link)
            # Quaternions: rerun converts a mat3x3 column one Python object per matrix (4x slower).
            quats = quaternions_xyzw(R_link).reshape(frames, -1, 4)
            for i, link in enumerate(view.links):
                columns = rr.Transform3D.columns(translation=p_link[:, i], quaternion=quats[:, i])
                rec.send_columns(f"{path}/{link}", indexes=indexes, columns=columns)
            if view.spheres is not None:
                j, offsets, _ = view.spheres
                centers = P[:, j] + np.einsum("fnij,nj->fni", R[:, j], offsets)
                n = centers.shape[1]
                columns = rr.Ellipsoids3D.columns(centers=centers.reshape(-1, 3)).partition(
                    lengths=[n] * frames
                )
                rec.send_columns(f"{path}/spheres", indexes=indexes, columns=columns)
            margin = np.minimum(Q - lower, upper - Q)
            margin[:, unbounded] = np.nan
            self._note_extent(f"{limits}/margin", margin)
            columns = rr.Scalars.columns(scalars=margin.ravel()).partition(lengths=[len(names)] * frames)
            rec.send_columns(f"{limits}/margin", indexes=indexes, columns=columns)
            active = np.count_nonzero(margin < view.limit_threshold, axis=1).astype(float)
            self._note_extent(f"{limits}/active", active)
            rec.send_columns(f"{limits}/active", indexes=indexes, columns=rr.Scalars.columns(scalars=active))

        self._blocks[("robot", path)] = Block([0], send)

    def _view(self, robot, path: str | None) -> RobotView:
        if path is not None:
            view = self._robots.get(path.strip("/"))
        else:
            view = next((v for v in self._robots.values() if v.robot is robot), None)
        if view is None or view.robot is not robot:
            raise RecorderError(
                f"log_robot_state: call log_robot({robot!r}) first (drawn robots: {list(self._robots) or 'none'})"
            )
        return view

    def log_robot_state(self, robot, q, qd=None, *, path: str | None = None) -> None:
        """The robot at q (at the current step, step 0 if no time was set): each link's world transform at
        ``<path>/<link>``, the collision-sphere centres at ``<path>/spheres``, and per joint the distance to its
        nearer limit (``robot/limits/margin``, rad or m) and the number of joints within ``limit_threshold``
        of a limit (``robot/limits/active``). Buffered (~2 µs a call); the poses are computed when sent.

        Poses come from the robot's shared kinematic state (:meth:`Robot.state`), which a rollout's last
        ``resolve`` at (q, q̇) has already computed: pass ``qd`` to reuse it. Equal to pinocchio's
        ``framesForwardKinematics`` placements ``data.oMf`` (base pose included).
        """
        self._check_open()
        view = self._view(robot, path)
        if self.step is None:
            self.set_time(0, 0.0)
        q = np.array(q, dtype=float)  # a copy: the caller may reuse its array
        state = robot.state(q, np.zeros_like(q) if qd is None else np.asarray(qd, dtype=float))
        # The joint poses only, copied (~1 KB a frame): keeping the whole state alive costs the loop more, in
        # memory it cannot reuse.
        self._append(self._blocks[("robot", view.path)], [(q, state.T[:, :3].copy())])

    def log_target(
        self,
        position,
        orientation=None,
        *,
        entity: str = "world/target",
        radius: float = 0.02,
        color=(40, 180, 60),
        axis_length: float = 0.1,
        label: str | None = None,
        static: bool = False,
    ) -> None:
        """A target at the current time: a point at ``position`` (3,) (m) and, with ``orientation`` (a 3x3
        rotation or a 4x4 pose), its axes as red/green/blue arrows of ``axis_length`` m at ``entity/axes``.
        Log it again when the target moves (the viewer shows the latest)."""
        self._check_open()
        rr = self._rr
        p = lift3(position)
        labels = None if label is None else [label]
        self.rec.log(entity, rr.Points3D(p, radii=radius, colors=[color], labels=labels), static=static)
        axes = f"{entity.rstrip('/')}/axes"
        if orientation is None:
            if axes in self._styled:
                self.rec.log(axes, rr.Clear(recursive=False), static=static)
            return
        R = np.asarray(orientation, dtype=float)
        R = R[:3, :3] if R.shape == (4, 4) else R
        if R.shape != (3, 3):
            raise ShapeError(f"log_target: orientation must be a 3x3 rotation or a 4x4 pose, got {R.shape}")
        self._styled.add(axes)
        self.rec.log(
            axes,
            rr.Arrows3D(
                origins=np.repeat(p, 3, axis=0),
                vectors=axis_length * R.T,
                colors=[[230, 40, 40], [40, 200, 40], [40, 90, 230]],
                radii=0.004,
            ),
            static=static,
        )
