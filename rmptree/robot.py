"""A robot from URDF: pinocchio's kinematic model, its limits and frames, its collision spheres, and one
shared kinematic state per (q, q̇) that every kinematic map of the robot reads.

All positions are in the world frame (m), after the robot's base pose: the base pose is folded into the
model's placements of the joints and frames attached to the universe, so every frame, Jacobian and sphere
moves with it.
"""

from __future__ import annotations

import difflib
import math
import operator
from collections.abc import Mapping
from numbers import Real
from pathlib import Path

import numpy as np

from ._jit import In1, In2, Out2, Out3, i8, kernel
from ._pinocchio import pinocchio
from ._validate import positive, vector
from .ee_frame import default_ee_frame
from .errors import RobotError, ShapeError, UnknownFrameError
from .limits import Limits, per_joint
from .packages import resolve_uri as resolve_package_uri  # noqa: F401  (the name users were given)
from .packages import share_dirs  # noqa: F401

_HOMOGENEOUS = operator.attrgetter("homogeneous")  # an SE3's 4x4 matrix


def as_pose(base_pose) -> np.ndarray:
    """A 4x4 homogeneous transform from None, a 4x4 matrix, a pinocchio SE3, or a translation (3,)."""
    if base_pose is None:
        return np.eye(4)
    if hasattr(base_pose, "homogeneous"):
        return np.array(base_pose.homogeneous, dtype=float)
    T = np.asarray(base_pose, dtype=float)
    if T.shape == (3,):
        out = np.eye(4)
        out[:3, 3] = T
        T = out
    if T.shape != (4, 4):
        raise ShapeError(
            f"base_pose: expected a 4x4 transform, a pinocchio SE3 or a translation (3,), got {T.shape}"
        )
    if not np.isfinite(T).all():
        raise ShapeError("base_pose: contains NaN or infinity")
    R = T[:3, :3]
    if (
        not np.allclose(R @ R.T, np.eye(3), atol=1e-6)
        or np.linalg.det(R) < 0
        or not np.allclose(T[3], [0, 0, 0, 1])
    ):
        raise ShapeError("base_pose: the rotation block is not a rotation, or the last row is not [0 0 0 1]")
    return T


def closest(name: str, names, n: int = 8) -> list[str]:
    """The names most like ``name`` (for error messages that say what exists)."""
    names = list(names)
    best = difflib.get_close_matches(name, names, n=n, cutoff=0.0)
    return best + [x for x in names if x not in best][: max(0, n - len(best))]


# skew(v).reshape(9) = v @ _SKEW: the cross-product matrices of many vectors in one product.
_SKEW = np.zeros((3, 9))
_SKEW[2, 1], _SKEW[1, 2], _SKEW[2, 3], _SKEW[0, 5], _SKEW[1, 6], _SKEW[0, 7] = -1, 1, 1, -1, -1, 1


def skew(v: np.ndarray) -> np.ndarray:
    """[v]× for vectors v (..., 3): matrices (..., 3, 3) with [v]× u = v × u."""
    return (v @ _SKEW).reshape(v.shape[:-1] + (3, 3))


@kernel(i8(In2, In2, In2, In1, Out2, Out3, Out3))
def state_terms(J, dJ, support, qd, sums, BcV, K):
    """The kinematic state's stacked terms from pinocchio's world Jacobians J, J̇ (6, dof) at (q, q̇), the
    joints' support (nj, dof) and q̇: per joint j, ``sums`` [v0, w, a0, α] = Σ_k support[j, k]·q̇_k·[J; J̇][:, k]
    (nj, 12); ``BcV`` (nj, 6, 4) = [B | c] over [[w]× | v0] with B = [α]× + w wᵀ − ‖w‖² I (= [α]× + [w]×²)
    and c = a0 + w × v0, so that a point P on the joint has J̇q̇ = [B | c] [P, 1] and J q̇ = [[w]× | v0] [P, 1];
    and ``K`` (4, 3, dof) with K[s, r, k] = [Ja[:, k]]×[r, s] (s < 3), Jl[r, k] (s = 3), so that the Jacobian
    of P is Σ_s [P, 1]_s K[s]. Returns nj."""
    nj, dof = support.shape
    for j in range(nj):
        for c in range(12):
            sums[j, c] = 0.0
        for k in range(dof):
            sk = support[j, k] * qd[k]
            if sk != 0.0:
                for c in range(6):
                    sums[j, c] += sk * J[c, k]
                    sums[j, 6 + c] += sk * dJ[c, k]
        v0, w, a0, al = sums[j, 0:3], sums[j, 3:6], sums[j, 6:9], sums[j, 9:12]
        ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
        for r in range(3):
            for c in range(3):
                BcV[j, r, c] = w[r] * w[c] - (ww if r == c else 0.0)
        BcV[j, 0, 1] -= al[2]
        BcV[j, 0, 2] += al[1]
        BcV[j, 1, 0] += al[2]
        BcV[j, 1, 2] -= al[0]
        BcV[j, 2, 0] -= al[1]
        BcV[j, 2, 1] += al[0]
        BcV[j, 0, 3] = a0[0] + w[1] * v0[2] - w[2] * v0[1]
        BcV[j, 1, 3] = a0[1] + w[2] * v0[0] - w[0] * v0[2]
        BcV[j, 2, 3] = a0[2] + w[0] * v0[1] - w[1] * v0[0]
        BcV[j, 3, 0], BcV[j, 3, 1], BcV[j, 3, 2], BcV[j, 3, 3] = 0.0, -w[2], w[1], v0[0]
        BcV[j, 4, 0], BcV[j, 4, 1], BcV[j, 4, 2], BcV[j, 4, 3] = w[2], 0.0, -w[0], v0[1]
        BcV[j, 5, 0], BcV[j, 5, 1], BcV[j, 5, 2], BcV[j, 5, 3] = -w[1], w[0], 0.0, v0[2]
    for k in range(dof):
        a0_, a1_, a2_ = J[3, k], J[4, k], J[5, k]
        for r in range(3):
            K[3, r, k] = J[r, k]
        K[0, 0, k], K[1, 0, k], K[2, 0, k] = 0.0, -a2_, a1_  # [a]× row 0 = (0, −a2, a1)
        K[0, 1, k], K[1, 1, k], K[2, 1, k] = a2_, 0.0, -a0_
        K[0, 2, k], K[1, 2, k], K[2, 2, k] = -a1_, a0_, 0.0
    return nj


class KinematicState:
    """The robot's kinematics at one (q, q̇), world frame, index 0 the universe: joint rotations ``R``
    (nj, 3, 3) and origins ``p`` (nj, 3); the world Jacobians ``Jl``, ``Ja`` (3, dof) (pinocchio's WORLD
    convention: column k moves the point at the world origin); and per joint j, sums over its supporting
    joints of columns times q̇: ``v0``, ``w`` (velocity of the world-origin point; angular velocity) and
    ``a0``, ``alpha`` (the same for J̇q̇: accelerations at q̈ = 0), each (nj, 3).

    A point P rigidly on joint j then has Jacobian column k  mask[j, k]·(Jl[:, k] + [Ja[:, k]]× P), which
    is ``Jl + (jac_skew @ P)`` reshaped, and J̇q̇ = a0 + α × P + w × (v0 + w × P) = ``c[j] + B[j] @ P`` with
    c = a0 + w × v0 and B = [α]× + [w]×² (both linear in P, so computed once per joint, not per point).

    The same terms are stored stacked for batched products, every field above being a view of them:
    ``T`` (nj, 4, 4) the joint poses; ``BcV`` (nj, 6, 4) = [B | c] over [[w]× | v0], so J̇q̇ = Bc[j] @ [P, 1]
    (``Bc`` its first three rows) and J q̇ = BcV[j, 3:] @ [P, 1]; ``K`` (4, 3·dof),
    so the Jacobian of P is ([P, 1] @ K).reshape(3, dof) times the mask; ``sums`` (nj, 12) = [v0, w, a0, α];
    ``J`` (6, dof) = [Jl; Ja]. Every array is made afresh for each (q, q̇) and never changed.
    """

    __slots__ = ("T", "sums", "BcV", "K", "_J", "_jac_skew")

    def __init__(self, T: np.ndarray, sums: np.ndarray, BcV: np.ndarray, K: np.ndarray):
        self.T, self.sums, self.BcV, self.K = T, sums, BcV, K
        self._J = self._jac_skew = None

    R = property(lambda self: self.T[:, :3, :3], doc="joint rotations (nj, 3, 3)")
    p = property(lambda self: self.T[:, :3, 3], doc="joint origins (nj, 3), m")
    Jl = property(lambda self: self.J[:3], doc="linear world Jacobian (3, dof)")
    Ja = property(lambda self: self.J[3:], doc="angular world Jacobian (3, dof)")
    v0 = property(lambda self: self.sums[:, 0:3])
    w = property(lambda self: self.sums[:, 3:6])
    a0 = property(lambda self: self.sums[:, 6:9])
    alpha = property(lambda self: self.sums[:, 9:12])
    Bc = property(lambda self: self.BcV[:, :3], doc="[B | c] per joint (nj, 3, 4)")
    B = property(lambda self: self.Bc[:, :, :3], doc="[α]× + [w]×² per joint (nj, 3, 3)")
    c = property(lambda self: self.Bc[:, :, 3], doc="a0 + w × v0 per joint (nj, 3)")

    @property
    def J(self) -> np.ndarray:
        """The world Jacobian [Jl; Ja] (6, dof), read back from K (its entries are J's, exactly)."""
        if self._J is None:
            K = self.K.reshape(4, 3, -1)  # [s, r, k]; Ja's entries sit in [Ja]×: (2, 1), (0, 2), (1, 0)
            self._J = np.vstack([K[3], K[1, 2], K[2, 0], K[0, 1]])
        return self._J

    @property
    def jac_skew(self) -> np.ndarray:
        """(dof·3, 3): the stacked [Ja[:, k]]×."""
        if self._jac_skew is None:
            dof = self.K.shape[1] // 3
            self._jac_skew = self.K[:3].reshape(3, 3, dof).transpose(2, 1, 0).reshape(3 * dof, 3)
        return self._jac_skew

    def __repr__(self) -> str:
        return f"KinematicState({self.T.shape[0]} joints, dof={self.K.shape[1] // 3})"


class Robot:
    """An arm (or any fixed-base chain of 1-DOF revolute/prismatic joints) from a URDF.

    Attributes: ``dof``, ``q0`` (default configuration), ``ee_frame`` (the frame meant by "end-effector"),
    ``model`` (the pinocchio model; its joints are the root's coordinates, in its order), ``joint_names``,
    ``lower``/``upper`` (position limits, rad or m), ``velocity_limit`` (rad/s or m/s), ``base_pose`` (4x4),
    ``spheres`` (a :class:`~rmptree.spheres.SphereSet` or None), ``urdf_path``, ``package_dirs``, ``name``,
    ``locked_joints`` ({joint name: value}, rad or m, the URDF joints :meth:`from_urdf` fixed; {} for none).

    Limits a real controller enforces, beside the URDF's: ``acceleration_limit`` (rad/s² or m/s²) and
    ``jerk_limit`` (rad/s³ or m/s³), one per joint or None where unknown (a URDF has neither: give them to
    :meth:`from_urdf`), and ``control_rate`` (Hz, the rate the controller takes commands at, or None);
    ``limits`` gathers all five into a :class:`~rmptree.limits.Limits`.
    """

    def __init__(
        self,
        model,
        *,
        name: str = "robot",
        urdf_path=None,
        package_dirs=(),
        q0=None,
        ee_frame=None,
        spheres=None,
        srdf_path=None,
        base_pose=None,
        acceleration_limit=None,
        jerk_limit=None,
        control_rate=None,
    ):
        pin = pinocchio()
        model = _angle_coordinates(pin, model)
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.nq != 1 or joint.nv != 1:
                raise RobotError(
                    f"{name}: joint '{model.names[j]}' is a {joint.shortname()} with nq={joint.nq}, nv={joint.nv}; "
                    "rmptree supports 1-DOF revolute (continuous too) and prismatic joints (lock it)"
                )
        if model.nv == 0:
            raise RobotError(f"{name}: the model has no movable joint (rmptree needs at least one)")
        self.name = name
        self.urdf_path = None if urdf_path is None else Path(urdf_path)
        self.srdf_path = None if srdf_path is None else Path(srdf_path)
        self.package_dirs = [Path(p) for p in package_dirs]
        self.base_pose = as_pose(base_pose)
        if base_pose is not None:
            _move_base(pin, model, self.base_pose)
        self.model = model
        self.data = model.createData()
        self._frame_ids: tuple[int, dict[str, int]] | None = None
        self.dof = int(model.nv)
        self.joint_names = [model.names[j] for j in range(1, model.njoints)]
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)
        self.acceleration_limit = per_joint(
            acceleration_limit, f"{name}: acceleration_limit", self.joint_names, unit="rad/s² or m/s²"
        )
        self.jerk_limit = per_joint(
            jerk_limit, f"{name}: jerk_limit", self.joint_names, unit="rad/s³ or m/s³"
        )
        self.control_rate = None if control_rate is None else positive(control_rate, f"{name}: control_rate")
        self.q0 = self._default_q(q0)
        if ee_frame is None:
            ee_frame, self.ee_frame_reason = default_ee_frame(model)
        else:
            self.ee_frame_reason = "given"
        self.ee_frame = ee_frame
        self.frame_id(self.ee_frame)  # fail now, naming the frames, rather than at the first map
        # support[j, k]: joint k (a column of the Jacobian) moves joint j.
        self.support = np.zeros((model.njoints, self.dof))
        for j in range(1, model.njoints):
            for k in model.supports[j]:
                if k > 0:
                    self.support[j, model.joints[k].idx_v] = 1.0
        self.spheres = None
        if spheres is not None:
            self.set_spheres(spheres)
        self.locked_joints: dict[str, float | tuple[float, ...]] = {}  # from_urdf records what it locked

    # --- construction -----------------------------------------------------------------------------------
    @classmethod
    def from_urdf(
        cls,
        path,
        package_dirs=None,
        locked_joints=(),
        base_pose=None,
        *,
        q0=None,
        ee_frame=None,
        spheres=None,
        srdf=None,
        name=None,
        acceleration_limit=None,
        jerk_limit=None,
        control_rate=None,
    ) -> Robot:
        """Build a robot from a URDF file (kinematics, limits, inertias by pinocchio).

        ``package_dirs`` are folders ``package://`` mesh URIs resolve against (example-robot-data's share folder
        is always tried); ``locked_joints`` are joints fixed and removed from the configuration: joint names
        (a list or tuple), each fixed at its neutral value clipped into its limits (0 rad or m for a
        revolute or prismatic joint whose range holds 0), or {joint name: value} (rad or m; an angle θ for a
        continuous joint; None for the neutral value), each value checked within the joint's URDF limits
        (LimitError naming the joint otherwise). The links beyond a locked joint become fixed to the link
        before it at that value, so their collision spheres and meshes are where the value puts them;
        ``robot.locked_joints`` records {joint name: value} as locked. ``base_pose`` places the robot in
        the world (4x4, SE3 or translation). Position and velocity limits come from the URDF; a URDF has no
        acceleration or jerk limits: ``acceleration_limit`` and ``jerk_limit`` (a number, one per joint, or
        {joint: value}) give them, else they stay None (the limit-aware resolve then needs them given);
        ``control_rate`` (Hz) is the controller's command rate.
        """
        from ._urdf import check_urdf_file

        pin = pinocchio()
        path = Path(path)
        if not path.is_file():
            raise RobotError(f"URDF file not found: {path}")
        # Checked here, not by pinocchio: its parser prints to stderr, drops bad elements silently, and
        # crashes the interpreter on very deep chains (see rmptree._urdf).
        check_urdf_file(path)
        try:
            full = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError with its parser's message
            raise RobotError(f"cannot parse URDF {path}: {exc}") from exc
        model, locked = full, {}
        if locked_joints:
            ids, q_ref, locked = _locked_configuration(pin, full, locked_joints, path.name)
            model = pin.buildReducedModel(full, ids, q_ref)
        robot = cls(
            model,
            name=name or path.stem,
            urdf_path=path,
            package_dirs=package_dirs or (),
            q0=q0,
            ee_frame=ee_frame,
            spheres=spheres,
            srdf_path=srdf,
            base_pose=base_pose,
            acceleration_limit=acceleration_limit,
            jerk_limit=jerk_limit,
            control_rate=control_rate,
        )
        robot.locked_joints = locked
        return robot

    def _default_q(self, q0) -> np.ndarray:
        if q0 is None:  # mid-range; a joint unbounded on a side: 0 clipped into its limit
            bounded = np.isfinite(self.lower) & np.isfinite(self.upper)
            mid = 0.5 * (np.where(bounded, self.lower, 0.0) + np.where(bounded, self.upper, 0.0))
            return np.where(bounded, mid, np.clip(0.0, self.lower, self.upper))
        q0 = vector(q0, f"{self.name} q0", self.dof)
        outside = np.flatnonzero((q0 < self.lower) | (q0 > self.upper))
        if outside.size:
            raise RobotError(
                f"{self.name}: q0 is outside the joint limits at "
                + ", ".join(
                    f"{self.joint_names[i]} ({q0[i]:.3f} not in [{self.lower[i]:.3f}, {self.upper[i]:.3f}])"
                    for i in outside
                )
            )
        return q0

    def set_spheres(self, spheres) -> None:
        """Attach a collision-sphere set (a SphereSet, or a path to a sphere file); checks its links exist."""
        from .spheres import SphereSet

        if not isinstance(spheres, SphereSet):
            spheres = SphereSet.load(spheres)
        spheres.check_links(self.link_names())
        self.spheres = spheres

    @property
    def limits(self) -> Limits:
        """Position, velocity, acceleration and jerk limits per joint (:class:`~rmptree.limits.Limits`)."""
        return Limits.of(self)

    # --- names ------------------------------------------------------------------------------------------
    def frames(self) -> list[str]:
        """Every frame name of the model (links, joints, fixed frames), in model order."""
        return [f.name for f in self.model.frames]

    def link_names(self) -> list[str]:
        pin = pinocchio()
        return [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]

    def frame_id(self, name: str) -> int:
        """The model index of a frame; an unknown name raises UnknownFrameError listing the closest names."""
        if not isinstance(name, str) or not self.model.existFrame(name):
            raise UnknownFrameError(
                f"{self.name} has no frame {name!r}; closest: {', '.join(closest(str(name), self.frames()))}"
            )
        ids = self._frame_ids
        if ids is None or ids[0] != self.model.nframes:  # built once (again if frames were added)
            body, table = pinocchio().FrameType.BODY, {}
            for i, f in enumerate(self.model.frames):
                # A link and a (fixed) joint may share a name: the link's frame is the one meant.
                if f.name not in table or (f.type == body and self.model.frames[table[f.name]].type != body):
                    table[f.name] = i
            ids = self._frame_ids = (self.model.nframes, table)
        return ids[1][name]

    def reach_radius(self, frame: str | None = None) -> tuple[np.ndarray, float]:
        """(centre (3,), radius m): every position ``frame`` (default ``ee_frame``) can take lies within the
        radius of the centre, the world position of the first moving joint on its chain. The radius is the
        sum of the chain's link lengths (joint origin to joint origin, then to the frame) at q0, plus the
        travel of prismatic joints: an upper bound, so a target outside it cannot be reached."""
        pin = pinocchio()
        model, data = self.model, self.data
        frame_index = self.frame_id(frame or self.ee_frame)
        pin.forwardKinematics(model, data, self.q0)
        pin.updateFramePlacements(model, data)
        chain, j = [], int(model.frames[frame_index].parentJoint)
        while j > 0:
            chain.append(j)
            j = int(model.parents[j])
        chain.reverse()
        points = [np.array(data.oMi[j].translation) for j in chain] + [
            np.array(data.oMf[frame_index].translation)
        ]
        radius = sum(float(np.linalg.norm(b - a)) for a, b in zip(points, points[1:]))
        for j in chain:
            if model.joints[j].shortname().startswith("JointModelP"):  # prismatic: its travel adds reach
                i = model.joints[j].idx_q
                span = model.upperPositionLimit[i] - model.lowerPositionLimit[i]
                radius += float(span) if np.isfinite(span) else np.inf
        centre = points[0] if chain else points[-1]
        return centre, radius

    def frame_on_joint(self, name: str) -> tuple[int, np.ndarray, np.ndarray]:
        """(joint index, rotation (3, 3), translation (3,)) of a frame relative to the joint it is fixed to."""
        frame = self.model.frames[self.frame_id(name)]
        return (
            int(frame.parentJoint),
            np.array(frame.placement.rotation),
            np.array(frame.placement.translation),
        )

    # --- kinematics -------------------------------------------------------------------------------------
    def kinematics(self, q: np.ndarray, qd: np.ndarray) -> KinematicState:
        """The kinematic state at (q, q̇) (rad, rad/s; float arrays of shape (dof,)), made afresh by one
        pinocchio call (``computeJointJacobiansTimeVariation``, which also does forward kinematics). A tree
        makes it once per evaluation and hands it to every map of this robot (``RobotMap.evaluate_from``)."""
        pin = pinocchio()
        model, data = self.model, self.data
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)  # checks the sizes of q and q̇
        if type(qd) is not np.ndarray or qd.dtype != np.float64:  # the kernel reads float64 only
            qd = np.asarray(qd, dtype=float)
        T = np.array(list(map(_HOMOGENEOUS, data.oMi.tolist())))  # no comprehension frame (~0.1 µs)
        nj, dof = model.njoints, self.dof
        sums, BcV, K = np.empty((nj, 12)), np.empty((nj, 6, 4)), np.empty((4, 3, dof))
        state_terms(data.J, data.dJ, self.support, qd, sums, BcV, K)  # pinocchio's J, J̇: only read
        return KinematicState(T, sums, BcV, K.reshape(4, 3 * dof))

    state = kinematics  # the name of earlier releases

    def frame_pose(self, frame: str, q) -> np.ndarray:
        """The world pose (4x4) of a frame at q."""
        pin = pinocchio()
        q = vector(q, "q", self.dof)
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[self.frame_id(frame)].homogeneous)

    def fk(self, q, frame: str | None = None) -> np.ndarray:
        """Forward kinematics: the world pose (4x4, m) of ``frame`` (default the robot's ``ee_frame``) at q."""
        return self.frame_pose(self.ee_frame if frame is None else frame, q)

    def ee_position(self, q) -> np.ndarray:
        """The end-effector frame's world position (3,) m at q."""
        return self.fk(q)[:3, 3].copy()

    def mass_matrix(self, q) -> np.ndarray:
        """The joint-space mass matrix M(q) (CRBA), kg·m² for revolute joints: the kinetic-energy metric
        ½q̇ᵀM(q)q̇ of the seed's Section 6.2, symmetric positive definite."""
        pin = pinocchio()
        q = vector(q, "q", self.dof)
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T  # pinocchio fills the upper triangle only

    def check_within_limits(self, q, name: str = "q", tol: float = 1e-9) -> None:
        """Raise LimitError when q lies outside the position limits, naming the joints."""
        from .errors import LimitError

        q = vector(q, name, self.dof)
        outside = np.flatnonzero((q < self.lower - tol) | (q > self.upper + tol))
        if outside.size:
            raise LimitError(
                f"{self.name}: {name} is outside the joint limits at "
                + ", ".join(
                    f"{self.joint_names[i]} ({q[i]:.4f} not in [{self.lower[i]:.4f}, {self.upper[i]:.4f}])"
                    for i in outside
                )
            )

    def __repr__(self) -> str:
        spheres = f", {len(self.spheres)} spheres" if self.spheres is not None else ""
        return f"Robot('{self.name}', dof={self.dof}, ee_frame='{self.ee_frame}'{spheres})"


def _locked_configuration(pin, full, locked_joints, where: str) -> tuple[list[int], np.ndarray, dict]:
    """(joint ids, reference configuration of ``full``, {name: value}) for locking ``locked_joints`` in
    ``full``: names (each at its neutral value clipped into its limits) or {name: value or None}. Values are
    rad or m, an angle for a continuous joint (configured by (cos θ, sin θ) in ``full``); a value outside the
    joint's URDF limits raises LimitError, an unknown name RobotError listing the joints; ``where`` (the
    URDF's file name) starts the messages."""
    from .errors import LimitError

    if isinstance(locked_joints, str):  # one name, not its letters
        locked_joints = (locked_joints,)
    requested = dict(locked_joints) if isinstance(locked_joints, Mapping) else dict.fromkeys(locked_joints)
    names = list(full.names)[1:]
    q_ref = np.clip(pin.neutral(full), full.lowerPositionLimit, full.upperPositionLimit)
    ids, locked = [], {}
    for joint, value in requested.items():
        if not isinstance(joint, str) or joint not in names:
            raise RobotError(
                f"{where}: cannot lock joint {joint!r}: no such joint; joints are "
                f"{', '.join(closest(str(joint), names))}"
            )
        j = full.getJointId(joint)
        iq, nq = full.joints[j].idx_q, full.joints[j].nq
        continuous = full.joints[j].nv == 1 and nq == 2  # (cos θ, sin θ)
        if value is not None:
            if nq != 1 and not continuous:
                raise RobotError(
                    f"{where}: cannot lock joint {joint!r} at {value!r}: it has {nq} coordinates "
                    "(lock it by name, at its neutral configuration)"
                )
            if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
                raise RobotError(
                    f"{where}: locked joint {joint!r}: the value must be a finite number, got {value!r}"
                )
            value = float(value)
            if continuous:
                q_ref[iq : iq + 2] = math.cos(value), math.sin(value)
            else:
                lower, upper = float(full.lowerPositionLimit[iq]), float(full.upperPositionLimit[iq])
                if not lower - 1e-12 <= value <= upper + 1e-12:
                    raise LimitError(
                        f"{where}: cannot lock joint {joint!r} at {value:g}: outside its limits "
                        f"[{lower:g}, {upper:g}] (rad or m)"
                    )
                q_ref[iq] = min(max(value, lower), upper)
        if continuous:
            locked[joint] = math.atan2(q_ref[iq + 1], q_ref[iq])
        elif nq == 1:
            locked[joint] = float(q_ref[iq])
        else:
            locked[joint] = tuple(float(v) for v in q_ref[iq : iq + nq])
        ids.append(j)
    return ids, q_ref, locked


def _angle_coordinates(pin, model):
    """The model itself, or, when it has continuous joints (pinocchio's unbounded revolutes, configured by
    (cos θ, sin θ), nq = 2), a copy in which each is a revolute about the same axis configured by its angle θ
    (rad) with infinite position limits: every joint then has nq = nv = 1, so q is a vector of Rⁿ."""
    unbounded = {"JointModelRUBX": "X", "JointModelRUBY": "Y", "JointModelRUBZ": "Z"}
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    if not any(k in unbounded or k == "JointModelRevoluteUnboundedUnaligned" for k in kinds):
        return model
    new = pin.Model()
    new.name, new.gravity = model.name, model.gravity
    for j, kind in enumerate(kinds, start=1):
        joint = model.joints[j]
        iq, iv, nq, nv = joint.idx_q, joint.idx_v, joint.nq, joint.nv
        lower = np.array(model.lowerPositionLimit[iq : iq + nq])
        upper = np.array(model.upperPositionLimit[iq : iq + nq])
        if kind in unbounded:
            joint = getattr(pin, f"JointModelR{unbounded[kind]}")()
        elif kind == "JointModelRevoluteUnboundedUnaligned":
            data = joint.createData()
            joint.calc(data, np.array([1.0, 0.0]))
            joint = pin.JointModelRevoluteUnaligned(np.array(data.S).reshape(-1)[3:])  # S = [0; axis]
        if joint.nq != nq:
            lower, upper = np.full(1, -np.inf), np.full(1, np.inf)
        v = slice(iv, iv + nv)
        index = new.addJoint(
            int(model.parents[j]),
            joint,
            model.jointPlacements[j],
            model.names[j],
            np.array(model.effortLimit[v]),
            np.array(model.velocityLimit[v]),
            lower,
            upper,
        )
        new.inertias[index] = model.inertias[j]
    for frame in list(model.frames)[1:]:  # same joints, same order: parent joint and frame indices hold
        new.addFrame(pin.Frame(frame), False)  # the inertias are the joints' already
    for field in ("friction", "damping", "armature", "rotorInertia", "rotorGearRatio"):
        setattr(new, field, np.array(getattr(model, field)))  # indexed by velocity: unchanged
    return new


def _move_base(pin, model, T: np.ndarray) -> None:
    """Fold the base pose into the placements of everything attached to the universe."""
    base = pin.SE3(T[:3, :3], T[:3, 3])
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = base * model.jointPlacements[j]
    for f in range(model.nframes):
        frame = model.frames[f]
        if frame.parentJoint == 0 and frame.name != "universe":
            frame.placement = base * frame.placement
            model.frames[f] = frame
