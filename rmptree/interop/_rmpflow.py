"""The Isaac RMPflow parameter YAML, mapped to ``presets.reach(..., family="lula")``'s arguments. See
:mod:`rmptree.interop.isaac`."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, ParameterError, ShapeError
from ._yaml import Ignored, as_list, as_mapping, as_number, as_numbers, read_document, warn_unknown

# --- the mapping: RMPflow YAML key -> rmptree argument --------------------------------------------------

# rmp_params section -> (presets.reach part, the lula leaf class's name, {YAML key: leaf argument}).
RMP_SECTIONS: dict[str, tuple[str, str, dict[str, str]]] = {
    "cspace_target_rmp": (
        "posture",
        "CSpaceTarget",
        {
            "metric_scalar": "metric",
            "position_gain": "kp",
            "damping_gain": "kd",
            "robust_position_term_thresh": "robust_threshold",
            "inertia": "inertia",
        },
    ),
    "joint_limit_rmp": (
        "joint_limits",
        "JointLimits",
        {
            "metric_scalar": "metric",
            "metric_length_scale": "length_scale",
            "metric_exploder_eps": "exploder_eps",
            "metric_velocity_gate_length_scale": "velocity_gate_length",
            "accel_damper_gain": "damper",
            "accel_potential_gain": "potential_gain",
            "accel_potential_exploder_length_scale": "potential_length",
            "accel_potential_exploder_eps": "potential_eps",
        },
    ),
    "joint_velocity_cap_rmp": (
        "velocity_cap",
        "VelocityCap",
        {
            "max_velocity": "max_velocity",
            "velocity_damping_region": "region",
            "damping_gain": "gain",
            "metric_weight": "weight",
        },
    ),
    "target_rmp": (
        "target",
        "TargetAttractor",
        {
            "accel_p_gain": "kp",
            "accel_d_gain": "kd",
            "accel_norm_eps": "eps",
            "metric_alpha_length_scale": "alpha_length",
            "min_metric_alpha": "min_alpha",
            "max_metric_scalar": "max_metric",
            "min_metric_scalar": "min_metric",
            "proximity_metric_boost_scalar": "boost",
            "proximity_metric_boost_length_scale": "boost_length",
        },
    ),
    "axis_target_rmp": (
        "orientation",
        "AxisTarget",
        {
            "accel_p_gain": "kp",
            "accel_d_gain": "kd",
            "metric_scalar": "metric",
            "proximity_metric_boost_scalar": "boost",
            "proximity_metric_boost_length_scale": "boost_length",
        },
    ),
    "collision_rmp": (
        "obstacles",
        "CollisionAvoidance",
        {
            "damping_gain": "damping_gain",
            "damping_std_dev": "damping_length",
            "damping_velocity_gate_length_scale": "velocity_gate_length",
            "repulsion_gain": "repulsion_gain",
            "repulsion_std_dev": "repulsion_length",
            "metric_modulation_radius": "modulation_radius",
            "metric_scalar": "metric",
            "metric_exploder_std_dev": "exploder_length",
            "metric_exploder_eps": "exploder_eps",
        },
    ),
    "damping_rmp": (
        "damping",
        "Damping",
        {"accel_d_gain": "kd", "metric_scalar": "metric", "inertia": "inertia"},
    ),
}

_NO_XI = "rmptree's lula leaves carry no curvature term ξ, so there is no ξ estimator to gate"
_NO_USER_WEIGHTS = "rmptree's leaves take no per-call user weights (scale the metric through params instead)"
# Keys of known sections with no counterpart in rmptree's forms, and why.
UNUSED_KEYS: dict[str, str] = {
    "rmp_params.target_rmp.xi_estimator_gate_std_dev": _NO_XI,
    "rmp_params.target_rmp.accept_user_weights": _NO_USER_WEIGHTS,
    "rmp_params.axis_target_rmp.xi_estimator_gate_std_dev": _NO_XI,
    "rmp_params.axis_target_rmp.accept_user_weights": _NO_USER_WEIGHTS,
    "rmp_params.collision_rmp.damping_robustness_eps": (
        "lula.CollisionAvoidance's damper max(0, −ẋ) needs no robustness ε"
    ),
    "rmp_params.cspace_trajectory_rmp": "rmptree has no c-space trajectory-following leaf",
    "rmp_params.cspace_affine_rmp": "rmptree has no c-space affine (trajectory hand-over) leaf",
    "canonical_resolve.projection_tolerance": (
        "rmptree's resolve has no projection step (its pseudoinverse cut-off is Tree.rcond)"
    ),
    "canonical_resolve.verbose": "a logging switch of Lula's solver",
    "api_version": "the version of Isaac's file format (read as 1.0)",
}
_BODY = (
    "Lula's self-collision of base cylinders against controller spheres has no counterpart in "
    "presets.reach; rmptree's self-collision uses the robot's sphere pairs (reach(self_collision=True))"
)
for _key in ("body_cylinders", "body_capsules", "body_collision_controllers"):
    UNUSED_KEYS[_key] = _BODY


# --- the RMPflow parameters -----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RmpflowConfig:
    """An Isaac RMPflow parameter YAML, mapped to ``presets.reach(..., family="lula")``'s arguments.

    - ``params``: {part: {leaf argument: value}} for ``reach(params=...)``, the keys the file gives
    - ``joint_limit_buffer`` (n,) rad or None: ``joint_limit_buffers``, in the file's c-space order
    - ``max_acceleration`` (rad/s²) or None: ``canonical_resolve.max_acceleration_norm``
    - ``ignored``: the keys not used, each with why (unknown ones also raised an :class:`IsaacConfigWarning`)
    - ``defaulted``: the known keys the file leaves out, for which rmptree's Franka value holds
    - ``body_cylinders``, ``body_collision_controllers``: as given (lists of mappings), not used by the tree
    - ``source``: the file
    """

    params: dict[str, dict]
    joint_limit_buffer: np.ndarray | None
    max_acceleration: float | None
    ignored: tuple[Ignored, ...] = ()
    defaulted: tuple[str, ...] = ()
    body_cylinders: tuple[dict, ...] = ()
    body_collision_controllers: tuple[dict, ...] = ()
    source: str | None = None

    def __repr__(self) -> str:
        parts = ", ".join(self.params)
        return f"RmpflowConfig(parts: {parts or 'none'}; {len(self.ignored)} keys ignored)"


def _leaf_class(name: str):
    from ..leaves import lula

    return getattr(lula, name)


def _check_leaf(section: str, cls_name: str, kwargs: dict, keys: dict[str, str], label: str) -> None:
    """Build the leaf with the section's values: an out-of-range value raises naming its YAML key."""
    cls = _leaf_class(cls_name)
    extra = {"target": np.zeros(1)} if cls_name == "CSpaceTarget" else {}
    yaml_key = {arg: key for key, arg in keys.items()}
    try:
        cls(**extra, **kwargs)
        return
    except (ParameterError, ShapeError) as exc:
        error = exc
    # Name the key: the one whose value, left out (its default in its place), makes the leaf valid.
    for arg in kwargs:
        try:
            cls(**extra, **{k: v for k, v in kwargs.items() if k != arg})
        except (ParameterError, ShapeError):
            continue
        raise ConfigError(f"{label}: 'rmp_params.{section}.{yaml_key[arg]}': {error}") from None
    raise ConfigError(f"{label}: 'rmp_params.{section}': {error}") from None


def _body_list(value, key: str, label: str) -> tuple[dict, ...]:
    items = as_list(value, key, label) if value is not None else []
    out = []
    for i, item in enumerate(items):
        item = as_mapping(item, f"{key}[{i}]", label)
        if "radius" in item:
            as_number(item["radius"], f"{key}[{i}].radius", label)
        for point in ("pt1", "pt2"):
            if point in item:
                c = as_numbers(item[point], f"{key}[{i}].{point}", label)
                if c.shape != (3,):
                    raise ConfigError(f"{label}: '{key}[{i}].{point}' must be [x, y, z]")
        out.append(copy.deepcopy(item))
    return tuple(out)


def load_rmpflow_config(path_or_text) -> RmpflowConfig:
    """Read an Isaac RMPflow parameter YAML (a path, the YAML text, or the parsed dict) and map each key to
    ``presets.reach(..., family="lula")``'s arguments (the module docstring's table; :data:`RMP_SECTIONS`).

    Each value is checked where it is read (a number, finite, in the leaf's range), so a bad value raises
    :class:`~rmptree.errors.ConfigError` naming the file and its key. Unused and unknown keys are listed on
    ``ignored`` (unknown ones with an :class:`IsaacConfigWarning`)."""
    doc, label = read_document(path_or_text, "RMPflow config")
    ignored: list[Ignored] = []
    defaulted: list[str] = []
    params: dict[str, dict] = {}
    buffers = None
    if doc.get("joint_limit_buffers") is not None:
        value = doc["joint_limit_buffers"]
        if isinstance(value, list):
            buffers = as_numbers(value, "joint_limit_buffers", label)
        else:
            buffers = np.array([as_number(value, "joint_limit_buffers", label)])
        if np.any(buffers < 0):
            raise ConfigError(f"{label}: 'joint_limit_buffers' must be >= 0 (rad), got {buffers.tolist()}")
    rmp = as_mapping(doc.get("rmp_params", {}) or {}, "rmp_params", label)
    for section, body in rmp.items():
        key = f"rmp_params.{section}"
        if section not in RMP_SECTIONS:
            ignored.append(Ignored(key, UNUSED_KEYS.get(key, "unknown section: skipped")))
            continue
        part, cls_name, keys = RMP_SECTIONS[section]
        body = as_mapping(body if body is not None else {}, key, label)
        kwargs = {}
        for name, value in body.items():
            sub = f"{key}.{name}"
            if name not in keys:
                ignored.append(Ignored(sub, UNUSED_KEYS.get(sub, "unknown key: skipped")))
                continue
            if isinstance(value, list) and section == "joint_velocity_cap_rmp":  # per joint
                kwargs[keys[name]] = as_numbers(value, sub, label)
            else:
                kwargs[keys[name]] = as_number(value, sub, label)
        _check_leaf(section, cls_name, kwargs, keys, label)
        params[part] = kwargs
        defaulted += [f"{key}.{name}" for name in keys if name not in body]
    defaulted += [
        f"rmp_params.{section}.{name}"
        for section, (_, _, keys) in RMP_SECTIONS.items()
        if section not in rmp
        for name in keys
    ]
    max_acc = None
    if doc.get("canonical_resolve") is not None:
        resolve = as_mapping(doc["canonical_resolve"], "canonical_resolve", label)
        for name, value in resolve.items():
            sub = f"canonical_resolve.{name}"
            if name == "max_acceleration_norm":
                max_acc = as_number(value, sub, label)
                if max_acc <= 0:
                    raise ConfigError(f"{label}: '{sub}' must be > 0 (rad/s²), got {max_acc}")
            else:
                ignored.append(Ignored(sub, UNUSED_KEYS.get(sub, "unknown key: skipped")))
    cylinders = _body_list(doc.get("body_cylinders"), "body_cylinders", label)
    cylinders += _body_list(doc.get("body_capsules"), "body_capsules", label)
    controllers = _body_list(doc.get("body_collision_controllers"), "body_collision_controllers", label)
    for key in doc:
        if key in ("joint_limit_buffers", "rmp_params", "canonical_resolve"):
            continue
        ignored.append(Ignored(str(key), UNUSED_KEYS.get(str(key), "unknown key: skipped")))
    warn_unknown(ignored, label)
    return RmpflowConfig(
        params, buffers, max_acc, tuple(ignored), tuple(defaulted), cylinders, controllers, label
    )
