"""``rmptree bench reach``: run a suite with the methods, print the table, write the JSON, the Markdown with
its plots and the recordings (``--help`` lists the options)."""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from .errors import BackendError, BenchmarkError
from .methods import DEFAULT_METHODS, METHODS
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
    p.add_argument(
        "--methods",
        default=",".join(DEFAULT_METHODS),
        help=f"comma-separated methods (default all: {','.join(DEFAULT_METHODS)})",
    )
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
        help="run trees as before the joint limits (no limit-aware resolve, no command stage), to compare",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--list", action="store_true", help="list the suites and methods and exit")
    return p


def main(argv: list[str] | None = None) -> int:
    from . import report
    from .runner import run

    args = parser().parse_args(argv)
    if args.list:
        print("suites:")
        for s in SUITES.values():
            print(f"  {s.name:<14} {s.description}")
        print("methods:")
        for m in METHODS.values():
            print(f"  {m.name:<24} {m.description}")
        return 0
    if args.out is None:
        from ..record import default_log_dir

        out = default_log_dir() / "bench"
    else:
        out = args.out
    json_path = out / f"{args.suite}.json"
    command = "rmptree bench reach " + shlex.join(argv if argv is not None else sys.argv[1:])
    start = time.perf_counter()
    try:
        records = run(
            args.suite,
            args.scenarios,
            args.methods,
            workers=args.workers,
            backend=args.backend,
            address=args.address,
            first_seed=args.seed,
            json_path=json_path,
            progress=not args.quiet,
            limits=not args.no_limits,
        )
    except BenchmarkError as exc:
        print(f"rmptree bench reach: {exc}", file=sys.stderr)
        if exc.partial is not None:
            print(f"rmptree bench reach: the runs finished so far are kept in {exc.partial}", file=sys.stderr)
        return 1 if isinstance(exc, BackendError) else 2
    except KeyboardInterrupt:
        kept = f"; the runs finished so far are kept in {json_path}" if json_path.is_file() else ""
        print(f"\nrmptree bench reach: interrupted{kept}", file=sys.stderr)
        return 130
    wall = time.perf_counter() - start
    methods = list(dict.fromkeys(r["method"] for r in records))
    print(
        f"rmptree bench reach: {args.suite}, {args.scenarios} scenarios, {len(records)} runs in {wall:.0f} s"
    )
    print(report.table(records, methods))
    cases = report.rerun_cases(
        args.suite, records, methods, out, record=not args.no_recordings, limits=not args.no_limits
    )
    md = report.write_markdown(
        args.suite,
        records,
        methods,
        out,
        cases,
        command=command,
        json_path=json_path,
        wall_time=wall,
        plots=not args.no_plots,
    )
    print(f"wrote {json_path}, {md}" + ("" if args.no_recordings else f" and the recordings in {out}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
