"""The result of a simulated run: a :class:`~rmptree.Trajectory` (what a rollout returns, so the recorder,
the exports and the benchmark read it unchanged) with the torques, the tracking of q̈ and MuJoCo's contacts."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..rollout import Trajectory
from .contacts import SimContact


@dataclass(frozen=True)
class SimTrajectory(Trajectory):
    """A simulated run: every field of :class:`~rmptree.Trajectory` (``q``, ``qd`` measured in MuJoCo,
    ``qdd`` the tree's q̈ at each row; ``executed_qdd`` (T, n) the realised q̈ over the control cycle after each
    row, (q̇ after − q̇ before)/T; ``position_limited``/``velocity_limited`` (T, n) the joints beyond their
    position or velocity limit at each row (MuJoCo's limit constraints act there; nothing clamps);
    ``guard_steps`` the control cycles that ended with a joint beyond a limit; ``cycles`` the positions at
    every control cycle), plus:

    - ``commanded_qdd`` (T, n) [rad/s²]: the acceleration the torque was computed for at each row (the tree's
      plus the PD's, :mod:`rmptree.sim.control`); ``qdd_error`` (T, n) realised − commanded;
      ``rms_qdd_error`` and ``max_qdd_error`` [rad/s²] over every joint and control cycle;
      ``reference_error`` (T, n) [rad] q_ref − q at each row; ``reference_resets`` how often it was reset.
    - ``torque`` (T, n) [N·m or N] applied in the cycle after each row, ``torque_ratio`` (T, n) the demanded
      |τ| / effort limit there (0 where the URDF gives none), ``max_torque_ratio`` its largest value over
      every control cycle (> 1: the demand was clipped), ``clipped_cycles`` the cycles with a clipped joint,
      ``effort`` (n,) the limits.
    - MuJoCo's contacts between robot and obstacles: ``sim_contacts`` (T,) how many at each row's state,
      ``sim_contact_steps`` the physics steps with at least one, ``sim_contact_total`` the contacts summed
      over physics steps, ``sim_contact_pairs`` each (robot geom, obstacle geom) pair that touched
      (:class:`~rmptree.sim.contacts.SimContact`), ``first_sim_contact`` the first of them or None.
    - ``period`` [s] the control period, ``substeps`` the physics steps per cycle, ``timestep`` [s] theirs.
    """

    commanded_qdd: np.ndarray | None = None
    qdd_error: np.ndarray | None = None
    rms_qdd_error: float = 0.0
    max_qdd_error: float = 0.0
    reference_error: np.ndarray | None = None
    reference_resets: int = 0
    torque: np.ndarray | None = None
    torque_ratio: np.ndarray | None = None
    max_torque_ratio: float = 0.0
    clipped_cycles: int = 0
    effort: np.ndarray | None = field(default=None, repr=False)
    sim_contacts: np.ndarray | None = None
    sim_contact_steps: int = 0
    sim_contact_total: int = 0
    sim_contact_pairs: tuple[SimContact, ...] = ()
    period: float = 0.0
    substeps: int = 1
    timestep: float = 0.0

    @property
    def first_sim_contact(self) -> SimContact | None:
        """The pair MuJoCo reported in contact first, or None."""
        return min(self.sim_contact_pairs, key=lambda c: c.time) if self.sim_contact_pairs else None

    def sim_summary(self) -> str:
        """Lines on the simulated run: MuJoCo's contacts, the torques against their limits, the tracking."""
        first = self.first_sim_contact
        contacts = (
            "no MuJoCo contact"
            if first is None
            else f"MuJoCo contacts in {self.sim_contact_steps} physics steps, first at {first.time:.3f} s: "
            f"{first.link} ({first.geom}) / {first.obstacle}, {1000 * first.depth:.1f} mm deep"
        )
        return "\n".join(
            [
                f"  {contacts}",
                f"  torque: max {100 * self.max_torque_ratio:.0f} % of the effort limits, clipped in "
                f"{self.clipped_cycles} cycles",
                f"  q̈ tracking (realised − commanded): rms {self.rms_qdd_error:.3g}, max "
                f"{self.max_qdd_error:.3g} rad/s²; reference resets {self.reference_resets}",
            ]
        )
