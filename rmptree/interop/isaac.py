"""Isaac Sim / Lula configuration files: a robot description YAML and an RMPflow parameter YAML, read into the
equivalent rmptree tree, so a user migrating from Isaac keeps their collision spheres and their tuning.

    >>> robot = rmptree.robots.load("panda")
    >>> tree = rmptree.interop.reach_from_isaac(
    ...     robot, "franka/robot_descriptor.yaml", "franka/rmpflow/franka_rmpflow_common.yaml",
    ...     target=[0.5, 0.2, 0.4], world=world)
    >>> traj = rmptree.rollout(tree, robot.q0, dt=1 / 240, steps=960)

**The robot description** (Lula's ``robot_descriptor.yaml``; :func:`load_robot_description`):

    cspace: [panda_joint1, ..., panda_joint7]           # the c-space joints, in order (URDF names)
    root_link: panda_link0
    default_q: [0.0, -1.3, 0.0, -2.87, 0.0, 2.0, 0.75]  # rad: the c-space target's posture
    acceleration_limits: [...]; jerk_limits: [...]      # optional, kept (rmptree's leaves do not use them)
    cspace_to_urdf_rules:                               # URDF joints outside the c-space, held fixed
      - {name: panda_finger_joint1, rule: fixed, value: 0.025}
    collision_spheres:                                  # per link, centres in the link's URDF frame (m)
      - panda_link0:
        - center: [0.0, 0.0, 0.05]
          radius: 0.045

**The RMPflow parameters** (``*_rmpflow_common.yaml``; :func:`load_rmpflow_config`): ``joint_limit_buffers``
(rad, per c-space joint), ``rmp_params`` with one section per leaf, ``canonical_resolve`` and optionally
``body_cylinders`` / ``body_capsules`` / ``body_collision_controllers``. Each key maps to one argument of
``presets.reach(..., family="lula", params={part: {argument: value}})`` (:data:`RMP_SECTIONS`; every lula
leaf's docstring gives the same mapping); the Franka file's values are :data:`rmptree.presets.LULA_DEFAULTS`:

    section                 part           section                 part
    cspace_target_rmp       posture        target_rmp              target
    joint_limit_rmp         joint_limits   axis_target_rmp         orientation
    joint_velocity_cap_rmp  velocity_cap   collision_rmp           obstacles
    damping_rmp             damping        canonical_resolve       max_acceleration_norm → tree.max_acceleration

Keys that rmptree's forms do not use (``xi_estimator_gate_std_dev``: these leaves carry no curvature term;
``collision_rmp.damping_robustness_eps``; the base cylinders of Lula's self-collision, ...) are listed on the
result's ``ignored`` with the reason. Keys rmptree does not know are listed there too, with an
:class:`IsaacConfigWarning`: users' files vary, and an unknown key does not stop the import. A file that does
not parse, or a key of the wrong type, raises :class:`~rmptree.errors.ConfigError` naming the file and the key.

Numbers: PyYAML reads ``1e-3`` (no dot) as a string, where Isaac's C++ parser reads a number; so a string
that spells a number is read as that number, as Isaac would, and any other string where a number belongs is
an error.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError, ParameterError, ShapeError
from ..robot import Robot
from ._description import (
    UNUSED_DESCRIPTION_KEYS,
    RobotDescription,
    load_robot_description,
    robot_description_from,
    robot_from_isaac,
)
from ._rmpflow import RMP_SECTIONS, UNUSED_KEYS, RmpflowConfig, load_rmpflow_config
from ._yaml import Ignored, IsaacConfigWarning

__all__ = [
    "load_robot_description",
    "robot_description_from",
    "robot_from_isaac",
    "load_rmpflow_config",
    "reach_from_isaac",
    "RobotDescription",
    "RmpflowConfig",
    "Ignored",
    "IsaacConfigWarning",
    "RMP_SECTIONS",
    "UNUSED_KEYS",
    "UNUSED_DESCRIPTION_KEYS",
]


# --- the tree -------------------------------------------------------------------------------------------

_SET_BY_YAML = ("family", "params", "posture", "joint_limit_buffer")


def reach_from_isaac(
    robot: Robot,
    description,
    rmpflow_config,
    target=None,
    world=None,
    *,
    cap_velocity: bool = True,
    **reach_kwargs,
):
    """The ``presets.reach(robot, target, family="lula", world=world)`` tree with an Isaac robot description
    and RMPflow config (paths, YAML texts, dicts, or the loaded :class:`RobotDescription` /
    :class:`RmpflowConfig`): the description's spheres (attached to ``robot`` with ``robot.set_spheres``: they
    replace its own), ``default_q`` as the posture target, ``joint_limit_buffers``, every leaf's tuning, and
    ``max_acceleration_norm`` as ``tree.max_acceleration``. Per-joint values are put in the robot's joint
    order. With a world, the avoidance range is the config's ``metric_modulation_radius`` (unless
    ``influence=`` is given), so no pair is cut off while its metric is non-zero.

    ``cap_velocity``: lower the config's ``max_velocity`` to the robot's URDF velocity limits where it exceeds
    them, keeping the damping region's share of the cap, as ``presets.reach`` does with Lula's Franka 4 rad/s
    (Isaac leaves that to the simulated articulation's own limits); False keeps the file's value.

    Other keywords (``orientation``, ``frame``, ``axis``, ``influence``, ``self_collision``, the part
    switches) go to ``presets.reach``; ``family``, ``params``, ``posture`` and ``joint_limit_buffer`` come
    from the files (edit ``RmpflowConfig.params`` to change a value)."""
    from .. import presets

    if not isinstance(robot, Robot):
        raise ParameterError(f"reach_from_isaac needs an rmptree Robot, got {type(robot).__name__}")
    clash = [k for k in _SET_BY_YAML if k in reach_kwargs]
    if clash:
        raise ParameterError(
            f"reach_from_isaac: {', '.join(clash)} come(s) from the Isaac files; edit the loaded "
            "RmpflowConfig.params (or the description) instead"
        )
    if isinstance(description, RobotDescription):
        desc = description.for_robot(robot)
    else:
        desc = load_robot_description(description, robot)
    config = (
        rmpflow_config if isinstance(rmpflow_config, RmpflowConfig) else load_rmpflow_config(rmpflow_config)
    )
    where = config.source or "RMPflow config"
    params = {part: dict(kwargs) for part, kwargs in config.params.items()}
    if world is None:  # the collision tuning then serves the self-collision leaf, if there is one
        obstacles = params.pop("obstacles", None)
        if obstacles is not None and reach_kwargs.get("self_collision"):
            params["self_collision"] = obstacles
    elif "influence" not in reach_kwargs and "modulation_radius" in params.get("obstacles", {}):
        reach_kwargs["influence"] = params["obstacles"]["modulation_radius"]
    cap = params.get("velocity_cap")
    if cap is not None:
        for key in ("max_velocity", "region"):
            if np.ndim(cap.get(key, 0.0)) == 1:
                try:
                    cap[key] = desc.to_robot(cap[key], f"{where}: rmp_params.joint_velocity_cap_rmp.{key}")
                except ShapeError as exc:
                    raise ConfigError(str(exc)) from None
        if cap_velocity and "max_velocity" in cap:
            defaults = presets.LULA_DEFAULTS["velocity_cap"]
            vmax_yaml, region = cap["max_velocity"], cap.get("region", defaults["region"])
            urdf = np.asarray(robot.velocity_limit, dtype=float)
            urdf = np.where(np.isfinite(urdf) & (urdf > 0), urdf, 2.0)  # presets.reach's rule for no limit
            if np.any(np.asarray(vmax_yaml) > urdf):
                share = region / vmax_yaml
                vmax = np.minimum(vmax_yaml, urdf)
                cap.update(max_velocity=vmax, region=np.minimum(region, share * vmax))
    buffer = None
    if config.joint_limit_buffer is not None:
        buffer = config.joint_limit_buffer
        if buffer.shape == (1,):
            buffer = float(buffer[0])
        elif buffer.shape != (desc.dof,):
            raise ConfigError(
                f"{where}: 'joint_limit_buffers' has {buffer.shape[0]} values; the robot description's "
                f"cspace has {desc.dof} joints"
            )
        else:
            buffer = desc.to_robot(buffer, "joint_limit_buffers")
    posture = None if desc.default_q is None else desc.to_robot(desc.default_q, "default_q")
    if desc.spheres is not None:
        robot.set_spheres(desc.spheres)
    tree = presets.reach(
        robot,
        target,
        family="lula",
        world=world,
        posture=posture,
        joint_limit_buffer=buffer,
        params=params,
        **reach_kwargs,
    )
    if config.max_acceleration is not None:
        tree.max_acceleration = config.max_acceleration
    return tree
