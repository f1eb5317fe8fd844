"""The command stage: each control cycle, the tree's acceleration becomes a command a real arm accepts.

A Franka Panda takes position and velocity commands at 1 kHz and stops with a reflex error when one exceeds
its joint velocity, acceleration or jerk limits; so does a UR arm at its rate. The limit-aware resolve
(:mod:`rmptree.feasible`) keeps velocity and acceleration; jerk needs the command's history. Per joint, with
the control period h and limits V, A, J, from the current (q, q̇, a) and the tree's q̈:

    a' = q̈ clipped to [a − Jh, a + Jh] ∩ [−A, A] ∩ [velocity-safe]       (jerk, acceleration, velocity)
    q̇' = q̇ + h(a + a')/2,   q' = q + h q̇ + h²(2a + a')/6                (the exact cubic of that jerk)

where velocity-safe means that after the cycle the joint can still bring its acceleration to zero at full
jerk without passing its velocity limit, nor inside the next cycle at a softer jerk: q̇' + a'²/2J + a'h/2 ≤ V
for a' ≥ 0 (a softer jerk crossing zero within a cycle adds at most ah/2), and the mirror image. Each cycle
is then a cubic of constant jerk ≤ J, its acceleration within ±A, its velocity within ±V, so the commanded
positions' finite differences at any period ≥ h respect all three limits; a steady q̈ is followed exactly, a
jump in q̈ is ramped at full jerk (≤ 2A/J, 4 ms on the Panda). The tree sees the executed state at the next cycle and
stays reactive.

Why not Ruckig: Ruckig (the standard online trajectory generator) plans time-optimal motions to a target
state. Fed a stream of accelerations through its velocity interface (target velocity ahead, target
acceleration 0) it follows them with jerk at ±J every half cycle (a 1 kHz sawtooth, within the limits but
at them all the time) and with a steady-state acceleration 0.5-1.3x the one asked for; through its position
interface (the next cycle's state as the target) it tracks exactly while it can but oscillates near the
acceleration limit and refuses targets it cannot reach. The stream needs a per-cycle jerk clip with a
velocity-safe bound, which is what this stage is: one clip and one cubic per joint.

The loop on a real arm (read state, resolve, command, send)::

    stage = CommandStage(robot.limits, 1 / robot.control_rate)
    stage.reset(q, qd)
    while running:                                   # at robot.control_rate
        q, qd = read_joint_state()                   # (or keep the commanded state, as a position loop does)
        res = tree.resolve(q, qd, dt=stage.period)   # the limit-aware resolve (presets.reach's default)
        command = stage.step(res.qdd)                # within velocity, acceleration and jerk limits
        send(command.q, command.qd)                  # position and velocity targets for the next cycle
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .errors import LimitError
from .limits import Limits


class Command(NamedTuple):
    """One cycle's command: position ``q``, velocity ``qd`` and acceleration ``qdd`` (n,) at the end of the
    cycle."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


class CommandStage:
    """Jerk-limited commands from a tree's accelerations, at a control period of ``period`` s.

    ``limits`` must give acceleration and jerk (a catalogue robot's ``robot.limits`` does). :meth:`reset` sets
    the current state (the arm's, at rest by default); each :meth:`step` takes the tree's q̈ and returns the
    next :class:`Command`, which becomes the current state (see the module docstring for the formulas).
    """

    def __init__(self, limits: Limits, period: float):
        if not isinstance(limits, Limits):
            raise LimitError(f"CommandStage needs an rmptree Limits (robot.limits), got {limits!r}")
        if limits.acceleration is None or limits.jerk is None:
            missing = "acceleration" if limits.acceleration is None else "jerk"
            raise LimitError(
                f"CommandStage needs {missing} limits: give them to Robot.from_urdf(..., acceleration_limit=..., "
                "jerk_limit=...) or Limits(...)"
            )
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise LimitError(
                f"CommandStage: the control period must be a positive number of seconds, got {period!r}"
            )
        self.limits, self.period = limits, float(period)
        n = limits.dof
        self.reset(np.zeros(n), np.zeros(n))

    def reset(self, q, qd, qdd=None) -> None:
        """Set the current state: position q, velocity q̇ and acceleration q̈ (zero by default)."""
        n = self.limits.dof
        self.q = np.array(q, dtype=float).reshape(n)
        self.qd = np.array(qd, dtype=float).reshape(n)
        self.qdd = np.zeros(n) if qdd is None else np.array(qdd, dtype=float).reshape(n)

    def step(self, qdd) -> Command:
        """The command after one period, following the tree's acceleration q̈ (n,) within the limits."""
        h, A, J, V = self.period, self.limits.acceleration, self.limits.jerk, self.limits.velocity
        q, v, a = self.q, self.qd, self.qdd
        hi = np.minimum(np.minimum(a + J * h, A), _velocity_safe(v, a, h, J, V))
        lo = np.maximum(np.maximum(a - J * h, -A), -_velocity_safe(-v, -a, h, J, V))
        # A velocity-safe bound out of the jerk's reach (a start past the invariant): jerk and acceleration
        # first (the hardware's), as close to safe as they allow.
        lo, hi = np.minimum(lo, np.minimum(a + J * h, A)), np.maximum(hi, np.maximum(a - J * h, -A))
        new_a = np.clip(np.asarray(qdd, dtype=float), np.minimum(lo, hi), hi)
        new_v = v + 0.5 * h * (a + new_a)
        new_q = q + h * v + (h * h / 6.0) * (2.0 * a + new_a)
        self.q, self.qd, self.qdd = new_q, new_v, new_a
        return Command(new_q, new_v, new_a)

    def __repr__(self) -> str:
        return f"CommandStage({self.limits.dof} joints, period={self.period:g} s)"


def _velocity_safe(v, a, h, J, V):
    """The largest a' with q̇' + a'²/2J + a'h/2 ≤ V after a cycle (q̇' = q̇ + h(a + a')/2) when a' ≥ 0: the root of
    a'²/2J + ha' + (q̇ + ha/2 − V) = 0; else 2(V − q̇)/h − a (the velocity alone); inf for V = inf."""
    room = V - v - 0.5 * h * a
    with np.errstate(invalid="ignore"):
        positive = np.sqrt(np.maximum((J * h) ** 2 + 2.0 * J * room, 0.0)) - J * h
    return np.where(room >= 0.0, positive, np.minimum(0.0, 2.0 * (V - v) / h - a))
