"""The controller interface: what a runner needs from "a tree you can run".

A runner (:func:`~rmptree.rollout`, :func:`rmptree.sim.simulate`, the benchmark, a robot driver) holds a
:class:`Controller` and, every control cycle, moves the worlds the controller reads to the time t, reads the
joint state (q, q̇) and asks ``resolve(q, q̇)`` for the joint acceleration q̈ to command. The other members
tell it how to run the controller: the robot it drives, the world it avoids (for contact checks and
simulators), the joint limits it keeps itself, the longest step it tolerates, and its goal (to time when it
is reached, and to move it).

:class:`~rmptree.Tree` implements it, so the presets' trees and the guided tree do. A controller of your own
subclasses :class:`Controller`, sets ``dim`` and writes ``resolve``; every other member has a default:

>>> class HoldStill(rt.Controller):
...     dim = 2
...     def resolve(self, q, qd, *, limits=None, dt=None):
...         return rt.Acceleration(-10.0 * q - 5.0 * qd)
>>> rt.rollout(HoldStill(), [0.3, -0.2], dt=0.01, steps=100)
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._validate import positive
from .errors import NotSupportedError

if TYPE_CHECKING:
    from .guidance import Guidance
    from .limits import Limits
    from .robot import Robot
    from .world import World


def substeps(dt: float, max_step: float | None) -> int:
    """The integration sub-steps per step of ``dt`` s that keep each under ``max_step`` s (1 for None)."""
    dt = positive(dt, "substeps_for dt")
    return 1 if max_step is None else max(1, math.ceil(dt / max_step - 1e-9))


@dataclass
class Acceleration:
    """A controller's answer at (q, q̇) when it is not a tree's :class:`~rmptree.Resolved`: ``qdd`` (dim,)
    rad/s² (m/s² for a prismatic joint), ``singular`` whether it came from a singular solve; ``executed_qdd``
    is set by a runner that passes q̈ through a command stage (the stage's acceleration)."""

    qdd: np.ndarray
    singular: bool = False
    executed_qdd: np.ndarray | None = None


class Controller(abc.ABC):
    """A tree you can run: ``resolve(q, q̇)`` → q̈, with what a runner needs to run it (module docstring).

    - ``dim``: the number of coordinates of q (the robot's joints)
    - ``resolve(q, qd, *, limits=None, dt=None)``: the acceleration at q (dim,) rad and q̇ (dim,) rad/s, an
      object with ``qdd`` (dim,) rad/s² and ``singular`` (a :class:`~rmptree.Resolved`, or an
      :class:`Acceleration`). ``limits``: None keeps the controller's own ``limits``, a
      :class:`~rmptree.Limits` keeps those over a step of ``dt`` s, False resolves without any
    - ``robot``: the :class:`~rmptree.Robot` it drives, or None; ``find_robot()`` the robot q belongs to
      (``robot``, else what the controller can tell: a Tree's maps' robot)
    - ``world``: the :class:`~rmptree.World` it avoids, or None; ``worlds()`` every World it reads, which a
      runner moves to t (``world.update(t)``) before resolving at t
    - ``limits``: the :class:`~rmptree.Limits` its resolve keeps on its own, or None (a runner then passes its
      own, the robot's by default)
    - ``max_step`` (s): the longest integration or control step it tolerates, or None; ``substeps_for(dt)``
      the sub-steps per step of ``dt`` s that keep under it
    - ``target`` (3,) m: its goal position in the world, or None (no goal); ``frame``: the robot frame the
      target is for (None: the robot's end-effector frame); ``errors(q)`` (position error m, orientation
      error rad or None) to the goal, which a runner's "reached" test reads; ``set_target(position,
      orientation=None)`` moves the goal (an approach point, then the goal; a sequence of targets)
    - ``guidance``: what its global guidance planned and did (a :class:`~rmptree.guidance.Guidance`), or None
      for a reactive controller
    """

    dim: int
    robot: Robot | None = None
    world: World | None = None
    limits: Limits | None = None
    max_step: float | None = None
    target: np.ndarray | None = None
    frame: str | None = None
    guidance: Guidance | None = None

    @abc.abstractmethod
    def resolve(self, q, qd, *, limits=None, dt=None):
        """The joint acceleration to command at (q, q̇) (see the class docstring)."""

    def find_robot(self) -> Robot | None:
        """The robot whose joints q are: ``robot`` (a controller that knows more overrides this)."""
        return self.robot

    def worlds(self) -> list:
        """The Worlds ``resolve`` reads, which a runner moves with time: ``world`` when there is one."""
        return [] if self.world is None else [self.world]

    def substeps_for(self, dt: float) -> int:
        """The sub-steps per step of ``dt`` s that keep each under ``max_step`` (1 without one)."""
        return substeps(dt, self.max_step)

    def errors(self, q) -> tuple[float, float | None]:
        """(‖p(q) − target‖ m, None): the distance of ``frame`` to ``target`` (a controller with an orientation
        goal overrides this to give the angle too)."""
        robot = self.robot
        if self.target is None or robot is None:
            raise NotSupportedError(f"{type(self).__name__} has no goal (a target on a robot) to measure")
        p = robot.frame_pose(self.frame or robot.ee_frame, q)[:3, 3]
        return float(np.linalg.norm(p - self.target)), None

    def set_target(self, position, orientation=None) -> None:
        """Move the goal to ``position`` (3,) m (or a 4x4 pose), ``orientation`` as the controller takes it;
        a controller with a goal to move overrides this."""
        raise NotSupportedError(
            f"{type(self).__name__} cannot move its goal: a run that moves goals (an approach point, a "
            "TargetSequence) needs a controller that writes set_target"
        )


class WithoutLimits(Controller):
    """``inner`` run without a limit-aware resolve: its own limits are off (``resolve(..., limits=False)``)
    and a runner's are not taken, the caller's controller left as it is (a comparison of a run without joint
    limits). Every other member is ``inner``'s."""

    def __init__(self, inner: Controller):
        self.inner = inner
        self.dim = inner.dim

    def resolve(self, q, qd, *, limits=None, dt=None):
        return self.inner.resolve(q, qd, limits=False)

    robot = property(lambda self: self.inner.robot)
    world = property(lambda self: self.inner.world)
    max_step = property(lambda self: self.inner.max_step)
    target = property(lambda self: self.inner.target)
    frame = property(lambda self: self.inner.frame)
    guidance = property(lambda self: self.inner.guidance)

    def find_robot(self):
        return self.inner.find_robot()

    def worlds(self) -> list:
        return self.inner.worlds()

    def substeps_for(self, dt: float) -> int:
        return self.inner.substeps_for(dt)

    def errors(self, q):
        return self.inner.errors(q)

    def set_target(self, position, orientation=None) -> None:
        self.inner.set_target(position, orientation)
