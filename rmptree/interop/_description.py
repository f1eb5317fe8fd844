"""The Isaac Sim / Lula robot description YAML: read (with a check against a robot), written, and a robot built
from it. See :mod:`rmptree.interop.isaac`."""

from __future__ import annotations

import dataclasses
import math
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError, ParameterError, RobotError, ShapeError, UnknownFrameError
from ..robot import Robot, closest
from ..spheres import SphereSet
from ._yaml import (
    Ignored,
    IsaacConfigWarning,
    as_list,
    as_mapping,
    as_name,
    as_number,
    as_numbers,
    describe,
    read_document,
    warn_unknown,
    yaml_float,
    yaml_floats,
    yaml_name,
)

# Robot description keys read but not used.
UNUSED_DESCRIPTION_KEYS: dict[str, str] = {
    "api_version": "the version of Isaac's file format (read as 1.0)",
    "composite_task_spaces": "rmptree builds its task spaces as tree nodes, not from the description",
}


# --- the robot description ------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RobotDescription:
    """An Isaac Sim / Lula robot description, read (:func:`load_robot_description`).

    - ``cspace`` (n,): the c-space joint names, in the file's order
    - ``default_q`` (n,) rad or None: the default configuration (the posture target), in ``cspace`` order
    - ``spheres``: the collision spheres as a :class:`~rmptree.spheres.SphereSet` (centres in each link's
      URDF frame, m), for ``robot.set_spheres``; None when the file has none
    - ``fixed_joints``: {URDF joint: value} from ``cspace_to_urdf_rules`` (joints held fixed, rad or m)
    - ``root_link``, ``acceleration_limits`` (n,) rad/s², ``jerk_limits`` (n,) rad/s³: as given, or None
    - ``ignored``: the keys not used, with why; ``source``: the file
    - ``robot``, ``robot_order``: set when checked against a robot (:meth:`for_robot`): the robot's name and
      the index array with ``q_robot = q_cspace[robot_order]`` (the identity when the orders agree)
    """

    cspace: tuple[str, ...]
    default_q: np.ndarray | None
    spheres: SphereSet | None
    fixed_joints: dict[str, float] = field(default_factory=dict)
    root_link: str | None = None
    acceleration_limits: np.ndarray | None = None
    jerk_limits: np.ndarray | None = None
    ignored: tuple[Ignored, ...] = ()
    source: str | None = None
    robot: str | None = None
    robot_order: np.ndarray | None = None

    @property
    def dof(self) -> int:
        """The number of c-space joints."""
        return len(self.cspace)

    @property
    def reordered(self) -> bool:
        """Whether the robot's joint order differs from the file's (only known after :meth:`for_robot`)."""
        return self.robot_order is not None and not np.array_equal(self.robot_order, np.arange(self.dof))

    def to_robot(self, values, name: str = "values") -> np.ndarray:
        """Per-joint ``values`` (n,) in the file's c-space order, in the robot's joint order."""
        arr = np.asarray(values, dtype=float)
        if arr.shape != (self.dof,):
            raise ShapeError(
                f"{name}: expected {self.dof} values (one per c-space joint), got shape {arr.shape}"
            )
        return arr.copy() if self.robot_order is None else arr[self.robot_order]

    def from_robot(self, values, name: str = "values") -> np.ndarray:
        """Per-joint ``values`` (n,) in the robot's joint order, in the file's c-space order."""
        arr = np.asarray(values, dtype=float)
        if arr.shape != (self.dof,):
            raise ShapeError(f"{name}: expected {self.dof} values (one per joint), got shape {arr.shape}")
        if self.robot_order is None:
            return arr.copy()
        out = np.empty_like(arr)
        out[self.robot_order] = arr
        return out

    def for_robot(self, robot: Robot) -> RobotDescription:
        """This description checked against ``robot``: every c-space joint is one of the robot's joints and
        every joint the robot moves is in the c-space (the order may differ: ``robot_order`` gives the
        permutation), no fixed joint is one the robot moves, and every sphere link is one of its links.
        Raises :class:`~rmptree.errors.UnknownFrameError` (listing the closest names) or
        :class:`~rmptree.errors.RobotError`; returns the checked copy (its spheres carry the robot's name)."""
        if not isinstance(robot, Robot):
            raise ParameterError(f"for_robot needs an rmptree Robot, got {type(robot).__name__}")
        where = f"{self.source}: " if self.source else ""
        joints = list(robot.joint_names)
        for name in self.cspace:
            if name not in joints:
                raise UnknownFrameError(
                    f"{where}cspace joint {name!r} is not a joint of {robot.name} (which moves "
                    f"{len(joints)}); closest: {', '.join(closest(name, joints))}"
                )
        extra = [j for j in joints if j not in self.cspace]
        if extra:
            raise RobotError(
                f"{where}{robot.name} moves joint(s) the cspace does not list: {', '.join(extra)}; lock them "
                "(Robot.from_urdf(..., locked_joints=[...]), or interop.robot_from_isaac) or add them to cspace"
            )
        moved = [j for j in self.fixed_joints if j in joints]
        if moved:
            raise RobotError(
                f"{where}cspace_to_urdf_rules fixes {', '.join(moved)}, but {robot.name} moves them"
            )
        spheres = self.spheres
        if spheres is not None:
            links = robot.link_names()
            for name in spheres.link_names():
                if name not in links:
                    raise UnknownFrameError(
                        f"{where}collision_spheres: link {name!r} ({spheres.links.count(name)} spheres) is not "
                        f"a link of {robot.name}; closest: {', '.join(closest(name, links))}"
                    )
            spheres = dataclasses.replace(spheres, robot=robot.name)
        if self.root_link is not None and self.root_link not in robot.frames():
            warnings.warn(
                f"{where}root_link {self.root_link!r} is not a frame of {robot.name}; closest: "
                f"{', '.join(closest(self.root_link, robot.frames(), 4))} (spheres are in link frames, so "
                "they are unaffected; the robot's base is robot.base_pose)",
                IsaacConfigWarning,
                stacklevel=2,
            )
        order = np.array([self.cspace.index(j) for j in joints], dtype=int)
        return dataclasses.replace(self, spheres=spheres, robot=robot.name, robot_order=order)

    def __repr__(self) -> str:
        spheres = "no spheres" if self.spheres is None else f"{len(self.spheres)} spheres"
        fixed = f", {len(self.fixed_joints)} fixed joints" if self.fixed_joints else ""
        robot = f", checked against '{self.robot}'" if self.robot else ""
        return f"RobotDescription({self.dof} c-space joints, {spheres}{fixed}{robot})"


def _spheres(value, label: str) -> tuple[list[str], list, list]:
    """(links, centres, radii) from ``collision_spheres``: a list of {link: [{center, radius}, ...]} (Isaac's
    form) or one mapping {link: [...]}. A link given as null (or an empty list) has no spheres."""
    if isinstance(value, dict):
        entries = [(name, spheres, f"collision_spheres.{name}") for name, spheres in value.items()]
    else:
        entries = []
        for i, item in enumerate(as_list(value, "collision_spheres", label)):
            if not isinstance(item, dict) or len(item) != 1:
                raise ConfigError(
                    f"{label}: 'collision_spheres[{i}]' must be one 'link: [spheres]' entry, got {describe(item)}"
                )
            name, spheres = next(iter(item.items()))
            entries.append((name, spheres, f"collision_spheres[{i}].{name}"))
    links, centers, radii = [], [], []
    for name, spheres, key in entries:
        as_name(name, f"{key} (a link name)", label)
        if spheres is None:
            continue
        for k, sphere in enumerate(as_list(spheres, key, label)):
            skey = f"{key}[{k}]"
            sphere = as_mapping(sphere, skey, label)
            for need in ("center", "radius"):
                if need not in sphere:
                    raise ConfigError(f"{label}: '{skey}' has no '{need}'")
            unknown = sorted(str(s) for s in set(sphere) - {"center", "radius"})
            if unknown:
                raise ConfigError(
                    f"{label}: '{skey}' has unknown key(s) {unknown}; a sphere has center, radius"
                )
            c = as_numbers(sphere["center"], f"{skey}.center", label)
            if c.shape != (3,):
                raise ConfigError(f"{label}: '{skey}.center' must be [x, y, z], got {len(c)} values")
            r = as_number(sphere["radius"], f"{skey}.radius", label)
            if r <= 0:
                raise ConfigError(f"{label}: '{skey}.radius' must be > 0 (m), got {r}")
            links.append(name)
            centers.append(c)
            radii.append(r)
    return links, centers, radii


def _fixed_rules(value, label: str, ignored: list[Ignored]) -> dict[str, float]:
    fixed = {}
    for i, rule in enumerate(as_list(value, "cspace_to_urdf_rules", label)):
        key = f"cspace_to_urdf_rules[{i}]"
        rule = as_mapping(rule, key, label)
        name = as_name(rule.get("name"), f"{key}.name", label)
        kind = rule.get("rule", "fixed")
        if kind != "fixed":
            ignored.append(Ignored(f"{key} ({name})", f"unknown rule {kind!r}: only 'fixed' is read"))
            continue
        if "value" not in rule:
            raise ConfigError(f"{label}: '{key}' ({name}) is a fixed rule without a 'value'")
        fixed[name] = as_number(rule["value"], f"{key}.value", label)
    return fixed


_DESCRIPTION_KEYS = (
    "cspace",
    "default_q",
    "root_link",
    "collision_spheres",
    "cspace_to_urdf_rules",
    "acceleration_limits",
    "jerk_limits",
)


def load_robot_description(path_or_text, robot: Robot | None = None) -> RobotDescription:
    """Read an Isaac Sim / Lula robot description YAML (a path, the YAML text, or the parsed dict).

    ``cspace`` is required; ``default_q``, ``root_link``, ``collision_spheres``, ``cspace_to_urdf_rules``,
    ``acceleration_limits`` and ``jerk_limits`` are read when present (per-joint lists must have one value per
    c-space joint). With ``robot``, the description is checked against it (:meth:`RobotDescription.for_robot`).
    A malformed file raises :class:`~rmptree.errors.ConfigError` naming the file and the key."""
    doc, label = read_document(path_or_text, "robot description")
    ignored: list[Ignored] = []
    if "cspace" not in doc:
        raise ConfigError(f"{label}: missing key 'cspace' (the list of c-space joint names, in order)")
    names = as_list(doc["cspace"], "cspace", label)
    if not names:
        raise ConfigError(f"{label}: 'cspace' is empty")
    cspace = tuple(as_name(n, f"cspace[{i}]", label) for i, n in enumerate(names))
    dupes = sorted({n for n in cspace if cspace.count(n) > 1})
    if dupes:
        raise ConfigError(f"{label}: 'cspace' lists {', '.join(dupes)} more than once")
    n = len(cspace)

    def per_joint(key):
        return as_numbers(doc[key], key, label, n) if doc.get(key) is not None else None

    default_q = per_joint("default_q")
    acc, jerk = per_joint("acceleration_limits"), per_joint("jerk_limits")
    for key, arr in (("acceleration_limits", acc), ("jerk_limits", jerk)):
        if arr is not None and np.any(arr <= 0):
            raise ConfigError(f"{label}: '{key}' must all be > 0, got {arr.tolist()}")
    root = doc.get("root_link")
    root = as_name(root, "root_link", label) if root is not None else None
    fixed = (
        _fixed_rules(doc["cspace_to_urdf_rules"], label, ignored) if doc.get("cspace_to_urdf_rules") else {}
    )
    both = [j for j in fixed if j in cspace]
    if both:
        raise ConfigError(
            f"{label}: {', '.join(both)} is both in 'cspace' and fixed by 'cspace_to_urdf_rules'"
        )
    spheres = None
    if doc.get("collision_spheres") is not None:
        links, centers, radii = _spheres(doc["collision_spheres"], label)
        if links:
            spheres = SphereSet(
                tuple(links),
                np.array(centers),
                np.array(radii),
                None,
                {"tool": "rmptree.interop.load_robot_description", "from": label},
                source=label,
            )
    for key in doc:
        if key in _DESCRIPTION_KEYS:
            continue
        reason = UNUSED_DESCRIPTION_KEYS.get(str(key), "unknown key: skipped")
        ignored.append(Ignored(str(key), reason))
    warn_unknown(ignored, label)
    desc = RobotDescription(cspace, default_q, spheres, fixed, root, acc, jerk, tuple(ignored), label)
    return desc.for_robot(robot) if robot is not None else desc


def _locked_joints(robot: Robot) -> dict[str, float]:
    """{joint: value} of the URDF's movable joints the robot does not move (locked by ``from_urdf``, at the
    values it records in ``robot.locked_joints``, else at their neutral value clipped into the limits, read
    from the robot's URDF); {} without one."""
    recorded = getattr(robot, "locked_joints", None)
    if recorded:
        return {name: float(value) for name, value in recorded.items()}
    if robot.urdf_path is None or not Path(robot.urdf_path).is_file():
        return {}
    try:
        root = ET.parse(robot.urdf_path).getroot()
    except (ET.ParseError, OSError):
        return {}
    out = {}
    for joint in root.iter("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind in (None, "fixed", "floating", "planar") or name in robot.joint_names:
            continue
        limit = joint.find("limit")
        lo = float(limit.get("lower", "-inf")) if limit is not None and kind != "continuous" else -math.inf
        hi = float(limit.get("upper", "inf")) if limit is not None and kind != "continuous" else math.inf
        out[name] = float(np.clip(0.0, lo, hi))
    return out


def robot_description_from(
    robot: Robot,
    path=None,
    *,
    acceleration_limits=None,
    jerk_limits=None,
    spheres: SphereSet | None = None,
) -> str:
    """An Isaac Sim / Lula robot description YAML for ``robot``: its joints as the c-space, ``robot.q0`` as
    ``default_q``, its root link, the URDF joints it does not move as fixed ``cspace_to_urdf_rules`` (at the
    value ``Robot.from_urdf`` locks them at), and its collision spheres (or ``spheres``) per link. Numbers are
    written exactly (they read back bit for bit). ``acceleration_limits``/``jerk_limits`` (per joint) are
    written when given. Returns the text; with ``path``, also writes it there."""
    if not isinstance(robot, Robot):
        raise ParameterError(f"robot_description_from needs an rmptree Robot, got {type(robot).__name__}")
    from .._version import __version__

    spheres = robot.spheres if spheres is None else spheres
    lines = [
        f"# Isaac Sim / Lula robot description of {robot.name}, written by rmptree {__version__}.",
        "# Sphere centres are in each link's URDF frame (m); radii in m; joint values in rad (m if prismatic).",
        "api_version: 1.0",
        "cspace:",
        *(f"  - {yaml_name(j)}" for j in robot.joint_names),
    ]
    pin_frames = robot.model.frames
    roots = [f.name for f in pin_frames if str(f.type).endswith("BODY") and int(f.parentJoint) == 0]
    if roots:
        lines.append(f"root_link: {yaml_name(roots[0])}")
    lines.append(f"default_q: {yaml_floats(robot.q0)}")
    for key, values in (("acceleration_limits", acceleration_limits), ("jerk_limits", jerk_limits)):
        if values is not None:
            from .._validate import vector

            lines.append(f"{key}: {yaml_floats(vector(values, key, robot.dof))}")
    locked = _locked_joints(robot)
    if locked:
        lines.append("cspace_to_urdf_rules:")
        lines += [
            f"  - {{name: {yaml_name(j)}, rule: fixed, value: {yaml_float(v)}}}" for j, v in locked.items()
        ]
    else:
        lines.append("cspace_to_urdf_rules: []")
    lines.append("composite_task_spaces: []")
    if spheres is not None and len(spheres):
        lines.append("collision_spheres:")
        for link in spheres.link_names():
            centers, radii = spheres.for_link(link)
            lines.append(f"  - {yaml_name(link)}:")
            for c, r in zip(centers, radii):
                lines.append(f"    - center: {yaml_floats(c)}")
                lines.append(f"      radius: {yaml_float(r)}")
    text = "\n".join(lines) + "\n"
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(text, encoding="utf-8")
    return text


def robot_from_isaac(
    urdf_path,
    description,
    *,
    ee_frame: str | None = None,
    package_dirs=None,
    base_pose=None,
    srdf=None,
    name: str | None = None,
) -> Robot:
    """A :class:`~rmptree.Robot` from a URDF and its Isaac / Lula robot description: the c-space joints move,
    every other movable URDF joint is locked (at its ``cspace_to_urdf_rules`` value, else at its neutral value
    clipped into its limits, with an :class:`IsaacConfigWarning`), ``q0`` is ``default_q`` and the
    description's spheres are attached. ``ee_frame`` defaults to the model's last frame, as in
    ``Robot.from_urdf``."""
    from .._pinocchio import pinocchio
    from ..robots import share_dirs

    desc = description if isinstance(description, RobotDescription) else load_robot_description(description)
    pin = pinocchio()
    path = Path(urdf_path)
    if not path.is_file():
        raise RobotError(f"URDF file not found: {path}")
    try:
        full = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError with its parser's message
        raise RobotError(f"cannot parse URDF {path}: {exc}") from exc
    names = list(full.names)[1:]
    where = f"{desc.source}: " if desc.source else ""
    for joint in desc.cspace:
        if joint not in names:
            raise UnknownFrameError(
                f"{where}cspace joint {joint!r} is not a joint of {path.name}; closest: "
                f"{', '.join(closest(joint, names))}"
            )
    q_ref = np.clip(pin.neutral(full), full.lowerPositionLimit, full.upperPositionLimit)
    lock, unruled = [], []
    for joint in names:
        if joint in desc.cspace:
            continue
        jid = full.getJointId(joint)
        lock.append(jid)
        if joint in desc.fixed_joints:
            idx, nq = full.joints[jid].idx_q, full.joints[jid].nq
            if nq != 1:
                raise RobotError(f"{where}cannot fix {joint} at one value: it has {nq} coordinates")
            q_ref[idx] = desc.fixed_joints[joint]
        else:
            unruled.append(joint)
    unknown = [j for j in desc.fixed_joints if j not in names]
    if unknown:
        warnings.warn(
            f"{where}cspace_to_urdf_rules name joint(s) {path.name} does not have: {', '.join(unknown)}",
            IsaacConfigWarning,
            stacklevel=2,
        )
    if unruled:
        warnings.warn(
            f"{where}joint(s) of {path.name} neither in cspace nor fixed by cspace_to_urdf_rules: "
            f"{', '.join(unruled)}; locked at their neutral value",
            IsaacConfigWarning,
            stacklevel=2,
        )
    model = pin.buildReducedModel(full, lock, q_ref) if lock else full
    joints = [model.names[j] for j in range(1, model.njoints)]
    order = np.array([desc.cspace.index(j) for j in joints], dtype=int)
    robot = Robot(
        model,
        name=name or path.stem,
        urdf_path=path,
        package_dirs=package_dirs if package_dirs is not None else share_dirs(),
        q0=None if desc.default_q is None else desc.default_q[order],
        ee_frame=ee_frame,
        srdf_path=srdf,
        base_pose=base_pose,
    )
    checked = desc.for_robot(robot)
    if checked.spheres is not None:
        robot.set_spheres(checked.spheres)
    return robot
