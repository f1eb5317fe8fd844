"""The documentation's code runs as printed: every ``python`` block of docs/ compiles, and each runs in a fresh
scope (a block that guards a benchmark run behind ``__main__`` only compiles); the README's runnable snippets
are the guide's; and the README's links into docs/ point at pages that exist. (``mkdocs build --strict``,
``make docs``, checks the links inside docs/.)"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = (ROOT / "README.md").read_text(encoding="utf-8")
_BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def blocks() -> list[tuple[str, int, str]]:
    """(page, index on the page, code) of every ``python`` block in docs/."""
    found = []
    for page in sorted(DOCS.rglob("*.md")):
        for i, code in enumerate(_BLOCK.findall(page.read_text(encoding="utf-8"))):
            found.append((str(page.relative_to(DOCS)), i, code))
    return found


BLOCKS = blocks()


def run(code: str, name: str) -> tuple[dict, str]:
    scope: dict = {"__name__": "docs"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, name, "exec"), scope)
    return scope, out.getvalue()


def test_the_guide_has_code():
    assert len(BLOCKS) >= 6


@pytest.mark.parametrize("page, index, code", BLOCKS, ids=[f"{p}#{i}" for p, i, _ in BLOCKS])
def test_docs_block_runs(page, index, code):
    if "__main__" in code:  # a benchmark run: the parent process's part is not run here
        compile(code, page, "exec")
        return
    run(code, page)


def test_extension_example_stops_above_the_floor_under_its_goal():
    (code,) = [c for p, _, c in BLOCKS if p == "guide/extending.md"]
    scope, out = run(code, "extending.md")
    q = scope["traj"].q
    assert q[:, 1].min() > 0.0  # the floor at y = 0 held, though the goal is at y = −1
    assert abs(q[-1, 0] - 1.0) < 0.01 and q[-1, 1] < 0.2  # on the floor, under the goal
    assert ": ok" in out  # check_map found the map's J and J̇ẋ right


def test_readme_snippets_are_in_the_guide():
    guide = "\n".join(p.read_text(encoding="utf-8") for p in DOCS.rglob("*.md"))
    snippets = re.findall(r"```python\n(.*?)```", README, re.S)
    assert len(snippets) >= 4
    missing = [s.splitlines()[0] for s in snippets if s not in guide]
    assert not missing, f"README snippets not in docs/: {missing}"


def test_readme_links_into_the_docs_exist():
    links = re.findall(r"\]\((docs/[^)#\s]+)(?:#[^)]*)?\)", README)
    assert len(links) >= 10
    broken = sorted({link for link in links if not (ROOT / link).is_file()})
    assert not broken, f"README links to missing pages: {broken}"


def test_readme_is_a_front_door():
    assert len(README.splitlines()) <= 400
    assert "make demo" in README and "make test" in README


def test_readme_results_are_in_the_measured_tables():
    """Every figure of the README's results table (%, µs, ms) is one docs/benchmarks.md states."""
    results = README[README.index("## Results") : README.index("## Limitations")]
    bench = (DOCS / "benchmarks.md").read_text(encoding="utf-8")
    quoted = re.findall(r"(\d+(?:\.\d+)?(?:–\d+)?) ?(%|µs|ms)", results)
    assert len(quoted) >= 15
    missing = [f"{v} {u}" for v, u in quoted if not re.search(rf"(?<![\d.]){re.escape(v)}(?!\d|\.\d)", bench)]
    assert not missing, f"README figures not in docs/benchmarks.md: {missing}"
