"""The reaching benchmark: reproducible suites and their constraints, identical figures whatever the worker
count, the JSON and Markdown, bad input, a user's method, partial results. Figures are measured, not asserted."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from rmptree import presets
from rmptree.benchmark import (
    METHODS,
    BackendError,
    BenchmarkError,
    get_method,
    register_method,
    report,
    run,
    scenario,
    scenarios,
    suites,
)
from rmptree.errors import RmpTreeError

FIELDS = ("method", "suite", "seed", "success", "collision", "time_to_goal", "min_clearance", "path_length")
FIELDS += ("final_error", "reached", "steps", "stopped", "first_contact", "error")
QUICK = ["rmpflow", "pinv-no-avoidance"]


def figures(records):
    """The records without their wall and CPU times (the fields that differ between identical runs)."""
    return [{k: v for k, v in r.items() if k not in ("wall_time", "cpu_time")} for r in records]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """3 scenarios of reach-3, two methods, in this process: (records, JSON path)."""
    path = tmp_path_factory.mktemp("bench") / "reach-3.json"
    return run("reach-3", 3, QUICK, workers=1, json_path=path, progress=False), path


@pytest.fixture
def registered():
    """Methods registered by a test are removed after it."""
    before = dict(METHODS)
    yield
    METHODS.clear()
    METHODS.update(before)


# --- suites --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("suite", sorted(suites.SUITES))
def test_same_seed_same_scenario(suite):
    a, b = scenario(suite, 7), scenario(suite, 7)
    assert a == b and a.to_dict() == b.to_dict()
    assert scenario(suite, 8).goal != a.goal
    assert [s.seed for s in scenarios(suite, 3, first_seed=5)] == [5, 6, 7]


def _in_torus(p) -> bool:
    ring = math.hypot(p[0], p[1]) - suites.TORUS_MAJOR
    return p[0] >= -1e-12 and math.hypot(ring, p[2] - suites.TORUS_HEIGHT) <= suites.TORUS_MINOR + 1e-12


@pytest.mark.parametrize("suite", ["reach-3", "reach-10", "moving"])
def test_constraints_hold(suite):
    ee = suites.start_ee()
    kinds = set()
    for sc in scenarios(suite, 12):
        assert np.linalg.norm(np.array(sc.goal) - ee) >= suites.GOAL_DISTANCE
        assert suites.start_clearance(sc) >= suites.START_CLEARANCE
        assert suites.goal_clearance(sc) >= suites.GOAL_MARGIN
        assert _in_torus(sc.goal)
        assert len(sc.obstacles) == (10 if suite == "reach-10" else 3)
        for o in sc.obstacles:
            kinds.add(o.kind)
            if o.kind == "sphere":
                assert 0.05 <= o.radius <= 0.10
            if suite == "moving":
                assert 0.25 <= np.linalg.norm(o.velocity) <= 0.5
            else:
                assert not o.moving
        assert (sc.hold > 0) == (suite == "moving")
    assert kinds == ({"sphere", "box"} if suite == "reach-10" else {"sphere"})


def test_moving_obstacles_follow_their_lines_and_spare_the_base():
    sc = scenario("moving", 3)
    world = sc.world()
    o = sc.obstacles[0]
    world.update(2.0)
    assert np.allclose(world[0].position, np.array(o.position) + 2.0 * np.array(o.velocity))
    start = suites._start()
    for t in np.arange(0.0, sc.horizon, 0.5):
        for spec in sc.obstacles:
            assert suites._clearance(spec, start.centers[start.fixed], start.radii[start.fixed], t) >= 0.1


def test_shelf_goals_lie_inside_and_the_direct_suite_shares_them():
    for seed in range(6):
        sc, direct = scenario("shelf", seed), scenario("shelf-direct", seed)
        assert sc.goal == direct.goal and sc.obstacles == direct.obstacles
        assert sc.approach is not None and direct.approach is None
        assert suites.start_clearance(sc) >= suites.START_CLEARANCE
        # The goal is behind the opening: farther from the base than the approach point, and inside the boards.
        assert np.linalg.norm(sc.goal[:2]) > np.linalg.norm(sc.approach[:2]) + 0.1
        assert suites.goal_clearance(sc) > 0.0


# --- running -------------------------------------------------------------------------------------------------


def test_json_schema(quick):
    records, path = quick
    doc = json.loads(path.read_text())
    assert doc["complete"] is True and doc["suite"] == "reach-3" and doc["methods"] == QUICK
    assert len(doc["scenarios"]) == 6 == len(records)
    for r in doc["scenarios"]:
        assert set(FIELDS) <= set(r)
        assert r["suite"] == "reach-3" and r["method"] in QUICK and r["seed"] in (0, 1, 2)
        assert isinstance(r["success"], bool) and isinstance(r["collision"], bool)
        assert r["success"] == (r["reached"] and not r["collision"])
        assert r["collision"] == (r["first_contact"] is not None) == (r["stopped"] == "contact")
        assert r["time_to_goal"] is None or 0 < r["time_to_goal"] <= 22.5
        if r["collision"]:
            assert r["min_clearance"] <= 0.0
        assert r["path_length"] > 0 and r["final_error"] >= 0 and r["error"] is None
    assert [(r["method"], r["seed"]) for r in doc["scenarios"]] == [(m, s) for m in QUICK for s in range(3)]


def test_rmpflow_reaches_and_does_not_touch(quick):
    for r in quick[0]:
        if r["method"] == "rmpflow":
            assert r["success"] and r["min_clearance"] > 0


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs 2 cores for 2 workers")
def test_workers_give_identical_figures(quick, tmp_path):
    records, _ = quick
    path = tmp_path / "two.json"
    two = run("reach-3", 3, QUICK, workers=2, json_path=path, progress=False)
    assert figures(two) == figures(records)
    assert figures(json.loads(path.read_text())["scenarios"]) == figures(records)


def test_ray_backend_gives_identical_figures(quick):
    pytest.importorskip("ray", reason="Ray is not installed (the optional extra: pip install 'rmptree[ray]')")
    records, _ = quick
    mine = [r for r in records if r["method"] == "pinv-no-avoidance"]
    on_ray = run("reach-3", 3, ["pinv-no-avoidance"], backend="ray", workers=1, progress=False)
    assert figures(on_ray) == figures(mine)


def test_markdown_and_plots(quick, tmp_path, monkeypatch):
    records, path = quick
    cases = report.rerun_cases("reach-3", records, QUICK, tmp_path, record=False)
    worst, typical = cases["pinv-no-avoidance"]["worst"], cases["rmpflow"]["typical"]
    assert figures([worst[1].record]) == figures([worst[0]])  # the re-run is the same run
    assert typical[0]["success"] and len(typical[1].clearance) == len(typical[1].t)
    md = report.write_markdown("reach-3", records, QUICK, tmp_path, cases, json_path=path)
    text = md.read_text()
    assert "| rmpflow |" in text and "success %" in text and "## Worst and typical scenarios" in text
    if report.have_matplotlib():
        for name in ("success", "time_to_goal", "clearance"):
            assert (tmp_path / f"reach-3_{name}.png").stat().st_size > 1000
        end = f"reach-3_pinv-no-avoidance_worst_seed{worst[0]['seed']}.png"  # a failure's end is drawn
        assert not worst[0]["success"] and (tmp_path / end).stat().st_size > 1000 and end in text
    monkeypatch.setattr(report, "have_matplotlib", lambda: False)
    text = report.write_markdown("reach-3", records, QUICK, tmp_path / "none", cases).read_text()
    assert "Plots skipped: matplotlib is not installed" in text and ".png" not in text
    table = report.table(records, QUICK)
    assert table.splitlines()[0].startswith("method") and len(table.splitlines()) == 3


def test_recording_of_a_case(quick, tmp_path):
    records, _ = quick
    cases = report.rerun_cases("reach-3", records, ["pinv-no-avoidance"], tmp_path)
    for _rec, _run, path in cases["pinv-no-avoidance"].values():
        assert (
            path.is_file() and path.stat().st_size > 0 and path.name.startswith("reach-3_pinv-no-avoidance_")
        )


def test_command_line(tmp_path, capsys):
    from rmptree import cli

    argv = ["bench", "reach", "--scenarios", "1", "--methods", "pinv-no-avoidance", "--out", str(tmp_path)]
    assert cli.main(argv + ["--no-recordings", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert (
        "pinv-no-avoidance" in out
        and (tmp_path / "reach-3.json").is_file()
        and (tmp_path / "reach-3.md").is_file()
    )
    assert cli.main(["bench", "reach", "--suite", "nope", "--out", str(tmp_path)]) == 2
    assert "unknown suite 'nope'" in capsys.readouterr().err


# --- bad input -----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(suite="reach-4"), "unknown suite 'reach-4'; the suites are: reach-3"),
        (dict(methods=["rmpflow", "rrt"]), "unknown method 'rrt'; the methods are: rmpflow"),
        (dict(scenarios=0), "the number of scenarios must be an integer >= 1, got 0"),
        (dict(workers=(os.cpu_count() or 1) + 1), "more than this machine's"),
        (dict(backend="slurm"), "unknown backend 'slurm'"),
        (dict(methods=[]), "give at least one method"),
    ],
)
def test_bad_input_raises_the_library_error(kwargs, message, tmp_path):
    args = dict(suite="reach-3", scenarios=1, methods=QUICK) | kwargs
    path = tmp_path / "out.json"
    with pytest.raises(BenchmarkError, match=message) as info:
        run(
            args.pop("suite"),
            args.pop("scenarios"),
            args.pop("methods"),
            json_path=path,
            progress=False,
            **args,
        )
    assert isinstance(info.value, RmpTreeError) and not path.exists()  # refused before anything ran
    with pytest.raises(BenchmarkError):
        scenario("reach-3", -1)


def test_a_ray_address_that_does_not_answer(tmp_path):
    try:
        import ray  # noqa: F401
    except ImportError:
        with pytest.raises(BenchmarkError, match="needs Ray"):
            run("reach-3", 1, ["pinv-no-avoidance"], backend="ray", progress=False)
        return
    with pytest.raises(BackendError, match="no Ray cluster answers at '127.0.0.1:9'"):
        run("reach-3", 1, ["pinv-no-avoidance"], backend="ray", address="127.0.0.1:9", progress=False)


# --- a user's method, failures, interruption -----------------------------------------------------------------


def softer(robot, target, world):
    """A user's method: the rmpflow tree with a longer avoidance range."""
    return presets.reach(robot, target, world=world, influence=0.4)


def test_a_registered_method_runs(registered):
    method = register_method("rmpflow-long-range", softer, "rmpflow, avoidance from 0.4 m")
    assert get_method("rmpflow-long-range") is method
    (record,) = run("reach-3", 1, ["rmpflow-long-range"], progress=False)
    assert record["method"] == "rmpflow-long-range" and record["success"] and record["error"] is None
    with pytest.raises(BenchmarkError, match="registered already"):
        register_method("rmpflow-long-range", softer)
    with pytest.raises(BenchmarkError, match="callable"):
        register_method("broken", None)


def test_a_failing_method_keeps_the_other_results(registered, tmp_path):
    def boom(robot, target, world):
        raise RuntimeError("no tree today")

    register_method("boom", boom)
    path = tmp_path / "partial.json"
    records = run("reach-3", 2, ["pinv-no-avoidance", "boom"], json_path=path, progress=False)
    doc = json.loads(path.read_text())
    assert doc["complete"] and len(doc["scenarios"]) == 4
    failed = [r for r in doc["scenarios"] if r["method"] == "boom"]
    assert [r["error"] for r in failed] == ["RuntimeError: no tree today"] * 2
    assert not any(r["success"] for r in failed)
    assert all(r["error"] is None for r in records if r["method"] == "pinv-no-avoidance")
    assert report.summary(records)[1]["errors"] == 2


def test_an_interrupted_run_keeps_what_finished(registered, tmp_path):
    calls = []

    def interrupted(robot, target, world):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return get_method("pinv-no-avoidance").factory(robot, target, world)

    register_method("interrupted", interrupted)
    path = tmp_path / "partial.json"
    with pytest.raises(KeyboardInterrupt):
        run("reach-3", 3, ["interrupted"], json_path=path, progress=False)
    doc = json.loads(path.read_text())
    assert doc["complete"] is False and doc["interrupted"] == "KeyboardInterrupt"
    assert [r["seed"] for r in doc["scenarios"]] == [0]


def test_a_backend_failure_names_the_partial_results(registered, tmp_path, monkeypatch):
    from rmptree.benchmark import runner

    def dies(jobs, workers, done):
        done(runner._job(*jobs[0]))
        raise BackendError("a worker process died")

    monkeypatch.setattr(runner, "_run_processes", dies)
    path = tmp_path / "partial.json"
    with pytest.raises(BackendError) as info:
        run("reach-3", 2, ["pinv-no-avoidance"], workers=2, json_path=path, progress=False)
    assert info.value.partial == path and len(json.loads(path.read_text())["scenarios"]) == 1


def test_the_guide_example_registers_its_method(registered):
    import re
    from pathlib import Path

    guide = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "benchmarks.md").read_text()
    section = guide.split("## Your own method", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, re.S)
    exec(compile(code, "benchmarks.md", "exec"), {"__name__": "guide_example"})  # not __main__: no run
    (record,) = run("reach-3", 1, ["rmpflow-long-range"], progress=False)
    assert record["success"] and record["method"] == "rmpflow-long-range"


def test_picture_of_a_state_draws_every_shape(tmp_path):
    from rmptree import robots
    from rmptree.benchmark.motion import picture
    from rmptree.world import Box, Capsule, Cylinder, Plane, Sphere, World

    bot = robots.load("panda")
    world = World(
        [
            Box([0.5, 0.0, 0.3], [0.1, 0.2, 0.3]),
            Sphere([0.4, 0.3, 0.5], 0.05),
            Cylinder([0.4, -0.3, 0.5], 0.05, 0.2),
            Capsule([0.3, -0.3, 0.8], [0.5, -0.3, 0.8], 0.03),
            Plane([0, 0, -0.01], [0, 0, 1]),
        ]
    )
    arm, scene = picture._meshes(bot, world, np.zeros(bot.dof))
    assert len(scene) == 4 and len(arm) >= 8  # the plane is unbounded: not drawn
    top = max(t[..., 2].max() for t in arm)
    assert 1.1 < top < 1.4  # the Panda stands upright at q = 0 (flange at 1.03 m): each link is placed
    path = picture.draw_state(bot, world, bot.q0, tmp_path / "state.png", goal=np.eye(4), title="q0")
    assert path.stat().st_size > 5000
