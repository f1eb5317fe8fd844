"""A robot's URDF as MuJoCo bodies, joints, geoms and motors in an ``MjSpec`` (no hand-written MJCF).

The URDF is read with yourdfpy (the file the :class:`~rmptree.Robot` was built from, ``package://`` URIs
resolved through ``robot.package_dirs`` and example-robot-data's share folder, as the recorder does). Each
URDF link becomes a body named after it, placed by its joint's origin in its parent link's body; the root
link is fixed in the world at ``robot.base_pose``.

- **Joints**: the robot's own (``robot.joint_names``) become hinges (revolute, continuous) or slides
  (prismatic) about the URDF axis, in the child link's frame, with the robot's position limits as their range
  (none for a continuous joint) and the URDF's ``<dynamics damping>`` [N·m·s/rad or N·s/m] and ``friction``
  (MuJoCo's ``frictionloss``) [N·m or N]. A locked joint (``robot.locked_joints``) and a fixed joint weld the
  child body to its parent, a locked one at its value: the origin times the joint's motion by that value
  (a rotation about the axis, a translation along it).
- **Inertias** from the URDF's ``<inertial>``: mass [kg], centre [m] and the inertia tensor [kg·m²], rotated
  into its principal axes (MuJoCo stores a body's inertia diagonal). A link without one has none (mass 0);
  geoms never add mass (``inertiafromgeom`` is off), so the MuJoCo model and pinocchio's agree.
- **Collision geometry**: each ``<collision>`` element becomes a geom named ``<link>/collision<i>``: a box,
  cylinder or sphere as the same MuJoCo primitive, a mesh (scaled as the URDF says) as a MuJoCo mesh from a
  binary STL (converted with trimesh when the file is another format, :mod:`rmptree.sim.meshes`). MuJoCo
  collides a mesh as its convex hull. Robot geoms collide with obstacles only (``contype`` 1,
  ``conaffinity`` 0; obstacles the reverse), not with each other.
- **Visual geometry** (``visual=True``): each ``<visual>`` element as a geom ``<link>/visual<i>`` that never
  collides (group 2), its mesh converted to STL when MuJoCo cannot read it (the Panda's are DAE).
- **Motors**: one torque actuator per robot joint, named after it, gear 1, ``ctrlrange`` ±the URDF's effort
  limit [N·m or N] (unlimited when the URDF gives none or 0).
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..packages import resolve_uri
from .errors import SimError
from .meshes import stl_file

ROBOT_RGBA = (0.75, 0.75, 0.8, 1.0)  # the collision geoms' colour (r, g, b, a) in [0, 1]
VISUAL_GROUP = 2  # the MuJoCo geom group of visual geoms (0 is the collision geoms')


@dataclass(frozen=True)
class RobotParts:
    """What :func:`add_robot` put into the spec: ``joints`` and ``actuators`` (MuJoCo names, in
    ``robot.joint_names`` order), ``links`` {URDF link: its body's name} (the link's own name; a link named
    "world", MuJoCo's world body, becomes ``<robot name>/world``), ``geoms``
    {collision geom name: link}, ``effort`` (dof,) [N·m or N] each joint's effort limit (inf for none),
    ``damping`` (dof,) [N·m·s/rad or N·s/m] and ``friction`` (dof,) [N·m or N] as given to MuJoCo, ``welded``
    {URDF joint: value or None} the joints that weld their child (a locked joint's value; None for fixed)."""

    joints: tuple[str, ...]
    actuators: tuple[str, ...]
    links: dict[str, str]
    geoms: dict[str, str]
    effort: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    welded: dict[str, float | None] = field(default_factory=dict)


def pos_quat(mj, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A 4x4 transform as MuJoCo's (pos (3,), quat (4,) w x y z)."""
    quat = np.zeros(4)
    mj.mju_mat2Quat(quat, np.ascontiguousarray(T[:3, :3], dtype=float).ravel())
    return np.array(T[:3, 3], dtype=float), quat


def axis_motion(kind: str, axis: np.ndarray, value: float) -> np.ndarray:
    """The 4x4 motion of a 1-DOF joint by ``value``: a rotation by ``value`` rad about the unit ``axis``
    (revolute, continuous; Rodrigues: R = I + sin θ [a]× + (1 − cos θ)[a]×²) or a translation by ``value``
    m along it (prismatic)."""
    T = np.eye(4)
    a = axis / np.linalg.norm(axis)
    if kind == "prismatic":
        T[:3, 3] = value * a
        return T
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    T[:3, :3] = np.eye(3) + math.sin(value) * K + (1.0 - math.cos(value)) * K @ K
    return T


def principal_inertia(inertial) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(mass kg, centre (3,) m, rotation (3, 3) of the principal axes in the link frame, principal moments
    (3,) kg·m²) of a URDF ``<inertial>``: I_link = R_o I R_oᵀ = V diag(λ) Vᵀ, V a rotation (det +1)."""
    origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
    mass = float(inertial.mass or 0.0)
    I = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
    I_link = origin[:3, :3] @ (0.5 * (I + I.T)) @ origin[:3, :3].T
    moments, V = np.linalg.eigh(I_link)
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    return mass, origin[:3, 3].copy(), V, np.maximum(moments, 0.0)


def _urdf(robot):
    import yourdfpy

    if robot.urdf_path is None:
        raise SimError(
            f"rmptree.sim: robot {robot.name!r} has no URDF file (robot.urdf_path is None): a MuJoCo model is "
            "built from the URDF; build the robot with Robot.from_urdf(path) or rt.robots.load(name)"
        )
    path = Path(robot.urdf_path)
    if not path.is_file():
        raise SimError(f"rmptree.sim: robot {robot.name!r}: URDF file not found: {path}")
    try:
        return yourdfpy.URDF.load(
            str(path), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
        ).robot
    except Exception as exc:  # yourdfpy's parser raises many kinds
        raise SimError(f"rmptree.sim: cannot read URDF {path}: {exc}") from exc


def _number(value, default: float = 0.0) -> float:
    """A URDF attribute as a float (yourdfpy keeps some, such as damping, as strings)."""
    if value is None:
        return default
    try:
        return float(value)
    except (TypeError, ValueError):
        return default


class _Builder:
    """One robot's walk down its URDF tree into a spec."""

    def __init__(self, mj, spec, robot, mesh_dir, visual: bool):
        self.mj, self.spec, self.robot, self.mesh_dir, self.visual = mj, spec, robot, mesh_dir, visual
        self.urdf = _urdf(robot)
        self.urdf_dir = Path(robot.urdf_path).parent
        self.links = {link.name: link for link in self.urdf.links}
        self.children = defaultdict(list)
        for joint in self.urdf.joints:
            self.children[joint.parent].append(joint)
        self.moving = {name: i for i, name in enumerate(robot.joint_names)}
        self.geoms: dict[str, str] = {}
        self.bodies: dict[str, str] = {}
        self.welded: dict[str, float | None] = {}
        self.meshes: dict[tuple, str] = {}
        dof = robot.dof
        self.effort, self.damping, self.friction = np.full(dof, np.inf), np.zeros(dof), np.zeros(dof)
        self.found = [False] * dof

    def root(self) -> str:
        child = {joint.child for joint in self.urdf.joints}
        roots = [name for name in self.links if name not in child]
        if len(roots) != 1:
            raise SimError(
                f"rmptree.sim: URDF {self.robot.urdf_path} has {len(roots)} root links {roots}; needs 1"
            )
        return roots[0]

    def build(self) -> RobotParts:
        root = self.root()
        pos, quat = pos_quat(self.mj, np.asarray(self.robot.base_pose, dtype=float))
        self.body(self.spec.worldbody, root, pos, quat)
        missing = [name for name, ok in zip(self.robot.joint_names, self.found) if not ok]
        if missing:
            raise SimError(
                f"rmptree.sim: robot {self.robot.name!r}: joints {missing} are not in its URDF "
                f"{self.robot.urdf_path}"
            )
        joints = tuple(self.robot.joint_names)
        for i, name in enumerate(joints):
            actuator = self.spec.add_actuator(name=name, target=name, trntype=self.mj.mjtTrn.mjTRN_JOINT)
            if hasattr(actuator, "set_to_motor"):  # a new actuator is a motor already: gain 1, no bias
                actuator.set_to_motor()
            if math.isfinite(self.effort[i]):
                actuator.ctrllimited = self.mj.mjtLimited.mjLIMITED_TRUE
                actuator.ctrlrange = [-self.effort[i], self.effort[i]]
            else:
                actuator.ctrllimited = self.mj.mjtLimited.mjLIMITED_FALSE
        return RobotParts(
            joints,
            joints,
            dict(self.bodies),
            dict(self.geoms),
            self.effort.copy(),
            self.damping.copy(),
            self.friction.copy(),
            dict(self.welded),
        )

    def body(self, parent, name: str, pos, quat):
        link = self.links[name]
        self.bodies[name] = f"{self.robot.name}/world" if name == "world" else name
        body = parent.add_body(name=self.bodies[name], pos=pos, quat=quat)
        if link.inertial is not None:
            mass, centre, V, moments = principal_inertia(link.inertial)
            _, iquat = pos_quat(
                self.mj, np.block([[V, centre[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]])
            )
            body.mass, body.ipos, body.iquat, body.inertia = mass, centre, iquat, moments
            if hasattr(body, "explicitinertial"):
                body.explicitinertial = True
        for i, element in enumerate(link.collisions):
            self.geom(body, name, f"{name}/collision{i}", element, collide=True)
        if self.visual:
            for i, element in enumerate(link.visuals):
                self.geom(body, name, f"{name}/visual{i}", element, collide=False)
        for joint in self.children[name]:
            self.joint(body, joint)
        return body

    def joint(self, body, joint) -> None:
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, dtype=float)
        kind = joint.type
        if joint.name in self.moving:
            i = self.moving[joint.name]
            pos, quat = pos_quat(self.mj, origin)
            child = self.body(body, joint.child, pos, quat)
            mj = self.mj
            hinge = kind in ("revolute", "continuous")
            added = child.add_joint(
                name=joint.name,
                type=mj.mjtJoint.mjJNT_HINGE if hinge else mj.mjtJoint.mjJNT_SLIDE,
                axis=axis / np.linalg.norm(axis),
            )
            lower, upper = float(self.robot.lower[i]), float(self.robot.upper[i])
            if math.isfinite(lower) and math.isfinite(upper):
                added.limited = mj.mjtLimited.mjLIMITED_TRUE
                added.range = [lower, upper]
            else:
                added.limited = mj.mjtLimited.mjLIMITED_FALSE
            dynamics, limit = joint.dynamics, joint.limit
            self.damping[i] = _number(getattr(dynamics, "damping", None))
            self.friction[i] = _number(getattr(dynamics, "friction", None))
            try:  # MuJoCo 4: (linear, polynomial terms); MuJoCo 3: one number
                added.damping = [self.damping[i], 0.0, 0.0]
            except TypeError:
                added.damping = self.damping[i]
            added.frictionloss = self.friction[i]
            effort = _number(getattr(limit, "effort", None))
            self.effort[i] = effort if effort > 0 else np.inf
            self.found[i] = True
            return
        if kind == "fixed":
            value = None
            T = origin
        elif joint.name in self.robot.locked_joints:
            value = self.robot.locked_joints[joint.name]
            if not isinstance(value, (int, float)):
                raise SimError(
                    f"rmptree.sim: robot {self.robot.name!r}: locked joint {joint.name!r} has value {value!r}; "
                    "a MuJoCo model needs one number (rad or m) per locked 1-DOF joint"
                )
            if kind not in ("revolute", "continuous", "prismatic"):
                raise SimError(
                    f"rmptree.sim: robot {self.robot.name!r}: cannot weld locked {kind} joint {joint.name!r}"
                )
            T = origin @ axis_motion(kind, axis, float(value))
        else:
            raise SimError(
                f"rmptree.sim: robot {self.robot.name!r}: URDF joint {joint.name!r} ({kind}) is neither one of "
                f"the robot's joints {list(self.robot.joint_names)} nor locked (robot.locked_joints)"
            )
        self.welded[joint.name] = value
        pos, quat = pos_quat(self.mj, T)
        self.body(body, joint.child, pos, quat)

    def geom(self, body, link: str, name: str, element, collide: bool) -> None:
        mj = self.mj
        origin = np.eye(4) if element.origin is None else np.asarray(element.origin, dtype=float)
        pos, quat = pos_quat(mj, origin)
        g = element.geometry
        kind = mj.mjtGeom
        if g.box is not None:
            args = dict(type=kind.mjGEOM_BOX, size=np.asarray(g.box.size, dtype=float) / 2.0)
        elif g.cylinder is not None:
            args = dict(
                type=kind.mjGEOM_CYLINDER, size=[float(g.cylinder.radius), float(g.cylinder.length) / 2, 0]
            )
        elif g.sphere is not None:
            args = dict(type=kind.mjGEOM_SPHERE, size=[float(g.sphere.radius), 0, 0])
        elif g.mesh is not None:
            args = dict(type=kind.mjGEOM_MESH, meshname=self.mesh(g.mesh, f"link {link!r}"))
        else:
            return  # an empty <geometry>: nothing to collide with
        geom = body.add_geom(name=name, pos=pos, quat=quat, **args)
        if collide:
            geom.contype, geom.conaffinity, geom.rgba = 1, 0, ROBOT_RGBA
            self.geoms[name] = link
        else:
            geom.contype, geom.conaffinity, geom.group = 0, 0, VISUAL_GROUP

    def mesh(self, mesh, where: str) -> str:
        source = resolve_uri(mesh.filename, self.robot.package_dirs, base_dir=self.urdf_dir)
        scale = np.ones(3) if mesh.scale is None else np.broadcast_to(np.asarray(mesh.scale, float), (3,))
        key = (str(source), tuple(scale))
        if key not in self.meshes:
            path = stl_file(source, self.mesh_dir, where=f"rmptree.sim: robot {self.robot.name!r}, {where}")
            name = self.meshes[key] = f"mesh{len(self.meshes)}_{Path(source).stem}"
            added = self.spec.add_mesh(name=name, file=str(path))
            added.scale = scale
        return self.meshes[key]


def add_robot(mj, spec, robot, *, mesh_dir=None, visual: bool = False) -> RobotParts:
    """Add ``robot`` (a :class:`~rmptree.Robot` built from a URDF) to ``spec`` (see the module docstring);
    SimError for a robot without a URDF, a URDF joint that is neither the robot's nor locked, or a mesh that
    cannot be read."""
    return _Builder(mj, spec, robot, mesh_dir, visual).build()
