"""The ``rmptree`` command line: ``rmptree demo [NAME]`` runs an example, ``rmptree bench`` a benchmark,
``rmptree spheres URDF`` fits collision spheres to a URDF's collision meshes, ``rmptree replay FILE.rrd`` opens a
recording in the Rerun viewer.

Demos are the numbered scripts of the checkout's ``examples/`` folder (the parent of the package folder), each
named from its file: ``01_point_obstacles.py`` is ``point-obstacles`` (:mod:`rmptree.demos`). ``rmptree bench``
hands its arguments to :func:`rmptree.benchmark.speed.main` (``rmptree bench reach`` and ``mbm`` to
:mod:`rmptree.benchmark.motion`).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from .demos import DEFAULT_DEMO, demo_title, demos, examples_dir, find_demo, load_demo


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rmptree", description="Riemannian Motion Policies on task trees.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser(
        "demo",
        help="run an example and record it to a Rerun .rrd file",
        description="Run an example script of examples/ and record it (see --list).",
    )
    demo.add_argument("name", nargs="?", help=f"the demo to run (default: {DEFAULT_DEMO})")
    demo.add_argument("--list", action="store_true", help="list the demos and exit")
    demo.add_argument("--steps", type=_positive_int, help="cut the run to at most N steps")
    demo.add_argument("--out", type=Path, help="where to write the recording (default: logs/<demo>.rrd)")
    sub.add_parser(
        "bench", help="run a benchmark suite (arguments go to rmptree.benchmark.speed)", add_help=False
    )
    _add_spheres_parser(sub)
    replay = sub.add_parser(
        "replay",
        help="open a recording (.rrd) in the Rerun viewer",
        description="Open a recording in the Rerun viewer installed next to this Python (the venv's rerun).",
    )
    replay.add_argument("file", type=Path, help="the recording, e.g. logs/panda_reach.rrd")
    replay.add_argument(
        "--print",
        dest="print_only",
        action="store_true",
        help="only print the viewer command (for scripts and machines without a screen)",
    )
    return parser


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a fraction in (0, 1], got {text!r}") from None
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"expected a fraction in (0, 1], got {value}")
    return value


def _length(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a length >= 0 in metres, got {text!r}") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a length >= 0 in metres, got {value}")
    return value


def _add_spheres_parser(sub) -> None:
    spheres = sub.add_parser(
        "spheres",
        help="fit collision spheres to a URDF's collision meshes and write them as JSON",
        description="Fit spheres to each link's collision geometry (in the link frame), print per link how much of "
        "the mesh they cover and how far they bulge out of it, and write the set as JSON.",
    )
    spheres.add_argument("urdf", help="the URDF: a path or package://NAME/... (resolved over --package-dir)")
    spheres.add_argument(
        "--out", type=Path, help="the JSON file to write (default: <URDF name>.spheres.json)"
    )
    spheres.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="a folder package:// URIs resolve against (repeatable; example-robot-data's is always tried)",
    )
    spheres.add_argument(
        "--coverage",
        type=_fraction,
        default=0.985,
        help="fraction of each link's surface samples to cover (default 0.985)",
    )
    spheres.add_argument(
        "--max-spheres-per-link",
        type=_positive_int,
        default=16,
        metavar="N",
        help="cap on the spheres of one link (default 16)",
    )
    spheres.add_argument(
        "--max-bulge",
        type=_length,
        default=0.025,
        metavar="M",
        help="how far (m) a sphere may stick out of the mesh; exceeded only where the cap "
        "binds, and then the summary says so (default 0.025)",
    )
    spheres.add_argument(
        "--samples",
        type=_positive_int,
        default=4000,
        help="surface samples per link to cover, and as many again to check (default 4000)",
    )
    spheres.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    spheres.add_argument("--links", nargs="+", metavar="L", help="fit only these links")
    spheres.add_argument("--robot", help="the robot name to record (default: the URDF's)")


def _demo(args) -> int:
    found = demos()
    if args.list:
        if not found:
            print(f"no demos: {examples_dir()} has no NN_name.py scripts", file=sys.stderr)
            return 1
        width = max(map(len, found))
        for name, path in found.items():
            print(f"{name:<{width}}  {demo_title(path)}")
        return 0
    path = find_demo(args.name, found)
    if path is None:
        where = f"known demos: {', '.join(found)}" if found else f"no demos found in {examples_dir()}"
        print(f"rmptree demo: unknown demo {args.name!r}; {where}", file=sys.stderr)
        return 2
    module = load_demo(path)
    if not callable(getattr(module, "main", None)):
        print(f"rmptree demo: {path} has no main(steps=, out=) function", file=sys.stderr)
        return 1
    module.main(steps=args.steps, out=args.out)
    return 0


def _bench(argv: list[str]) -> int:
    if argv[:1] == ["reach"]:  # the reaching benchmark among obstacles, with its own options
        from .benchmark.motion.command import main as reach

        return reach(argv[1:])
    if argv[:1] == ["mbm"]:  # MotionBenchMaker's problems, with their own options
        from .benchmark.motion.command import mbm_main

        return mbm_main(argv[1:])
    from .benchmark.speed import main as bench

    return int(bench(argv) or 0)


def _spheres(args) -> int:
    from .errors import RmpTreeError
    from .spheres import fit_urdf, resolve_uri

    try:
        urdf = resolve_uri(args.urdf, args.package_dir)
        spheres, report = fit_urdf(
            urdf,
            package_dirs=args.package_dir,
            links=args.links,
            coverage=args.coverage,
            max_spheres=args.max_spheres_per_link,
            max_bulge=args.max_bulge,
            samples=args.samples,
            seed=args.seed,
            robot=args.robot,
        )
    except RmpTreeError as exc:
        print(f"rmptree spheres: {exc}", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else Path(f"{urdf.stem}.spheres.json")
    if args.robot is not None:
        spheres.meta["tool"] += f" --robot {shlex.quote(args.robot)}"
    spheres.meta["tool"] += f" --out {shlex.quote(str(out))}"
    spheres.save(out)
    print(report.table())
    print(f"wrote {out}: {len(spheres)} spheres on {len(report.links)} links")
    for line in report.summary():
        print(f"rmptree spheres: {line}", file=sys.stderr)
    if not report.ok():
        short = [name for name, r in report.links.items() if r.coverage < args.coverage]
        print(
            f"rmptree spheres: below the {100 * args.coverage:.1f} % coverage target: {', '.join(short)}",
            file=sys.stderr,
        )
        return 1
    return 0


def viewer_argv(path: Path) -> list[str] | None:
    """The command that opens ``path`` in the viewer: the ``rerun`` next to this Python (the venv's), else the
    one on PATH; None when there is none."""
    import shutil

    local = Path(sys.executable).parent / "rerun"
    rerun = str(local) if local.is_file() else shutil.which("rerun")
    return None if rerun is None else [rerun, str(path)]


def _replay(args) -> int:
    import subprocess

    path = args.file
    if not path.is_file():
        print(f"rmptree replay: no such recording: {path}", file=sys.stderr)
        return 2
    argv = viewer_argv(path)
    if argv is None:
        print("rmptree replay: the rerun viewer is not installed (pip install rerun-sdk)", file=sys.stderr)
        return 2
    if args.print_only:
        print(shlex.join(argv))
        return 0
    try:
        return subprocess.run(argv).returncode
    except KeyboardInterrupt:
        return 130


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rmptree`` console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    # bench parses its own options (its --help included), so forward everything after the word untouched.
    if argv and argv[0] == "bench":
        return _bench(argv[1:])
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command == "demo":
        return _demo(args)
    if args.command == "spheres":
        return _spheres(args)
    if args.command == "replay":
        return _replay(args)
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
