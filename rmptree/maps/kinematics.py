"""Kinematic maps of a robot: frame positions, frame axes, full frame poses, all collision-sphere centres at
once, and joint-limit gaps. Each reads the robot's shared kinematic state (one pinocchio call per (q, q̇)).

Points rigidly attached to joint j, at P in the world: J[:, k] = mask[j, k]·(Jl[:, k] + Ja[:, k] × P) and
J̇q̇ = a0ⱼ + αⱼ × P + wⱼ × Ṗ with Ṗ = v0ⱼ + wⱼ × P; both are linear in P once per-joint terms are known
(see ``KinematicState``), so any number of points costs a few batched products.
"""

from __future__ import annotations

import abc

import numpy as np

from .._jit import In1, In2, In3, Ints, Out1, Out2, Out3, contiguous, i8, kernel
from .._pinocchio import pinocchio
from .._validate import vector
from ..errors import ShapeError
from ..layout import Compiled, Layout, MapKind
from .base import Map
from .generic import AFFINE, affine_map

POINTS = Layout(MapKind.POINTS, vectors="anchors masks", ints="joints")
AXIS = Layout(MapKind.AXIS, vectors="axis[3] mask", ints="joint")


def bind_robot(map_: Map, robot) -> None:
    """Give ``map_`` its robot (an rmptree Robot, else ShapeError) and the robot's dof as input dimension."""
    from ..robot import Robot

    if not isinstance(robot, Robot):
        raise ShapeError(f"{type(map_).__name__} needs an rmptree Robot, got {type(robot).__name__}")
    map_.robot = robot
    map_.input_dim = robot.dof


class RobotMap(Map):
    """A map of a robot's configuration q ∈ R^dof that reads the robot's kinematic state.

    A subclass writes ``output_dim`` and ``evaluate_from(state, q, qd)`` → ``(y, J, J̇q̇, ẏ)`` from the
    :class:`~rmptree.robot.KinematicState` at (q, q̇). In a tree, the state is computed once per evaluation
    and handed to every robot map of the same robot and input node; on its own, ``evaluate`` computes it.
    """

    reads_kinematics = True
    output_dim: int | None

    def __init__(self, robot):
        bind_robot(self, robot)

    def output_dim_for(self, n: int) -> int | None:
        self.check_input_dim(n)
        return self.output_dim

    @abc.abstractmethod
    def evaluate_from(self, state, q: np.ndarray, qd: np.ndarray):
        """(y, J, J̇q̇, ẏ) from the robot's kinematic state at (q, q̇)."""

    def evaluate(self, x, xd):
        return self.evaluate_from(self.robot.kinematics(x, xd), x, xd)[:3]

    def evaluate_with_rate(self, x, xd):
        return self.evaluate_from(self.robot.kinematics(x, xd), x, xd)


class PairDistances(RobotMap):
    """A map over the pairs that matter at each evaluation (sphere-obstacle, sphere-sphere): its output
    dimension varies, so its leaves must act elementwise; ``pairs`` holds the last evaluation's pairs."""

    output_dim = None

    def _no_pairs(self, name: str | None) -> None:
        self.name = name
        self.pairs = (np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp))


class _Points(RobotMap):
    """N points rigidly attached to joints (joint index, offset in the joint frame): R^dof → R^{3N}.

    With the state's stacked terms (``KinematicState``) each point costs three small products with the rows of
    its own joint: [P, 1] from the joint pose T, the Jacobian rows [P, 1] @ K (masked by the joints that move
    the point) and J̇q̇ = [B | c] @ [P, 1], all points in one compiled loop (:func:`point_columns`).
    """

    compiled = Compiled(POINTS)

    def _set_points(self, joints: np.ndarray, offsets: np.ndarray) -> None:
        self.joints = np.asarray(joints, dtype=np.intp)
        self.offsets = np.asarray(offsets, dtype=float).reshape(-1, 3, 1)
        self.mask = self.robot.support[self.joints][:, None, :]  # (N, 1, dof)
        self.output_dim = 3 * len(self.joints)
        # [P_joint, 1] (N, 4) in each point's joint frame, and the joints moving each point (N, dof)
        self.anchors = np.hstack([self.offsets[:, :, 0], np.ones((len(self.joints), 1))])
        self.masks = np.ascontiguousarray(self.mask[:, 0, :])

    def table(self) -> tuple[np.ndarray, np.ndarray]:
        """(anchors (N, 4) = [P_joint, 1] in each point's joint frame, masks (N, dof): the joints moving each
        point), with ``joints`` (N,) what :func:`point_columns` reads."""
        return self.anchors, self.masks

    def points(self, state) -> np.ndarray:
        """The points' world positions (N, 3)."""
        return self.columns(state)[1][0].T.copy()

    def evaluate_from(self, st, q, qd):
        """(y, J, J̇q̇, ẏ): the value, Jacobian, J̇q̇ and the velocity ẏ = J q̇, from :meth:`columns` (so the
        tree needs no J q̇ of its own)."""
        J, Y = self.columns(st)  # one implementation for both layouts: (3, N, dof) → (N, 3, dof) here
        if self.output_dim == 3:  # one point (a frame position)
            return Y[0, :, 0], J[:, 0, :], Y[2, :, 0], Y[1, :, 0]
        dof = self.robot.dof
        return (
            Y[0].T.reshape(-1),
            J.transpose(1, 0, 2).reshape(-1, dof),
            Y[2].T.reshape(-1),
            Y[1].T.reshape(-1),
        )

    def columns(self, st) -> tuple[np.ndarray, np.ndarray]:
        """(J (3, N, dof), Y (3, 3, N)) from the kinematic state, component-major: J[c] the c-th rows of the
        points' Jacobians, and, a point a column, their positions, velocities J q̇ and J̇q̇ (both from the
        per-joint ``BcV``): the layout of the sphere-pair kernel and of ``ObstacleDistances``' nᵀJ. One
        compiled loop (:func:`point_columns`)."""
        dof, n = self.robot.dof, len(self.joints)
        J, Y = np.empty((3, n, dof)), np.empty((3, 3, n))
        point_columns(st.T, st.K.reshape(4, 3, dof), st.BcV, self.anchors, self.joints, self.masks, J, Y)
        return J, Y


@kernel(contiguous(i8(In3, In3, In3, In2, Ints, In2, Out3, Out3)))  # its callers' arrays are all C-contiguous
def point_columns(T, K, BcV, offsets, joints, mask, J, Y):
    """Points rigidly on joints (``joints`` (N,), ``offsets`` (N, 4) = [P_joint, 1]) from the state's joint
    poses T (nj, 4, 4), Jacobian factor K (4, 3, dof) and [B | c] over [[w]× | v0] (nj, 6, 4): with
    [P, 1] = T_j [P_joint, 1], the Jacobian rows J[c, i] = mask_i ⊙ Σ_s [P, 1]_s K[s, c] and the columns
    Y[:, :, i] = (P, J q̇ = BcV_j[3:] [P, 1], J̇q̇ = BcV_j[:3] [P, 1]). Returns N."""
    dof = K.shape[2]
    ph = np.empty(4)
    for i in range(joints.shape[0]):
        j = joints[i]
        for r in range(4):
            ph[r] = (
                T[j, r, 0] * offsets[i, 0]
                + T[j, r, 1] * offsets[i, 1]
                + T[j, r, 2] * offsets[i, 2]
                + T[j, r, 3] * offsets[i, 3]
            )
        for c in range(3):
            Y[0, c, i] = ph[c]
            Y[1, c, i] = (
                BcV[j, 3 + c, 0] * ph[0]
                + BcV[j, 3 + c, 1] * ph[1]
                + BcV[j, 3 + c, 2] * ph[2]
                + BcV[j, 3 + c, 3] * ph[3]
            )
            Y[2, c, i] = (
                BcV[j, c, 0] * ph[0] + BcV[j, c, 1] * ph[1] + BcV[j, c, 2] * ph[2] + BcV[j, c, 3] * ph[3]
            )
            for k in range(dof):
                J[c, i, k] = (
                    ph[0] * K[0, c, k] + ph[1] * K[1, c, k] + ph[2] * K[2, c, k] + ph[3] * K[3, c, k]
                ) * mask[i, k]
    return joints.shape[0]


class FramePosition(_Points):
    """The world position (m) of a frame's origin, or of a point at ``offset`` (m, in the frame's own axes):
    R^dof → R³, J = (Jl − [P]×Ja)·mask, J̇q̇ = a0 + α × P + w × Ṗ."""

    def __init__(self, robot, frame: str | None = None, offset=None, name: str | None = None):
        super().__init__(robot)
        self.frame = frame or robot.ee_frame
        joint, R, t = robot.frame_on_joint(self.frame)
        self.offset = np.zeros(3) if offset is None else vector(offset, "FramePosition.offset", 3)
        self._set_points([joint], [t + R @ self.offset])
        self.name = name

    def __repr__(self) -> str:
        off = "" if not self.offset.any() else f", offset={self.offset.tolist()}"
        return f"FramePosition('{self.frame}'{off})"

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot

        return cls(tiny_robot(), "tip", offset=rng.normal(size=3) * 0.1), 4


class LinkSpheres(_Points):
    """The world centres (m) of all the robot's collision spheres in one map, R^dof → R^{3N}, batched over
    spheres (no Python loop per sphere). ``radii`` (N,) are their radii (m), ``links`` their links."""

    def __init__(self, robot, spheres=None, name: str | None = None):
        super().__init__(robot)
        spheres = spheres if spheres is not None else robot.spheres
        if spheres is None or len(spheres) == 0:
            raise ShapeError(
                f"LinkSpheres: {robot.name} has no collision spheres (give spheres=, robot.set_spheres, or a "
                "catalogue robot; `rmptree spheres URDF` fits a set)"
            )
        spheres.check_links(robot.link_names())
        joints, offsets = [], []
        for link, c in zip(spheres.links, spheres.centers):
            joint, R, t = robot.frame_on_joint(link)
            joints.append(joint)
            offsets.append(t + R @ c)
        self._set_points(joints, offsets)
        self.radii = np.array(spheres.radii, dtype=float)
        self.radii.flags.writeable = False  # maps and worlds keep values derived from the radii
        self.links = tuple(spheres.links)
        self.name = name

    def __repr__(self) -> str:
        return f"LinkSpheres({self.robot.name}, {len(self.radii)} spheres)"

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot

        return cls(tiny_robot()), 4


class FrameAxis(RobotMap):
    """A frame's axis in the world, a = R·e (unit vector), for axis-alignment targets: R^dof → R³.
    ȧ = w × a, so J[:, k] = Ja[:, k] × a (masked) and J̇q̇ = α × a + w × (w × a) = ([α]× + [w]×²) a
    (compiled, :func:`frame_axis`)."""

    compiled = Compiled(AXIS, axis="joint_axis")

    def __init__(self, robot, frame: str | None = None, axis="z", name: str | None = None):
        super().__init__(robot)
        self.frame = frame or robot.ee_frame
        self.joint, R, _ = robot.frame_on_joint(self.frame)
        if isinstance(axis, str):
            if axis not in ("x", "y", "z"):
                raise ShapeError(f"FrameAxis: axis must be 'x', 'y', 'z' or a 3-vector, got {axis!r}")
            e = np.eye(3)["xyz".index(axis)]
        else:
            e = vector(axis, "FrameAxis.axis", 3)
            if np.linalg.norm(e) < 1e-12:
                raise ShapeError("FrameAxis: the axis must not be zero")
            e = e / np.linalg.norm(e)
        self.axis = e
        self._e_joint = R @ e
        self.mask = robot.support[self.joint]
        self.output_dim = 3
        self.name = name

    @property
    def joint_axis(self) -> np.ndarray:
        """The axis in its joint's frame (3,): a = R_joint · this."""
        return self._e_joint

    def evaluate_from(self, st, q, qd):
        """(a, J, J̇q̇) in one compiled call (:func:`frame_axis`), and ȧ = J q̇."""
        dof = self.robot.dof
        a, J, curvature = np.empty(3), np.empty((3, dof)), np.empty(3)
        frame_axis(
            st.T, st.K.reshape(4, 3, dof), st.BcV, self.joint, self.joint_axis, self.mask, a, J, curvature
        )
        return a, J, curvature, J @ qd

    def __repr__(self) -> str:
        return f"FrameAxis('{self.frame}', axis={self.axis.tolist()})"

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot

        return cls(tiny_robot(), "tip", axis=rng.normal(size=3)), 4


@kernel(contiguous(i8(In3, In3, In3, i8, In1, In1, Out1, Out2, Out1)))
def frame_axis(T, K, BcV, j, e, mask, a, J, curvature):
    """The frame axis map from the state's joint poses T, Jacobian factor K (4, 3, dof) and [B | c] (``BcV``),
    for the axis e (3,) in joint j's frame: a = R_j e into ``a``, J[:, k] = (Ja[:, k] × a)·mask_k =
    (Σ_s a_s K[s, :, k])·mask_k into ``J`` (3, dof) and J̇q̇ = B_j a into ``curvature``. The products are
    BLAS's (``np.dot``), as numpy's are. Returns 3."""
    dof = K.shape[2]
    R = np.empty((3, 3))  # R_j, then B_j: contiguous for BLAS
    R[:, :] = T[j, :3, :3]
    np.dot(R, e, a)
    row = np.empty(3 * dof)
    np.dot(a, K[:3].reshape(3, 3 * dof), row)
    for r in range(3):
        for k in range(dof):
            J[r, k] = row[r * dof + k] * mask[k]
    R[:, :] = BcV[j, :3, :3]
    np.dot(R, a, curvature)
    return 3


class FramePose(RobotMap):
    """A frame's pose error to a target pose T_t = (R_t, p_t): y = (p − p_t, log(R_tᵀR)) ∈ R⁶ (m, rad),
    zero at the target. The rotation part's Jacobian is Jlog(R_tᵀR)·Rᵀ·Ja (pinocchio's Jlog3, the inverse right
    Jacobian of SO(3)); its J̇q̇ uses a central difference of Jlog3 along the motion (accurate to ~1e-9).
    Set ``target`` (4x4) to move the target between steps."""

    def __init__(self, robot, frame: str | None = None, target=None, name: str | None = None):
        super().__init__(robot)
        self.frame = frame or robot.ee_frame
        self.joint, self._R_jf, t = robot.frame_on_joint(self.frame)
        self._position = FramePosition(robot, self.frame)
        self.mask = robot.support[self.joint]
        self.output_dim = 6
        self.target = np.eye(4) if target is None else target
        self.name = name

    @property
    def target(self) -> np.ndarray:
        return self._target

    @target.setter
    def target(self, T) -> None:
        from ..robot import as_pose

        self._target = as_pose(T)

    def evaluate_from(self, st, q, qd):
        pin = pinocchio()
        p, Jp, ap, _ = self._position.evaluate_from(st, q, qd)
        j = self.joint
        R = st.R[j] @ self._R_jf
        Rt = self._target[:3, :3]
        Re = Rt.T @ R
        e = pin.log3(Re)
        Jlog = pin.Jlog3(Re)
        w = st.w[j]
        wb = R.T @ w  # the body angular velocity of R (and of R_tᵀR)
        Jr = Jlog @ R.T @ (st.Ja * self.mask)
        h = 1e-6
        dJlog = (pin.Jlog3(Re @ pin.exp3(h * wb)) - pin.Jlog3(Re @ pin.exp3(-h * wb))) / (2 * h)
        ar = dJlog @ wb + Jlog @ (R.T @ st.alpha[j])
        y = np.concatenate([p - self._target[:3, 3], e])
        J = np.vstack([Jp, Jr])
        return y, J, np.concatenate([ap, ar]), J @ qd

    def __repr__(self) -> str:
        return f"FramePose('{self.frame}')"

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot

        robot = tiny_robot()
        T = robot.frame_pose("tip", robot.q0)
        T[:3, 3] += rng.normal(size=3) * 0.1
        return cls(robot, "tip", target=T), 4


class JointLimitGaps(Map):
    """Distances to the position limits, y = (q − lower, upper − q) ∈ R^{2·dof} (rad or m), positive inside the
    limits; J = [I; −I]. Joints with an infinite limit get no row for it. ``buffer`` (per joint or scalar)
    shifts the limits inwards."""

    is_linear = True
    compiled = Compiled(AFFINE)

    def __init__(self, robot, buffer=0.0, name: str | None = None):
        bind_robot(self, robot)
        buf = np.broadcast_to(np.asarray(buffer, dtype=float), (robot.dof,)).copy()
        lo, hi = robot.lower + buf, robot.upper - buf
        self.lower_rows = np.flatnonzero(np.isfinite(lo))
        self.upper_rows = np.flatnonzero(np.isfinite(hi))
        self.lower, self.upper = lo, hi
        eye = np.eye(robot.dof)
        self._J = np.vstack([eye[self.lower_rows], -eye[self.upper_rows]])
        self.signed_rows = (
            np.concatenate([self.lower_rows, self.upper_rows]),
            np.concatenate([np.ones(len(self.lower_rows)), -np.ones(len(self.upper_rows))]),
        )
        self._b = np.concatenate([-lo[self.lower_rows], hi[self.upper_rows]])
        self.output_dim = self._J.shape[0]
        self._zeros = np.zeros(self.output_dim)
        self.name = name

    @property
    def A(self) -> np.ndarray:
        """The Jacobian [I; −I] (rows of the finite limits) (2·dof, dof): y = A q + b."""
        return self._J

    @property
    def b(self) -> np.ndarray:
        """The offsets (−lower, upper) of the finite limits: y = A q + b."""
        return self._b

    def output_dim_for(self, n: int) -> int:
        self.check_input_dim(n)
        return self.output_dim

    def evaluate(self, x, xd):
        return affine_map(self._J, self._b, x, self._zeros, self)  # the affine map's formula

    def __repr__(self) -> str:
        return f"JointLimitGaps({self.robot.name}, {self.output_dim} gaps)"

    @classmethod
    def example(cls, rng):
        from .._tiny import tiny_robot

        return cls(tiny_robot(), buffer=0.01), 4
