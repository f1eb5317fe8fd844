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


def test_readme_robot_example_runs_and_reaches_its_target():
    code = re.findall(r"```python\n(.*?)```", README, re.S)[1]
    scope: dict = {}
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(code, "README.md", "exec"), scope)
    tree, traj = scope["tree"], scope["traj"]
    reached = scope["rt"].maps.FramePosition(tree.robot).value(traj.q[-1])
    assert np.linalg.norm(reached - np.array([0.5, 0.2, 0.4])) < 0.01
    np.testing.assert_allclose(tree.target, [0.4, -0.2, 0.5])  # the README's last line moved the goal


def test_readme_world_example_runs():
    code = re.findall(r"```python\n(.*?)```", README, re.S)[2]
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    expected = [[0.1, np.hypot(0.25, 0.2)], [np.sqrt(0.1**2 + 0.3**2 + 0.2**2) - 0.1, -0.05]]  # by hand
    np.testing.assert_allclose(scope["dense"].distance, expected, atol=1e-12)
    near = scope["near"]
    assert set(zip(near.point.tolist(), near.obstacle.tolist())) == {(0, 0), (1, 1)}  # 0.1 m and −0.05 m


def test_readme_avoidance_example_runs_without_contact():
    code = re.findall(r"```python\n(.*?)```", README, re.S)[3]
    out = io.StringIO()
    scope: dict = {}
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), scope)
    traj, tree = scope["traj"], scope["tree"]
    assert traj.first_contact is None and traj.min_clearance > 0.0
    assert tree.errors(traj.q[-1])[0] < 0.01  # 2 s is enough to get behind the crate
    assert "no contact" in out.getvalue()


def test_readme_preset_extension_example_runs_and_reaches():
    block = next(b for b in re.findall(r"```py\n(.*?)```", README, re.S) if "elbow" in b)
    code = "import numpy as np\nimport rmptree as rt\nrobot = rt.robots.load('panda')\n"
    code += "\n".join(line.strip() for line in block.splitlines())
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    traj = scope["traj"]
    assert traj.stopped == "reached" and traj.reached_at == traj.t[-1]
