"""The methods the benchmark compares, and ``register_method(name, factory)`` to add one.

A method is a factory ``factory(robot, target, world)`` called once per run with the catalogue robot, the
first target (3,) m and a fresh World. It returns either

- a tree (an :class:`~rmptree.Controller`, e.g. ``presets.reach(robot, target, world=world)``): the runner
  integrates it to second order with :func:`~rmptree.rollout` at the scenario's step and the tree's
  ``substeps_for(dt)``; or
- a :class:`VelocityPolicy` (``velocity(q) -> q̇``): the runner steps q ← q + h·q̇ (first order).

Either needs ``set_target(position)`` for scenarios with an approach point (the shelf). In MuJoCo
(``--sim mujoco``) only trees run: a method's ``order`` (2 a tree, 1 a VelocityPolicy) lets the runner refuse
the first-order ones before anything runs. Built in:

- ``rmpflow``: ``presets.reach(robot, target, world=world)``, the RMPflow leaves (second order).
- ``lula``: the same tree with ``family="lula"`` (Isaac Sim's Franka values; its leaves need sub-steps of
  1/960 s, so 12 per step of 1/80 s).
- ``rmpflow-first-order``: the same rmpflow tree, descended to first order (seed Section 5): q̇ = −A⁺∇ψ, the
  natural gradient (``Tree.natural_gradient``), under the speed limit below, at the tree's sub-steps.
- ``pinv-no-avoidance``: the seed's Eq. 8, q̇ = J⁺·k(p_goal − p) with J the end-effector's position
  Jacobian (the steepest descent of ψ = ½k‖p − p_goal‖² under the metric JᵀJ); no obstacle avoidance.
- ``gradient-no-avoidance``: Section 5's plain parametric gradient of the same ψ, q̇ = k·Jᵀ(p_goal − p) (the
  steepest descent under the Euclidean metric on q); no avoidance.
- ``rmpflow-guided``, ``lula-guided``: the rmpflow and lula trees with global guidance,
  ``presets.reach(..., plan=True)`` (OMPL's path from the scenario's start to its goal configuration, or to one
  found by IK, followed as one more leaf; see :mod:`rmptree.guidance`); the record adds the planning
  time (``planning_time``, s) and what the guidance did (``guidance``, ``plans``, ``replans``). Not in the
  default methods: they need OMPL (``pip install 'rmptree[plan]'``). OMPL is reseeded before every plan, so a
  run's plans do not depend on the runs before it in its process; the one exception to the runner's "same
  figures whatever the workers" left is a plan that needs its whole wall-clock time limit (rare: the median
  plan takes 0.02-0.3 s of its 1.4, by the machine), which a loaded machine may cut short.

The speed limit of the first-order methods (so their times to goal compare with the second-order ones): q̇ is
scaled down, direction kept, until every joint is within the robot's ``velocity_limit`` and the end-effector
moves at most ``EE_SPEED`` = 0.67 m/s, the terminal speed of the rmpflow goal attractor (gain/η).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ...controller import substeps
from .errors import BenchmarkError

EE_SPEED = 0.67  # m/s: the first-order methods' end-effector speed limit (rmpflow's terminal speed, 20/30)
GOAL_RATE = 10.0  # 1/s: k of the two baselines, ψ = ½k‖p − p_goal‖² (the error shrinks as e^{−kt} with pinv)


class FrameKinematics:
    """A robot frame's position and position Jacobian, on pinocchio data of its own (so the robot's shared
    kinematic state is left alone)."""

    def __init__(self, robot, frame: str | None = None):
        from ..._pinocchio import pinocchio

        self.robot, self._pin = robot, pinocchio()
        self.frame = robot.frame_id(frame or robot.ee_frame)
        self._data = robot.model.createData()

    def position(self, q) -> np.ndarray:
        return self.pose(q)[0]

    def pose(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(p (3,) m, R (3, 3)) of the frame at q, world frame."""
        pin = self._pin
        pin.framesForwardKinematics(self.robot.model, self._data, np.asarray(q, dtype=float))
        placement = self._data.oMf[self.frame]
        return placement.translation.copy(), placement.rotation.copy()

    def jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(p (3,) m, J (3, dof)) at q, J in the world frame."""
        pin, model, data = self._pin, self.robot.model, self._data
        q = np.asarray(q, dtype=float)
        J = pin.computeFrameJacobian(model, data, q, self.frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacements(model, data)
        return data.oMf[self.frame].translation.copy(), np.asarray(J[:3])


class VelocityPolicy:
    """A first-order method: ``velocity(q) -> q̇`` (rad/s), stepped by the runner as q ← q + h·q̇ with h =
    dt/``substeps_for(dt)``, joints clamped into their limits. ``robot`` and ``target`` (3,) m are set by
    the constructor; ``set_target`` moves the goal.

    Subclasses write ``direction(q)``, the unlimited field; :meth:`velocity` applies the speed limit (module
    docstring): q̇ = s·v with s = min(1, min_i v_max,i/|vᵢ|, EE_SPEED/‖J v‖)."""

    max_step: float | None = None  # s: the longest sub-step the field tolerates (None: one per step)
    guidance = None  # a first-order method follows no plan (a guided tree's Guidance otherwise)

    def __init__(self, robot, target, ee_speed: float = EE_SPEED):
        self.robot = robot
        self.ee = FrameKinematics(robot)
        self.vmax = np.where(
            np.isfinite(robot.velocity_limit) & (robot.velocity_limit > 0), robot.velocity_limit, 2.0
        )
        self.ee_speed = float(ee_speed)
        self.set_target(target)

    def set_target(self, position) -> None:
        """The goal position (3,) m (of a 4x4 pose, its translation: these baselines reach positions)."""
        target = np.array(position, dtype=float)
        self.target = target[:3, 3].copy() if target.shape == (4, 4) else target

    def direction(self, q) -> np.ndarray:
        raise NotImplementedError

    def velocity(self, q) -> np.ndarray:
        v = np.asarray(self.direction(q), dtype=float)
        scale = 1.0
        big = np.abs(v) > self.vmax
        if big.any():
            scale = float(np.min(self.vmax[big] / np.abs(v[big])))
        _, J = self.ee.jacobian(q)
        speed = float(np.linalg.norm(J @ v)) * scale
        if speed > self.ee_speed:
            scale *= self.ee_speed / speed
        return scale * v

    def substeps_for(self, dt: float) -> int:
        return substeps(dt, self.max_step)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.robot.name}, target={np.round(self.target, 3).tolist()})"


class NaturalGradient(VelocityPolicy):
    """The first-order descent of a tree (seed Section 5): q̇ = −A⁺∇ψ, ``tree.natural_gradient(q).direction``,
    with A = Σ JᵢᵀBᵢJᵢ and ∇ψ = Σ Jᵢᵀ∇ψᵢ over the tree's leaves (their first-order metrics and potentials)."""

    def __init__(self, tree, ee_speed: float = EE_SPEED):
        self.tree = tree
        super().__init__(tree.robot, tree.target, ee_speed)
        self.max_step, self.world = tree.max_step, tree.world

    def set_target(self, position) -> None:
        super().set_target(position)
        self.tree.set_target(position)

    def direction(self, q) -> np.ndarray:
        return self.tree.natural_gradient(q).direction


class PseudoinverseStep(VelocityPolicy):
    """The seed's Eq. 8 toward the goal: q̇ = J⁺·k(p_goal − p), the natural gradient of ψ = ½k‖p − p_goal‖²
    under the pulled-back metric JᵀJ (k = ``rate`` 1/s; J⁺ the least-squares pseudoinverse, rcond 1e-6)."""

    def __init__(self, robot, target, rate: float = GOAL_RATE, ee_speed: float = EE_SPEED):
        super().__init__(robot, target, ee_speed)
        self.rate = float(rate)

    def direction(self, q) -> np.ndarray:
        p, J = self.ee.jacobian(q)
        return np.linalg.pinv(J, rcond=1e-6) @ (self.rate * (self.target - p))


class GradientStep(VelocityPolicy):
    """Section 5's plain parametric gradient: q̇ = −∇_q ψ = k·Jᵀ(p_goal − p) for ψ = ½k‖p − p_goal‖², the
    steepest descent under the Euclidean metric on joint angles (k = ``rate`` 1/s, J in m/rad)."""

    def __init__(self, robot, target, rate: float = GOAL_RATE, ee_speed: float = EE_SPEED):
        super().__init__(robot, target, ee_speed)
        self.rate = float(rate)

    def direction(self, q) -> np.ndarray:
        p, J = self.ee.jacobian(q)
        return J.T @ (self.rate * (self.target - p))


# --- the built-in factories (module-level functions, so worker processes can receive them) ---------------


def rmpflow(robot, target, world):
    from ... import presets

    return presets.reach(robot, target, world=world)


def lula(robot, target, world):
    from ... import presets

    return presets.reach(robot, target, world=world, family="lula")


def rmpflow_first_order(robot, target, world):
    from ... import presets

    return NaturalGradient(presets.reach(robot, target, world=world))


def rmpflow_guided(robot, target, world, start=None, goal_configuration=None, grasp=None):
    from ... import presets

    return presets.reach(
        robot, target, world=world, grasp=grasp, plan=True, start=start, goal_configuration=goal_configuration
    )


def lula_guided(robot, target, world, start=None, goal_configuration=None, grasp=None):
    from ... import presets

    return presets.reach(
        robot,
        target,
        world=world,
        family="lula",
        grasp=grasp,
        plan=True,
        start=start,
        goal_configuration=goal_configuration,
    )


def pinv_no_avoidance(robot, target, world):
    return PseudoinverseStep(robot, target)


def gradient_no_avoidance(robot, target, world):
    return GradientStep(robot, target)


@dataclass(frozen=True)
class Method:
    """A named factory ``factory(robot, target, world) -> tree or VelocityPolicy``. A factory that also takes
    keyword arguments ``start``, ``goal_configuration`` (configurations (dof,) rad, or None) or ``grasp``
    (the name of the obstacle the goal grasps, or None) gets the scenario's: a method that can use a goal
    configuration (a planner, a posture) may. ``order``: 2 when the factory returns a tree, 1 a
    :class:`VelocityPolicy`, None when not said (known when it runs); ``run(..., sim="mujoco")`` refuses
    first-order methods before anything runs."""

    name: str
    factory: Callable = field(repr=False)
    description: str = ""
    order: int | None = None

    def make(self, robot, target, world, scenario=None):
        """The method's tree or policy for one run (``target`` (3,) m or a 4x4 pose)."""
        import inspect

        try:
            takes = inspect.signature(self.factory).parameters
        except (TypeError, ValueError):
            takes = {}
        extra = {}
        if scenario is not None:
            for key in ("start", "goal_configuration", "grasp"):
                value = getattr(scenario, key)
                if key in takes:
                    extra[key] = value if value is None or isinstance(value, str) else np.array(value)
        return self.factory(robot, target, world, **extra)


METHODS: dict[str, Method] = {}


def register_method(
    name: str, factory: Callable, description: str = "", *, replace: bool = False, order: int | None = None
) -> Method:
    """Add a method to the benchmark: ``factory(robot, target, world)`` returns a tree (integrated to second
    order) or a :class:`VelocityPolicy`; it then runs like the built-in ones (``run(..., methods=[name])``,
    ``rmptree bench reach --methods name``). For ``--workers`` > 1 the factory must be a module-level
    function (worker processes import it by name). ``replace`` allows re-registering a name; ``order`` (2 a
    tree, 1 a VelocityPolicy, None unsaid) lets ``--sim mujoco`` refuse a first-order method up front."""
    if not isinstance(name, str) or not name or "," in name or name != name.strip():
        raise BenchmarkError(
            f"a method name must be a non-empty string without commas or edge spaces, got {name!r}"
        )
    if not callable(factory):
        raise BenchmarkError(f"register_method({name!r}): the factory must be callable, got {factory!r}")
    if name in METHODS and not replace:
        raise BenchmarkError(f"a method {name!r} is registered already (register_method(..., replace=True))")
    if order not in (None, 1, 2):
        raise BenchmarkError(f"register_method({name!r}): order must be 1, 2 or None, got {order!r}")
    method = Method(name, factory, description, order)
    METHODS[name] = method
    return method


def get_method(name: str) -> Method:
    """The method called ``name``; BenchmarkError listing the methods otherwise."""
    if name not in METHODS:
        raise BenchmarkError(f"unknown method {name!r}; the methods are: {', '.join(METHODS)}")
    return METHODS[name]


BUILT_IN = (
    ("rmpflow", rmpflow, "second-order tree, RMPflow leaves (presets.reach)", 2),
    ("lula", lula, "second-order tree, Lula-style leaves (Isaac Sim's Franka values)", 2),
    ("rmpflow-first-order", rmpflow_first_order, "first-order natural gradient of the rmpflow tree", 1),
    ("pinv-no-avoidance", pinv_no_avoidance, "Eq. 8 pseudoinverse step to the goal, no avoidance", 1),
    ("gradient-no-avoidance", gradient_no_avoidance, "plain parametric gradient step, no avoidance", 1),
)
GUIDED = (
    (
        "rmpflow-guided",
        rmpflow_guided,
        "the rmpflow tree following an OMPL path (presets.reach(plan=True))",
        2,
    ),
    ("lula-guided", lula_guided, "the lula tree following an OMPL path (presets.reach(plan=True))", 2),
)
for _name, _factory, _text, _order in BUILT_IN + GUIDED:
    register_method(_name, _factory, _text, order=_order)
DEFAULT_METHODS = tuple(name for name, _, _, _ in BUILT_IN)
