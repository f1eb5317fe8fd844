"""``rmptree bench reach``: run a suite with the methods, print the table, write the JSON, the Markdown with
its plots and the recordings (``--help`` lists the options). With ``--sim mujoco`` each tree runs in MuJoCo
(:func:`rmptree.sim.simulate`) and the files are named ``<suite>-mujoco.*``, beside the kinematic ones."""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
import time
from pathlib import Path

from .errors import BackendError, BenchmarkError
from .methods import DEFAULT_METHODS, METHODS, get_method
from .suites import SUITES


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rmptree bench reach",
        description="Reaching among obstacles: every method on the same seeded scenarios; success, collisions "
        "(on the collision meshes), time to goal, clearance, path length, final error.",
    )
    p.add_argument("--suite", default="reach-3", help=f"the scenarios: {', '.join(SUITES)} (default reach-3)")
    p.add_argument("--scenarios", type=int, default=200, help="how many scenarios (default 200)")
    p.add_argument("--seed", type=int, default=0, help="the first scenario's seed (default 0)")
    _common(p, default_methods=",".join(DEFAULT_METHODS))
    p.add_argument("--list", action="store_true", help="list the suites and methods and exit")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.list:
        print("suites:")
        for s in SUITES.values():
            print(f"  {s.name:<14} {s.description}")
        print("  mbm            MotionBenchMaker's Panda problems (rmptree bench mbm --help)")
        print("methods:")
        for m in METHODS.values():
            print(f"  {m.name:<24} {m.description}")
        return 0
    return _run("rmptree bench reach", args.suite, args.scenarios, args, argv)


def mbm_parser() -> argparse.ArgumentParser:
    from .mbm import DEFAULT_FOLDER, FAMILIES

    p = argparse.ArgumentParser(
        prog="rmptree bench mbm",
        description="MotionBenchMaker's Panda problems (7 scene families x 100): full-pose goals (1 cm, 0.1 rad) "
        "from each problem's start; success, collisions, executable motion, per family.",
    )
    p.add_argument(
        "--problems",
        type=Path,
        default=DEFAULT_FOLDER,
        help=f"the problems' folder (default {DEFAULT_FOLDER})",
    )
    p.add_argument(
        "--fetch",
        action="store_true",
        help="download the problems into --problems first (VAMP's sdist, ~65 MB)",
    )
    p.add_argument("--scenes", help=f"comma-separated families (default all: {','.join(FAMILIES)})")
    p.add_argument("--per-scene", type=int, help="the first N problems of each family (default all 100)")
    p.add_argument("--keep-target", action="store_true", help="keep the object the goal grasps in the scene")
    p.add_argument(
        "--goal",
        choices=("pose", "configuration"),
        default="pose",
        help="what the methods are given: the goal pose alone (default: the guided trees find their goal "
        "configuration by IK), or also the problem's goal configuration",
    )
    p.add_argument(
        "--ik",
        action="store_true",
        help="time the IK alone (the guided trees' goal configuration from the goal pose) and exit",
    )
    _common(p, default_methods="rmpflow,lula")
    return p


def mbm_main(argv: list[str] | None = None) -> int:
    from . import mbm
    from .mbm_suite import scenarios

    args = mbm_parser().parse_args(argv)
    try:
        if args.fetch:
            mbm.fetch(args.problems)
        items = scenarios(args.problems, args.scenes, args.per_scene, keep_target=args.keep_target)
        if args.goal == "pose":  # the goal pose alone, as a user whose grasp comes from perception has it
            items = [dataclasses.replace(sc, goal_configuration=None) for sc in items]
    except BenchmarkError as exc:
        print(f"rmptree bench mbm: {exc}", file=sys.stderr)
        return 2
    if args.ik:
        from . import ik
        from .suites import robot

        print(ik.table(ik.survey(items, robot("panda"))))
        return 0
    invalid = [sc for sc in items if sc.invalid]
    removed = sum(bool(sc.removed) for sc in items)
    print(
        f"rmptree bench mbm: {len(items)} problems, {len(invalid)} invalid (left out of the rates), "
        f"{removed} with the grasped object removed"
        + (" (kept: --keep-target)" if args.keep_target else "")
        + f"; the methods are given the goal {args.goal}"
    )
    return _run("rmptree bench mbm", "mbm", items, args, argv)


def _common(p: argparse.ArgumentParser, default_methods: str) -> None:
    p.add_argument(
        "--methods",
        default=None,
        help=f"comma-separated methods (default {default_methods}; with --sim mujoco its second-order ones)",
    )
    p.set_defaults(default_methods=default_methods)
    p.add_argument(
        "--workers", type=int, default=1, help="processes (default 1; at most the machine's cores)"
    )
    p.add_argument("--backend", default="processes", choices=("processes", "ray"), help="where runs execute")
    p.add_argument("--address", help="the Ray cluster (ray.init address; default: start a local instance)")
    p.add_argument("--out", type=Path, help="the output folder (default logs/bench)")
    p.add_argument("--no-recordings", action="store_true", help="skip the Rerun recordings")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument(
        "--no-limits",
        action="store_true",
        help="run trees without the joint limits (no limit-aware resolve, no command stage), to compare",
    )
    p.add_argument(
        "--sim",
        default="none",
        choices=("none", "mujoco"),
        help="mujoco: run each tree in MuJoCo (computed torque at the control rate, MuJoCo's contacts, torques "
        "against the effort limits; pip install 'rmptree[sim]'); first-order methods cannot run there "
        "(default none: the kinematic rollout)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _run(prog: str, suite: str, scenarios, args, argv) -> int:
    """Run, print the table, write the JSON, the Markdown and the recordings; the exit status."""
    from . import report
    from .runner import run

    if args.out is None:
        from ...record import default_log_dir

        out = default_log_dir() / "bench"
    else:
        out = args.out
    sim = None if args.sim == "none" else args.sim
    stem = suite if sim is None else f"{suite}-{sim}"
    json_path = out / f"{stem}.json"
    command = prog + " " + shlex.join(argv if argv is not None else sys.argv[1:])
    methods = args.methods
    if methods is None:
        methods = args.default_methods
        if sim is not None:  # the defaults' first-order methods cannot run in a simulator: left out, said so
            names = [m.strip() for m in methods.split(",") if m.strip()]
            skipped = [n for n in names if get_method(n).order == 1]
            methods = ",".join(n for n in names if n not in skipped)
            if skipped:
                print(
                    f"{prog}: --sim {sim} runs second-order methods only (MuJoCo's torques come from a tree's "
                    f"q̈); skipping {', '.join(skipped)}",
                    file=sys.stderr,
                )
    start = time.perf_counter()
    try:
        records = run(
            suite,
            scenarios,
            methods,
            workers=args.workers,
            backend=args.backend,
            address=args.address,
            first_seed=getattr(args, "seed", 0),
            json_path=json_path,
            progress=not args.quiet,
            limits=not args.no_limits,
            sim=sim,
        )
    except BenchmarkError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        if exc.partial is not None:
            print(f"{prog}: the runs finished so far are kept in {exc.partial}", file=sys.stderr)
        return 1 if isinstance(exc, BackendError) else 2
    except KeyboardInterrupt:
        kept = f"; the runs finished so far are kept in {json_path}" if json_path.is_file() else ""
        print(f"\n{prog}: interrupted{kept}", file=sys.stderr)
        return 130
    wall = time.perf_counter() - start
    methods = list(dict.fromkeys(r["method"] for r in records))
    count = len(scenarios) if isinstance(scenarios, list) else scenarios
    where = "" if sim is None else " in MuJoCo"
    print(f"{prog}: {suite}{where}, {count} scenarios, {len(records)} runs in {wall:.0f} s")
    print(report.table(records, methods))
    if any(r.get("family") for r in records):
        print(report.family_table(records, methods))
    lookup = None if not isinstance(scenarios, list) else {sc.seed: sc for sc in scenarios}.get
    cases = report.rerun_cases(
        suite,
        records,
        methods,
        out,
        record=not args.no_recordings,
        limits=not args.no_limits,
        lookup=lookup,
        pictures=not args.no_plots,
        sim=sim,
        stem=stem,
    )
    md = report.write_markdown(
        suite,
        records,
        methods,
        out,
        cases,
        command=command,
        json_path=json_path,
        wall_time=wall,
        plots=not args.no_plots,
        stem=stem,
    )
    print(f"wrote {json_path}, {md}" + ("" if args.no_recordings else f" and the recordings in {out}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
