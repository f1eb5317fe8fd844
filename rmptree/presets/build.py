"""``reach``: check the arguments, then build each part that is switched on with the family's builder."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .._validate import positive, vector
from ..errors import LimitError, ParameterError, ShapeError
from ..limits import Limits
from ..robot import Robot
from ..world import World
from .families import LulaFamily, RMPflowFamily
from .goals import AXES, orientation_targets, split_target
from .grasp import grasp_request
from .parts import PARTS, Family, ReachRequest
from .reach_tree import ReachTree

# The leaf families by name, for reach(family=name). Register your own by adding an instance of a Family
# subclass: ``FAMILIES["mine"] = MyFamily()`` (its ``name`` the key); reach(family=MyFamily()) works too.
FAMILIES: dict[str, Family] = {family.name: family for family in (RMPflowFamily(), LulaFamily())}

# The built-in families' data by name, as each family object holds it (``FAMILIES[name].max_step`` ...).
# s: the longest explicit-Euler sub-step each family's leaves tolerate on the Panda (``tree.max_step``).
MAX_STEP = {name: family.max_step for name, family in FAMILIES.items()}
# m: how far from an obstacle a collision sphere's pair becomes active (the avoidance leaf's range).
OBSTACLE_INFLUENCE = {name: family.obstacle_influence for name, family in FAMILIES.items()}


def reach(
    robot: Robot,
    target=None,
    *,
    orientation=None,
    family: str | Family = "rmpflow",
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
    limits="auto",
    grasp=None,
    grasp_links=None,
    grasp_margin: float | None = None,
    plan=False,
    plan_options: dict | None = None,
    start=None,
    goal_configuration=None,
) -> ReachTree:
    """The standard arm tree: reach ``target`` with ``frame`` (default ``robot.ee_frame``).

    - ``target``: the goal position (3,) m in the world, or a 4x4 pose (its rotation becomes ``orientation``
      unless that is given); None: the frame's position at ``robot.q0`` (hold still)
    - ``orientation``: None (position only); a 3-vector: the world direction for the frame's ``axis``
      ("x", "y" or "z"); a 3x3 rotation or 4x4 pose: the full rotation (its z and x axes are aligned)
    - ``family``: "rmpflow" (geometric leaves, ``RMPFLOW_DEFAULTS``) or "lula" (``LULA_DEFAULTS``, the
      Franka values), any name registered in ``FAMILIES``, or a :class:`Family` instance
    - ``posture``: the posture target q (default ``robot.q0``); False drops the posture leaf
    - ``joint_limits``, ``velocity_cap``, ``damping``: False drops that part
    - ``joint_limit_buffer``: rad, scalar or per joint, by which the limits are moved in (default: 0 for
      "rmpflow"; the Franka buffers for "lula" on the Panda, else 0.01)
    - ``world``: a :class:`~rmptree.World` to avoid: an ``obstacles`` node ``ObstacleDistances(robot, world,
      influence)`` (the robot's collision spheres to the obstacles, over the pairs within ``influence``)
      with one elementwise avoidance leaf (``ObstacleAvoidance``, cut off at the influence, or
      ``lula.CollisionAvoidance``, modulated to zero there); the world may move and change between steps
    - ``influence``: m, the range of obstacle avoidance (default the family's, ``OBSTACLE_INFLUENCE``)
    - ``self_collision``: True adds a ``self_collision`` node, ``SelfDistances(robot, influence=SELF_INFLUENCE)``
      (pairs of spheres on links that can touch: not adjacent, not disabled by the robot's SRDF), with the
      family's avoidance leaf; off by default (the posture leaf keeps an arm unfolded, and it adds a second
      pair query to every resolve)
    - ``params``: {part: {leaf argument: value}} overrides of the family's defaults, for the parts
      "target", "orientation", "posture", "joint_limits", "velocity_cap", "damping", "obstacles",
      "self_collision" (the obstacles' leaf arguments, for the self-collision leaf)

    - ``grasp``: the name of one of the world's obstacles (or the obstacle) the hand is to grasp: the hand's
      collision spheres may then come within millimetres of it, and overlap it by up to ``grasp_margin``,
      while the rest of the arm avoids it as it avoids the other obstacles (nodes "obstacles", the world less it;
      "obstacles_grasped", the arm's other spheres to it; "grasp", the hand's spheres to it with a short
      barrier, the family's ``grasp_influence``; see :mod:`rmptree.presets.grasp`). Open the gripper
      (``robots.load(name, gripper="open")``) for a grasp around the object.
    - ``grasp_links``: the hand's link names (default: :func:`~rmptree.presets.grasp.hand_links`, the
      end-effector frame's link, or the first above it with spheres, and every link beyond it that moves
      with it, e.g. the Panda's hand and fingers)
    - ``grasp_margin``: m, how far a hand sphere may overlap the grasped obstacle at the goal (the grasp
      barrier moves from sphere distance 0 to −b over the family's last ``grasp_approach``, 5 cm, to the
      goal; default the family's ``grasp_margin``, 1 cm, under the spheres' 10-15 mm bulge out of the
      Panda's meshes)

    - ``limits``: the joint limits the tree's resolve keeps (``Tree.resolve``, :mod:`rmptree.feasible`):
      "auto" (the default) the robot's own when it has acceleration limits (every catalogue robot does), else
      none; True the robot's, a LimitError if it has no acceleration limits; a :class:`~rmptree.Limits`;
      False none. Steps of 1/``robot.control_rate`` (1 ms when it is unknown) unless ``rollout`` says.

    - ``plan``: True adds global guidance (:mod:`rmptree.guidance`, needs OMPL: ``pip install
      'rmptree[plan]'``): the tree plans a collision-free path with OMPL, always, from ``start`` (dof,) rad at
      construction when it is given, else from the q of its first resolve, to ``goal_configuration`` (dof,)
      rad when given, else to a configuration its own IK finds; it follows the path with a ``path`` branch,
      hands over to the pose target over the path's end, replans (at most 3 times) when pushed off the path
      or when a moving obstacle blocks it, and falls back to the reactive tree when planning fails
      (``tree.guidance`` says what happened). ``plan_options``: {setting: value} of
      :class:`~rmptree.guidance.GuidanceSettings` (planner, time_limit, margin, replans, ...)

    Returns a :class:`ReachTree` (a :class:`~rmptree.guidance.GuidedReachTree` with ``plan=True``).
    """
    if not isinstance(robot, Robot):
        raise ParameterError(f"reach needs an rmptree Robot, got {type(robot).__name__}")
    leaf_family = _family(family)
    if world is not None and not isinstance(world, World):
        raise ParameterError(f"reach: world must be an rmptree World, got {type(world).__name__}")
    if (world is not None or self_collision) and robot.spheres is None:
        raise ParameterError(
            f"reach(world=..., self_collision=...): {robot.name} has no collision spheres: fit them to its "
            "collision meshes (`rmptree spheres URDF`, or rmptree.spheres.fit_urdf) and give them to "
            "robot.set_spheres"
        )
    if axis not in AXES:
        raise ParameterError(f"reach: axis must be 'x', 'y' or 'z', got {axis!r}")
    params = _checked_params(params)
    if world is None and (influence is not None or "obstacles" in params):
        raise ParameterError(
            "reach: influence and params['obstacles'] configure obstacle avoidance: give world="
        )
    if grasp is None and (grasp_links is not None or grasp_margin is not None):
        raise ParameterError("reach: grasp_links and grasp_margin configure a grasp: give grasp=")
    if plan is not None and not isinstance(plan, bool):
        raise ParameterError(f"reach: plan must be True or False, got {plan!r}")
    guided = bool(plan)
    if not guided and (plan_options is not None or start is not None or goal_configuration is not None):
        raise ParameterError(
            "reach: plan_options, start and goal_configuration configure planning: give plan=True"
        )
    frame = frame or robot.ee_frame
    robot.frame_id(frame)  # an unknown frame raises here, listing the frames that exist
    grasped = None
    if grasp is not None:
        margin = leaf_family.grasp_margin if grasp_margin is None else grasp_margin
        grasped = grasp_request(robot, world, grasp, frame, links=grasp_links, margin=margin)
    if target is None:
        target = robot.frame_pose(frame, robot.q0)[:3, 3]
    position, orientation = split_target(target, orientation)
    axes = orientation_targets(orientation, axis)

    switched_on = {
        "target": True,
        "orientation": axes is not None,
        "posture": posture is not False,
        "joint_limits": bool(joint_limits),
        "velocity_cap": bool(velocity_cap),
        "damping": bool(damping),
        "obstacles": world is not None,
        "grasp": grasped is not None,
        "self_collision": bool(self_collision),
    }
    parts = [part for part in PARTS if switched_on[part]]
    for part in parts:
        leaf_family.check_overrides(part, params.get(part, {}))
    posture_target = None  # rad (dof,), for the posture part
    if switched_on["posture"]:
        posture_target = robot.q0 if posture is None else vector(posture, "reach posture", robot.dof)
    if switched_on["joint_limits"] and joint_limit_buffer is not None:
        _check_buffer(joint_limit_buffer, robot.dof)
    if world is not None:
        influence = (
            leaf_family.obstacle_influence if influence is None else positive(influence, "reach influence")
        )
    request = ReachRequest(
        robot=robot,
        frame=frame,
        position=position,
        axes=axes or {},
        posture=posture_target,
        joint_limit_buffer=joint_limit_buffer,
        world=world,
        influence=influence,
        params=params,
        grasp=grasped,
        release=guided,
    )

    kind = ReachTree
    if guided:  # the guided tree is the guidance package's, which imports the planner: only for plan=True
        from ..guidance import GuidedReachTree as kind
    tree = kind(robot, leaf_family, frame, position)
    for part in parts:  # the family's builder for each part switched on, in the order of PARTS
        for branch in leaf_family.build(part, request):
            tree.add_branch(branch)
    tree.world = world
    tree.grasp = None if grasped is None else grasped.obstacle.name
    tree.limits = _limits(robot, limits)
    if robot.control_rate is not None:
        tree.limits_dt = 1.0 / robot.control_rate
    if guided:
        tree.guide(start=start, goal_configuration=goal_configuration, options=plan_options)
    return tree


def _limits(robot: Robot, limits) -> Limits | None:
    """The Limits of ``reach(limits=...)``: see :func:`reach`."""
    if isinstance(limits, Limits):
        return limits
    if limits is False or limits is None:
        return None
    if limits == "auto":
        return robot.limits if robot.acceleration_limit is not None else None
    if limits is True:
        if robot.acceleration_limit is None:
            raise LimitError(
                f"reach(limits=True): {robot.name} has no acceleration limits; give them to Robot.from_urdf(..., "
                "acceleration_limit=..., jerk_limit=...), or pass limits=Limits(...)"
            )
        return robot.limits
    raise ParameterError(f"reach: limits must be 'auto', True, False or a Limits, got {limits!r}")


def _family(family) -> Family:
    """The Family object for a registered name or a Family instance, else ParameterError."""
    if isinstance(family, Family):
        return family
    if isinstance(family, str) and family in FAMILIES:
        return FAMILIES[family]
    raise ParameterError(f"reach: family must be one of {tuple(FAMILIES)} or a Family, got {family!r}")


def _checked_params(params) -> dict[str, dict]:
    """``params`` as {part: {leaf argument: value}} ({} for None), else ParameterError naming what is wrong."""
    if params is None:
        return {}
    if not isinstance(params, Mapping):
        raise ParameterError(
            f"reach: params must be a dict {{part: {{leaf argument: value}}}}, got {type(params).__name__}"
        )
    unknown = sorted(set(params) - set(PARTS), key=str)
    if unknown:
        raise ParameterError(f"reach: unknown params part(s) {unknown}; the parts are {PARTS}")
    for part, overrides in params.items():
        if not isinstance(overrides, Mapping):
            raise ParameterError(
                f"reach: params[{part!r}] must be a dict {{leaf argument: value}}, got {type(overrides).__name__}"
            )
    return dict(params)


def _check_buffer(buffer, dof: int) -> None:
    """ShapeError unless ``buffer`` (rad) is a scalar or one value per joint."""
    shape = np.shape(buffer)
    if shape not in ((), (1,), (dof,)):
        raise ShapeError(
            f"reach joint_limit_buffer: expected a scalar or {dof} values (one per joint), got shape {shape}"
        )
