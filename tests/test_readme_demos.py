"""The README's demo table against what the demos print: every figure a row states (cm, rad, %, a count of
goals) must be one the demo prints when run to its end, rounded as the row rounds it, and "no contact" and
"all reached" must hold. Each demo runs in its own process, as a user runs it (the planner's random state
is per process)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
UNITS = ("cm", "rad", "%")
_NUMBER = r"(\d+(?:\.\d+)?)"


def demo_rows() -> dict[str, str]:
    """The demo table's rows: demo name → what the row says it shows."""
    rows = {}
    for line in README.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\| `([a-z0-9-]+)`(?: \(default\))? \| (.+) \|$", line)
        if m:
            rows[m.group(1)] = m.group(2)
    return rows


def figures(text: str) -> list[tuple[str, str]]:
    """(number as written, unit) for every figure in ``text`` with a unit of :data:`UNITS`."""
    return re.findall(_NUMBER + r" ?(cm|rad|%)(?![a-zA-Z])", text)


def printed(output: str, unit: str) -> list[float]:
    return [float(v) for v, u in figures(output) if u == unit]


def matches(written: str, values: list[float]) -> bool:
    """Whether one of ``values`` rounds to ``written`` at its precision (32 matches 32.3; 1.4 matches 1.43)."""
    places = len(written.partition(".")[2])
    return any(round(v, places) == float(written) for v in values)


ROWS = demo_rows()
WITH_FIGURES = sorted(name for name, row in ROWS.items() if figures(row) or "all reached" in row)


def test_the_table_lists_the_robot_demos():
    assert {"panda-obstacles", "panda-shelf", "panda-dodge", "panda-mujoco"} <= set(WITH_FIGURES)


@pytest.mark.parametrize("name", WITH_FIGURES)
def test_readme_row_matches_the_demo_output(name, tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "rmptree.cli", "demo", name, "--out", str(tmp_path / f"{name}.rrd")],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    output, row = done.stdout, ROWS[name]
    wrong = [f"{v} {u}" for v, u in figures(row) if not matches(v, printed(output, u))]
    assert not wrong, f"the README says {wrong} for {name}, which printed:\n{output}"
    if "no contact" in row:
        assert "no contact" in output and not re.search(r"\b[1-9]\d* contacts?\b", output)
    goals = re.search(r"(\d+) goals, all reached", row)
    if goals:
        reached = len(re.findall(r"\breached in\b", output))
        assert reached == int(goals.group(1)), output
    if "all reached" in row:
        assert "not reached" not in output and "stalled" not in output, output
