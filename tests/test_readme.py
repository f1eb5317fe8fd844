"""The README's tree declaration runs as printed, and its printed tree is what ``print(tree)`` shows."""

import contextlib
import io
import re
from pathlib import Path

import numpy as np

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_readme_example_runs_and_reaches_its_goal():
    code = re.findall(r"```python\n(.*?)```", README, re.S)[0]
    out = io.StringIO()
    scope: dict = {}
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), scope)
    assert np.linalg.norm(scope["traj"].q[-1] - scope["goal"]) < 0.01
    printed = re.findall(r"`print\(tree\)` shows the tree as declared:\n\n```\n(.*?)```", README, re.S)[0]
    assert out.getvalue().strip() == printed.strip()
