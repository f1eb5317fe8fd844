"""A sequence of targets for a reach tree: each is held once reached, then the next is set."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import positive
from .errors import ParameterError
from .running import controller_of
from .tree import Tree


@dataclass(frozen=True)
class TargetResult:
    """How one target of a :class:`TargetSequence` went: ``time`` (s from when it was set to when it was
    first reached, None if never), the errors when it was left (m, rad or None), and the closest the robot
    came to an obstacle meanwhile (m, from the tree's ``obstacles`` node; None without one)."""

    name: str
    time: float | None
    position_error: float
    axis_error: float | None
    clearance: float | None = None


class TargetSequence:
    """Steps a controller with a goal (a :class:`~rmptree.presets.ReachTree`: ``target``, ``errors(q)`` and
    ``set_target``) through ``targets``, a list of (name, position) or
    (name, position, orientation) (position (3,) m, orientation as ``ReachTree.set_target`` takes it).

    Call ``update(t, result)`` at every rollout step (``rollout(..., on_step=..., stop=seq.stop)``): a target
    counts as reached within ``tolerance`` = (m, rad); once held for ``hold`` s, or after ``timeout`` s, the
    next is set. ``done`` turns True after the last; ``results`` holds one :class:`TargetResult` per target
    left, ``index`` the current one.
    """

    def __init__(self, tree, targets, tolerance=(0.01, 0.05), hold: float = 0.5, timeout: float = 6.0):
        if not targets:
            raise ParameterError("TargetSequence: give at least one target")
        self.tree = controller_of(tree, "TargetSequence")
        if self.tree.target is None:
            raise ParameterError(
                f"TargetSequence: the tree must have a goal to move (a target, as presets.reach trees have); "
                f"{type(tree).__name__} has none"
            )
        self.targets = [self._entry(i, t) for i, t in enumerate(targets)]
        self.tolerance = (positive(tolerance[0], "tolerance (m)"), positive(tolerance[1], "tolerance (rad)"))
        self.hold = positive(hold, "TargetSequence.hold", allow_zero=True)
        self.timeout = positive(timeout, "TargetSequence.timeout")
        self.index, self.started, self.reached_at = 0, 0.0, None
        self.results: list[TargetResult] = []
        self.errors: tuple[float, float | None] = (np.inf, None)
        self.done = False
        self._closest = np.inf
        self._set(0)

    @staticmethod
    def _entry(i: int, target) -> tuple:
        if (
            not isinstance(target, (tuple, list))
            or len(target) not in (2, 3)
            or not isinstance(target[0], str)
        ):
            raise ParameterError(
                f"TargetSequence: target {i} must be (name, position) or (name, position, orientation)"
            )
        return (target[0], target[1], target[2] if len(target) == 3 else None)

    @property
    def name(self) -> str:
        """The current target's name."""
        return self.targets[min(self.index, len(self.targets) - 1)][0]

    def _set(self, i: int) -> None:
        _, position, orientation = self.targets[i]
        self.tree.set_target(position, orientation)

    def _reached(self) -> bool:
        pos, ang = self.errors
        return pos < self.tolerance[0] and (ang is None or ang < self.tolerance[1])

    def update(self, t: float, result) -> None:
        """Measure the errors at this step (from ``result.q``) and move on when due."""
        if self.done:
            return
        self.errors = self.tree.errors(result.q)
        closest = _closest(self.tree, result)
        if closest is not None:
            self._closest = min(self._closest, closest)
        if self.reached_at is None and self._reached():
            self.reached_at = t
        held = self.reached_at is not None and t - self.reached_at >= self.hold
        if not (held or t - self.started >= self.timeout):
            return
        pos, ang = self.errors
        self.results.append(
            TargetResult(
                self.name,
                None if self.reached_at is None else self.reached_at - self.started,
                pos,
                ang,
                None if not np.isfinite(self._closest) else float(self._closest),
            )
        )
        self.index += 1
        self._closest = np.inf
        if self.index == len(self.targets):
            self.done = True
            return
        self.started, self.reached_at = t, None
        self._set(self.index)

    def run(self, q0=None, qd0=None, *, dt: float, steps: int, on_step=None, **rollout_args):
        """``rollout`` the tree from q0 (default the robot's q0) through the targets: ``update`` at every step,
        then ``on_step`` (e.g. a recorder's logger); stops after the last target or ``steps`` steps. Other
        keyword arguments go to :func:`~rmptree.rollout` (``contact=``, ``substeps=``, ...)."""
        from .rollout import rollout

        def step(k, t, q, qd, result):
            self.update(t, result)
            if on_step is not None:
                on_step(k, t, q, qd, result)

        robot = self.tree.find_robot()
        if q0 is None and robot is None:
            raise ParameterError(
                "TargetSequence.run: give q0 (the tree names no robot whose q0 to start from)"
            )
        q0 = robot.q0 if q0 is None else q0
        return rollout(self.tree, q0, qd0, dt=dt, steps=steps, on_step=step, stop=self.stop, **rollout_args)

    def stop(self, t, q, qd, result):
        """A ``rollout`` stop rule: "done" after the last target."""
        return "done" if self.done else None

    def summary(self, traj, title: str) -> str:
        """The run in a few lines: ``title``, its steps and why it stopped, :meth:`report`, and the mesh
        contact check's line when the rollout had one."""
        lines = [f"{title}: {len(traj) - 1} steps, {traj.t[-1]:.2f} s simulated, stopped: {traj.stopped}"]
        lines += self.report()
        if traj.min_clearance is not None:
            lines.append(traj.contact_summary())
        return "\n".join(lines)

    def report(self) -> list[str]:
        """One line per target left: reached or not, in how long, the final errors and clearance."""
        lines = []
        for r in self.results:
            when = "not reached" if r.time is None else f"reached in {r.time:.2f} s"
            line = f"  {r.name:<24} {when:<18} final error {100 * r.position_error:.2f} cm"
            if r.axis_error is not None:
                line += f", {r.axis_error:.3f} rad"
            if r.clearance is not None:
                line += f"; closest sphere {100 * r.clearance:.1f} cm from an obstacle"
            lines.append(line)
        return lines


def _closest(tree, result) -> float | None:
    """The smallest sphere-to-obstacle distance at this step, from the tree's node named "obstacles" (no extra
    kinematics), or None without one."""
    nodes = tree.nodes() if isinstance(tree, Tree) else ()
    node = next((n for n in nodes if n.name == "obstacles"), None)
    if node is None:
        return None
    d = result.states().get(node.path, (None,))[0]
    return float(d.min()) if d is not None and d.size else None
