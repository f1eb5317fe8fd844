"""What a benchmark run reports: the table per method, the Markdown with its plots, and the recordings of
each method's worst and typical scenario.

Per method (over its runs of the suite): ``success`` % (within the tolerance before the horizon, no contact),
``collision`` % (any contact on the collision meshes), the time to goal (s; median and 90th percentile over
the runs that reached it), the minimum clearance (mm; the worst run's, and the median of the runs' minima;
negative: penetration), the end-effector's path length (m, median), the final error (mm, median), the runs
whose method raised, and the CPU time of all the method's runs (s; where the time goes). Executable motion:
``executable`` % (the run's motion within the robot's velocity, acceleration and jerk limits, by finite
differences at every control cycle) and ``executable success`` % (success, and executable): what a real arm
would run. Runs in MuJoCo (``--sim mujoco``) add ``MuJoCo contacts`` % (the runs in which MuJoCo reported a
robot–obstacle contact) and ``max torque ratio`` (the largest demanded |τ|/effort limit over the runs; > 1:
clipped).

Plots (matplotlib, the optional extra ``plots``; without it the Markdown says they were skipped): success and
collision per method, the time-to-goal distribution, the velocity, acceleration and jerk ratios (|value|/limit,
1 the limit) per method, and the meshes' clearance over time in each method's worst scenario.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path

import numpy as np

PLOTS_HINT = "pip install 'rmptree[plots]'"
MBM_DESCRIPTION = (
    "MotionBenchMaker's Panda problems (Chamzas et al. 2022): full-pose goals (1 cm, 0.1 rad), the problem's "
    "start, the grasped object removed unless --keep-target"
)


def _values(records, key) -> np.ndarray:
    return np.array([r[key] for r in records if r.get(key) is not None], dtype=float)


def _pct(x, q) -> float:
    return float(np.percentile(x, q)) if len(x) else math.nan


def summary(records: list[dict], methods: list[str] | None = None) -> list[dict]:
    """One row per method (in ``methods`` order, else first appearance): the figures of the module docstring."""
    names = methods or list(dict.fromkeys(r["method"] for r in records))
    rows = []
    for name in names:
        mine = [
            r for r in records if r["method"] == name and not r.get("invalid")
        ]  # invalid: not in the rates
        if not mine:
            continue
        n = len(mine)
        ttg, clear = _values(mine, "time_to_goal"), _values(mine, "min_clearance")
        rows.append(
            dict(
                method=name,
                runs=n,
                success=100.0 * sum(bool(r["success"]) for r in mine) / n,
                executable_success=100.0 * sum(bool(r["success"] and r.get("executable")) for r in mine) / n,
                executable=100.0 * sum(bool(r.get("executable")) for r in mine) / n,
                collision=100.0 * sum(bool(r["collision"]) for r in mine) / n,
                errors=sum(r.get("error") is not None for r in mine),
                time_to_goal_median=_pct(ttg, 50),
                time_to_goal_p90=_pct(ttg, 90),
                min_clearance=float(clear.min()) if len(clear) else math.nan,
                min_clearance_median=_pct(clear, 50),
                path_length=_pct(_values(mine, "path_length"), 50),
                final_error=_pct(_values(mine, "final_error"), 50),
                final_angle=_pct(_values(mine, "final_angle_error"), 50),
                cpu=float(sum(r.get("cpu_time", r.get("wall_time")) or 0.0 for r in mine)),
            )
        )
        if any(r.get("sim") for r in mine):
            torque = _values(mine, "max_torque_ratio")
            rows[-1].update(
                sim_contact=100.0 * sum(bool(r.get("sim_collision")) for r in mine) / n,
                max_torque_ratio=float(torque.max()) if len(torque) else math.nan,
            )
    return rows


_COLUMNS = (
    ("method", "method", "{}"),
    ("runs", "runs", "{:d}"),
    ("success", "success %", "{:.1f}"),
    ("executable_success", "executable success %", "{:.1f}"),
    ("executable", "executable %", "{:.1f}"),
    ("collision", "collision %", "{:.1f}"),
    ("sim_contact", "MuJoCo contacts %", "{:.1f}"),
    ("max_torque_ratio", "max torque ratio", "{:.2f}"),
    ("time_to_goal_median", "time to goal s (median)", "{:.2f}"),
    ("time_to_goal_p90", "(p90)", "{:.2f}"),
    ("min_clearance", "min clearance mm (worst)", "{:.1f}"),
    ("min_clearance_median", "(median)", "{:.1f}"),
    ("path_length", "path m (median)", "{:.2f}"),
    ("final_error", "final error mm (median)", "{:.1f}"),
    ("final_angle", "final angle rad (median)", "{:.3f}"),
    ("errors", "errors", "{:d}"),
    ("cpu", "CPU s", "{:.0f}"),
)
_MM = {"min_clearance", "min_clearance_median", "final_error"}
_SIM_COLUMNS = {"sim_contact", "max_torque_ratio"}  # shown when some run was in MuJoCo


def _columns(rows: list[dict]) -> list[tuple]:
    sim = any("sim_contact" in r for r in rows)
    return [c for c in _COLUMNS if sim or c[0] not in _SIM_COLUMNS]


def _cells(row: dict, columns=_COLUMNS) -> list[str]:
    out = []
    for key, _, fmt in columns:
        v = row.get(key, math.nan)
        if isinstance(v, float) and not math.isfinite(v):
            out.append("-")
        else:
            out.append(fmt.format(v * 1000.0 if key in _MM else v))
    return out


def table(records: list[dict], methods: list[str] | None = None, markdown: bool = False) -> str:
    """The summary as a text table (or a Markdown one); the MuJoCo columns when some run was simulated."""
    summed = summary(records, methods)
    columns = _columns(summed)
    rows = [_cells(r, columns) for r in summed]
    head = [h for _, h, _ in columns]
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] + ["--:"] * (len(head) - 1)) + "|"]
        return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    fmt = lambda cells: "  ".join(  # noqa: E731
        c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths))
    )
    return "\n".join([fmt(head)] + [fmt(r) for r in rows])


def family_table(records: list[dict], methods: list[str] | None = None, markdown: bool = False) -> str:
    """Per family (``record["family"]``, MotionBenchMaker's) and method: the valid problems, success %,
    executable success %, collisions, time to goal (median), and the invalid problems left out; with guided
    methods' records (``planning_time``), the planning time's median and 95th percentile (s); with runs in
    MuJoCo, the runs with a MuJoCo contact (%) after the collisions."""
    names = methods or list(dict.fromkeys(r["method"] for r in records))
    families = list(dict.fromkeys(r["family"] for r in records if r.get("family")))
    planned = any(r.get("planning_time") is not None for r in records)
    sim = any(r.get("sim") for r in records)
    head = [
        "family",
        "method",
        "problems",
        "success %",
        "executable success %",
        "collision %",
        *(["MuJoCo contacts %"] if sim else []),
        "time to goal s",
        "invalid",
    ] + (["planning s, median (p95)"] if planned else [])
    rows = []
    for family in families:
        for name in names:
            mine = [r for r in records if r.get("family") == family and r["method"] == name]
            if not mine:
                continue
            valid = [r for r in mine if not r.get("invalid")]
            row = summary(valid, [name])[0] if valid else None
            rows.append(
                [
                    family,
                    name,
                    str(len(valid)),
                    "-" if row is None else f"{row['success']:.1f}",
                    "-" if row is None else f"{row['executable_success']:.1f}",
                    "-" if row is None else f"{row['collision']:.1f}",
                    *(
                        ["-" if row is None or "sim_contact" not in row else f"{row['sim_contact']:.1f}"]
                        if sim
                        else []
                    ),
                    "-"
                    if row is None or not math.isfinite(row["time_to_goal_median"])
                    else f"{row['time_to_goal_median']:.2f}",
                    str(len(mine) - len(valid)),
                ]
                + ([_planning(valid)] if planned else [])
            )
    if markdown:
        lines = [
            "| " + " | ".join(head) + " |",
            "|" + "|".join(["---", "---"] + ["--:"] * (len(head) - 2)) + "|",
        ]
        return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    fmt = lambda cells: "  ".join(  # noqa: E731
        c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths))
    )
    return "\n".join([fmt(head)] + [fmt(r) for r in rows])


def _planning(records: list[dict]) -> str:
    """'median (p95)' of the records' planning times (s), or '-' when none has one."""
    times = np.array([r["planning_time"] for r in records if r.get("planning_time") is not None], dtype=float)
    return "-" if not len(times) else f"{np.median(times):.2f} ({np.percentile(times, 95):.2f})"


def worst_and_typical(records: list[dict], method: str) -> tuple[dict | None, dict | None]:
    """A method's worst run (the deepest contact; else the farthest from the goal among failures; else the
    smallest clearance) and a typical one (the success whose time to goal is nearest the median, or without
    successes the run of median final error). Runs whose method raised are left out."""
    mine = [r for r in records if r["method"] == method and r.get("error") is None and not r.get("invalid")]
    if not mine:
        return None, None

    def badness(r):
        clear = r["min_clearance"] if r["min_clearance"] is not None else math.inf
        if r["collision"] or r.get("sim_collision"):
            return (0, clear, r["seed"])
        if not r["success"]:
            return (1, -(r["final_error"] or 0.0), r["seed"])
        return (2, clear, r["seed"])

    worst = min(mine, key=badness)
    good = [r for r in mine if r["success"]]
    if good:
        median = float(np.median([r["time_to_goal"] for r in good]))
        typical = min(good, key=lambda r: (abs(r["time_to_goal"] - median), r["seed"]))
    else:
        ordered = sorted(mine, key=lambda r: (r["final_error"], r["seed"]))
        typical = ordered[len(ordered) // 2]
    return worst, typical


# --- plots -------------------------------------------------------------------------------------------------


def _figure(width=7.0, height=3.6):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def plot_success(rows: list[dict], path: Path) -> Path:
    fig = _figure()
    ax = fig.add_subplot()
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [r["success"] for r in rows], 0.4, label="success", color="#3a923a")
    ax.bar(x + 0.2, [r["collision"] for r in rows], 0.4, label="collision", color="#c03d3e")
    ax.set_xticks(x, [r["method"] for r in rows], rotation=15, ha="right", fontsize=8)
    ax.set_ylabel("% of scenarios")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return path


def plot_time_to_goal(records: list[dict], methods: list[str], path: Path) -> Path:
    fig = _figure()
    ax = fig.add_subplot()
    data = [_values([r for r in records if r["method"] == m], "time_to_goal") for m in methods]
    shown = [(m, d) for m, d in zip(methods, data) if len(d)]
    if shown:
        ax.boxplot([d for _, d in shown], showfliers=True)
        ax.set_xticks(
            np.arange(1, len(shown) + 1), [m for m, _ in shown], rotation=15, ha="right", fontsize=8
        )
    ax.set_ylabel("time to goal (s), runs that reached it")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return path


RATIOS = (
    ("max_velocity_ratio", "velocity"),
    ("max_acceleration_ratio", "acceleration"),
    ("max_jerk_ratio", "jerk"),
)


def plot_ratios(records: list[dict], methods: list[str], path: Path) -> Path:
    """Per method, the distribution over runs of the largest |value|/limit of velocity, acceleration and jerk
    (log scale; the line at 1 is the limit)."""
    fig = _figure(width=9.0, height=3.4)
    for k, (key, label) in enumerate(RATIOS):
        ax = fig.add_subplot(1, 3, k + 1)
        data = [(m, _values([r for r in records if r["method"] == m], key)) for m in methods]
        shown = [(m, d[d > 0]) for m, d in data if len(d[d > 0])]
        if shown:
            ax.boxplot([d for _, d in shown], showfliers=True)
            ax.set_xticks(
                np.arange(1, len(shown) + 1), [m for m, _ in shown], rotation=25, ha="right", fontsize=7
            )
            ax.set_yscale("log")
        ax.axhline(1.0, color="#c03d3e", lw=1.0)
        ax.set_title(f"max {label} / limit", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return path


def plot_clearance(runs: dict, path: Path) -> Path:
    """``runs``: {method: (record, Run)} of each method's worst scenario."""
    fig = _figure(height=4.0)
    ax = fig.add_subplot()
    for method, (record, run) in runs.items():
        if len(run.t) == len(run.clearance) and len(run.t):
            ax.plot(run.t, 1000.0 * run.clearance, label=f"{method} (seed {record['seed']})", lw=1.2)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("collision-mesh clearance (mm)")
    ax.set_yscale("symlog", linthresh=10.0)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return path


def have_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


# --- recordings --------------------------------------------------------------------------------------------


def rerun_cases(
    suite: str,
    records: list[dict],
    methods: list[str],
    out: Path,
    record: bool = True,
    limits: bool = True,
    lookup=None,
    pictures: bool = True,
    sim: str | None = None,
    stem: str | None = None,
) -> dict:
    """Re-run each method's worst and typical scenario (same seeds, same ``limits`` and ``sim``, same figures),
    saved as Rerun recordings ``<stem>_<method>_<worst|typical>_seed<N>.rrd`` in ``out`` when ``record``
    (``stem`` default the suite's name). Returns {method: {"worst" | "typical": (record, Run, path or None)}};
    when ``pictures`` (and matplotlib is installed) a failed worst run's end is drawn beside them
    (:func:`draw_end`). ``lookup(seed)`` gives a record's scenario (default ``scenario(suite, seed)``, the
    seeded suites')."""
    from .methods import get_method
    from .runner import run_one
    from .suites import scenario

    find = lookup if lookup is not None else (lambda seed: scenario(suite, seed))
    stem = stem or suite
    cases: dict = {}
    for method in methods:
        worst, typical = worst_and_typical(records, method)
        for kind, rec in (("worst", worst), ("typical", typical)):
            if rec is None:
                continue
            if kind == "typical" and worst is not None and rec["seed"] == worst["seed"]:
                cases.setdefault(method, {})[kind] = cases[method]["worst"]
                continue
            path = out / f"{stem}_{method}_{kind}_seed{rec['seed']}.rrd" if record else None
            if path is not None:
                from ...record import Recorder, display_every

                sc = find(rec["seed"])
                with Recorder(path, app_id=f"rmptree_bench_{suite}", every=display_every(sc.dt)) as recorder:
                    run = run_one(sc, get_method(method), recorder=recorder, limits=limits, sim=sim)
            else:
                run = run_one(find(rec["seed"]), get_method(method), limits=limits, sim=sim)
            cases.setdefault(method, {})[kind] = (rec, run, path)
            if kind == "worst" and pictures and not rec["success"] and len(run.q) and have_matplotlib():
                draw_end(find(rec["seed"]), run, rec, _end_picture(out, stem, method, rec))
    return cases


def _end_picture(out: Path, suite: str, method: str, rec: dict) -> Path:
    return out / f"{suite}_{method}_worst_seed{rec['seed']}.png"


def draw_end(sc, run, rec: dict, path: Path) -> Path:
    """A picture of where a run ended (:func:`~rmptree.benchmark.motion.picture.draw_state`): the robot's last
    configuration among the scenario's obstacles at that time, the goal, and why the run ended."""
    from .picture import draw_state
    from .suites import robot

    world = sc.world()
    if hasattr(world, "update"):
        world.update(float(run.t[-1]))
    goal = np.array(sc.goal) if sc.orientation is None else sc.goal_pose
    name = rec.get("problem") or f"{rec['suite']} seed {rec['seed']}"
    why = (
        "contact"
        if rec["collision"]
        else "MuJoCo contact"
        if rec.get("sim_collision")
        else rec.get("stopped") or "horizon"
    )
    title = f"{rec['method']}, {name}: ended ({why}) {1000 * rec['final_error']:.0f} mm from the goal"
    return draw_state(robot(sc.robot), world, run.q[-1], path, goal=goal, title=title)


# --- the Markdown ------------------------------------------------------------------------------------------


def write_markdown(
    suite: str,
    records: list[dict],
    methods: list[str],
    out: Path,
    cases: dict,
    *,
    command: str | None = None,
    json_path: Path | None = None,
    wall_time: float | None = None,
    plots: bool = True,
    stem: str | None = None,
) -> Path:
    """``out/<stem>.md`` (``stem`` default the suite's name): the table, the plots (PNG beside it) or a note
    that they were skipped, and the recordings of the worst and typical scenarios with the command that
    replays each."""
    from .suites import get_suite

    stem = stem or suite
    sim = next((r["sim"] for r in records if r.get("sim")), None)
    out.mkdir(parents=True, exist_ok=True)
    rows = summary(records, methods)
    seeds = sorted({r["seed"] for r in records})
    description = MBM_DESCRIPTION if suite == "mbm" else get_suite(suite).description
    lines = [f"# rmptree benchmark: {suite}" + (" in MuJoCo" if sim else ""), "", description + "."]
    lines.append("")
    scen = f"{len(seeds)} scenarios (seeds {seeds[0]}-{seeds[-1]})" if seeds else "no scenarios"
    lines.append(
        f"{scen} × {len(methods)} methods = {len(records)} runs"
        + (f", {wall_time:.0f} s wall time." if wall_time is not None else ".")
    )
    if command:
        lines += ["", f"    {command}"]
    if json_path is not None:
        lines += ["", f"Every run's figures: `{json_path.name}`."]
    lines += ["", table(records, methods, markdown=True), ""]
    if any(r.get("family") for r in records):
        invalid = sorted({(r.get("problem"), r["invalid"]) for r in records if r.get("invalid")})
        removed = len({r.get("problem") for r in records if r.get("removed")})
        lines += [
            "Per family:",
            "",
            family_table(records, methods, markdown=True),
            "",
            f"{removed} problems had the grasped object removed from the scene; {len(invalid)} problems were "
            "invalid (a start or goal touching the scene) and are left out of the rates"
            + (": " + "; ".join(f"{p} ({why})" for p, why in invalid[:10]) if invalid else "")
            + ".",
            "",
        ]
    lines.append(
        "Success: the end-effector within the suite's tolerance of the goal before the horizon, with no contact on "
        "the collision meshes. Collision: any contact (the run stops there). Time to goal over the runs that "
        "reached it. Clearance: the collision meshes' distance to the nearest obstacle (negative: penetration). "
        "Executable: the run's motion within the robot's velocity, acceleration and jerk limits (finite "
        "differences of the positions at every control cycle); executable success: both."
    )
    if sim:
        lines[-1] += (
            " In MuJoCo (`--sim mujoco`): each tree drives the robot by computed torque at the control rate, "
            "through the command stage; MuJoCo contacts: the runs in which MuJoCo reported a robot–obstacle "
            "contact (the run stops there and fails); max torque ratio: the largest demanded |τ| over the URDF's "
            "effort limits (> 1: clipped)."
        )
    errors = [r for r in records if r.get("error")]
    if errors:
        lines += ["", f"**{len(errors)} runs raised** (counted as failures):", ""]
        lines += [f"- {r['method']} seed {r['seed']}: `{r['error']}`" for r in errors[:10]]
    lines += ["", "## Plots", ""]
    if plots and have_matplotlib() and rows:
        success = plot_success(rows, out / f"{stem}_success.png")
        ttg = plot_time_to_goal(records, methods, out / f"{stem}_time_to_goal.png")
        ratios = plot_ratios(records, methods, out / f"{stem}_limits.png")
        worst = {m: (c["worst"][0], c["worst"][1]) for m, c in cases.items() if "worst" in c}
        clear = plot_clearance(worst, out / f"{stem}_clearance.png")
        lines += [
            f"![success and collision per method]({success.name})",
            "",
            f"![time to goal]({ttg.name})",
            "",
            "The largest velocity, acceleration and jerk of each run over the robot's limits (1: at the limit):",
            "",
            f"![limit ratios]({ratios.name})",
            "",
            "Clearance over time in each method's worst scenario:",
            "",
            f"![clearance of the worst scenarios]({clear.name})",
        ]
        for method in methods:
            worst = cases.get(method, {}).get("worst")
            picture = _end_picture(out, stem, method, worst[0]) if worst else None
            if picture is not None and picture.is_file():
                lines += [
                    "",
                    f"Where {method}'s worst run ended:",
                    "",
                    f"![{method}'s worst run]({picture.name})",
                ]
    else:
        why = "matplotlib is not installed" if not have_matplotlib() else "plots were turned off"
        lines.append(f"Plots skipped: {why} ({PLOTS_HINT}).")
    lines += ["", "## Worst and typical scenarios", ""]
    for method in methods:
        for kind in ("worst", "typical"):
            case = cases.get(method, {}).get(kind)
            if case is None:
                continue
            rec, _, path = case
            what = _describe(rec)
            replay = f": `rmptree replay {shlex.quote(str(path))}`" if path is not None else ""
            lines.append(f"- {method}, {kind}: seed {rec['seed']}, {what}{replay}")
    path = out / f"{stem}.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _describe(rec: dict) -> str:
    if rec["collision"]:
        c = rec["first_contact"]
        return (
            f"contact at {c['time']:.2f} s, {c['link']} on {c['obstacle']}, {1000 * c['depth']:.1f} mm deep"
        )
    if rec.get("sim_collision") and rec.get("first_sim_contact"):
        c = rec["first_sim_contact"]
        return (
            f"MuJoCo contact at {c['time']:.2f} s, {c['link']} on {c['obstacle']}, "
            f"{1000 * c['depth']:.1f} mm deep"
        )
    if not rec["success"]:
        return f"not reached, {1000 * rec['final_error']:.0f} mm from the goal at {rec['duration']:.1f} s"
    clear = rec["min_clearance"]
    shown = "" if clear is None else f", clearance ≥ {1000 * clear:.0f} mm"
    return f"reached in {rec['time_to_goal']:.2f} s{shown}"
