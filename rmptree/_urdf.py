"""A URDF's text checked before pinocchio sees it.

pinocchio's URDF parser (urdfdom) prints its complaints to the process's stderr and then either raises a bare
"The XML stream does not contain a valid URDF model" or, worse, drops the bad element and carries on: an
``<inertial>`` with a mass of ``nan`` is silently ignored, a joint whose parent is its own child vanishes with
its subtree, a joint axis of zero makes a joint that moves nothing. A chain of ~3,700 links overflows the
parser's recursion and crashes the interpreter (a segfault at an 8 MB stack). :func:`check_urdf` finds all of
these first and raises :class:`~rmptree.errors.RobotError` naming the element.

Checked: well-formed XML (entities not expanded, no network); a ``<robot name>``; unique named links, joints
and materials; top-level materials with a colour or a texture; joint types; parent and child
links that exist and differ; each link the child of one joint at most, one root, every link reachable from it
(no loops); at most ``MAX_LINKS`` links; every number urdfdom reads (origins, axes, limits, masses, inertias,
geometry sizes, colours, dynamics, mimic) a finite decimal, as many as it needs; axes non-zero; limits
ordered; efforts, velocities, masses and sizes ≥ 0.
"""

from __future__ import annotations

import re
from pathlib import Path

from .errors import RobotError

# More links than any robot has; far below the depth (~3,700 at an 8 MB stack) where the parser crashes.
MAX_LINKS = 1000
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_MOVING_AXIS = ("revolute", "continuous", "prismatic", "planar")
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


class _Bad(Exception):
    """A problem found in the text (turned into RobotError with the file's name)."""


def check_urdf(text: bytes | str, source: str = "<string>") -> None:
    """Raise RobotError (``cannot parse URDF <source>: <problem>``) unless ``text`` is a URDF pinocchio can
    build a model from without dropping anything."""
    try:
        _check(text)
    except _Bad as exc:
        raise RobotError(f"cannot parse URDF {source}: {exc}") from None


def _check(text) -> None:
    from lxml import etree

    data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, huge_tree=False, remove_comments=True, remove_pis=True
    )
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise _Bad(f"not well-formed XML: {exc}") from None
    except ValueError as exc:  # lxml refuses some inputs (e.g. a str with an encoding declaration)
        raise _Bad(f"not readable XML: {exc}") from None
    if root is None:
        raise _Bad("empty document")
    if root.tag != "robot":
        raise _Bad(f"the top element is <{root.tag}>, expected <robot>")
    if not (root.get("name") or "").strip():
        raise _Bad("<robot> has no name")
    _materials(root)
    links = _links(root)
    joints = _joints(root, links)
    _check_tree(links, joints)


def _name(el, what: str) -> str:
    name = el.get("name")
    if name is None or not name.strip():
        raise _Bad(f"a <{what}> without a name (line {el.sourceline})")
    return name


def _numbers(el, attr: str, where: str, count: int | None = None, *, required: bool = False):
    """The attribute's whitespace-separated finite decimals (None when absent and not required)."""
    value = el.get(attr)
    if value is None:
        if required:
            raise _Bad(f"{where}: <{el.tag}> needs the attribute {attr!r}")
        return None
    parts = value.split()
    if count is not None and len(parts) != count:
        raise _Bad(f"{where}: <{el.tag} {attr}={value!r}> needs {count} numbers, got {len(parts)}")
    out = []
    for part in parts:
        if not _NUMBER.fullmatch(part):
            raise _Bad(f"{where}: <{el.tag} {attr}={value!r}>: {part!r} is not a decimal number")
        number = float(part)
        if number in (float("inf"), float("-inf")):
            raise _Bad(f"{where}: <{el.tag} {attr}={value!r}>: {part!r} overflows a double")
        out.append(number)
    return out


def _scalar(el, attr: str, where: str, *, required: bool = False, nonnegative: bool = False):
    values = _numbers(el, attr, where, 1, required=required)
    if values is None:
        return None
    if nonnegative and values[0] < 0:
        raise _Bad(f"{where}: <{el.tag} {attr}={el.get(attr)!r}> must be >= 0")
    return values[0]


def _origin(parent, where: str) -> None:
    for origin in parent.findall("origin"):
        _numbers(origin, "xyz", where, 3)
        _numbers(origin, "rpy", where, 3)


def _material(material, where: str, *, top_level: bool) -> None:
    """A <material> as urdfdom reads it: a name attribute; a colour of 4 numbers in [0, 1] if it gives one; at
    the top level a colour or a texture file (in a <visual> a bare name is a reference, even to nothing)."""
    if material.get("name") is None:
        raise _Bad(f"{where}: a <material> without a name attribute (line {material.sourceline})")
    color, texture = material.find("color"), material.find("texture")
    has_rgb = color is not None and color.get("rgba") is not None
    if has_rgb:
        rgba = _numbers(color, "rgba", where, 4)
        if any(not 0.0 <= v <= 1.0 for v in rgba):
            raise _Bad(f"{where}: <color rgba={color.get('rgba')!r}> needs 4 numbers in [0, 1]")
    has_file = texture is not None and texture.get("filename") is not None
    if top_level and not (has_rgb or has_file):
        raise _Bad(f"{where}: <material> has neither a <color rgba> nor a <texture filename>")


def _materials(root) -> None:
    """The robot's own (top-level) materials: unique names, each with a colour or a texture."""
    names: set[str] = set()
    for material in root.findall("material"):
        name = material.get("name")
        where = f"material {name!r}"
        _material(material, where, top_level=True)
        if name in names:
            raise _Bad(f"{where} is defined twice")
        names.add(name)


def _links(root) -> dict[str, object]:
    links: dict[str, object] = {}
    for link in root.findall("link"):
        name = _name(link, "link")
        if name in links:
            raise _Bad(f"link {name!r} is defined twice")
        links[name] = link
        where = f"link {name!r}"
        inertials = link.findall("inertial")
        if len(inertials) > 1:
            raise _Bad(f"{where}: {len(inertials)} <inertial> elements, at most one allowed")
        for inertial in inertials:
            _origin(inertial, where)
            mass, inertia = inertial.find("mass"), inertial.find("inertia")
            if mass is None or inertia is None:
                raise _Bad(f"{where}: <inertial> needs a <mass> and an <inertia>")
            _scalar(mass, "value", where, required=True, nonnegative=True)
            for attr in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                _scalar(inertia, attr, where, required=True)
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                _origin(element, where)
                _geometry(element, f"{where} <{kind}>")
        for visual in link.findall("visual"):
            for material in visual.findall("material"):
                _material(material, f"{where} <visual>", top_level=False)
    if not links:
        raise _Bad("no <link> elements")
    if len(links) > MAX_LINKS:
        raise _Bad(f"{len(links)} links; rmptree reads at most {MAX_LINKS}")
    return links


def _geometry(element, where: str) -> None:
    geometry = element.find("geometry")
    shapes = [] if geometry is None else [child for child in geometry if isinstance(child.tag, str)]
    if len(shapes) != 1:
        raise _Bad(f"{where}: needs a <geometry> with one shape, found {len(shapes)}")
    shape = shapes[0]
    if shape.tag == "box":
        if any(v < 0 for v in _numbers(shape, "size", where, 3, required=True)):
            raise _Bad(f"{where}: <box size={shape.get('size')!r}> has a negative side")
    elif shape.tag == "sphere":
        _scalar(shape, "radius", where, required=True, nonnegative=True)
    elif shape.tag == "cylinder":
        _scalar(shape, "radius", where, required=True, nonnegative=True)
        _scalar(shape, "length", where, required=True, nonnegative=True)
    elif shape.tag == "mesh":
        if not (shape.get("filename") or "").strip():
            raise _Bad(f"{where}: <mesh> has no filename")
        _numbers(shape, "scale", where, 3)
    else:
        raise _Bad(f"{where}: unknown geometry <{shape.tag}> (box, sphere, cylinder or mesh)")


def _joints(root, links) -> dict[str, tuple[str, str]]:
    """joint name -> (parent link, child link), every number of every joint checked."""
    joints: dict[str, tuple[str, str]] = {}
    for joint in root.findall("joint"):
        name = _name(joint, "joint")
        where = f"joint {name!r}"
        if name in joints:
            raise _Bad(f"joint {name!r} is defined twice")
        kind = joint.get("type")
        if kind not in JOINT_TYPES:
            raise _Bad(f"{where}: type {kind!r} is not one of {', '.join(JOINT_TYPES)}")
        ends = []
        for tag in ("parent", "child"):
            el = joint.find(tag)
            link = None if el is None else el.get("link")
            if link is None:
                raise _Bad(f"{where}: needs a <{tag} link=...>")
            if link not in links:
                raise _Bad(f"{where}: {tag} link {link!r} is not defined")
            ends.append(link)
        if ends[0] == ends[1]:
            raise _Bad(f"{where}: its parent and child are the same link {ends[0]!r} (a loop)")
        joints[name] = (ends[0], ends[1])
        _origin(joint, where)
        axis = joint.find("axis")
        if axis is not None and kind in _MOVING_AXIS:
            xyz = _numbers(axis, "xyz", where, 3)
            if xyz is not None and not any(xyz):
                raise _Bad(f"{where}: <axis xyz={axis.get('xyz')!r}> is the zero vector")
        limit = joint.find("limit")
        if limit is None and kind in ("revolute", "prismatic"):
            raise _Bad(f"{where}: a {kind} joint needs a <limit>")
        if limit is not None:
            lower, upper = _scalar(limit, "lower", where), _scalar(limit, "upper", where)
            _scalar(limit, "effort", where, required=True, nonnegative=True)
            _scalar(limit, "velocity", where, required=True, nonnegative=True)
            if kind in ("revolute", "prismatic") and (lower or 0.0) > (upper or 0.0):
                raise _Bad(f"{where}: <limit> lower {lower} is above upper {upper}")
        for tag, attrs in (
            ("dynamics", ("damping", "friction")),
            ("safety_controller", ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity")),
            ("calibration", ("rising", "falling", "reference_position")),
            ("mimic", ("multiplier", "offset")),
        ):
            el = joint.find(tag)
            if el is not None:
                for attr in attrs:
                    _scalar(el, attr, where)
        # pinocchio ignores <mimic> (the joint stays independent), so only what urdfdom insists on is checked.
        mimic = joint.find("mimic")
        if mimic is not None and not (mimic.get("joint") or "").strip():
            raise _Bad(f"{where}: <mimic> does not name the joint it mimics")
    return joints


def _check_tree(links, joints) -> None:
    parent_of: dict[str, str] = {}
    for name, (_, child) in joints.items():
        if child in parent_of:
            raise _Bad(f"link {child!r} is the child of two joints ({parent_of[child]!r} and {name!r})")
        parent_of[child] = name
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        if not roots:
            raise _Bad("every link is some joint's child: the joints form a loop")
        raise _Bad(f"{len(roots)} root links ({', '.join(roots[:5])}); a URDF is one tree with one root")
    children: dict[str, list[str]] = {}
    for parent, child in joints.values():
        children.setdefault(parent, []).append(child)
    seen, stack = {roots[0]}, [roots[0]]
    while stack:
        for child in children.get(stack.pop(), ()):
            if child not in seen:
                seen.add(child)
                stack.append(child)
    unreached = [link for link in links if link not in seen]
    if unreached:
        raise _Bad(
            f"links {', '.join(map(repr, unreached[:5]))} are not reachable from the root {roots[0]!r}: "
            "their joints form a loop"
        )


def check_urdf_file(path: Path) -> None:
    """:func:`check_urdf` on a file's bytes (a file that cannot be read raises RobotError too)."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise RobotError(f"cannot read URDF {path}: {exc}") from exc
    check_urdf(data, str(path))
