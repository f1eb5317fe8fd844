"""The two leaf families of ``reach``: :class:`RMPflowFamily` (geometric leaves tuned here) and
:class:`LulaFamily` (Isaac Sim's Lula forms with its Franka values), each one builder per part."""

from __future__ import annotations

import inspect

import numpy as np

from .. import leaves, maps
from ..robot import Robot
from .grasp import grasp_distances, obstacle_nodes
from .parts import SELF_INFLUENCE, Branch, Family, ReachRequest


def velocity_limits(robot: Robot) -> np.ndarray:
    """The robot's joint speed limits (dof,) rad/s; URDFs without one give 0 or inf: those joints get 2 rad/s."""
    vmax = np.asarray(robot.velocity_limit, dtype=float)
    return np.where(np.isfinite(vmax) & (vmax > 0), vmax, 2.0)


def goal_offset(request: ReachRequest) -> maps.Affine:
    """x ↦ x − p_goal on a position (m): Affine(I, −p_goal), moved by ``set_target``."""
    return maps.Affine(np.eye(3), -request.position)


def signature_defaults(cls) -> dict:
    """A leaf class's keyword defaults (its documented values), read from its signature."""
    params = inspect.signature(cls).parameters.values()
    return {
        p.name: p.default for p in params if p.default is not p.empty and p.name not in ("name", "target")
    }


# --- RMPflow ------------------------------------------------------------------------------------------------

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
    # in fast is braked from ~20 cm; the gentle gain lets the hand reach goals 1-3 cm from an obstacle. The
    # length scale trades local minima against early braking. With the joint limits, a pair closing fast gets
    # less than the barrier asks, and a sphere near the base can barely be moved (0.1-1 m/s² within the
    # Panda's acceleration limits): the barrier reads the distance left after braking at brake = 1 m/s² (at
    # most 40 % of it, the leaf's lookahead; ObstacleAvoidance). The values are the measured choice
    # (docs/benchmarks.md: the braking barrier, the avoidance's length scale).
    "obstacles": dict(
        length_scale=0.085, weight=300.0, epsilon=7e-4, gain=5.0, damping=0.0, soften=0.1, brake=1.0
    ),
    # The same form on the hand's spheres and the grasped obstacle (reach(grasp=...), GraspDistances), short
    # and stiff: it is silent beyond grasp_influence (5 cm) so the object does not hold the hand off a goal
    # beside it, and with so short a range only a stiff push (at rest ẍ ≈ κℓ/(s + δ): 45 m/s² at contact,
    # the obstacles' 4 m/s²) holds a hand the target pulls through the object. On six side grasps of a
    # can (tests/test_grasp.py's scene, 6 positions) ℓ = 1, 2, 3 cm with κ = 5 / 50 / 150 all reach within
    # 5 mm; the mesh clearance on the way grows from 0.4 mm (1 cm, 5) to ≥ 7 mm (3 cm, 150), the clearance
    # of the grasp pose itself.
    "grasp": dict(length_scale=0.03, weight=300.0, epsilon=7e-4, gain=150.0, damping=0.0, soften=0.1),
    # The same form on the robot's own sphere pairs, over a shorter range (SELF_INFLUENCE).
    "self_collision": dict(length_scale=0.03, weight=300.0, epsilon=7e-4, gain=50.0, damping=0.0, soften=0.1),
}


class RMPflowFamily(Family):
    """GoalAttractor, AxisTarget, PostureTarget, JointLimitAvoidance, VelocityCap (at the robot's
    velocity_limit) and Damper, all geometric (``rmptree.leaves.arm``), with :data:`RMPFLOW_DEFAULTS`;
    ObstacleAvoidance on the obstacle and self-collision distances, cut off at their influence."""

    name = "rmpflow"
    defaults = RMPFLOW_DEFAULTS
    leaf_types = {
        "target": leaves.GoalAttractor,
        "orientation": leaves.AxisTarget,
        "posture": leaves.PostureTarget,
        "joint_limits": leaves.JointLimitAvoidance,
        "velocity_cap": leaves.VelocityCap,
        "damping": leaves.Damper,
        "obstacles": leaves.ObstacleAvoidance,
        "grasp": leaves.ObstacleAvoidance,
        "self_collision": leaves.ObstacleAvoidance,
    }
    # s: the longest explicit-Euler sub-step its leaves tolerate on the Panda.
    max_step = 0.01
    # m: how far from an obstacle a collision sphere's pair becomes active (the avoidance leaf's cutoff).
    obstacle_influence = 0.3
    # m: the grasp barrier's range (its cutoff), how far a hand sphere may overlap the grasped obstacle at the
    # goal (under the Panda's 10-15 mm bulge), and the distance to the goal within which that margin is let
    # go (the fingers' half opening and more: see rmptree.presets.grasp).
    grasp_influence = 0.05
    grasp_margin = 0.01
    grasp_approach = 0.05
    # The avoidance leaf's cutoff is the node's influence, set by the builders.
    fixed_arguments = frozenset({"target", "name", "cutoff"})

    def target(self, request):
        goal = goal_offset(request)
        leaf = leaves.GoalAttractor(**self.settings("target", request))
        ee = maps.FramePosition(request.robot, request.frame)
        return (Branch("target", leaf, (("ee", ee), ("target", goal)), goal_maps=(goal,)),)

    def orientation(self, request):
        branches = []
        for axis, direction in request.axes.items():
            node_map = maps.FrameAxis(request.robot, request.frame, axis)
            leaf = leaves.AxisTarget(direction, **self.settings("orientation", request))
            branches.append(Branch(f"axis_{axis}", leaf, ((f"axis_{axis}", node_map),), aligns=axis))
        return tuple(branches)

    def posture(self, request):
        leaf = leaves.PostureTarget(request.posture, **self.settings("posture", request))
        return (Branch("posture", leaf),)

    def joint_limits(self, request):
        robot = request.robot
        buffer = 0.0 if request.joint_limit_buffer is None else request.joint_limit_buffer
        gaps = maps.JointLimitGaps(robot, buffer=buffer)
        kwargs = self.settings("joint_limits", request)
        if np.ndim(kwargs["length_scale"]) == 0:
            # A joint with a short range (a prismatic one) gets a barrier of at most a tenth of it.
            span = np.where(np.isfinite(robot.upper - robot.lower), robot.upper - robot.lower, np.inf)
            ell = np.minimum(kwargs["length_scale"], 0.1 * span)
            if np.any(ell < kwargs["length_scale"]):
                kwargs["length_scale"] = np.concatenate([ell[gaps.lower_rows], ell[gaps.upper_rows]])
        leaf = leaves.JointLimitAvoidance(**kwargs)
        return (Branch("joint_limits", leaf, (("joint_limits", gaps),)),)

    def velocity_cap(self, request):
        kwargs = self.settings("velocity_cap", request)
        max_velocity = kwargs.pop("max_velocity", velocity_limits(request.robot))  # rad/s, default the URDF's
        return (Branch("velocity_cap", leaves.VelocityCap(max_velocity, **kwargs)),)

    def damping(self, request):
        return (Branch("damping", leaves.Damper(**self.settings("damping", request))),)

    def obstacles(self, request):
        # Cut off where the node stops listing pairs, so a pair entering or leaving changes nothing abruptly.
        kwargs = self.settings("obstacles", request)
        return tuple(
            Branch(name, leaves.ObstacleAvoidance(cutoff=request.influence, **kwargs), ((name, distances),))
            for name, distances in obstacle_nodes(request)
        )

    def grasp(self, request):
        distances, goal = grasp_distances(request, self.grasp_influence, self.grasp_approach)
        leaf = leaves.ObstacleAvoidance(cutoff=self.grasp_influence, **self.settings("grasp", request))
        return (Branch("grasp", leaf, (("grasp", distances),), goal_maps=(goal,)),)

    def self_collision(self, request):
        distances = maps.SelfDistances(request.robot, influence=SELF_INFLUENCE)
        leaf = leaves.ObstacleAvoidance(cutoff=SELF_INFLUENCE, **self.settings("self_collision", request))
        return (Branch("self_collision", leaf, (("self_collision", distances),)),)


# --- Lula ---------------------------------------------------------------------------------------------------

LULA_LEAVES = {
    "target": leaves.lula.TargetAttractor,
    "orientation": leaves.lula.AxisTarget,
    "posture": leaves.lula.CSpaceTarget,
    "joint_limits": leaves.lula.JointLimits,
    "velocity_cap": leaves.lula.VelocityCap,
    "damping": leaves.lula.Damping,
    "obstacles": leaves.lula.CollisionAvoidance,
    "grasp": leaves.lula.CollisionAvoidance,  # with the obstacles' settings, shorter (see its builder)
    "self_collision": leaves.lula.CollisionAvoidance,  # with the obstacles' settings (see its builder)
}

# The Franka values of Isaac Sim's RMPflow YAML: the lula leaves' own defaults, gathered here so a user sees
# (and can override, through ``params=``) every value in one place.
LULA_DEFAULTS = {
    part: signature_defaults(cls)
    for part, cls in LULA_LEAVES.items()
    if part not in ("grasp", "self_collision")
}

# The Lula grasp leaf: the obstacles' settings with these changed (then the user's params["grasp"]),
# modulated to zero at grasp_influence. With Isaac's values (metric 10⁴, repulsion σ 1 cm) over that range
# the hand is still 7-11 cm short of a side grasp of a can after 5 s (held off while it slides round the
# can); with metric 100 and σ 5 mm it reaches all six of tests/test_grasp.py's scene within 4 mm in 10 s
# (metric 1000: 5 of 6), mesh clearance ≥ 6 mm. Without grasp= the Lula tree stops 8-12 cm short (5 s).
LULA_GRASP = dict(repulsion_length=0.005, damping_length=0.01, metric=100.0)

# rad/s²: the Franka YAML's ``max_acceleration_norm`` for the resolved q̈.
LULA_MAX_ACCELERATION = 50.0


class LulaFamily(Family):
    """The ``rmptree.leaves.lula`` set with :data:`LULA_DEFAULTS` (the Franka values of Isaac Sim's YAML),
    the joint-limit buffers of that YAML on the Panda, and Isaac's cap on the resolved acceleration."""

    name = "lula"
    defaults = LULA_DEFAULTS
    leaf_types = LULA_LEAVES
    # s: the longest explicit-Euler sub-step on the Panda. Lula's joint-limit leaf (metric up to 10⁶, switched
    # on and off by a 0.01 rad/s velocity gate) chatters at 240 Hz and can then be pushed past a limit by the
    # boosted target metrics; at ≥ 960 Hz it holds (Lula integrates at ≥ 300 Hz).
    max_step = 1 / 960
    # m: how far from an obstacle a collision sphere's pair becomes active; the YAML's
    # metric_modulation_radius, where the collision metric reaches zero.
    obstacle_influence = 0.5
    # Isaac's resolve caps the acceleration norm (its YAML's max_acceleration_norm).
    max_acceleration = LULA_MAX_ACCELERATION
    # m: the grasp barrier's range (its modulation radius), how far a hand sphere may overlap the object at
    # the goal, and the distance to the goal within which that margin is let go.
    grasp_influence = 0.05
    grasp_margin = 0.01
    grasp_approach = 0.05

    def target(self, request):
        goal = goal_offset(request)
        leaf = leaves.lula.TargetAttractor(**self.settings("target", request))
        ee = maps.FramePosition(request.robot, request.frame)
        return (Branch("target", leaf, (("ee", ee), ("target", goal)), goal_maps=(goal,)),)

    def orientation(self, request):
        robot, frame = request.robot, request.frame
        branches = []
        for axis, direction in request.axes.items():
            # On [p − p_goal, a]: Lula's axis leaf boosts its metric as the position goal nears.
            offset = goal_offset(request)
            node_map = maps.Stack(
                [maps.Compose(offset, maps.FramePosition(robot, frame)), maps.FrameAxis(robot, frame, axis)]
            )
            leaf = leaves.lula.AxisTarget(direction, **self.settings("orientation", request))
            branches.append(
                Branch(f"axis_{axis}", leaf, ((f"axis_{axis}", node_map),), goal_maps=(offset,), aligns=axis)
            )
        return tuple(branches)

    def posture(self, request):
        leaf = leaves.lula.CSpaceTarget(request.posture, **self.settings("posture", request))
        return (Branch("posture", leaf),)

    def joint_limits(self, request):
        robot, buffer = request.robot, request.joint_limit_buffer
        if buffer is None:  # the YAML's joint_limit_buffers on the Franka; a hundredth of a radian elsewhere
            franka = robot.name in ("panda", "franka") and robot.dof == 7
            buffer = leaves.lula.FRANKA_JOINT_LIMIT_BUFFERS if franka else 0.01
        gaps = maps.JointLimitGaps(robot, buffer=buffer)
        leaf = leaves.lula.JointLimits(**self.settings("joint_limits", request))
        return (Branch("joint_limits", leaf, (("joint_limits", gaps),)),)

    def velocity_cap(self, request):
        kwargs = self.settings("velocity_cap", request)
        if "max_velocity" not in request.overrides("velocity_cap"):
            # Lula's 4 rad/s exceeds many URDF limits (the Panda's 2.175-2.61): lower the cap to the robot's
            # velocity_limit there, keeping the region's share of the cap (1.5 of 4).
            share = kwargs["region"] / kwargs["max_velocity"]
            vmax = np.minimum(kwargs["max_velocity"], velocity_limits(request.robot))
            kwargs.update(max_velocity=vmax, region=np.minimum(kwargs["region"], share * vmax))
        return (Branch("velocity_cap", leaves.lula.VelocityCap(**kwargs)),)

    def damping(self, request):
        return (Branch("damping", leaves.lula.Damping(**self.settings("damping", request))),)

    def obstacles(self, request):
        kwargs = self.settings("obstacles", request)
        if "modulation_radius" not in request.overrides("obstacles"):
            # The metric reaches zero where the node stops listing pairs: none is cut off while it weighs.
            kwargs["modulation_radius"] = request.influence
        return tuple(
            Branch(name, leaves.lula.CollisionAvoidance(**kwargs), ((name, distances),))
            for name, distances in obstacle_nodes(request)
        )

    def grasp(self, request):
        distances, goal = grasp_distances(request, self.grasp_influence, self.grasp_approach)
        # Lula's collision form with the obstacles' settings, shortened (LULA_GRASP), then the user's grasp
        # overrides, modulated to zero at the grasp range.
        kwargs = {**self.settings("obstacles", request), **LULA_GRASP, **request.overrides("grasp")}
        kwargs["modulation_radius"] = min(kwargs["modulation_radius"], self.grasp_influence)
        leaf = leaves.lula.CollisionAvoidance(**kwargs)
        return (Branch("grasp", leaf, (("grasp", distances),), goal_maps=(goal,)),)

    def self_collision(self, request):
        distances = maps.SelfDistances(request.robot, influence=SELF_INFLUENCE)
        # Lula's collision form with the obstacles' settings, then the self-collision overrides, modulated
        # to zero at the self-collision range.
        kwargs = {**self.settings("obstacles", request), **request.overrides("self_collision")}
        kwargs["modulation_radius"] = min(kwargs["modulation_radius"], SELF_INFLUENCE)
        leaf = leaves.lula.CollisionAvoidance(**kwargs)
        return (Branch("self_collision", leaf, (("self_collision", distances),)),)
