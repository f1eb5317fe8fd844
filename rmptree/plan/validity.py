"""Which configurations and motions are free: the robot's collision spheres against the World, with a margin,
batched over many configurations at once.

The model is the one the tree avoids with (the spheres; they stand 10-15 mm out of the Panda's meshes), so a
planned path is one the avoidance leaves let the arm follow. A state q is **valid** when every sphere i,
centre cᵢ(q) and radius rᵢ, keeps

    sd(cᵢ(q)) − rᵢ ≥ margin    (sd: the world's signed distance, m)

A **motion** from a to b (the straight segment in configuration space) is checked at states so close that no
sphere centre moves more than ``resolution`` [m] between two of them. The bound on that motion is exact, not
sampled: a sphere's centre moves at most ‖Δc‖ ≤ Σⱼ Rⱼ·|Δqⱼ|, Rⱼ [m/rad] the longest lever of any sphere about
joint j (:attr:`SphereKinematics.levers`, the link lengths from joint j to the sphere, by the triangle
inequality), so a segment gets n = ⌈Σⱼ Rⱼ|bⱼ − aⱼ| / resolution⌉ intervals, and every state in between is within
resolution/2 of a checked one: along a valid motion every sphere keeps a clearance ≥ margin − resolution/2.
The states of a motion are checked in batches (forward kinematics in numpy over the batch, one sparse
distance query for all their spheres): a coarse batch first, whose clearances also certify the intervals
between its states that are too far from any obstacle to touch one (:meth:`StateValidity.motion_valid`),
then the states of the intervals left.

**Compiled.** With numba (a dependency) and a world of obstacles with compiled formulas (spheres, boxes,
capsules, cylinders, planes, any rounded box), the same
checks run in the compiled kernels of :mod:`~rmptree.plan.validity_kernels`: a state, a batch or a whole motion in one
call, each state stopping at its first sphere that breaks the margin, a link's spheres skipped together for
an obstacle they are far from, a motion stopping at its first state refused outside the funnels (its last
state first). The answers are the numpy path's (tests compare them; only a tie to the last bit could differ).
The numpy path remains for other worlds, should numba fail to load, and with ``compiled=False``.
"""

from __future__ import annotations

import math

import numpy as np

from .._pinocchio import pinocchio
from .._validate import positive, vector
from ..errors import ParameterError, ShapeError
from ..joints import joint_motion
from ..maps import LinkSpheres
from ..world import World

# States per batch of a motion check: the coarse pass takes every COARSE-th state (it catches most blocked
# motions at a fraction of the cost), then the rest.
COARSE = 8


def _plain(x: np.ndarray) -> np.ndarray:
    """x as a writeable C-contiguous float array (one compiled signature for every caller's arrays)."""
    if x.dtype != np.float64 or not x.flags.c_contiguous or not x.flags.writeable:
        return np.array(x, dtype=np.float64, order="C")
    return x


def load_kernels():
    """The compiled kernels (:mod:`~rmptree.plan.validity_kernels`), or None without numba (or when numba cannot set
    them up, e.g. without a writeable cache folder: the numpy path then)."""
    try:
        from . import validity_kernels as kernels
    except Exception:  # ImportError without numba; numba's own errors otherwise
        return None
    return kernels


class SphereKinematics:
    """The robot's collision-sphere centres at many configurations at once: forward kinematics in numpy over
    a batch (per joint j, T_j = T_parent · M_j · X_j(q_j), X_j a rotation about or a translation along the
    joint axis), then each centre as its joint's pose times its offset. Tied to pinocchio by a test.

    - ``radii`` (N,) m, ``links`` (N,) the spheres' link names
    - ``levers`` (dof,) m/rad (m/m for a prismatic joint): Rⱼ, an upper bound of ‖∂cᵢ/∂qⱼ‖ over every sphere i
      and every configuration: a sphere moves at most Σⱼ Rⱼ|Δqⱼ| when q moves by Δq along a segment
    """

    def __init__(self, robot):
        spheres = LinkSpheres(robot)  # its joints and offsets: each sphere's centre in its joint's frame
        model = robot.model
        self.robot = robot
        self.radii = np.array(spheres.radii, dtype=float)
        self.links = tuple(spheres.links)
        self.joints = np.asarray(spheres.joints, dtype=np.intp)
        self.offsets = np.asarray(spheres.offsets, dtype=float).reshape(-1, 3)
        self._offsets_h = np.hstack([self.offsets, np.ones((len(self.offsets), 1))])
        self.njoints = model.njoints
        self.parents = [int(model.parents[j]) for j in range(model.njoints)]
        self.placements = [np.array(model.jointPlacements[j].homogeneous) for j in range(model.njoints)]
        self.index = [int(model.joints[j].idx_q) for j in range(model.njoints)]  # the q entry of joint j
        self.kinds, self.axes = ["universe"], [np.zeros(3)]
        for j in range(1, model.njoints):
            kind, axis = joint_motion(model.joints[j])
            self.kinds.append(kind)
            self.axes.append(axis)
        self._skews = [_skew(a) for a in self.axes]
        self._squares = [K @ K for K in self._skews]
        self.levers = self._levers(robot)
        self._pin, self._data = pinocchio(), model.createData()  # its own data: the robot's state stays valid

    def _levers(self, robot) -> np.ndarray:
        """Rⱼ: for each joint, the longest distance from its origin to a sphere centre it moves, bounded by
        the lengths of the joint placements along the chain (plus a prismatic joint's travel), m/rad."""
        lower, upper = robot.lower, robot.upper
        R = np.zeros(robot.dof)
        for i, J in enumerate(self.joints):
            chain = []  # J, its parent, ... up to the first joint
            k = int(J)
            while k > 0:
                chain.append(k)
                k = self.parents[k]
            reach = float(np.linalg.norm(self.offsets[i]))  # from joint J's origin to the centre
            for k in chain:  # joints from J up: reach is the bound from k's origin
                q = self.index[k]
                if self.kinds[k] == "prismatic":
                    R[q] = max(R[q], 1.0)
                    reach += max(abs(lower[q]), abs(upper[q]))
                else:
                    R[q] = max(R[q], reach)
                reach += float(np.linalg.norm(self.placements[k][:3, 3]))
        return R

    def joint_poses(self, Q: np.ndarray) -> np.ndarray:
        """T_world_joint (B, njoints, 4, 4) at the configurations Q (B, dof)."""
        B = Q.shape[0]
        if B == 1:  # one state: pinocchio's forward kinematics beats seven rounds of small numpy calls
            self._pin.forwardKinematics(self.robot.model, self._data, Q[0])
            return np.array([M.homogeneous for M in self._data.oMi])[None]
        T = np.empty((B, self.njoints, 4, 4))
        T[:, 0] = np.eye(4)
        eye = np.eye(3)
        for j in range(1, self.njoints):
            x = Q[:, self.index[j]]
            X = np.zeros((B, 4, 4))
            X[:, 3, 3] = 1.0
            if self.kinds[j] == "revolute":  # Rodrigues: R = I + sin θ K + (1 − cos θ) K²
                K = self._skews[j]
                K2 = self._squares[j]
                X[:, :3, :3] = eye + np.sin(x)[:, None, None] * K + (1.0 - np.cos(x))[:, None, None] * K2
            else:
                X[:, :3, :3] = eye
                X[:, :3, 3] = x[:, None] * self.axes[j]
            T[:, j] = T[:, self.parents[j]] @ (self.placements[j] @ X)
        return T

    def centres(self, Q) -> np.ndarray:
        """The sphere centres (B, N, 3) m in the world at configurations Q (B, dof) (or one q (dof,): (N, 3))."""
        Q = np.asarray(Q, dtype=float)
        one = Q.ndim == 1
        Q2 = Q.reshape(1, -1) if one else Q
        T = self.joint_poses(Q2)[:, self.joints, :3, :]  # (B, N, 3, 4)
        C = np.einsum("bnij,nj->bni", T, self._offsets_h)
        return C[0] if one else C

    def sweep(self, a: np.ndarray, b: np.ndarray) -> float:
        """The bound Σⱼ Rⱼ|bⱼ − aⱼ| [m] on how far any sphere centre moves along the segment a → b."""
        return float(self.levers @ np.abs(np.asarray(b, dtype=float) - np.asarray(a, dtype=float)))


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class Collision:
    """The deepest sphere-obstacle pair of a state: ``link``, ``obstacle`` (names), ``clearance`` [m]
    (sd(c) − r; below the margin when the state is invalid, negative when the sphere overlaps)."""

    __slots__ = ("link", "obstacle", "clearance")

    def __init__(self, link: str, obstacle: str, clearance: float):
        self.link, self.obstacle, self.clearance = link, obstacle, clearance

    def __repr__(self) -> str:
        return f"Collision({self.link} / {self.obstacle}, clearance {1000 * self.clearance:.1f} mm)"


class StateValidity:
    """State and motion validity of ``robot`` among ``world``'s obstacles (see the module docstring).

    - ``margin`` [m]: the clearance every sphere must keep at a valid state (default 0.01)
    - ``resolution`` [m]: the largest move of any sphere centre between two checked states of a motion
      (default 0.02, twice the default margin): along a valid motion every sphere keeps ≥ margin −
      resolution/2, that is ≥ 0 with the defaults (the spheres themselves clear, the meshes inside them more)
    - ``valid(q)``, ``valid_many(Q)``: one state, or a batch (B, dof) → (B,) bools
    - ``clearances(Q)``: (B,) m, each state's smallest sphere clearance sd − r (inf where nothing is nearer
      than the largest radius + margin + ``reach``)
    - ``collision(q)``: the deepest pair of an invalid state (:class:`Collision`), None for a valid one
    - ``motion_valid(a, b)``, ``motion_states(a, b)``: the segment's check and the states it checks
    - ``checks``: the states checked so far (a counter for reports)
    - ``compiled``: None (default) runs the numba kernels when numba is installed, True requires them,
      False keeps the numpy path; the property :attr:`uses_kernels` says whether a check now runs compiled

    The world is read as it is at each call: obstacles that move are checked where they are now.
    """

    def __init__(
        self, robot, world, margin: float = 0.01, resolution: float = 0.02, *, compiled: bool | None = None
    ):
        if not isinstance(world, World):
            raise ParameterError(f"StateValidity needs an rmptree World, got {type(world).__name__}")
        self.robot, self.world = robot, world
        self.margin = positive(margin, "StateValidity margin", allow_zero=True)
        self.resolution = positive(resolution, "StateValidity resolution")
        self.spheres = SphereKinematics(robot)
        self.lower, self.upper = np.array(robot.lower), np.array(robot.upper)
        self.checks = 0
        self._kernels = None if compiled is False else load_kernels()
        if compiled and self._kernels is None:
            raise ParameterError("StateValidity(compiled=True) needs numba: pip install numba")
        self._kinematics = None
        if self._kernels is not None:
            self._kinematics, _ = self._kernels.kinematics(self.spheres)
        self._joint_rows = np.ascontiguousarray(np.vstack([self.spheres.levers, self.lower, self.upper]))
        self._out = np.empty((2, 256), dtype=np.int64)  # the kernels' states left to the funnels
        self._info = np.zeros(3, dtype=np.int64)
        self._obstacles = None  # the kernels' obstacle table,
        self._version = None  # made at this world version
        self._no_endpoints = np.zeros((0, robot.dof))

    @property
    def uses_kernels(self) -> bool:
        """Whether checks run in the compiled kernels (numba is there and every obstacle is of a kind they
        evaluate), for the world as it is now."""
        return self._table() is not None

    def _table(self):
        """The kernels' obstacle table of the world as it is now (rebuilt when its version moves on), None
        on the numpy path."""
        if self._kernels is None:
            return None
        if self._version != self.world.version:
            self._obstacles = self._kernels.obstacle_table(self.world)
            self._version = self.world.version
        return self._obstacles

    def __repr__(self) -> str:
        return (
            f"StateValidity({self.robot.name}, {len(self.world)} obstacles, margin={self.margin:g} m, "
            f"resolution={self.resolution:g} m)"
        )

    # --- states ------------------------------------------------------------------------------------------
    def _pairs(self, Q: np.ndarray, reach: float = 0.0):
        """(state index (M,), sphere index (M,), obstacle (M,), slack (M,)): the sphere-obstacle pairs of the
        states Q (B, dof) with slack sd − r − margin < reach."""
        C = self.spheres.centres(Q)
        B, N = C.shape[:2]
        self.checks += B
        radii = self.spheres.radii
        near = self.world.signed_distance(
            C.reshape(-1, 3), max_distance=float(radii.max()) + self.margin + reach
        )
        sphere = near.point % N
        slack = near.distance - radii[sphere] - self.margin
        keep = slack < reach
        return near.point[keep] // N, sphere[keep], near.obstacle[keep], slack[keep]

    def _batch(self, Q) -> np.ndarray:
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.robot.dof:
            raise ShapeError(
                f"StateValidity: expected configurations of shape (B, {self.robot.dof}), got {Q.shape}"
            )
        return Q

    def valid_many(self, Q) -> np.ndarray:
        """(B,) bools: which of the configurations Q (B, dof) are within the joint limits and keep every
        sphere ``margin`` off every obstacle."""
        Q = self._batch(Q)
        table = self._table()
        if table is not None and len(table):
            return self._valid_compiled(_plain(Q), table)
        ok = np.all((Q >= self.lower - 1e-12) & (Q <= self.upper + 1e-12), axis=1)
        if not len(self.world) or not ok.any():
            return ok
        state, _, _, slack = self._pairs(Q)
        ok[state[slack < 0.0]] = False
        return ok

    def valid(self, q) -> bool:
        """Whether one configuration (dof,) is valid."""
        if not (isinstance(q, np.ndarray) and q.dtype == np.float64 and q.shape == (self.robot.dof,)):
            q = vector(q, "StateValidity q", self.robot.dof)  # a float array is taken as it is (NaN: invalid)
        return bool(self.valid_many(q[None])[0])

    def clearances(self, Q, reach: float = 0.1) -> np.ndarray:
        """(B,) m: each state's smallest sphere clearance sd(c) − r over the pairs within ``reach`` [m] beyond
        the margin (inf where there is none)."""
        Q = self._batch(Q)
        table = self._table()
        if table is not None and len(table):
            self.checks += len(Q)
            out = np.empty(len(Q))
            params = np.array((self.margin, self.resolution, 0.0))
            self._kernels.clearances(_plain(Q), params, *self._kinematics, table, float(reach), out)
            return out
        out = np.full(len(Q), math.inf)
        if len(self.world):
            state, _, _, slack = self._pairs(Q, reach)
            np.minimum.at(out, state, slack + self.margin)
        return out

    def collision(self, q) -> Collision | None:
        """The deepest sphere-obstacle pair of q when q is invalid (joint limits aside), else None."""
        q = vector(q, "StateValidity q", self.robot.dof)
        if not len(self.world):
            return None
        _, sphere, obstacle, slack = self._pairs(q[None])
        if not len(slack) or slack.min() >= 0.0:
            return None
        i = int(np.argmin(slack))
        name = self.world[int(obstacle[i])].name
        return Collision(self.spheres.links[int(sphere[i])], name, float(slack[i] + self.margin))

    # --- motions -----------------------------------------------------------------------------------------
    def motion_states(self, a, b) -> np.ndarray:
        """The states (n + 1, dof) a motion check of the segment a → b looks at, ends included: n intervals,
        each moving no sphere centre more than ``resolution``."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(1, math.ceil(self.spheres.sweep(a, b) / self.resolution - 1e-12))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        return a + t * (b - a)

    def motion_valid(self, a, b) -> bool:
        """Whether the segment a → b is a valid motion (the ends included).

        The coarse states (every COARSE-th of :meth:`motion_states`, and the ends) are checked first, with
        their sphere clearances c: an interval between two of them, a and b, whose spheres move at most S
        (the sweep bound) is free without looking inside when c_a + c_b ≥ S + 2g, g = margin −
        resolution/2 (every state inside is within tS of a and (1 − t)S of b, so it keeps
        max(c_a − tS, c_b − (1 − t)S) ≥ (c_a + c_b − S)/2). Only the other intervals' states are checked,
        in one batch: in open space a motion costs an eighth of its states.

        Compiled (:mod:`~rmptree.plan.validity_kernels`), the whole check is one call, which stops at the first state
        refused outside the funnels; the refused states it leaves to them are decided here after it."""
        table = self._table()
        if table is not None:
            return self._motion_compiled(a, b, table)
        Q = self.motion_states(a, b)
        picks = np.unique(np.append(np.arange(0, len(Q), COARSE), len(Q) - 1))
        coarse = Q[picks]
        c = self.clearances(coarse, reach=COARSE * self.resolution)
        free = c >= self.margin
        if not free.all():
            free[~free] = self.valid_many(coarse[~free])  # a funnel may take what the spheres refuse
            if not free.all():
                return False
        sweeps = self.spheres.levers @ np.abs(np.diff(coarse, axis=0)).T  # (intervals,) m
        guarantee = self.margin - 0.5 * self.resolution
        open_ = c[:-1] + c[1:] >= sweeps + 2.0 * guarantee
        inner = [np.arange(picks[i] + 1, picks[i + 1]) for i in np.flatnonzero(~open_)]
        inner = np.concatenate(inner) if inner else np.zeros(0, dtype=np.intp)
        return bool(not len(inner) or self.valid_many(Q[inner]).all())

    def _valid_compiled(self, Q: np.ndarray, table: np.ndarray) -> np.ndarray:
        self.checks += len(Q)
        endpoints, funnel = self._funnels()
        ok = np.empty(len(Q), dtype=bool)
        out = self._out if len(Q) <= self._out.shape[1] else np.empty((2, len(Q)), dtype=np.int64)
        params = np.array((self.margin, self.resolution, funnel))
        m = self._kernels.valid_states(
            Q, self._joint_rows, params, *self._kinematics, table, endpoints, ok, out
        )
        for i, e in zip(out[0, :m].tolist(), out[1, :m].tolist()):
            ok[i] = self._funnel_accepts(Q[i], e)
        return ok

    def _motion_compiled(self, a, b, table) -> bool:
        a, b = _plain(np.asarray(a, dtype=float)), _plain(np.asarray(b, dtype=float))
        endpoints, funnel = self._funnels()
        params = np.array((self.margin, self.resolution, funnel))
        kernels = self._kernels
        code = kernels.motion(
            a, b, COARSE, self._joint_rows, params, *self._kinematics, table, endpoints, self._out, self._info
        )
        n, m, count = self._info.tolist()
        self.checks += count
        if code == kernels.BLOCKED:
            return False
        if code == kernels.OVERFLOW:  # more states left to the funnels than the buffer holds: again, larger
            self._out = np.empty((2, 2 * (n + 1)), dtype=np.int64)
            return self._motion_compiled(a, b, table)
        if not m:
            return True
        deferred, nearest = self._out[0, :m].copy(), self._out[1, :m].tolist()
        t = deferred * (1.0 / n)  # the states of motion_states, exactly
        t[deferred == n] = 1.0
        Q = a + t[:, None] * (b - a)
        return all(self._funnel_accepts(q, e) for q, e in zip(Q, nearest))

    def _funnels(self) -> tuple[np.ndarray, float]:
        """(endpoints (E, dof), funnel [m]): a state the spheres refuse within ``funnel`` of sphere travel of
        an endpoint is decided by :meth:`_funnel_accepts` (none here)."""
        return self._no_endpoints, 0.0

    def _funnel_accepts(self, q: np.ndarray, endpoint: int) -> bool:
        """Whether q (dof,), refused by the spheres in the funnel of ``endpoint``, is valid (never here)."""
        return False

    def path_valid(self, vertices) -> bool:
        """Whether every segment of a polyline (K, dof) is a valid motion (all states in one batch)."""
        V = self._batch(vertices)
        if len(V) == 1:
            return bool(self.valid_many(V)[0])
        states = np.concatenate([self.motion_states(a, b)[:-1] for a, b in zip(V[:-1], V[1:])] + [V[-1:]])
        return bool(self.valid_many(states).all())


class FunnelValidity(StateValidity):
    """:class:`StateValidity` with funnels at the ends of a plan: near the start and the goal a state the
    spheres refuse is decided on the collision meshes instead.

    A grasp pose or a start may sit closer to an obstacle than the spheres allow (they stand 10-15 mm out of the
    Panda's meshes: MotionBenchMaker's cage goals have link 6's spheres 2-11 mm into a wall, its meshes clear).
    Within ``funnel`` [m] of sphere travel of an endpoint e (Σⱼ Rⱼ|qⱼ − eⱼ| < funnel), a state whose spheres
    fail the margin is valid when the meshes (``checker``, a :class:`~rmptree.ContactChecker`) keep

        mesh clearance ≥ clip(c_e − τ, 0, mesh_margin)

    c_e the endpoint's own mesh clearance and τ = ``TOLERANCE`` (1 mm): as close as the endpoint itself, never
    in contact. Elsewhere the spheres decide alone, as in :class:`StateValidity`.
    """

    TOLERANCE = 1e-3  # m

    def __init__(
        self,
        robot,
        world,
        margin: float = 0.01,
        resolution: float = 0.02,
        *,
        checker=None,
        endpoints=(),
        funnel: float = 0.1,
        mesh_margin: float = 0.005,
        compiled: bool | None = None,
    ):
        super().__init__(robot, world, margin, resolution, compiled=compiled)
        self.checker = checker
        self.funnel = positive(funnel, "FunnelValidity funnel", allow_zero=True)
        self.mesh_margin = positive(mesh_margin, "FunnelValidity mesh_margin", allow_zero=True)
        self.endpoints = np.zeros((0, robot.dof))
        self.required = np.zeros(0)
        self.mesh_checks = 0
        for e in endpoints:
            self.add_endpoint(e)

    def add_endpoint(self, q) -> float:
        """Open a funnel at q (dof,); returns q's mesh clearance c_e [m] (inf without a checker)."""
        q = vector(q, "FunnelValidity endpoint", self.robot.dof)
        c = self.mesh_clearance(q)
        self.endpoints = np.vstack([self.endpoints, q])
        self.required = np.append(self.required, min(max(c - self.TOLERANCE, 0.0), self.mesh_margin))
        return c

    def mesh_clearance(self, q) -> float:
        """The meshes' clearance [m] at q (inf without a checker)."""
        if self.checker is None:
            return math.inf
        self.mesh_checks += 1
        return float(self.checker.check(q).clearance)

    def _funnels(self) -> tuple[np.ndarray, float]:
        if self.checker is None or not len(self.endpoints):
            return self._no_endpoints, 0.0
        return self.endpoints, self.funnel

    def _funnel_accepts(self, q: np.ndarray, endpoint: int) -> bool:
        return self.mesh_clearance(q) >= self.required[endpoint]

    def valid_many(self, Q) -> np.ndarray:
        table = self._table()
        if table is not None and len(table):  # compiled: the funnels decided in StateValidity.valid_many
            return super().valid_many(Q)
        ok = super().valid_many(Q)
        if self.checker is None or not len(self.endpoints) or ok.all():
            return ok
        Q = np.asarray(Q, dtype=float)
        refused = np.flatnonzero(~ok & np.all((Q >= self.lower - 1e-12) & (Q <= self.upper + 1e-12), axis=1))
        if not len(refused):
            return ok
        travel = np.abs(Q[refused, None, :] - self.endpoints[None]) @ self.spheres.levers  # (R, E) m
        nearest = np.argmin(travel, axis=1)
        for row, (i, e) in enumerate(zip(refused, nearest)):
            if travel[row, e] < self.funnel:
                ok[i] = self.mesh_clearance(Q[i]) >= self.required[e]
        return ok
