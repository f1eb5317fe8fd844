"""Ready-made trees: ``reach(robot, target)``, the standard arm tree a user then extends.

    >>> robot = rmptree.robots.load("panda")
    >>> tree = rmptree.presets.reach(robot, [0.5, 0.2, 0.4])           # RMPflow leaves
    >>> tree = rmptree.presets.reach(robot, T_world_goal, family="lula")  # 4x4 pose: position + orientation
    >>> traj = rmptree.rollout(tree, robot.q0, dt=1 / 240, steps=960, substeps=tree.substeps_for(1 / 240))
    >>> tree.set_target([0.4, -0.2, 0.5])                               # move the goal between steps

The tree (``print(tree)`` shows it), one branch per part of :data:`PARTS` that is switched on:

    root (q)
    ├── ee: FramePosition(frame) → target: Affine(I, −p_goal) → position-target leaf
    ├── axis_z (and axis_x for a full rotation): FrameAxis(frame, axis) → axis-target leaf
    ├── posture leaf (to robot.q0 unless told otherwise)
    ├── joint_limits: JointLimitGaps(robot, buffer) → joint-limit leaf
    ├── velocity-cap leaf
    ├── damping leaf
    ├── obstacles: ObstacleDistances(robot, world, influence) → avoidance leaf   (with world=)
    ├── obstacles_grasped, grasp: the arm's and the hand's spheres to the grasped obstacle  (with grasp=)
    └── self_collision: SelfDistances(robot, SELF_INFLUENCE) → avoidance leaf    (with self_collision=True)

``family="rmpflow"``: GoalAttractor, AxisTarget, PostureTarget, JointLimitAvoidance, VelocityCap (at the
robot's velocity_limit) and Damper, all geometric (``rmptree.leaves.arm``), with defaults tuned here for
arms of the Panda's size. ``family="lula"``: the ``rmptree.leaves.lula`` set with the Franka defaults of
Isaac Sim's YAML (joint-limit buffers included when the robot is the Panda); its stiff joint-limit leaf needs
integration sub-steps of ≤ 1/960 s (``tree.max_step``; ``rollout(..., substeps=tree.substeps_for(dt))``).

How it is built (parts × family): ``reach`` (``build.py``) checks its arguments into a :class:`ReachRequest`,
then, for each part switched on, calls that part's builder on the family object (:class:`RMPflowFamily`,
:class:`LulaFamily` in ``families.py``; the :class:`Family` base in ``parts.py``) and adds the
:class:`Branch` es it returns (node maps from the root down, a leaf at the end) to a :class:`ReachTree`
(``reach_tree.py``). Everything that differs between the families lives in their builders and data.

With ``grasp="can_1"`` (one of the world's obstacles) the hand may close around that obstacle: its pairs
with the hand's spheres leave the obstacle avoidance for a short barrier of their own (``grasp.py``).

With ``plan=True`` the tree is a :class:`GuidedReachTree` (:mod:`rmptree.guidance`, with its settings and
record): it plans a path with OMPL (:mod:`rmptree.plan`) and follows it as one more branch, ``path:
PathError → PathAttractor``, the pose target and posture leaves gated until the path's end. Its names here
(``GuidedReachTree``, ``GuidanceSettings``, ``Guidance``) are imported at their first use: the guidance
package imports the planner, which a reach tree without ``plan=True`` does not need.

A family of your own: subclass :class:`Family` (or a built-in family, to change a few parts), write the nine
builders and set ``name``, ``defaults``, ``leaf_types``, ``max_step``, ``obstacle_influence``,
``grasp_influence``, ``grasp_margin`` and ``grasp_approach``; then pass an instance, ``reach(robot, target,
family=MyFamily())``, or register it by name, ``FAMILIES["mine"] = MyFamily()``, for ``reach(robot, target,
family="mine")``.
"""

from ..errors import NotSupportedError  # noqa: F401  (re-exported)
from .build import FAMILIES, MAX_STEP, OBSTACLE_INFLUENCE, reach
from .families import LULA_DEFAULTS, LULA_MAX_ACCELERATION, RMPFLOW_DEFAULTS, LulaFamily, RMPflowFamily
from .grasp import Grasp, hand_links
from .parts import PARTS, SELF_INFLUENCE, Branch, Family, ReachRequest
from .reach_tree import ReachTree

_GUIDANCE = ("GuidedReachTree", "GuidanceSettings", "Guidance")  # rmptree.guidance's, imported at first use

__all__ = [
    "reach",
    "ReachTree",
    "GuidedReachTree",
    "Guidance",
    "GuidanceSettings",
    "FAMILIES",
    "PARTS",
    "Family",
    "RMPflowFamily",
    "LulaFamily",
    "ReachRequest",
    "Branch",
    "Grasp",
    "hand_links",
    "RMPFLOW_DEFAULTS",
    "LULA_DEFAULTS",
    "LULA_MAX_ACCELERATION",
    "MAX_STEP",
    "OBSTACLE_INFLUENCE",
    "SELF_INFLUENCE",
]


def __getattr__(name: str):
    if name in _GUIDANCE:
        from .. import guidance

        return getattr(guidance, name)
    raise AttributeError(f"module 'rmptree.presets' has no attribute {name!r}")
