"""Computed torque: a tree's joint acceleration q̈ turned into the joint torques that give it, by inverse
dynamics, with a small PD on the tracking error of a reference integrated from the commanded q̈.

Each control cycle of period T, at the measured (q, q̇) and the tree's q̈:

    q̈_cmd = q̈ + K_p (q_ref − q) + K_d (q̇_ref − q̇)                       [rad/s²]
    τ     = M(q) q̈_cmd + C(q, q̇) q̇ + g(q) + D q̇                          [N·m]
    τ     ← clip(τ, −τ_max, τ_max)                                       (the URDF's effort limits)

then the reference moves on by the tree's q̈ exactly as the physics will if it is followed, over s physics
steps of semi-implicit Euler with constant q̈: q̇_ref ← q̇_ref + T q̈, q_ref ← q_ref + T q̇_ref⁻ + T² q̈ (s + 1)/(2s)
(q̇_ref⁻ the velocity before the update). The reference starts at the measured state and is reset to it when
it drifts more than ``reset`` [rad or m] from it on some joint (a contact held the arm, a torque saturated).

With a command stage (``simulate(..., execute=True)``, :mod:`rmptree.command_stage`) the reference is the stage's
instead: each cycle the stage turns the tree's q̈ into a jerk-limited command, its acceleration ramping from a
to a' over the cycle; the feedforward is their mean (a + a')/2 (the velocity change the stage commands) and
the PD acts on the stage's state at the start of the cycle (:meth:`ComputedTorque.track`).

M(q)q̈ + C(q, q̇)q̇ + g(q) is the robot's own model's (pinocchio's recursive Newton-Euler, ``pin.rnea`` on
``robot.model``: the controller knows the URDF, not the simulator), or MuJoCo's (``dynamics="mujoco"``:
``mj_inverse``, which also counts constraint forces); D q̇ compensates the joints' viscous damping
(MuJoCo's ``dof_damping``, from the URDF). Coulomb friction (``frictionloss``) is not compensated: the PD
takes it up.

**Gains.** They act on accelerations, so through M(q) they are the same for every robot and joint:
K_p = 100 /s² and K_d = 20 /s by default, a critically damped error (ζ = K_d / (2√K_p) = 1) at a natural
frequency ω = √K_p = 10 rad/s, a settling time of ~0.5 s. When the simulator's model is the controller's (as
:class:`~rmptree.sim.SimModel` builds it from the same URDF), the realised q̈ is q̈_cmd to the physics step's
discretisation and the PD term stays near zero; it corrects what the model does not know (friction, torque
clipping, contacts) without competing with the tree, whose own feedback acts at the measured state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import SimError

KP = 100.0  # 1/s²: the PD's stiffness on the reference's position error
KD = 20.0  # 1/s: its damping on the velocity error (2√KP: critically damped)
RESET = 0.05  # rad or m: a reference farther than this from the measured state on some joint is reset to it
DYNAMICS = ("pinocchio", "mujoco")


@dataclass(frozen=True)
class Command:
    """One control cycle's output: ``torque`` (dof,) [N·m or N] applied (clipped), ``demand`` (dof,) before
    the clip, ``qdd`` (dof,) [rad/s²] the acceleration the torque was computed for (the tree's plus the PD's),
    ``clipped`` whether some joint's demand exceeded its effort limit, ``reset`` whether the reference was
    reset to the measured state this cycle."""

    torque: np.ndarray
    demand: np.ndarray
    qdd: np.ndarray
    clipped: bool
    reset: bool


def _gain(value, name: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value < 0
    ):
        raise SimError(f"rmptree.sim: {name} must be a finite number >= 0, got {value!r}")
    return float(value)


class ComputedTorque:
    """The computed-torque controller of the module docstring, for the robot of ``sim`` (a
    :class:`~rmptree.sim.SimModel`). ``kp`` [1/s²], ``kd`` [1/s], ``reset`` [rad or m], ``dynamics``
    "pinocchio" or "mujoco"; ``substeps`` the physics steps per control cycle (for the reference's update)."""

    def __init__(
        self, sim, *, kp: float = KP, kd: float = KD, reset: float = RESET, dynamics: str = "pinocchio"
    ):
        if dynamics not in DYNAMICS:
            raise SimError(f"rmptree.sim: dynamics must be one of {DYNAMICS}, got {dynamics!r}")
        self.kp, self.kd = _gain(kp, "kp"), _gain(kd, "kd")
        self.reset_threshold = _gain(reset, "reset")
        if self.reset_threshold == 0.0:
            raise SimError("rmptree.sim: reset must be > 0 (the reference would be reset every cycle)")
        self.sim, self.dynamics = sim, dynamics
        self.robot = sim.robot
        self.effort, self.damping = np.asarray(sim.effort, float), np.asarray(sim.damping, float)
        self._pin_data = self.robot.model.createData()  # its own: robot.data serves the tree's kinematics
        self.q_ref = self.qd_ref = None
        self.resets = 0

    def reset(self, q, qd) -> None:
        """Start the reference at the measured state."""
        self.q_ref, self.qd_ref = np.array(q, dtype=float), np.array(qd, dtype=float)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """τ = M(q)q̈ + C(q, q̇)q̇ + g(q) + Dq̇ [N·m or N] by the chosen model (the simulator must be at (q, q̇)
        for "mujoco")."""
        if self.dynamics == "mujoco":
            return self.sim.inverse_dynamics(qdd)  # its −qfrc_passive already holds +Dq̇
        from .._pinocchio import pinocchio

        tau = pinocchio().rnea(self.robot.model, self._pin_data, q, qd, qdd)
        return np.asarray(tau, dtype=float) + self.damping * qd

    def track(self, q, qd, qdd, q_ref, qd_ref, reset: bool = False) -> Command:
        """The torque for one cycle at the measured (q, q̇) that gives ``qdd`` (the feedforward acceleration)
        plus the PD on (``q_ref`` − q, ``qd_ref`` − q̇), a reference kept outside (the command stage's state,
        ``simulate(..., execute=True)``); ``reset`` is passed on to the :class:`Command`."""
        qdd_cmd = qdd + self.kp * (q_ref - q) + self.kd * (qd_ref - qd)
        demand = self.inverse_dynamics(q, qd, qdd_cmd)
        torque = np.clip(demand, -self.effort, self.effort)
        clipped = bool((np.abs(demand) > self.effort).any())
        return Command(torque, demand, qdd_cmd, clipped, reset)

    def command(self, q, qd, qdd, period: float, substeps: int = 1) -> Command:
        """The torque for one cycle of ``period`` s at the measured (q, q̇) and the tree's ``qdd``, with the
        controller's own reference; moves the reference on (see the module docstring)."""
        if self.q_ref is None:
            self.reset(q, qd)
        reset = bool(np.max(np.abs(self.q_ref - q), initial=0.0) > self.reset_threshold)
        if reset:
            self.reset(q, qd)
            self.resets += 1
        command = self.track(q, qd, qdd, self.q_ref, self.qd_ref, reset)
        s = max(1, int(substeps))
        self.q_ref = self.q_ref + period * self.qd_ref + period * period * qdd * (s + 1) / (2 * s)
        self.qd_ref = self.qd_ref + period * qdd
        return command

    def __repr__(self) -> str:
        return f"ComputedTorque(kp={self.kp:g} /s², kd={self.kd:g} /s, reset={self.reset_threshold:g}, {self.dynamics})"
