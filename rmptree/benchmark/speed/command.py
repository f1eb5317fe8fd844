"""``rmptree bench [SUITE] [--json PATH] [--wall]``: run one suite and print its table (``speed``: write its
JSON and plot too). The motion benchmarks, ``rmptree bench reach`` and ``rmptree bench mbm``, are
:mod:`rmptree.benchmark`'s."""

from __future__ import annotations

import argparse

import numpy as np

from . import speed
from .recording import bench_record
from .suites import bench_core, bench_robot, bench_world
from .timing import clock_name, use_wall_clock

SUITES = {"core": bench_core, "robot": bench_robot, "world": bench_world, "record": bench_record}


def parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rmptree bench",
        description="Median timings of rmptree's hot path. The motion benchmarks have their own options: "
        "`rmptree bench reach --help` (seeded reaching suites among obstacles: reach-3, reach-10, moving, "
        "shelf, shelf-direct) and `rmptree bench mbm --help` (MotionBenchMaker's Panda problems).",
    )
    parser.add_argument("suite", nargs="?", default="core", choices=sorted([*SUITES, "speed"]))
    parser.add_argument(
        "--json", help="speed: where to write the table (default examples/benchmarks/speed.json)"
    )
    parser.add_argument(
        "--wall",
        action="store_true",
        help="time wall-clock (time.perf_counter) instead of the process's CPU time (time.process_time)",
    )
    return parser


def print_table(suite: str, rows) -> None:
    """A suite's rows ``(label, median µs, reference µs, target µs)`` as an aligned table (NaN: blank)."""
    what = "median time per rollout step" if suite == "record" else "median time per Tree.resolve"
    print(f"rmptree bench {suite}: {what} ({clock_name()})")
    print(f"{'case':<52} {'median µs':>10} {'reference µs':>13} {'target µs':>10}")
    for label, us, ref, target in rows:
        ref_s = f"{ref:>13.0f}" if np.isfinite(ref) else f"{'':>13}"
        tgt_s = f"{target:>10.0f}" if np.isfinite(target) else f"{'':>10}"
        print(f"{label:<52} {us:>10.1f} {ref_s} {tgt_s}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``rmptree bench``; returns the exit status."""
    args = parser().parse_args(argv)
    use_wall_clock(args.wall)
    if args.suite == "speed":  # every suite's resolve in one table, its spread, the scaling; a JSON kept
        return speed.main(args.json)
    print_table(args.suite, SUITES[args.suite]())
    return 0
