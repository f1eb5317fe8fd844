"""The benchmark's reaching scenarios in MuJoCo: one seeded scenario, run by :func:`~rmptree.sim.simulate`
with the benchmark's rules, as one JSON-ready record.

A scenario (:class:`rmptree.benchmark.motion.suites.Scenario`, read by duck typing: ``goal``, ``world()``, ``dt``,
``steps``, ``tolerance``, ``hold``, ``start``, ``approach``) is run with ``presets.reach(robot, goal,
world=world)`` (or the tree ``method(robot, target, world)`` returns), through the jerk-limited command stage
as the benchmark runs trees (``simulate(..., execute=True)``), from the scenario's start, through its
approach point when it has one (the target until the end-effector is within 2 cm of it), until the goal is
reached within the tolerance and the scenario's ``hold`` has passed, then ``settle`` s more (to see the arm
stay there), or the horizon. The mesh check (:class:`~rmptree.ContactChecker`) and MuJoCo judge contact;
the run stops at the first contact by either.

Record: ``suite``, ``seed``, ``success`` (reached within the tolerance before the horizon, and no contact by
either judge), ``reached``, ``time_to_goal`` (s), ``final_error`` (m, at the last row), ``collision`` (the
mesh check), ``min_clearance`` (m, the meshes'), ``sim_collision`` (MuJoCo), ``sim_contact_steps``,
``first_sim_contact`` ({time, link, geom, obstacle, depth} or None), ``max_torque_ratio``, ``clipped_cycles``,
``rms_qdd_error`` and ``max_qdd_error`` (rad/s², realised − commanded), ``reference_resets``,
``max_velocity_ratio``, ``max_acceleration_ratio``, ``max_jerk_ratio`` (of the positions at every control
cycle), ``duration`` (s simulated), ``stopped``, ``wall_time`` (s).

From the command line (``--workers`` is 1: one process, the scenarios in turn)::

    python -m rmptree.sim.reach reach-3 --seeds 20          # seeds 0..19, a table and the totals
    python -m rmptree.sim.reach reach-3 --seeds 20 --json logs/sim/reach-3.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..running import controller_of
from .errors import SimError
from .loop import simulate

APPROACH_RADIUS = 0.02  # m: the approach point counts as passed within this distance (the benchmark's)
SETTLE = 0.5  # s: the run goes on this long after the goal is reached (and held), to see the arm stay


def _default_tree(robot, target, world):
    from ..presets import reach

    return reach(robot, target, world=world)


def reach_scenario(
    sc,
    robot=None,
    *,
    method: Callable | None = None,
    settle: float = SETTLE,
    on_step: Callable | None = None,
    **simulate_args,
) -> dict:
    """Run one scenario in MuJoCo and return its record (see the module docstring). ``robot``: default the
    catalogue's Panda (or ``sc.robot``); ``method(robot, target, world)`` returns the tree (default
    ``presets.reach``); other keyword arguments go to :func:`~rmptree.sim.simulate` (``kp``, ``rate``, ...)."""
    from .. import robots
    from ..contact_check import ContactChecker

    if getattr(sc, "orientation", None) is not None:
        raise SimError(f"rmptree.sim.reach: {sc!r} has a full-pose goal; only position goals are run here")
    start = time.perf_counter()
    bot = robot if robot is not None else robots.load(getattr(sc, "robot", "panda"))
    world = sc.world()
    goal = np.asarray(sc.goal, dtype=float)
    via = None if getattr(sc, "approach", None) is None else np.asarray(sc.approach, dtype=float)
    tree = controller_of(
        (method or _default_tree)(bot, goal if via is None else via, world), "rmptree.sim.reach"
    )
    checker = ContactChecker(bot, world)
    hold = float(getattr(sc, "hold", 0.0))
    state = {"via": via, "reached": None}

    frame = tree.frame or bot.ee_frame  # the frame the tree's goal is for

    def stop(t, q, qd, result):
        p = bot.frame_pose(frame, q)[:3, 3]
        if state["via"] is not None and np.linalg.norm(p - state["via"]) <= APPROACH_RADIUS:
            state["via"] = None
            tree.set_target(goal)
        if state["via"] is None and state["reached"] is None and np.linalg.norm(p - goal) <= sc.tolerance:
            state["reached"] = t
        if state["reached"] is not None and t >= max(hold, state["reached"] + settle) - 1e-9:
            return "goal"
        return None

    q0 = bot.q0 if getattr(sc, "start", None) is None else np.asarray(sc.start, dtype=float)
    simulate_args.setdefault("execute", True)  # through the command stage, as the benchmark runs trees
    traj = simulate(
        tree,
        q0,
        dt=sc.dt,
        steps=sc.steps,
        stop=stop,
        on_step=on_step,
        contact=checker,
        stop_on_contact=True,
        **simulate_args,
    )
    p_end = bot.frame_pose(frame, traj.q[-1])[:3, 3]
    collision = traj.first_contact is not None
    sim_collision = traj.sim_contact_steps > 0 or bool(traj.sim_contacts.max(initial=0))
    first = traj.first_sim_contact
    ratios = traj.ratios()
    reached = state["reached"] is not None
    return {
        "suite": getattr(sc, "suite", None),
        "seed": getattr(sc, "seed", None),
        "success": bool(reached and not collision and not sim_collision),
        "reached": reached,
        "time_to_goal": state["reached"],
        "final_error": float(np.linalg.norm(p_end - goal)),
        "collision": collision,
        "min_clearance": traj.min_clearance,
        "sim_collision": sim_collision,
        "sim_contact_steps": traj.sim_contact_steps,
        "first_sim_contact": None
        if first is None
        else {
            "time": first.time,
            "link": first.link,
            "geom": first.geom,
            "obstacle": first.obstacle,
            "depth": first.depth,
        },
        "max_torque_ratio": traj.max_torque_ratio,
        "clipped_cycles": traj.clipped_cycles,
        "rms_qdd_error": traj.rms_qdd_error,
        "max_qdd_error": traj.max_qdd_error,
        "reference_resets": traj.reference_resets,
        "max_velocity_ratio": ratios["velocity"],
        "max_acceleration_ratio": ratios["acceleration"],
        "max_jerk_ratio": ratios["jerk"],
        "duration": float(traj.t[-1]),
        "stopped": {"steps": "horizon"}.get(traj.stopped, traj.stopped),
        "wall_time": time.perf_counter() - start,
    }


def table(records: Sequence[dict]) -> str:
    """The records as a Markdown table, one row per scenario, then the totals."""
    lines = [
        "| seed | success | to goal s | final mm | mesh clearance mm | MuJoCo contacts | max τ/τmax | clipped |",
        "|--:|:-:|--:|--:|--:|--:|--:|--:|",
    ]
    for r in records:
        to_goal = "—" if r["time_to_goal"] is None else f"{r['time_to_goal']:.2f}"
        clearance = "—" if r["min_clearance"] is None else f"{1000 * r['min_clearance']:.1f}"
        lines.append(
            f"| {r['seed']} | {'yes' if r['success'] else 'NO'} | {to_goal} | {1000 * r['final_error']:.2f} | "
            f"{clearance} | {r['sim_contact_steps']} | {r['max_torque_ratio']:.2f} | {r['clipped_cycles']} |"
        )
    n = len(records)
    if n:
        ok = sum(r["success"] for r in records)
        times = [r["time_to_goal"] for r in records if r["time_to_goal"] is not None]
        lines.append("")
        lines.append(
            f"{ok}/{n} succeeded ({100 * ok / n:.1f} %); mesh contact in {sum(r['collision'] for r in records)}, "
            f"MuJoCo contact in {sum(r['sim_collision'] for r in records)}; "
            f"max torque ratio {max(r['max_torque_ratio'] for r in records):.2f}, "
            f"clipped cycles {sum(r['clipped_cycles'] for r in records)}; "
            f"median time to goal {np.median(times) if times else float('nan'):.2f} s; "
            f"worst mesh clearance {1000 * min(r['min_clearance'] for r in records):.1f} mm; "
            f"max velocity / acceleration / jerk ratio "
            + " / ".join(
                f"{max(r[k] for r in records):.3f}" if all(r[k] is not None for r in records) else "—"
                for k in ("max_velocity_ratio", "max_acceleration_ratio", "max_jerk_ratio")
            )
            + "; "
            f"q̈ tracking rms ≤ {max(r['rms_qdd_error'] for r in records):.2g} rad/s²; "
            f"wall {sum(r['wall_time'] for r in records):.0f} s"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rmptree.sim.reach SUITE --seeds N [--first S] [--json PATH]``."""
    from ..benchmark.motion.suites import scenario

    parser = argparse.ArgumentParser(prog="python -m rmptree.sim.reach", description=__doc__.splitlines()[0])
    parser.add_argument(
        "suite", help="a benchmark suite with position goals: reach-3, reach-10, moving, shelf"
    )
    parser.add_argument("--seeds", type=int, default=20, help="how many scenarios (default 20)")
    parser.add_argument("--first", type=int, default=0, help="the first seed (default 0)")
    parser.add_argument("--json", type=Path, default=None, help="write the records here")
    args = parser.parse_args(argv)
    records = []
    for seed in range(args.first, args.first + args.seeds):
        record = reach_scenario(scenario(args.suite, seed))
        records.append(record)
        print(
            f"seed {seed}: {'ok' if record['success'] else 'FAILED'} ({record['stopped']}, "
            f"{record['wall_time']:.1f} s wall)",
            file=sys.stderr,
            flush=True,
        )
    print(table(records))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"suite": args.suite, "records": records}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
