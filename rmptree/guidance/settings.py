"""What the guided tree is told and what it did: :class:`GuidanceSettings` (``reach(..., plan=True,
plan_options={...})``, checked where they enter) and :class:`Guidance` (``tree.guidance``: every plan, replan
and event, the planning time, the progress along the path). The tree itself is
:class:`~rmptree.guidance.GuidedReachTree`."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .._validate import positive
from ..errors import ParameterError
from ..plan.ompl import PlanResult, check_planner, check_time_limit
from ..plan.path import ConfigurationPath


@dataclass(frozen=True)
class GuidanceSettings:
    """The guided tree's settings (``reach(..., plan=True, plan_options={...})`` sets any of them).

    - ``planner``: OMPL's planner by name (``rmptree.plan.planner_names()``); ``time_limit`` s per attempt
    - ``first_time_limit`` s: the first attempt's own limit (None: ``time_limit``), for less waiting where
      narrow passages are common: most paths at ``margin`` are found quickly, and one not found in a fraction
      of a second mostly runs through a narrow passage, which the margin-0 attempt finds sooner; it trades
      success for planning time (measured: docs/benchmarks.md, Guidance settings)
    - ``margin`` m: the clearance the planned states keep with the collision spheres; ``funnel`` m: how far
      (sphere travel) from the start and the goal the collision meshes decide instead of the spheres
      (:class:`~rmptree.plan.FunnelValidity`; a grasp inside a cage sits closer to its bars than the spheres)
    - ``tight_margin`` m: the margin of a second attempt when the first found no path (None: no such attempt);
      the spheres stand 10-15 mm out of the meshes, so a path at 0 still clears them. ``tight_planner``: that
      attempt's planner (None: ``planner``). LBKPIECE1, OMPL's lazy bi-directional KPIECE, checks a motion
      only once it joins a candidate path and spreads its trees over a projection's cells: it finds the
      narrow passages that made the first attempt fail (measured: docs/benchmarks.md, Guidance settings)
    - ``approach`` m: the pre-grasp retreat of the last attempt (0: no such attempt)
    - ``ik_seeds``: the IK's first seeds when no goal configuration is given (the current q, ``robot.q0``,
      random ones); ``ik_restarts``: how many random seeds it may draw after them (compiled, in batches of
      64, until one is accepted: :func:`~rmptree.plan.goal_configurations`)
    - ``replans``: at most this many replans per goal (the next trigger hands over to the reactive tree);
      ``corridor`` rad: the distance from the path that makes one; ``horizon`` rad: how much of the path ahead
      must stay free in a moving world, checked every ``check_every`` s; ``stall`` s: no progress for this
      long makes one
    - ``blend`` rad: the path's last stretch over which the pose target (and the posture) takes over;
      ``end_weight``: the share of the path leaf's weight left at the end
    - the path leaf's ``lookahead`` L rad, ``weight`` w, ``gain`` k [1/s²], ``damping`` d [1/s], ``threshold``
      θ rad (:class:`~rmptree.guidance.PathAttractor`); w None: the family's (``PATH_WEIGHTS``). The arm runs
      along the path at about k·θ/d = 2 rad/s (the velocity cap and limits permitting)
    - ``slow_within`` m, ``slowest``: the arm slows down where the path runs close to the obstacles. The path
      leaf's damping is d/v, v = φ + (1 − φ)·min(1, c/c_s), φ = ``slowest``, c_s = ``slow_within``, c the
      smallest sphere clearance of the path over the next two look-aheads (0: full speed everywhere): the
      speed along the path is about v·k·θ/d, and the pull's saturation k·θ stays (a lower gain would let the
      avoidance push the hand off the path): at full speed an arm on a path that turns 1 cm from a board cuts
      the turn; slowed, it follows it
    - defaults: up to three attempts of 1.4 s (at ``margin``, at ``tight_margin``, to the pre-grasp); the
      margin-0 attempt second, before the pre-grasp, which plans faster and reaches more often than the other
      order (docs/benchmarks.md)
    - ``seed``: OMPL's random seed, set before each plan to ``seed`` + the plans made so far (a run's plans are
      reproducible, and a replan from where a path left the arm is not that path again)
    """

    planner: str = "RRTConnect"
    time_limit: float = 1.4
    first_time_limit: float | None = None
    margin: float = 0.01
    funnel: float = 0.3
    tight_margin: float | None = 0.0
    tight_planner: str | None = "LBKPIECE1"
    approach: float = 0.12
    ik_seeds: int = 8
    ik_restarts: int = 1024
    replans: int = 3
    corridor: float = 0.5
    horizon: float = 1.0
    check_every: float = 0.1
    stall: float = 2.0
    blend: float = 0.3
    end_weight: float = 0.1
    lookahead: float = 0.3
    weight: float | None = None
    gain: float = 50.0
    damping: float = 5.0
    threshold: float = 0.2
    slow_within: float = 0.04
    slowest: float = 0.4
    seed: int | None = 0

    @classmethod
    def of(cls, options) -> GuidanceSettings:
        """The settings with ``options`` ({name: value}, or None) over the defaults, checked."""
        options = {} if options is None else dict(options)
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(options) - set(names))
        if unknown:
            raise ParameterError(
                f"reach(plan_options=...): unknown option(s) {unknown}; the options are {names}"
            )
        settings = cls(**options)
        check_time_limit(settings.time_limit)
        if settings.first_time_limit is not None:
            check_time_limit(settings.first_time_limit, "reach plan_options first_time_limit")
        check_planner(settings.planner)  # OmplMissingError here when OMPL is not installed
        if settings.tight_planner is not None:
            check_planner(settings.tight_planner)
        for name in (
            "margin",
            "funnel",
            "approach",
            "corridor",
            "horizon",
            "check_every",
            "stall",
            "blend",
            "lookahead",
            "slow_within",
        ):
            positive(getattr(settings, name), f"reach plan_options {name}", allow_zero=True)
        if settings.weight is not None:
            positive(settings.weight, "reach plan_options weight")
        if settings.tight_margin is not None:
            positive(settings.tight_margin, "reach plan_options tight_margin", allow_zero=True)
        if not 0.0 <= settings.end_weight <= 1.0:
            raise ParameterError(
                f"reach plan_options end_weight must lie in [0, 1], got {settings.end_weight!r}"
            )
        if not 0.0 < settings.slowest <= 1.0:  # 0 would stop the arm where the path touches
            raise ParameterError(f"reach plan_options slowest must lie in (0, 1], got {settings.slowest!r}")
        for name in ("ik_seeds", "ik_restarts", "replans"):
            value = getattr(settings, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise ParameterError(f"reach plan_options {name} must be an integer >= 0, got {value!r}")
        return settings


@dataclass
class Guidance:
    """What the guided tree planned and did (``tree.guidance``).

    - ``status``: "waiting" (no plan yet), "following" (a path is followed), "reactive" (planning failed: the
      reactive tree alone); ``reason``: why it is reactive (the error or the planner's status), else None
    - ``goal_configuration`` (dof,) rad: the configuration planned to, and ``goal_source`` ("given", "ik")
    - ``plans``: every :class:`~rmptree.plan.PlanResult`, the first plan and the replans, in order;
      ``replans``: replans for the current goal; ``events``: (time s or None, text) in order
    - ``planning_time`` s: the wall time of IK and planning together; ``ik_time`` s of it the IK's
    - ``progress`` rad: s on the current path; ``remaining`` rad: S − s; ``travelled`` rad: the progress summed
      over every path followed (it only grows: a run's measure of getting on)
    - ``gate``: the gate g ∈ [0, 1] of the pose target and posture leaves (1: in full, as in the reactive tree)
    """

    status: str = "waiting"
    reason: str | None = None
    goal_configuration: np.ndarray | None = None
    goal_source: str | None = None
    plans: list[PlanResult] = field(default_factory=list)
    replans: int = 0
    events: list[tuple[float | None, str]] = field(default_factory=list)
    planning_time: float = 0.0
    ik_time: float = 0.0
    progress: float = 0.0
    remaining: float = 0.0
    travelled: float = 0.0
    gate: float = 1.0

    @property
    def path(self) -> ConfigurationPath | None:
        """The path being followed (the last successful plan's), or None."""
        for result in reversed(self.plans):
            if result.success:
                return result.path
        return None

    def summary(self) -> str:
        """One line: the status, the plans and their time."""
        why = f" ({self.reason})" if self.reason else ""
        return (
            f"{self.status}{why}: {len(self.plans)} plan(s), {self.replans} replan(s), "
            f"{self.planning_time:.3f} s planning, progress {self.progress:.2f} of "
            f"{self.progress + self.remaining:.2f} rad"
        )
