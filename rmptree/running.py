"""What every runner of a :class:`~rmptree.Controller` decides the same way: :func:`~rmptree.rollout`
integrating it, :func:`rmptree.sim.simulate` driving a robot with it in MuJoCo, and the benchmark that runs
both. Each helper reads the controller interface and checks the run's arguments where they enter; ``where``
names the runner in the messages and ``error`` is the runner's exception type."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ._validate import positive
from .contact_check import Contact, ContactChecker
from .controller import Controller
from .errors import ParameterError
from .limits import Limits

DEFAULT_RATE = 1000.0  # Hz: the control rate of a robot that has none


def controller_of(value, where: str) -> Controller:
    """``value`` if it is a :class:`~rmptree.Controller` with a ``dim``, else ParameterError saying what runs."""
    if not isinstance(value, Controller):
        raise ParameterError(
            f"{where}: the tree must be an rmptree Controller (a Tree, a presets.reach tree, or a subclass "
            f"of rmptree.Controller with dim and resolve), got {type(value).__name__}"
        )
    dim = getattr(value, "dim", None)  # the one member the base cannot give
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        raise ParameterError(
            f"{where}: {type(value).__name__}.dim must be a positive integer (the number of joints), got {dim!r}"
        )
    return value


def whole(value, name: str, where: str) -> int:
    """``value`` as an int if it is a whole number (2 or 2.0), else ParameterError: steps=2.5 must not run 2
    steps."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{where}: {name} must be a whole number, got {value!r}")
    if not float(value).is_integer():
        raise ParameterError(f"{where}: {name} must be a whole number, got {value!r}")
    return int(value)


def run_limits(limits, robot, n: int, where: str, error=ParameterError) -> Limits | None:
    """The run's joint limits for ``limits``: None; "auto" (``robot``'s, None without a robot); a Robot's; a
    :class:`~rmptree.Limits` for ``n`` joints."""
    if limits is None:
        return None
    if isinstance(limits, str):
        if limits != "auto":
            raise error(f"{where}: limits must be 'auto', a Robot, a Limits or None, got {limits!r}")
        return Limits.of(robot) if robot is not None else None
    box = limits if isinstance(limits, Limits) else Limits.of(limits)
    for name in ("lower", "upper", "velocity"):
        if np.shape(getattr(box, name)) != (n,):
            raise error(f"{where}: limits.{name} has shape {np.shape(getattr(box, name))}, expected ({n},)")
    return box


def resolver(controller: Controller, box: Limits | None, h: float) -> Callable:
    """The run's resolve(q, q̇): limit-aware over a step of h s with the controller's own limits, else the
    run's when they have accelerations; else the controller's plain resolve."""
    chosen = controller.limits
    if chosen is None and box is not None and box.acceleration is not None:
        chosen = box
    if chosen is None:
        return controller.resolve
    return lambda q, qd: controller.resolve(q, qd, limits=chosen, dt=h)


def control_period(robot, controller: Controller, dt: float, rate: float | None = None) -> tuple[float, int]:
    """(T s, cycles per step): the control period — 1/``rate`` (default the robot's ``control_rate``, else
    1 kHz), no longer than the controller's ``max_step`` — shortened so that a whole number of cycles makes
    ``dt``."""
    if rate is None:
        rate = (robot.control_rate if robot is not None else None) or DEFAULT_RATE
    period = 1.0 / float(rate)
    if controller.max_step is not None:
        period = min(
            period, float(controller.max_step)
        )  # the leaves need cycles this short, whatever the rate
    cycles = max(1, math.ceil(dt / period - 1e-9))
    return dt / cycles, cycles


def command_stage(execute, box: Limits | None, period: float, where: str, error=ParameterError):
    """The run's command stage for ``execute``: None (False or None), the one given, or True's, a stage of
    ``period`` s on ``box`` (which needs acceleration and jerk limits)."""
    from .command_stage import CommandStage

    if execute is False or execute is None:
        return None
    if isinstance(execute, CommandStage):
        return execute
    if execute is not True:
        raise error(f"{where}: execute must be True, False or a CommandStage, got {execute!r}")
    if box is None or box.acceleration is None or box.jerk is None:
        raise error(
            f"{where}(execute=True) needs limits with acceleration and jerk (a robot's: give limits= a Robot "
            "or a Limits, or a tree with a robot)"
        )
    return CommandStage(box, period)


def contact_checker(contact, robot, world, where: str, error=ParameterError) -> ContactChecker | None:
    """The run's mesh contact check for ``contact``: None (False or None), the ContactChecker given, or True's,
    one built from the run's ``robot`` and ``world``."""
    if contact is None or contact is False:
        return None
    if isinstance(contact, ContactChecker):
        return contact
    if contact is not True:
        raise error(f"{where}: contact must be a ContactChecker, True or None, got {contact!r}")
    if robot is None or world is None:
        missing = "robot" if robot is None else "world"
        raise error(
            f"{where}(contact=True) builds the check from the tree's robot and world, but there is no "
            f"{missing} (build the tree with a world, e.g. presets.reach(robot, target, world=...), or pass a "
            "ContactChecker)"
        )
    return ContactChecker(robot, world)


def moving_worlds(controller: Controller, checker, *extra) -> list:
    """The distinct Worlds a run moves with time: ``extra`` ones (a simulator's), the controller's
    (``worlds()``), the contact checker's."""
    from .world import World

    found = [*extra, *controller.worlds()]
    if checker is not None:
        found.append(checker.world)
    out = []
    for world in found:
        if isinstance(world, World) and not any(world is w for w in out):
            out.append(world)
    return out


class Reached:
    """The stop rule "the goal is reached": a controller's ``errors(q)`` (position error m, angle error rad or
    None) within ``position`` m and ``angle`` rad (1 cm and 0.1 rad, the benchmark's tolerances), and the
    joint speed ‖q̇‖ below ``speed`` rad/s (None: any speed). ``rollout(..., stop="reached")`` uses the
    defaults; pass ``stop=Reached(tree, ...)`` for others. Returns "reached" (the rollout's ``stopped``) or
    None."""

    def __init__(self, tree, position: float = 0.01, angle: float = 0.1, speed: float | None = None):
        if controller_of(tree, "Reached").target is None:
            raise ParameterError(
                f"rollout: stop='reached' needs a tree with a goal (a target, as presets.reach trees have); "
                f"{type(tree).__name__} has none"
            )
        self.tree = tree
        self.position = positive(position, "Reached.position")
        self.angle = positive(angle, "Reached.angle")
        self.speed = None if speed is None else positive(speed, "Reached.speed")

    def within(self, q) -> bool:
        """Whether q is within the goal's tolerances (the speed aside)."""
        error, angle = self.tree.errors(q)
        return error <= self.position and (angle is None or angle <= self.angle)

    def __call__(self, t, q, qd, result=None):
        if self.speed is not None and float(np.linalg.norm(qd)) > self.speed:
            return None
        return "reached" if self.within(q) else None


def stop_and_goal(controller: Controller, stop, where: str):
    """(the stop rule, the :class:`Reached` rule that times ``reached_at`` or None) for a run's ``stop``: a
    function, None, or "reached"; ``where`` names the caller in errors. The goal is timed for any controller
    with a ``target``."""
    if isinstance(stop, str):
        if stop != "reached":
            raise ParameterError(f"{where}: stop must be a function or 'reached', got {stop!r}")
        stop = Reached(controller)
    if isinstance(stop, Reached):
        return stop, stop
    return stop, Reached(controller) if controller.target is not None else None


class RowJudge:
    """What a run's loop decides at each recorded row: the mesh contact check (``clearances`` per row,
    ``first`` contact, ``start_hit``) and whether the run ends there (:meth:`end`: "contact" with
    ``stop_on_contact``, else the stop rule's word)."""

    def __init__(self, checker, stop, stop_on_contact: bool):
        self.checker, self.stop, self.stop_on_contact = checker, stop, stop_on_contact
        self.clearances: list[float] = []
        self.first: Contact | None = None
        self.start_hit: bool | None = None

    def contact(self, k: int, t: float, q) -> bool:
        """Check row k (time t, configuration q) on the meshes; whether it is in contact (False unchecked)."""
        if self.checker is None:
            return False
        report = self.checker.check(q)
        self.clearances.append(report.clearance)
        if k == 0:
            self.start_hit = report.in_contact
        if report.in_contact and self.first is None:
            self.first = Contact(t, report.link, report.obstacle, report.depth)
        return report.in_contact

    def end(self, touched: bool, t: float, q, qd, result) -> str | None:
        """Why the run ends at this row, or None to go on."""
        if self.stop_on_contact and touched:
            return "contact"
        if self.stop is not None:
            why = self.stop(t, q, qd, result)
            if why:
                return why if isinstance(why, str) else "stop rule"
        return None
