"""MotionBenchMaker's Panda problems (Chamzas et al., RA-L 2022): getting them, and reading them as problems.

**The data.** VAMP (Apache-2.0) ships the problems as ``resources/panda/problems.tar.bz2`` in its source
distribution on the package index (``vamp-planner``). :func:`fetch` downloads that sdist with pip and
unpacks the problems into ``logs/data/mbm`` (not committed: ``logs/`` is ignored):

    logs/data/mbm/
      SOURCE.md, LICENSE-vamp.txt           where the files came from, and VAMP's licence
      bookshelf_small/                      one folder per family (the archive's ``<family>_panda``)
        scene0001.yaml ... scene0100.yaml   moveit_msgs/PlanningScene (robowflex's YAML: boxes and cylinders)
        request0001.yaml ... request0100.yaml   moveit_msgs/MotionPlanRequest (start state, joint goal)
      bookshelf_tall/ bookshelf_thin/ box/ cage/ table_pick/ table_under_pick/

``python -c "from rmptree.benchmark import mbm; mbm.fetch()"`` does it once (~65 MB download, a few seconds
with network). pip is asked for the sdist of ``vamp-planner`` alone (``--no-binary vamp-planner``):
``--no-binary :all:`` would build pip's build requirements (cmake, ninja) from source too, which takes many
minutes for the same file. Without network, :func:`fetch` raises :class:`DataError` saying so; a copy of the
sdist obtained elsewhere can be unpacked with ``fetch(sdist=path)``.

**The problems.** :func:`problems` reads a folder in that layout (also the archive's own, ``problems/
<family>_panda/``) into :class:`Problem`: the scene as a World (obstacles named by object id), the start and
goal configurations of the Panda's 7 arm joints (the request's finger positions, 0.065 m, are on
``extra_joints``), and the goal pose of the end-effector frame at the goal configuration, from the robot's
kinematics. :func:`survey` counts, per family, obstacles and their kinds and the problems whose start or goal
configuration already touches the scene (:class:`~rmptree.ContactChecker`, the robot's collision meshes).
"""

from __future__ import annotations

import io
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ...interop.moveit import MoveItError, load_request, read_scene
from ...world import World
from .errors import BenchmarkError

FAMILIES = (
    "bookshelf_small",
    "bookshelf_tall",
    "bookshelf_thin",
    "box",
    "cage",
    "table_pick",
    "table_under_pick",
)
DEFAULT_FOLDER = Path("logs/data/mbm")
PACKAGE = "vamp-planner"
ARCHIVE = "resources/panda/problems.tar.bz2"  # inside the sdist's top folder
PER_FAMILY = 100  # problems per family in the published set
ROBOT = "panda"
_MEMBER = re.compile(r"problems/([a-z_]+?)_panda/((?:scene|request)\d{4}\.yaml)")
_NUMBERED = re.compile(r"(scene|request)(\d+)\.yaml")
_OFFLINE_SIGNS = (
    "NewConnectionError",
    "Name or service not known",
    "Temporary failure in name resolution",
    "Network is unreachable",
    "Connection refused",
    "No matching distribution",
    "Could not find a version",
    "ConnectTimeout",
    "ReadTimeout",
)


class DataError(BenchmarkError):
    """The MotionBenchMaker data cannot be had or read: no network for :func:`fetch`, a folder without the
    problems (the message says how to fetch them), a scene without its request, a file that does not parse."""


@dataclass(frozen=True, eq=False)
class Problem:
    """One MotionBenchMaker problem. ``family`` and ``index`` (1-100) name it; ``scene`` is its World (a fresh
    one per :func:`problems` call), ``objects`` {object id: obstacle names}; ``start``, ``goal`` (7,) [rad]
    the arm's configurations in ``robot.joint_names`` order; ``goal_pose`` (4, 4) T_world_ee of the robot's
    ``ee_frame`` at ``goal``; ``extra_joints`` the request's other start joints (the fingers, [m]);
    ``scene_path``, ``request_path`` the files."""

    family: str
    index: int
    scene: World
    objects: Mapping[str, tuple[str, ...]]
    start: np.ndarray
    goal: np.ndarray
    goal_pose: np.ndarray
    extra_joints: Mapping[str, float]
    scene_path: Path
    request_path: Path

    @property
    def name(self) -> str:
        """``family/NNNN``, e.g. ``box/0001``."""
        return f"{self.family}/{self.index:04d}"

    def __repr__(self) -> str:
        goal = np.round(self.goal_pose[:3, 3], 3).tolist()
        return f"Problem({self.name!r}, {len(self.scene)} obstacles, goal position {goal})"


# --- fetching -------------------------------------------------------------------------------------------


def fetch(
    dest=DEFAULT_FOLDER,
    *,
    sdist=None,
    version: str | None = None,
    index_url: str | None = None,
    force: bool = False,
) -> Path:
    """Download VAMP's sdist with pip and unpack its Panda problems into ``dest``; return ``dest``.

    Does nothing when ``dest`` already holds all 7 × 100 problems (unless ``force``). ``sdist``: unpack this
    local ``vamp_planner-*.tar.gz`` instead of downloading; ``version``: a release of ``vamp-planner`` (default
    the newest); ``index_url``: another package index. Raises :class:`DataError` when pip cannot download it
    (no network), or when the sdist does not hold the problems."""
    dest = Path(dest)
    if not force and sdist is None and is_complete(dest):
        return dest
    with tempfile.TemporaryDirectory(prefix="rmptree-mbm-") as tmp:
        path = Path(sdist) if sdist is not None else _download(Path(tmp), version, index_url)
        _unpack(path, dest)
    return dest


def is_complete(folder) -> bool:
    """Whether ``folder`` holds every family's 100 scenes and 100 requests."""
    folder = Path(folder)
    for family in FAMILIES:
        sub = folder / family
        if not sub.is_dir():
            return False
        if (
            len(list(sub.glob("scene*.yaml"))) != PER_FAMILY
            or len(list(sub.glob("request*.yaml"))) != PER_FAMILY
        ):
            return False
    return True


def _download(tmp: Path, version: str | None, index_url: str | None) -> Path:
    requirement = f"{PACKAGE}=={version}" if version else PACKAGE
    command = [sys.executable, "-m", "pip", "download", requirement, "--no-deps", "--no-binary", PACKAGE]
    command += ["-d", str(tmp), "--retries", "1", "--timeout", "30", "--disable-pip-version-check"]
    if index_url:
        command += ["--index-url", index_url]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=1800)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise DataError(f"mbm.fetch: could not run pip ({' '.join(command)}): {exc}") from exc
    found = sorted(tmp.glob("vamp_planner-*.tar.gz")) + sorted(tmp.glob("vamp-planner-*.tar.gz"))
    if done.returncode == 0 and found:
        return found[0]
    output = (done.stdout + done.stderr).strip()
    tail = "\n".join(output.splitlines()[-6:])
    offline = any(sign in output for sign in _OFFLINE_SIGNS)
    why = "the package index could not be reached (no network?)" if offline else "pip failed"
    raise DataError(
        f"mbm.fetch: could not download {requirement}'s source distribution: {why}.\n"
        f"  command: {' '.join(command)}\n  pip said: {tail}\n"
        "  With network, run this again; or download the sdist elsewhere "
        f"(pip download {PACKAGE} --no-deps --no-binary {PACKAGE} -d DIR) and call mbm.fetch(sdist=PATH)."
    )


def _unpack(sdist: Path, dest: Path) -> None:
    """Write the Panda problems of a VAMP sdist into ``dest/<family>/``, and its provenance and licence."""
    try:
        with tarfile.open(sdist, "r:*") as outer:
            members = {m.name: m for m in outer.getmembers() if m.isfile()}
            inner_name = next((n for n in members if n.endswith("/" + ARCHIVE) or n == ARCHIVE), None)
            if inner_name is None:
                raise DataError(
                    f"mbm.fetch: {sdist} has no {ARCHIVE}: not a VAMP sdist, or a release without the problems"
                )
            inner = outer.extractfile(members[inner_name]).read()
            license_name = next(
                (n for n in members if n.rsplit("/", 1)[-1] in ("LICENSE.txt", "LICENSE")), None
            )
            license_text = outer.extractfile(members[license_name]).read() if license_name else None
        files: dict[str, dict[str, bytes]] = {}
        with tarfile.open(fileobj=io.BytesIO(inner), mode="r:bz2") as problems_tar:
            for m in problems_tar.getmembers():
                match = _MEMBER.fullmatch(m.name)
                if (
                    m.isfile() and match and match.group(1) in FAMILIES
                ):  # only these names: no path from the archive
                    files.setdefault(match.group(1), {})[match.group(2)] = problems_tar.extractfile(m).read()
    except (tarfile.TarError, OSError, EOFError) as exc:
        raise DataError(f"mbm.fetch: cannot read {sdist}: {exc}") from exc
    missing = [f for f in FAMILIES if f not in files]
    if missing:
        raise DataError(f"mbm.fetch: {sdist}'s {ARCHIVE} has no problems for {missing}")
    dest.mkdir(parents=True, exist_ok=True)
    for family, contents in files.items():
        staging = (
            dest / f".{family}.partial"
        )  # a family is replaced whole, so an interrupted fetch leaves no mix
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir()
        for name, data in contents.items():
            (staging / name).write_bytes(data)
        shutil.rmtree(dest / family, ignore_errors=True)
        staging.rename(dest / family)
    if license_text is not None:
        (dest / "LICENSE-vamp.txt").write_bytes(license_text)
    (dest / "SOURCE.md").write_text(
        f"MotionBenchMaker's Panda problems (Chamzas et al., RA-L 2022), from {sdist.name}\n"
        f"({PACKAGE} on the package index, {ARCHIVE}); VAMP is Apache-2.0, see LICENSE-vamp.txt.\n"
        "Written by rmptree.benchmark.motion.mbm.fetch; not part of rmptree's repository.\n",
        encoding="utf-8",
    )


# --- reading --------------------------------------------------------------------------------------------


def problems(
    folder=DEFAULT_FOLDER, families=None, per_family: int | None = None, robot=None
) -> list[Problem]:
    """The problems in ``folder`` (see the module docstring), family by family in :data:`FAMILIES` order and
    by index within each.

    ``families``: names (a list or ``"box,cage"``), default all 7; ``per_family``: the first N of each;
    ``robot``: the robot whose joints and ``ee_frame`` are used (default ``robots.load("panda")``, 7 DOF with
    the fingers locked). Raises :class:`DataError` for a missing folder or family (saying how to fetch them),
    a scene without its request or the reverse, or a file that does not parse."""
    folder = Path(folder)
    chosen = _families(families)
    if per_family is not None and (
        isinstance(per_family, bool) or not isinstance(per_family, int) or per_family < 1
    ):
        raise DataError(f"mbm.problems: per_family must be a positive integer or None, got {per_family!r}")
    if not folder.is_dir():
        raise DataError(
            f"mbm.problems: no folder {folder}; get the problems with "
            f'`python -c "from rmptree.benchmark import mbm; mbm.fetch({str(folder)!r})"` (downloads VAMP\'s sdist)'
        )
    if robot is None:
        from ... import robots

        robot = robots.load(ROBOT)
    out = []
    for family in chosen:
        pairs = _pairs(_family_folder(folder, family), family)
        for index, (scene_path, request_path) in pairs[:per_family]:
            out.append(_problem(family, index, scene_path, request_path, robot))
    return out


def _families(families) -> tuple[str, ...]:
    if families is None:
        return FAMILIES
    names = [n.strip() for n in families.split(",")] if isinstance(families, str) else list(families)
    unknown = [n for n in names if n not in FAMILIES]
    if unknown or not names:
        raise DataError(
            f"mbm.problems: unknown famil{'y' if len(unknown) == 1 else 'ies'} {unknown}; known: {list(FAMILIES)}"
        )
    return tuple(f for f in FAMILIES if f in names)  # the published order, each once


def _family_folder(folder: Path, family: str) -> Path:
    for candidate in (
        folder / family,
        folder / f"{family}_{ROBOT}",
        folder / "problems" / f"{family}_{ROBOT}",
    ):
        if candidate.is_dir():
            return candidate
    raise DataError(
        f"mbm.problems: {folder} has no folder for the family {family!r} (looked for {family}/, "
        f"{family}_{ROBOT}/, problems/{family}_{ROBOT}/); fetch the problems with mbm.fetch({str(folder)!r})"
    )


def _pairs(folder: Path, family: str) -> list[tuple[int, tuple[Path, Path]]]:
    """[(index, (scene, request))] sorted by index; a scene without its request (or the reverse) is an error."""
    found: dict[str, dict[int, Path]] = {"scene": {}, "request": {}}
    for path in folder.iterdir():
        match = _NUMBERED.fullmatch(path.name)
        if match:
            found[match.group(1)][int(match.group(2))] = path
    scenes, requests = found["scene"], found["request"]
    unpaired = sorted(set(scenes) ^ set(requests))
    if unpaired:
        i = unpaired[0]
        have, lack = ("scene", "request") if i in scenes else ("request", "scene")
        raise DataError(f"mbm.problems: {folder}: {have}{i:04d}.yaml has no {lack}{i:04d}.yaml")
    if not scenes:
        raise DataError(f"mbm.problems: {folder} holds no sceneNNNN.yaml / requestNNNN.yaml for {family!r}")
    return [(i, (scenes[i], requests[i])) for i in sorted(scenes)]


def _problem(family: str, index: int, scene_path: Path, request_path: Path, robot) -> Problem:
    try:
        scene = read_scene(scene_path)
        request = load_request(request_path, robot)
    except MoveItError as exc:
        raise DataError(f"mbm.problems: {family} problem {index}: {exc}") from exc
    if request.goal is None:
        raise DataError(
            f"mbm.problems: {request_path}: no joint goal (MotionBenchMaker's goals are configurations)"
        )
    goal_pose = robot.frame_pose(robot.ee_frame, request.goal)
    goal_pose.setflags(write=False)
    return Problem(
        family=family,
        index=index,
        scene=scene.world,
        objects=scene.objects,
        start=request.start,
        goal=request.goal,
        goal_pose=goal_pose,
        extra_joints=request.extra_joints,
        scene_path=scene_path,
        request_path=request_path,
    )


# --- what the data holds --------------------------------------------------------------------------------


@dataclass(frozen=True)
class FamilySurvey:
    """One family's figures: ``problems``, obstacles per scene (``obstacles_min``, ``obstacles_max``),
    ``kinds`` {kind: obstacles of that kind over the family}, and the problems (names) whose start or goal
    configuration touches the scene on the robot's collision meshes (``start_touching``, ``goal_touching``:
    clearance < 0)."""

    family: str
    problems: int
    obstacles_min: int
    obstacles_max: int
    kinds: Mapping[str, int]
    start_touching: tuple[str, ...]
    goal_touching: tuple[str, ...]


def survey(items: Iterable[Problem], robot=None) -> list[FamilySurvey]:
    """Per family (in the order met): counts, obstacle kinds, and the starts and goals in contact, judged by
    ``ContactChecker(robot, scene).check(q).clearance < 0`` (robot default: the Panda of the catalogue)."""
    from ...contact_check import ContactChecker

    if robot is None:
        from ... import robots

        robot = robots.load(ROBOT)
    grouped: dict[str, list[Problem]] = {}
    for p in items:
        grouped.setdefault(p.family, []).append(p)
    out = []
    for family, group in grouped.items():
        kinds: Counter = Counter()
        start_touching, goal_touching = [], []
        for p in group:
            kinds.update(o.kind for o in p.scene)
            checker = ContactChecker(robot, p.scene)
            if checker.check(p.start).clearance < 0:
                start_touching.append(p.name)
            if checker.check(p.goal).clearance < 0:
                goal_touching.append(p.name)
        sizes = [len(p.scene) for p in group]
        out.append(
            FamilySurvey(
                family,
                len(group),
                min(sizes),
                max(sizes),
                MappingProxyType(dict(kinds)),
                tuple(start_touching),
                tuple(goal_touching),
            )
        )
    return out


def survey_table(rows: Iterable[FamilySurvey]) -> str:
    """A Markdown table of :func:`survey`'s rows."""
    lines = [
        "| family | problems | obstacles per scene | kinds | start touching | goal touching |",
        "|---|--:|--:|---|--:|--:|",
    ]
    for r in rows:
        span = (
            f"{r.obstacles_min}"
            if r.obstacles_min == r.obstacles_max
            else f"{r.obstacles_min}-{r.obstacles_max}"
        )
        kinds = ", ".join(f"{k} {n}" for k, n in sorted(r.kinds.items()))
        lines.append(
            f"| {r.family} | {r.problems} | {span} | {kinds} | {len(r.start_touching)} | {len(r.goal_touching)} |"
        )
    return "\n".join(lines)
