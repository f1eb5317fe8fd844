"""Reading ROS message fields from YAML values, with errors that name the file, the object and the field.

Both spellings of geometry that planning-scene YAML files use are read:

- ROS message YAML (``rostopic echo``, ``ros2 topic echo``, a message's ``to_yaml``): a point is
  ``{x: .., y: .., z: ..}``, a quaternion ``{x: .., y: .., z: .., w: ..}``;
- robowflex's YAML, which MotionBenchMaker writes: a point is ``[x, y, z]``, a quaternion ``[x, y, z, w]``.

ROS quaternions are (x, y, z, w), scalar last, in both. A quaternion whose norm is within 1e-6 of 1 is
normalised; any other (zero included) is refused: it is a typo or a default-constructed message, and
guessing a rotation would move the obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._yaml import describe, read_document
from .errors import MoveItError

QUATERNION_TOL = 1e-6  # max |‖q‖ − 1| of a quaternion that is normalised rather than refused
_MISSING = object()


@dataclass(frozen=True)
class Where:
    """Where a value sits: ``label`` the file (or ``<planning scene>``), ``owner`` the object or constraint it
    belongs to (``collision object 'Can1'``, or ""), ``path`` its field (``world.collision_objects[0].pose``).
    ``where / "key"`` and ``where / 3`` go one field down."""

    label: str
    path: str = ""
    owner: str = ""

    def __truediv__(self, key: str | int) -> Where:
        if isinstance(key, int):
            return Where(self.label, f"{self.path}[{key}]", self.owner)
        return Where(self.label, f"{self.path}.{key}" if self.path else key, self.owner)

    def owned_by(self, owner: str) -> Where:
        return Where(self.label, self.path, owner)

    def error(self, problem: str, kind: type[MoveItError] = MoveItError) -> MoveItError:
        parts = [self.label] + [p for p in (self.owner, self.path) if p]
        return kind(": ".join(parts) + ": " + problem)


def read_yaml(source, what: str) -> tuple[dict, str]:
    """(the top-level mapping, a label naming the file) from a path, YAML text or a dict (see
    ``rmptree.interop._yaml.read_document``), a MoveItError naming the file otherwise."""
    return read_document(source, what, MoveItError)


def get(mapping: dict, key: str, where: Where, default=_MISSING):
    """``mapping[key]``; without a default, a missing key is an error naming it."""
    if key in mapping:
        return mapping[key]
    if default is _MISSING:
        raise (where / key).error("missing key")
    return default


def as_mapping(value, where: Where) -> dict:
    if not isinstance(value, dict):
        raise where.error(f"expected a mapping of keys, got {describe(value)}")
    return value


def as_list(value, where: Where) -> list:
    if not isinstance(value, list):
        raise where.error(f"expected a list, got {describe(value)}")
    return value


def as_number(value, where: Where) -> float:
    """A finite float from a YAML int or float (booleans refused)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise where.error(f"expected a number, got {describe(value)}")
    try:
        v = float(value)
    except OverflowError:  # a YAML integer beyond any float
        v = math.inf
    if not math.isfinite(v):
        raise where.error(f"expected a finite number, got {value!r}")
    return v


def as_index(value, where: Where) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise where.error(f"expected an integer, got {describe(value)}")
    return value


def as_name(value, where: Where, allow_empty: bool = False) -> str:
    if not isinstance(value, str) or (not value and not allow_empty):
        wanted = "a string" if allow_empty else "a non-empty string"
        raise where.error(f"expected {wanted}, got {describe(value)}")
    return value


def as_numbers(value, where: Where) -> list[float]:
    return [as_number(v, where / i) for i, v in enumerate(as_list(value, where))]


def _components(value, names: str, where: Where) -> np.ndarray:
    """A vector from ``[a, b, ..]`` or ``{a: .., b: ..}`` (robowflex's and ROS's spellings)."""
    if isinstance(value, dict):
        return np.array([as_number(get(value, n, where), where / n) for n in names])
    if isinstance(value, list):
        if len(value) != len(names):
            raise where.error(f"expected {len(names)} numbers [{', '.join(names)}], got {len(value)}")
        return np.array(as_numbers(value, where))
    raise where.error(
        f"expected [{', '.join(names)}] or a mapping with keys {', '.join(names)}, got {describe(value)}"
    )


def vector3(value, where: Where) -> np.ndarray:
    """A point or vector (3,) from ``[x, y, z]`` or ``{x, y, z}``."""
    return _components(value, "xyz", where)


def quaternion(value, where: Where) -> np.ndarray:
    """A rotation matrix (3, 3) from a ROS quaternion (x, y, z, w), ``[x, y, z, w]`` or ``{x, y, z, w}``."""
    q = _components(value, "xyzw", where)
    norm = float(np.linalg.norm(q))
    if norm == 0.0:
        raise where.error("the quaternion is zero (x, y, z, w all 0): no rotation; identity is [0, 0, 0, 1]")
    if abs(norm - 1.0) > QUATERNION_TOL:
        raise where.error(
            f"the quaternion (x, y, z, w) = {q.tolist()} has norm {norm:.9g}, not 1 (within {QUATERNION_TOL:g})"
        )
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(q / norm).as_matrix()  # scipy's order is (x, y, z, w), as ROS's


def matrix_to_quaternion(R: np.ndarray) -> list[float]:
    """The ROS quaternion [x, y, z, w] (w ≥ 0) of a rotation matrix (3, 3)."""
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(R).as_quat()
    return (q if q[3] >= 0 else -q).tolist()


def homogeneous(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def pose(value, where: Where) -> np.ndarray:
    """T (4, 4) from a geometry_msgs/Pose: ``{position: <point>, orientation: <quaternion>}``."""
    value = as_mapping(value, where)
    p = vector3(get(value, "position", where), where / "position")
    R = quaternion(get(value, "orientation", where), where / "orientation")
    return homogeneous(R, p)


def transform(value, where: Where) -> np.ndarray:
    """T (4, 4) from a geometry_msgs/Transform: ``{translation: <vector>, rotation: <quaternion>}``."""
    value = as_mapping(value, where)
    p = vector3(get(value, "translation", where), where / "translation")
    R = quaternion(get(value, "rotation", where), where / "rotation")
    return homogeneous(R, p)


def frame_id(message: dict, where: Where) -> str:
    """The ``header.frame_id`` of a stamped message, "" (the planning frame) when there is no header."""
    header = get(message, "header", where, None)
    if header is None:
        return ""
    header = as_mapping(header, where / "header")
    return as_name(get(header, "frame_id", where / "header", ""), where / "header" / "frame_id", True)
