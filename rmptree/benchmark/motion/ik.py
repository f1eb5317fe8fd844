"""The IK alone over MotionBenchMaker's goal poses (``rmptree bench mbm --ik``): for each problem, the
collision-free goal configuration that ``presets.reach(..., plan=True)`` would plan to, from the goal pose
alone (:func:`rmptree.plan.goal_configurations` with the guided tree's seeds and restarts), timed in the
process's wall clock; success and time per family."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class IKRecord:
    """One problem's IK: ``problem`` ("family/NNNN"), ``found``, ``seconds`` (wall), ``reason`` when not."""

    problem: str
    found: bool
    seconds: float
    reason: str = ""


def survey(items, robot, restarts: int | None = None) -> list[IKRecord]:
    """The IK of every valid scenario of ``items`` (MotionBenchMaker scenarios, ``mbm_suite.scenarios``)."""
    import warnings

    from ... import presets
    from ...contact_check import ContactChecker
    from ...errors import UnreachableTargetWarning
    from ...guidance import GuidanceSettings
    from ...plan import NoIKSolutionError, goal_configurations, seeds_for

    settings = GuidanceSettings()
    restarts = settings.ik_restarts if restarts is None else restarts
    checker, out = None, []
    for sc in items:
        if sc.invalid:
            continue
        world = sc.world()
        if checker is None:
            checker = ContactChecker(robot, world)
        checker.world = world
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UnreachableTargetWarning)
            tree = presets.reach(robot, sc.goal_pose, world=world)
        seeds = seeds_for(robot, [np.asarray(sc.start)], count=settings.ik_seeds, rng=0)
        began = time.perf_counter()
        try:
            goal_configurations(tree, seeds, checker, restarts=restarts, rng=0)
            found, reason = True, ""
        except NoIKSolutionError as exc:
            found, reason = False, str(exc)
        out.append(IKRecord(sc.problem, found, time.perf_counter() - began, reason))
    return out


def table(records: list[IKRecord]) -> str:
    """Success % and the median and 95th percentile time (ms) per family and over all."""
    families: dict[str, list[IKRecord]] = {}
    for r in records:
        families.setdefault(r.problem.split("/")[0], []).append(r)
    rows = ["family              problems  found %  median ms  p95 ms"]
    for name, rs in [*families.items(), ("all", records)]:
        t = 1000.0 * np.array([r.seconds for r in rs])
        found = 100.0 * np.mean([r.found for r in rs])
        rows.append(
            f"{name:<18} {len(rs):>9} {found:>8.1f} {np.median(t):>10.1f} {np.percentile(t, 95):>7.1f}"
        )
    rows += [f"not found: {r.problem}: {r.reason}" for r in records if not r.found]
    return "\n".join(rows)
