"""Ready-made trees: ``reach(robot, target)``, the standard arm tree a user then extends.

    >>> robot = rmptree.robots.load("panda")
    >>> tree = rmptree.presets.reach(robot, [0.5, 0.2, 0.4])           # RMPflow leaves
    >>> tree = rmptree.presets.reach(robot, T_world_goal, family="lula")  # 4x4 pose: position + orientation
    >>> traj = rmptree.rollout(tree, robot.q0, dt=1 / 240, steps=960, substeps=tree.substeps_for(1 / 240))
    >>> tree.set_target([0.4, -0.2, 0.5])                               # move the goal between steps

The tree (``print(tree)`` shows it):

    root (q)
    ├── ee: FramePosition(frame) → target: Affine(I, −p_goal) → position-target leaf
    ├── axis_z (and axis_x for a full rotation): FrameAxis(frame, axis) → axis-target leaf
    ├── posture leaf (to robot.q0 unless told otherwise)
    ├── joint_limits: JointLimitGaps(robot, buffer) → joint-limit leaf
    ├── velocity-cap leaf
    └── damping leaf

``family="rmpflow"``: GoalAttractor, AxisTarget, PostureTarget, JointLimitAvoidance, VelocityCap (at the
robot's velocity_limit) and Damper, all geometric (``rmptree.leaves.arm``), with defaults tuned here for
arms of the Panda's size. ``family="lula"``: the ``rmptree.leaves.lula`` set with the Franka defaults of
Isaac Sim's YAML (joint-limit buffers included when the robot is the Panda); its stiff joint-limit leaf needs
integration sub-steps of ≤ 1/960 s (``tree.max_step``; ``rollout(..., substeps=tree.substeps_for(dt))``).
"""

from __future__ import annotations

import inspect
import math
import warnings

import numpy as np

from . import leaves, maps
from ._validate import matrix, positive, vector
from .errors import NotSupportedError, ParameterError, ShapeError, UnreachableTargetWarning  # noqa: F401  (NotSupportedError: re-exported)
from .robot import Robot
from .tree import Tree
from .world import World

FAMILIES = ("rmpflow", "lula")
PARTS = (
    "target",
    "orientation",
    "posture",
    "joint_limits",
    "velocity_cap",
    "damping",
    "obstacles",
    "self_collision",
)

# The RMPflow family's defaults for an arm of about a metre, tuned on the Panda: random targets across its
# workspace are reached within 1 cm in 1-4 s of simulated time, joint speeds stay below the URDF limits.
RMPFLOW_DEFAULTS = {
    # Terminal speed gain/η ≈ 0.67 m/s; near the goal a spring of gain·α = 200 /s² with η = 30 /s, about
    # critically damped; w_u = 30 makes the goal outweigh the posture and limits it competes with near it.
    "target": dict(w_u=30.0, w_l=1.0, sigma=0.1, alpha=10.0, eta=30.0, gain=20.0, tol=0.0),
    # A spring of 40 /s² on the axis, about critically damped; weight 3 holds the axis against the position.
    "orientation": dict(weight=3.0, gain=40.0, damping=12.0),
    "posture": dict(weight=0.1, gain=4.0, damping=4.0, threshold=0.5),
    "joint_limits": dict(length_scale=0.1, weight=1.0, epsilon=0.2, gain=20.0, damping=0.0, soften=0.1),
    "velocity_cap": dict(onset=0.7, weight=10.0, gain=20.0),
    "damping": dict(w=0.05, eta=2.0),
    # The barrier on sphere-to-obstacle distances, silent beyond the influence. A heavy weight with a small
    # metric at rest (weight·epsilon = 0.21): an obstacle at rest nearby barely weighs on the goal, one closing
    # in fast is braked from ~20 cm (panda-dodge: balls at 1.5 m/s at the held hand, mesh clearance >= 3 cm;
    # with weight 1, epsilon 0.2 it grazes); the gentle gain lets the hand reach goals 1-3 cm from an
    # obstacle. The length scale trades local minima against early braking: on the benchmark's first 200
    # scenes, 0.07 / 0.085 / 0.1 m reach reach-3 in 99.5 / 99 / 98.5 %, reach-10 in 94 / 95 / 96 %.
    "obstacles": dict(length_scale=0.085, weight=300.0, epsilon=7e-4, gain=5.0, damping=0.0, soften=0.1),
    # The same form on the robot's own sphere pairs, over a shorter range (SELF_INFLUENCE).
    "self_collision": dict(length_scale=0.03, weight=300.0, epsilon=7e-4, gain=50.0, damping=0.0, soften=0.1),
}

# m: how far from an obstacle a collision sphere's pair becomes active (the avoidance leaf's range).
OBSTACLE_INFLUENCE = {"rmpflow": 0.3, "lula": 0.5}
# m: the same for pairs of the robot's own spheres (reach(self_collision=True)); shorter, as links pass close.
SELF_INFLUENCE = 0.1


def _defaults(cls) -> dict:
    """A leaf class's keyword defaults (its documented values), read from its signature."""
    params = inspect.signature(cls).parameters.values()
    return {
        p.name: p.default for p in params if p.default is not p.empty and p.name not in ("name", "target")
    }


# The Franka values of Isaac Sim's RMPflow YAML: the lula leaves' own defaults, gathered here so a user sees
# (and can override, through ``params=``) every value in one place.
LULA_DEFAULTS = {
    part: _defaults(cls)
    for part, cls in (
        ("target", leaves.lula.TargetAttractor),
        ("orientation", leaves.lula.AxisTarget),
        ("posture", leaves.lula.CSpaceTarget),
        ("joint_limits", leaves.lula.JointLimits),
        ("velocity_cap", leaves.lula.VelocityCap),
        ("damping", leaves.lula.Damping),
        ("obstacles", leaves.lula.CollisionAvoidance),
    )
}


# rad/s²: the Franka YAML's ``max_acceleration_norm`` for the resolved q̈.
LULA_MAX_ACCELERATION = 50.0

# The longest explicit-Euler sub-step (s) each family's leaves tolerate on the Panda. Lula's joint-limit leaf
# (metric up to 10⁶, switched on and off by a 0.01 rad/s velocity gate) chatters at 240 Hz and can then be
# pushed past a limit by the boosted target metrics; at ≥ 960 Hz it holds (Lula integrates at ≥ 300 Hz).
MAX_STEP = {"rmpflow": 0.01, "lula": 1 / 960}


def _rotation(value, name: str) -> np.ndarray:
    R = matrix(value, name)
    if R.shape == (4, 4):
        R = R[:3, :3]
    if R.shape != (3, 3):
        raise ShapeError(
            f"{name}: expected a 3-vector axis, a 3x3 rotation or a 4x4 pose, got shape {R.shape}"
        )
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ShapeError(f"{name}: not a rotation matrix (RᵀR ≠ I or det R < 0)")
    return R


def _split_target(target, orientation):
    """(position (3,), orientation or None) from a 3-vector or a 4x4 pose target."""
    arr = np.asarray(target, dtype=float)
    if arr.shape == (4, 4):
        T = arr
        return vector(T[:3, 3], "reach target position", 3), (
            T[:3, :3] if orientation is None else orientation
        )
    return vector(target, "reach target", 3), orientation


def _orientation_targets(orientation, axis: str) -> dict[str, np.ndarray] | None:
    """{frame axis name: world target axis} for a 3-vector (that axis) or a rotation (its z and x axes)."""
    if orientation is None:
        return None
    arr = np.asarray(orientation, dtype=float)
    if arr.ndim == 1:
        v = vector(arr, "orientation", 3)
        if np.linalg.norm(v) < 1e-12:
            raise ShapeError("orientation: the target axis must not be zero")
        return {axis: v / np.linalg.norm(v)}
    R = _rotation(arr, "orientation")
    return {"z": R[:, 2].copy(), "x": R[:, 0].copy()}


class ReachTree(Tree):
    """The standard arm tree of :func:`reach`, a :class:`~rmptree.Tree` with the handles a user needs.

    - ``robot``, ``family``, ``frame`` (the end-effector frame the target is for)
    - ``target`` (3,) the goal position (m, world); ``orientation``: None, {frame axis: world axis}
    - ``set_target(position, orientation=None)``: move the goal (position a 3-vector or a 4x4 pose)
    - ``set_posture(q)``: move the posture target
    - ``nodes_by_name`` ("root", "ee", "target", "axis_z", "axis_x", "joint_limits") and ``leaves_by_name``
      ("target", "axis_z", "axis_x", "posture", "joint_limits", "velocity_cap", "damping"), for the parts built
    - ``errors(q)``: (position error m, orientation error rad or None), the distances to the goal
    - ``reachable``: False when the target lies beyond ``robot.reach_radius`` (an UnreachableTargetWarning
      said so when it was set)
    - ``max_step`` (s): the longest integration sub-step the family's leaves tolerate, and
      ``substeps_for(dt)``: the ``rollout`` sub-steps that keep under it at a step of ``dt``
    """

    def __init__(self, robot: Robot, family: str, frame: str):
        super().__init__(robot.dof, name="root")
        self.robot, self.family, self.frame = robot, family, frame
        self.max_step = MAX_STEP[family]
        self.nodes_by_name: dict[str, object] = {"root": self.root}
        self.leaves_by_name: dict[str, leaves.Leaf] = {}
        self._goal_maps: list[maps.Affine] = []  # every Affine(I, −p_goal) that must follow the position
        self._target = np.zeros(3)
        self._axes: dict[str, np.ndarray] = {}
        self.world = None  # the World the tree avoids (reach(world=...)), for rollouts' contact checks
        self.reachable = True  # False when the target lies beyond the arm's reach (see _check_reach)
        self._reach: tuple[np.ndarray, float] | None = None

    # --- the goal -------------------------------------------------------------------------------------
    @property
    def target(self) -> np.ndarray:
        """The goal position (3,), m, in the world."""
        return self._target.copy()

    @property
    def orientation(self) -> dict[str, np.ndarray] | None:
        """The orientation goal as {frame axis ("z", "x", ...): world target axis}, or None."""
        return {k: v.copy() for k, v in self._axes.items()} or None

    def set_target(self, position, orientation=None) -> None:
        """Move the goal: ``position`` (3,) m, or a 4x4 pose; ``orientation`` a 3-vector (the new direction of
        a one-axis tree's axis) or a 3x3 rotation / 4x4 pose. A pose's rotation is the orientation unless
        ``orientation`` is given, and is ignored by a tree built without orientation; an explicit
        ``orientation`` needs a tree built with one (``reach(..., orientation=...)``)."""
        implicit = orientation is None and np.shape(position) == (4, 4)
        p, orientation = _split_target(position, orientation)
        new = {}
        if orientation is not None and not (implicit and not self._axes):
            if not self._axes:
                raise ParameterError(
                    "set_target: this tree has no orientation target; build it with reach(..., orientation=...)"
                )
            if np.ndim(orientation) == 1:
                if len(self._axes) != 1:
                    raise ParameterError(
                        "set_target: this tree aligns a full rotation; give a 3x3 rotation or a 4x4 pose"
                    )
                new = _orientation_targets(orientation, next(iter(self._axes)))
            else:
                R = _rotation(orientation, "orientation")
                new = {name: R[:, "xyz".index(name)].copy() for name in self._axes}
        # Everything is checked: now move the goal.
        for m in self._goal_maps:
            m.b = -p
        self._target = p
        self._check_reach()
        for name, axis in new.items():
            self.leaves_by_name[f"axis_{name}"].target = axis
            self._axes[name] = axis

    def _check_reach(self) -> None:
        """Set ``reachable`` and warn (UnreachableTargetWarning) when the target is beyond the arm's reach."""
        if self._reach is None:  # once per tree: the robot's geometry does not change
            self._reach = self.robot.reach_radius(self.frame)
        centre, radius = self._reach
        distance = float(np.linalg.norm(self._target - centre))
        self.reachable = distance <= radius
        if not self.reachable:
            warnings.warn(
                UnreachableTargetWarning(
                    f"reach target {np.round(self._target, 3).tolist()} is {distance:.3f} m from {self.robot.name}'s "
                    f"first joint, beyond its reach of {radius:.3f} m: the arm will stop short"
                ),
                stacklevel=3,
            )

    def substeps_for(self, dt: float) -> int:
        """The number of ``rollout`` sub-steps per step of ``dt`` seconds that keeps each under ``max_step``."""
        return max(1, math.ceil(positive(dt, "substeps_for dt") / self.max_step - 1e-9))

    def set_posture(self, q) -> None:
        """Move the posture target (dof,), rad."""
        leaf = self.leaves_by_name.get("posture")
        if leaf is None:
            raise ParameterError("set_posture: this tree was built with posture=False")
        leaf.target = vector(q, "posture", self.robot.dof)

    def errors(self, q) -> tuple[float, float | None]:
        """(‖p(q) − p_goal‖ in m, the largest angle in rad between a frame axis and its target, or None)."""
        T = self.robot.frame_pose(self.frame, q)
        pos = float(np.linalg.norm(T[:3, 3] - self._target))
        if not self._axes:
            return pos, None
        angles = [
            float(np.arccos(np.clip(T[:3, "xyz".index(k)] @ t, -1.0, 1.0))) for k, t in self._axes.items()
        ]
        return pos, max(angles)

    # --- printing -------------------------------------------------------------------------------------
    def _summary(self) -> str:
        goal = ", ".join(f"{v:.3f}" for v in self._target)
        axes = "" if not self._axes else f", orientation={'+'.join(self._axes)}"
        return f"ReachTree({self.robot.name}, family='{self.family}', frame='{self.frame}', target=[{goal}]{axes})"

    def __str__(self) -> str:
        body = super().__str__().split("\n", 1)[1]  # drop Tree's own header line
        return f"{self._summary()}\n{body}"

    def __repr__(self) -> str:
        return self._summary()


def _velocity_limit(robot: Robot) -> np.ndarray:
    """The robot's joint speed limits; URDFs without one give 0 or inf: those joints get 2 rad/s."""
    vmax = np.asarray(robot.velocity_limit, dtype=float)
    return np.where(np.isfinite(vmax) & (vmax > 0), vmax, 2.0)


def _merged(defaults: dict, params: dict | None, part: str) -> dict:
    out = dict(defaults.get(part, {}))
    if params and part in params:
        out.update(params[part])
    return out


def reach(
    robot: Robot,
    target=None,
    *,
    orientation=None,
    family: str = "rmpflow",
    posture=None,
    world=None,
    frame: str | None = None,
    axis: str = "z",
    joint_limits: bool = True,
    velocity_cap: bool = True,
    damping: bool = True,
    joint_limit_buffer=None,
    params: dict[str, dict] | None = None,
    influence: float | None = None,
    self_collision: bool = False,
) -> ReachTree:
    """The standard arm tree: reach ``target`` with ``frame`` (default ``robot.ee_frame``).

    - ``target``: the goal position (3,) m in the world, or a 4x4 pose (its rotation becomes ``orientation``
      unless that is given); None: the frame's position at ``robot.q0`` (hold still)
    - ``orientation``: None (position only); a 3-vector: the world direction for the frame's ``axis``
      ("x", "y" or "z"); a 3x3 rotation or 4x4 pose: the full rotation (its z and x axes are aligned)
    - ``family``: "rmpflow" (geometric leaves, ``RMPFLOW_DEFAULTS``) or "lula" (``LULA_DEFAULTS``, the
      Franka values)
    - ``posture``: the posture target q (default ``robot.q0``); False drops the posture leaf
    - ``joint_limits``, ``velocity_cap``, ``damping``: False drops that part
    - ``joint_limit_buffer``: rad, scalar or per joint, by which the limits are moved in (default: 0 for
      "rmpflow"; the Franka buffers for "lula" on the Panda, else 0.01)
    - ``world``: a :class:`~rmptree.World` to avoid: an ``obstacles`` node ``ObstacleDistances(robot, world,
      influence)`` (the robot's collision spheres to the obstacles, over the pairs within ``influence``)
      with one elementwise avoidance leaf (``ObstacleAvoidance``, cut off at the influence, or
      ``lula.CollisionAvoidance``, modulated to zero there); the world may move and change between steps
    - ``influence``: m, the range of obstacle avoidance (default ``OBSTACLE_INFLUENCE[family]``)
    - ``self_collision``: True adds a ``self_collision`` node, ``SelfDistances(robot, influence=SELF_INFLUENCE)``
      (pairs of spheres on links that can touch: not adjacent, not disabled by the robot's SRDF), with the
      family's avoidance leaf; off by default (the posture leaf keeps an arm unfolded, and it costs ~60 µs
      per resolve on the Panda)
    - ``params``: {part: {leaf argument: value}} overrides of the family's defaults, for the parts
      "target", "orientation", "posture", "joint_limits", "velocity_cap", "damping", "obstacles",
      "self_collision" (the obstacles' leaf arguments, for the self-collision leaf)

    Returns a :class:`ReachTree`.
    """
    if not isinstance(robot, Robot):
        raise ParameterError(f"reach needs an rmptree Robot, got {type(robot).__name__}")
    if family not in FAMILIES:
        raise ParameterError(f"reach: family must be one of {FAMILIES}, got {family!r}")
    if world is not None and not isinstance(world, World):
        raise ParameterError(f"reach: world must be an rmptree World, got {type(world).__name__}")
    if (world is not None or self_collision) and robot.spheres is None:
        raise ParameterError(
            f"reach(world=..., self_collision=...): {robot.name} has no collision spheres: fit them to its "
            "collision meshes (`rmptree spheres URDF`, or rmptree.spheres.fit_urdf) and give them to "
            "robot.set_spheres"
        )
    if axis not in ("x", "y", "z"):
        raise ParameterError(f"reach: axis must be 'x', 'y' or 'z', got {axis!r}")
    if params is not None:
        unknown = sorted(set(params) - set(PARTS))
        if unknown:
            raise ParameterError(f"reach: unknown params part(s) {unknown}; the parts are {PARTS}")
    if world is None and (influence is not None or "obstacles" in (params or {})):
        raise ParameterError(
            "reach: influence and params['obstacles'] configure obstacle avoidance: give world="
        )
    frame = frame or robot.ee_frame
    robot.frame_id(frame)  # an unknown frame raises here, listing the frames that exist
    if target is None:
        target = robot.frame_pose(frame, robot.q0)[:3, 3]
    position, orientation = _split_target(target, orientation)
    axes = _orientation_targets(orientation, axis)

    tree = ReachTree(robot, family, frame)
    defaults = RMPFLOW_DEFAULTS if family == "rmpflow" else LULA_DEFAULTS
    lula = family == "lula"
    if lula:  # Isaac's resolve caps the acceleration norm (its YAML's max_acceleration_norm)
        tree.max_acceleration = LULA_MAX_ACCELERATION

    def add_leaf(node, leaf, name):
        node.add(leaf, name=name)
        tree.leaves_by_name[name] = leaf

    # Position target.
    ee = tree.root.add(maps.FramePosition(robot, frame), "ee")
    goal_map = maps.Affine(np.eye(3), -position)
    goal = ee.add(goal_map, "target")
    tree._goal_maps.append(goal_map)
    tree.nodes_by_name.update(ee=ee, target=goal)
    kwargs = _merged(defaults, params, "target")
    add_leaf(
        goal, leaves.lula.TargetAttractor(**kwargs) if lula else leaves.GoalAttractor(**kwargs), "target"
    )
    tree._target = position
    tree._check_reach()

    # Orientation: one axis target per frame axis.
    for name, t in (axes or {}).items():
        kwargs = _merged(defaults, params, "orientation")
        if lula:  # on [p − p_goal, a], so the metric is boosted as the position goal nears
            offset = maps.Affine(np.eye(3), -position)
            tree._goal_maps.append(offset)
            node_map = maps.Stack(
                [maps.Compose(offset, maps.FramePosition(robot, frame)), maps.FrameAxis(robot, frame, name)]
            )
            leaf = leaves.lula.AxisTarget(t, **kwargs)
        else:
            node_map = maps.FrameAxis(robot, frame, name)
            leaf = leaves.AxisTarget(t, **kwargs)
        node = tree.root.add(node_map, f"axis_{name}")
        tree.nodes_by_name[f"axis_{name}"] = node
        add_leaf(node, leaf, f"axis_{name}")
        tree._axes[name] = leaf.target.copy()

    # Posture.
    if posture is not False:
        q_post = robot.q0 if posture is None else vector(posture, "reach posture", robot.dof)
        kwargs = _merged(defaults, params, "posture")
        leaf = leaves.lula.CSpaceTarget(q_post, **kwargs) if lula else leaves.PostureTarget(q_post, **kwargs)
        add_leaf(tree.root, leaf, "posture")

    # Joint limits.
    if joint_limits:
        if joint_limit_buffer is None:
            if not lula:
                joint_limit_buffer = 0.0
            elif robot.name in ("panda", "franka") and robot.dof == 7:
                joint_limit_buffer = leaves.lula.FRANKA_JOINT_LIMIT_BUFFERS
            else:
                joint_limit_buffer = 0.01
        gaps = tree.root.add(maps.JointLimitGaps(robot, buffer=joint_limit_buffer), "joint_limits")
        tree.nodes_by_name["joint_limits"] = gaps
        kwargs = _merged(defaults, params, "joint_limits")
        if not lula and np.ndim(kwargs["length_scale"]) == 0:
            # A joint with a short range (a prismatic one) gets a barrier of at most a tenth of it.
            span = np.where(np.isfinite(robot.upper - robot.lower), robot.upper - robot.lower, np.inf)
            ell = np.minimum(kwargs["length_scale"], 0.1 * span)
            if np.any(ell < kwargs["length_scale"]):
                rows = gaps.map
                kwargs["length_scale"] = np.concatenate([ell[rows.lower_rows], ell[rows.upper_rows]])
        leaf = leaves.lula.JointLimits(**kwargs) if lula else leaves.JointLimitAvoidance(**kwargs)
        add_leaf(gaps, leaf, "joint_limits")

    # Joint-velocity cap.
    if velocity_cap:
        kwargs = _merged(defaults, params, "velocity_cap")
        if lula:
            if "max_velocity" not in (params or {}).get("velocity_cap", {}):
                # Lula's 4 rad/s exceeds many URDF limits (the Panda's 2.175-2.61): lower the cap to the
                # robot's velocity_limit there, keeping the region's share of the cap (1.5 of 4).
                share = kwargs["region"] / kwargs["max_velocity"]
                vmax = np.minimum(kwargs["max_velocity"], _velocity_limit(robot))
                kwargs.update(max_velocity=vmax, region=np.minimum(kwargs["region"], share * vmax))
            leaf = leaves.lula.VelocityCap(**kwargs)
        else:
            leaf = leaves.VelocityCap(kwargs.pop("max_velocity", _velocity_limit(robot)), **kwargs)
        add_leaf(tree.root, leaf, "velocity_cap")

    # Damping.
    if damping:
        kwargs = _merged(defaults, params, "damping")
        add_leaf(tree.root, leaves.lula.Damping(**kwargs) if lula else leaves.Damper(**kwargs), "damping")

    # Obstacles: one node for all sphere-obstacle pairs within reach, one elementwise leaf on it.
    if world is not None:
        reach_m = OBSTACLE_INFLUENCE[family] if influence is None else positive(influence, "reach influence")
        node = tree.root.add(maps.ObstacleDistances(robot, world, influence=reach_m), "obstacles")
        tree.nodes_by_name["obstacles"] = node
        kwargs = _merged(defaults, params, "obstacles")
        if lula:
            if "modulation_radius" not in (params or {}).get("obstacles", {}):
                kwargs["modulation_radius"] = reach_m
            leaf = leaves.lula.CollisionAvoidance(**kwargs)
        else:
            leaf = leaves.ObstacleAvoidance(cutoff=reach_m, **kwargs)
        add_leaf(node, leaf, "obstacles")
        tree.world = world

    # Self-collision: the robot's own sphere pairs that can touch, one elementwise leaf.
    if self_collision:
        node = tree.root.add(maps.SelfDistances(robot, influence=SELF_INFLUENCE), "self_collision")
        tree.nodes_by_name["self_collision"] = node
        if lula:  # Lula's collision form, modulated to zero at the self-collision range
            kwargs = _merged(defaults, params, "obstacles")
            kwargs.update((params or {}).get("self_collision", {}))
            kwargs["modulation_radius"] = min(kwargs["modulation_radius"], SELF_INFLUENCE)
            leaf = leaves.lula.CollisionAvoidance(**kwargs)
        else:
            kwargs = _merged(defaults, params, "self_collision")
            leaf = leaves.ObstacleAvoidance(cutoff=SELF_INFLUENCE, **kwargs)
        add_leaf(node, leaf, "self_collision")
    return tree
