"""``rmptree bench speed``: the per-``resolve`` timings of the core, robot and world suites in one table, with
their spread, and how the time scales with obstacles and with collision spheres.

Every case is timed by :func:`~rmptree.benchmark.speed.timing.median_us` (the median of 7 batches of CPU time); the
spread is the fastest and slowest batch. ``--json PATH`` (default ``examples/benchmarks/speed.json``, kept in
the repository so a change that slows the library shows in its diff) stores the table; with matplotlib, the
scaling plot goes beside it as ``speed.png``.
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import numpy as np

from ...demos import examples_dir
from .cases import (
    active_pairs,
    formation,
    panda_reach_tree,
    panda_reach_tree_with_spheres,
    panda_world_tree,
    point_example,
    resolve_step,
)
from .timing import spread_us

OBSTACLES = (0, 10, 30, 100, 300, 1000)  # world sizes of the scaling rows, 3 obstacles near the arm
SPHERES = (12, 25, 49, 98, 196)  # collision-sphere counts of the scaling rows (the Panda has 49)
WORLD_TARGETS = {10: 50.0, 100: 300.0, 1000: 60.0}  # µs, by world size


def cases() -> list[dict]:
    """Every case: {name, group, median, low, high, target (µs or None), size (obstacles or spheres)}."""
    rows = []
    for label, build, target in (
        ("core (a): 2-D example, 1 goal, 1 obstacle, damper", point_example, 11.0),
        ("core (b): 10-robot formation, 20-D root, 45 pairs", formation, 400.0),
    ):
        tree, q, qd = build()
        timing = spread_us(lambda t=tree, q=q, qd=qd: t.resolve(q, qd))
        rows.append(dict(name=label, group="core", target=target, **timing))
    tree, robot, q, qd = panda_reach_tree()
    timing = spread_us(resolve_step(tree, robot, q, qd))
    rows.append(dict(name="robot: Panda reach tree + 49 spheres", group="robot", target=40.0, **timing))
    for n in OBSTACLES:
        tree, robot, q, qd = panda_world_tree(n if n else None, min(3, n), seed=n + 3)
        pairs = active_pairs(tree, q, qd) if n else 0
        rows.append(
            dict(name=f"world: {n} obstacles ({pairs} active pairs)", group="obstacles", size=n, pairs=pairs,
                 target=WORLD_TARGETS.get(n), **spread_us(resolve_step(tree, robot, q, qd)))
        )  # fmt: skip
    for n in SPHERES:
        tree, robot, q, qd = panda_reach_tree_with_spheres(n)
        timing = spread_us(resolve_step(tree, robot, q, qd))
        rows.append(dict(name=f"spheres: Panda reach tree + {n} spheres", group="spheres", size=n, **timing))
    return rows


def table(rows: list[dict]) -> str:
    """The cases as an aligned text table."""
    lines = [f"{'case':<56} {'median µs':>10} {'spread µs':>15} {'target µs':>10}"]
    for r in rows:
        target = f"{r['target']:>10.0f}" if r.get("target") else f"{'':>10}"
        spread = f"{r['low']:.0f}–{r['high']:.0f}"
        lines.append(f"{r['name']:<56} {r['median']:>10.1f} {spread:>15} {target}")
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> Path | None:
    """Time per resolve against obstacles and against spheres (two panels); None without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, group, xlabel in (
        (axes[0], "obstacles", "obstacles (3 near the arm)"),
        (axes[1], "spheres", "collision spheres"),
    ):
        sel = [r for r in rows if r["group"] == group]
        x = np.array([max(r["size"], 1) for r in sel])
        med = np.array([r["median"] for r in sel])
        err = np.array([[r["median"] - r["low"] for r in sel], [r["high"] - r["median"] for r in sel]])
        ax.errorbar(x, med, yerr=err, marker="o", capsize=3)
        ax.set_xscale("log")
        ax.set_xticks(x, [str(r["size"]) for r in sel])
        ax.minorticks_off()
        for r, xi, yi in zip(sel, x, med):
            if group == "obstacles":  # what the time follows: the active pairs
                ax.annotate(
                    f"{r['pairs']} pairs", (xi, yi), textcoords="offset points", xytext=(4, -12), fontsize=7
                )
        ax.set_xlabel(xlabel)
        ax.set_ylabel("µs per resolve (CPU)")
        ax.grid(alpha=0.3)
    axes[0].set_title("Panda reach tree avoiding a world")
    axes[1].set_title("Panda reach tree + sphere node")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def default_json() -> Path:
    """Where the table is kept: ``examples/benchmarks/speed.json`` of the checkout."""
    return examples_dir() / "benchmarks" / "speed.json"


def main(json_path: str | Path | None = None) -> int:
    """Time every case, print the table, write the JSON (and the plot beside it); returns the exit status."""
    rows = cases()
    print(
        "rmptree bench speed: median time per Tree.resolve (CPU time), spread = fastest–slowest of 7 batches"
    )
    print(table(rows))
    path = Path(json_path) if json_path is not None else default_json()
    path.parent.mkdir(parents=True, exist_ok=True)
    info = dict(date=time.strftime("%Y-%m-%d"), python=platform.python_version(), numpy=np.__version__,
                machine=platform.machine(), clock="process CPU time")  # fmt: skip
    path.write_text(json.dumps(dict(info=info, cases=rows), indent=1) + "\n")
    png = plot(rows, path.with_suffix(".png"))
    print(f"wrote {path}" + (f" and {png}" if png else " (no plot: pip install matplotlib)"))
    return 0
