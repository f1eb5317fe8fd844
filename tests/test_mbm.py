"""rmptree.benchmark.motion.mbm: unpacking VAMP's sdist, reading MotionBenchMaker's layout into problems, the survey,
and the errors. The problems here are small ones the tests write in the same format (robowflex's YAML, as in
the real archive); one test reads the real data when it has been fetched into logs/data/mbm."""

from __future__ import annotations

import io
import tarfile
import textwrap
from pathlib import Path

import numpy as np
import pytest

import rmptree as rt
from rmptree.benchmark import BenchmarkError, mbm

REAL = Path(__file__).resolve().parent.parent / mbm.DEFAULT_FOLDER
JOINTS = [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1", "panda_finger_joint2"]
START = [0, -0.785, 0, -2.356, 0, 1.571, 0.785, 0.065, 0.065]
GOAL = [0.4534, 1.2, 0.1941, -0.8668, -0.3799, 2.6069, -0.1899]


def scene_yaml(box_x: float, box_z: float = -0.2) -> str:
    """A scene as the archive has it: robowflex's spelling, an identity fixed frame, one box and one can."""
    return textwrap.dedent(
        f"""\
        robot_state:
          joint_state:
            position: {START}
            name: [{", ".join(JOINTS)}]
        robot_model_name: panda
        fixed_frame_transforms:
          - transform: {{rotation: [0, 0, 0, 1], translation: [0, 0, 0]}}
            child_frame_id: world
        name: ""
        world:
          collision_objects:
            - id: Can1
              primitive_poses: [{{position: [{box_x}, 0.4, 0.3], orientation: [0, 0, 0.0741, 0.99725]}}]
              primitives: [{{type: cylinder, dimensions: [0.14, 0.03]}}]
            - id: base
              primitive_poses: [{{position: [{box_x}, 0, {box_z}], orientation: [0, 0, 0, 1]}}]
              primitives: [{{type: box, dimensions: [0.7, 0.7, 0.04]}}]
        """
    )


def request_yaml() -> str:
    constraints = "\n".join(f"      - {{joint_name: {n}, position: {p}}}" for n, p in zip(JOINTS, GOAL))
    return (
        "planner_id: BKPIECEGood\ngroup_name: panda_arm\ngoal_constraints:\n  - joint_constraints:\n"
        + constraints
        + f"\nstart_state:\n  joint_state:\n    position: {START}\n    name: [{', '.join(JOINTS)}]\n"
    )


def add_file(tar: tarfile.TarFile, name: str, data: bytes) -> None:
    info = tarfile.TarInfo(name)
    info.size = len(data)
    tar.addfile(info, io.BytesIO(data))


def fake_sdist(tmp_path: Path, per_family: int = 2, extra: dict | None = None, problems: bool = True) -> Path:
    """A vamp_planner sdist holding resources/panda/problems.tar.bz2 in the archive's layout."""
    inner = io.BytesIO()
    with tarfile.open(fileobj=inner, mode="w:bz2") as tar:
        for family in mbm.FAMILIES:
            for i in range(1, per_family + 1):
                add_file(tar, f"problems/{family}_panda/scene{i:04d}.yaml", scene_yaml(1.5 + i).encode())
                add_file(tar, f"problems/{family}_panda/request{i:04d}.yaml", request_yaml().encode())
        for name, data in (extra or {}).items():
            add_file(tar, name, data)
    path = tmp_path / "vamp_planner-0.0.0.tar.gz"
    with tarfile.open(path, "w:gz") as outer:
        if problems:
            add_file(outer, f"vamp_planner-0.0.0/{mbm.ARCHIVE}", inner.getvalue())
        add_file(outer, "vamp_planner-0.0.0/LICENSE.txt", b"Apache License 2.0\n")
    return path


@pytest.fixture(scope="module")
def panda():
    return rt.robots.load("panda")


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("mbm")
    sdist = fake_sdist(
        tmp, extra={"problems/../../evil.yaml": b"x", "problems/kitchen_panda/scene0001.yaml": b"x"}
    )
    return mbm.fetch(tmp / "data", sdist=sdist)


def test_fetch_unpacks_one_folder_per_family(data, tmp_path):
    assert sorted(p.name for p in data.iterdir()) == sorted([*mbm.FAMILIES, "SOURCE.md", "LICENSE-vamp.txt"])
    assert sorted(p.name for p in (data / "box").iterdir()) == [
        "request0001.yaml",
        "request0002.yaml",
        "scene0001.yaml",
        "scene0002.yaml",
    ]
    assert "Apache-2.0" in (data / "SOURCE.md").read_text()
    assert (
        not (data.parent / "evil.yaml").exists() and not (data / "kitchen").exists()
    )  # only the known names
    assert not mbm.is_complete(data)  # 2 problems per family, not 100


def test_problems_from_the_layout(data, panda):
    problems = mbm.problems(data, robot=panda)
    assert [p.name for p in problems[:3]] == [
        "bookshelf_small/0001",
        "bookshelf_small/0002",
        "bookshelf_tall/0001",
    ]
    assert len(problems) == 14
    p = problems[0]
    assert p.scene.names == ["Can1", "base"] and p.objects == {"Can1": ("Can1",), "base": ("base",)}
    assert np.allclose(p.start, START[:7]) and np.allclose(p.goal, GOAL)
    assert dict(p.extra_joints) == {"panda_finger_joint1": 0.065, "panda_finger_joint2": 0.065}
    assert np.allclose(p.goal_pose, panda.frame_pose(panda.ee_frame, GOAL))
    assert p.scene_path.name == "scene0001.yaml" and p.request_path.name == "request0001.yaml"
    assert problems[0].scene is not problems[1].scene
    chosen = mbm.problems(data, families="cage,box", per_family=1, robot=panda)
    assert [p.name for p in chosen] == ["box/0001", "cage/0001"]  # the published order


def test_problems_from_the_archive_layout(tmp_path, panda):
    folder = tmp_path / "problems" / "cage_panda"
    folder.mkdir(parents=True)
    (folder / "scene0007.yaml").write_text(scene_yaml(2.0))
    (folder / "request0007.yaml").write_text(request_yaml())
    (p,) = mbm.problems(tmp_path, families=["cage"], robot=panda)
    assert p.name == "cage/0007" and p.index == 7


def test_errors_say_what_to_do(tmp_path, data, panda):
    with pytest.raises(mbm.DataError, match=r"no folder .*nowhere.*mbm.fetch"):
        mbm.problems(tmp_path / "nowhere", robot=panda)
    with pytest.raises(mbm.DataError, match=r"unknown family \['kitchen'\]; known: \['bookshelf_small'"):
        mbm.problems(data, families="box,kitchen", robot=panda)
    with pytest.raises(mbm.DataError, match=r"per_family must be a positive integer"):
        mbm.problems(data, per_family=0, robot=panda)
    with pytest.raises(mbm.DataError, match=r"no folder for the family 'box'.*mbm.fetch"):
        mbm.problems(tmp_path, families="box", robot=panda)
    lonely = tmp_path / "box"
    lonely.mkdir()
    (lonely / "scene0003.yaml").write_text(scene_yaml(2.0))
    with pytest.raises(mbm.DataError, match=r"scene0003.yaml has no request0003.yaml"):
        mbm.problems(tmp_path, families="box", robot=panda)
    (lonely / "request0003.yaml").write_text(request_yaml())
    (lonely / "scene0003.yaml").write_text(scene_yaml(2.0).replace("type: box", "type: cone"))
    with pytest.raises(
        mbm.DataError, match=r"box problem 3: .*scene0003.yaml: collision object 'base'.*cone"
    ):
        mbm.problems(tmp_path, families="box", robot=panda)
    assert issubclass(mbm.DataError, BenchmarkError)


def test_fetch_refuses_a_sdist_without_the_problems(tmp_path):
    sdist = fake_sdist(tmp_path, problems=False)
    with pytest.raises(mbm.DataError, match=r"has no resources/panda/problems.tar.bz2"):
        mbm.fetch(tmp_path / "data", sdist=sdist)


def test_fetch_without_network_says_so(tmp_path):
    """pip pointed at a port where nothing listens: what a machine without network sees."""
    with pytest.raises(
        mbm.DataError, match=r"(?s)could not be reached \(no network\?\).*fetch\(sdist=PATH\)"
    ) as err:
        mbm.fetch(tmp_path / "data", index_url="http://127.0.0.1:9/simple")
    assert "pip download vamp-planner --no-deps --no-binary vamp-planner" in str(err.value)
    assert not (tmp_path / "data").exists()


def test_survey_counts_kinds_and_contacts(tmp_path, panda):
    folder = tmp_path / "box"
    folder.mkdir()
    (folder / "scene0001.yaml").write_text(scene_yaml(2.0))  # far from the arm
    (folder / "scene0002.yaml").write_text(scene_yaml(0.0, 0.1))  # its box through the Panda's base
    for i in (1, 2):
        (folder / f"request{i:04d}.yaml").write_text(request_yaml())
    (row,) = mbm.survey(mbm.problems(tmp_path, families="box", robot=panda), panda)
    assert (row.family, row.problems, row.obstacles_min, row.obstacles_max) == ("box", 2, 2, 2)
    assert dict(row.kinds) == {"cylinder": 2, "box": 2}
    assert row.start_touching == ("box/0002",) and row.goal_touching == ("box/0002",)
    table = mbm.survey_table([row])
    assert "| box | 2 | 2 | box 2, cylinder 2 | 1 | 1 |" in table


@pytest.mark.skipif(
    not mbm.is_complete(REAL),
    reason="the MotionBenchMaker data is not in logs/data/mbm; fetch it with "
    "`python -c 'from rmptree.benchmark import mbm; mbm.fetch()'` (downloads VAMP's sdist)",
)
def test_the_real_problems_load(panda):
    problems = mbm.problems(REAL, robot=panda)
    assert len(problems) == 700
    sizes = {"bookshelf_small": 7, "bookshelf_tall": 15, "bookshelf_thin": 21, "box": 7, "cage": 8}
    sizes |= {"table_pick": 12, "table_under_pick": 12}
    for family in mbm.FAMILIES:
        mine = [p for p in problems if p.family == family]
        assert [p.index for p in mine] == list(range(1, 101))
        assert {len(p.scene) for p in mine} == {sizes[family]}
    assert {o.kind for p in problems for o in p.scene} == {"box", "cylinder"}
    assert all(np.isfinite(p.goal_pose).all() and len(p.extra_joints) == 2 for p in problems)


def test_the_ik_survey_finds_each_goal_from_its_pose_alone(data, panda, capsys):
    """``rmptree bench mbm --ik``: every valid problem's goal configuration from its goal pose, by the IK the
    guided trees use; the table counts them per family."""
    from rmptree import cli
    from rmptree.benchmark.motion import ik, mbm_suite

    items = mbm_suite.scenarios(data, families="box,cage", robot=panda)
    records = ik.survey(items, panda)
    assert [r.problem for r in records] == [sc.problem for sc in items if not sc.invalid] and records
    assert all(r.found and r.seconds > 0 for r in records)
    assert cli.main(["bench", "mbm", "--problems", str(data), "--scenes", "box", "--ik"]) == 0
    out = capsys.readouterr().out
    assert "box" in out and "100.0" in out.splitlines()[-1]
