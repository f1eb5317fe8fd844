"""The robot catalogue: ``rmptree.robots.names()`` and ``rmptree.robots.load(name)``.

Each entry is a JSON file in the repository's ``robots/`` folder (or the folder ``$RMPTREE_ROBOTS`` names):

    {"name": "panda", "description": "...", "urdf": "package://example-robot-data/robots/.../panda.urdf",
     "srdf": "package://..." or null, "locked_joints": [...], "q0": [...], "ee_frame": "panda_hand_tcp",
     "spheres": "panda.spheres.json",
     "gripper": {"joints": ["panda_finger_joint1", "panda_finger_joint2"], "open": 0.04, "closed": 0.0}}

Paths that are not ``package://`` URIs are relative to the catalogue folder; ``package://`` resolves against
example-robot-data's installed share folder. ``gripper`` (optional) names the joints of the robot's gripper
and their value (rad or m, each joint) when open and when closed: ``load(name, gripper="open")`` locks them
there (``gripper=`` a number: at that value); without ``gripper=`` they are locked as ``locked_joints`` says.
"""

from __future__ import annotations

import json
import math
import os
from numbers import Real
from pathlib import Path

from .errors import RobotError
from .robot import Robot, closest, resolve_package_uri, share_dirs

_REQUIRED = ("name", "urdf", "q0", "ee_frame")


def catalogue_dir() -> Path:
    """The folder of catalogue entries: ``$RMPTREE_ROBOTS``, else ``robots/`` beside the package."""
    env = os.environ.get("RMPTREE_ROBOTS")
    return Path(env) if env else Path(__file__).resolve().parent.parent / "robots"


def _entries() -> dict[str, Path]:
    folder = catalogue_dir()
    if not folder.is_dir():
        raise RobotError(f"no robot catalogue at {folder} (set RMPTREE_ROBOTS to the robots/ folder)")
    return {
        p.name[: -len(".json")]: p
        for p in sorted(folder.glob("*.json"))
        if not p.name.endswith(".spheres.json")
    }


def names() -> list[str]:
    """The catalogue's robot names."""
    return list(_entries())


def entry(name: str) -> dict:
    """A catalogue entry as a dict, checked; unknown names raise RobotError listing the names."""
    entries = _entries()
    if name not in entries:
        raise RobotError(f"unknown robot {name!r}; the catalogue has: {', '.join(closest(name, entries))}")
    path = entries[name]
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:  # ValueError: also bad JSON, bad UTF-8, huge ints
        raise RobotError(f"robot catalogue entry {path}: not readable JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise RobotError(f"robot catalogue entry {path}: expected a JSON object")
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise RobotError(f"robot catalogue entry {path}: missing {', '.join(missing)}")
    _check_types(data, path)
    data["_path"] = path
    return data


def _check_types(data: dict, path: Path) -> None:
    """Each field of an entry has the type it is read as (else RobotError naming the field)."""

    def bad(key: str, want: str):
        return RobotError(f"robot catalogue entry {path}: {key!r} must be {want}, got {data[key]!r}")

    for key in ("name", "urdf", "ee_frame"):
        if not isinstance(data[key], str) or not data[key].strip():
            raise bad(key, "a non-empty string")
    for key in ("srdf", "spheres"):
        if data.get(key) is not None and not isinstance(data[key], str):
            raise bad(key, "a string or null")
    locked = data.get("locked_joints", [])
    if not isinstance(locked, list) or not all(isinstance(j, str) for j in locked):
        raise bad("locked_joints", "a list of joint names")

    def numbers(value) -> bool:
        return isinstance(value, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        )

    if not numbers(data["q0"]):
        raise bad("q0", "a list of numbers")
    for key in ("acceleration_limit", "jerk_limit"):
        if data.get(key) is not None and not numbers(data[key]):
            raise bad(key, "a list of numbers (one per joint) or null")
    rate = data.get("control_rate")
    if rate is not None and (isinstance(rate, bool) or not isinstance(rate, (int, float))):
        raise bad("control_rate", "a number (Hz) or null")
    gripper = data.get("gripper")
    if gripper is not None:
        want = 'an object {"joints": [names], "open": number, "closed": number} or null'
        if not isinstance(gripper, dict) or set(gripper) != {"joints", "open", "closed"}:
            raise bad("gripper", want)
        joints = gripper["joints"]
        if not (isinstance(joints, list) and joints and all(isinstance(j, str) and j for j in joints)):
            raise bad("gripper", want)
        if not numbers([gripper["open"], gripper["closed"]]):
            raise bad("gripper", want)


def _gripper_value(data: dict, gripper) -> float:
    """The value (rad or m) ``load(..., gripper=...)`` locks the gripper joints of entry ``data`` at."""
    spec = data.get("gripper")
    if spec is None:
        raise RobotError(
            f"{data['name']}: load(..., gripper={gripper!r}): the robot has no gripper in its catalogue entry "
            f"({data['_path']}: no 'gripper' key); robots with one: "
            f"{', '.join(n for n in names() if entry(n).get('gripper') is not None) or 'none'}"
        )
    if isinstance(gripper, str):
        if gripper not in ("open", "closed"):
            raise RobotError(
                f"{data['name']}: gripper must be 'open', 'closed' or a number (rad or m), got {gripper!r}"
            )
        return float(spec[gripper])
    if isinstance(gripper, bool) or not isinstance(gripper, Real) or not math.isfinite(gripper):
        raise RobotError(
            f"{data['name']}: gripper must be 'open', 'closed' or a number (rad or m), got {gripper!r}"
        )
    return float(gripper)


def _locked_joints(data: dict, gripper) -> tuple[str, ...] | dict[str, float | None]:
    """``Robot.from_urdf``'s ``locked_joints`` for entry ``data``: its names, with the gripper's joints at
    the value ``gripper`` asks for (None: the names alone)."""
    names_only = tuple(data.get("locked_joints", ()))
    if gripper is None:
        return names_only
    value = _gripper_value(data, gripper)
    locked: dict[str, float | None] = dict.fromkeys(names_only)
    locked.update(dict.fromkeys(data["gripper"]["joints"], value))
    return locked


def _resolve(value: str, folder: Path) -> Path:
    return resolve_package_uri(value) if value.startswith("package://") else folder / value


def load(name: str, base_pose=None, *, spheres: bool = True, gripper=None) -> Robot:
    """A catalogue robot, standing at ``base_pose`` (4x4, SE3 or translation; default the world origin).

    ``gripper``: None (the entry's locked joints as it gives them: the Panda's fingers closed), "open" or
    "closed" (the entry's ``gripper`` values), or a number (rad or m, every gripper joint at it, within the
    joints' limits: the Panda's fingers 0 to 0.04 m each). The gripper's joints are locked at that value, and
    the collision spheres and meshes of its links go with them. A robot whose entry has no ``gripper``
    raises RobotError.
    """
    data = entry(name)
    folder = data["_path"].parent
    urdf = _resolve(data["urdf"], folder)
    srdf = _resolve(data["srdf"], folder) if data.get("srdf") else None
    sphere_file = _resolve(data["spheres"], folder) if spheres and data.get("spheres") else None
    return Robot.from_urdf(
        urdf,
        package_dirs=share_dirs(),
        locked_joints=_locked_joints(data, gripper),
        base_pose=base_pose,
        q0=data["q0"],
        ee_frame=data["ee_frame"],
        spheres=sphere_file,
        srdf=srdf,
        name=data["name"],
        acceleration_limit=data.get("acceleration_limit"),
        jerk_limit=data.get("jerk_limit"),
        control_rate=data.get("control_rate"),
    )
