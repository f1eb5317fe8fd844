"""Interop with the tools users come from and go to.

- :mod:`rmptree.interop.isaac`: read an Isaac Sim / Lula robot description YAML (c-space joints, default q,
  collision spheres) and an RMPflow parameter YAML into the equivalent ``presets.reach(..., family="lula")``
  tree (:func:`reach_from_isaac`), and write a robot description from an rmptree robot.
- :mod:`rmptree.interop.export`: a rollout's rows and a resolve's terms as plain numpy arrays, or as flat
  1-D columns for ``pandas.DataFrame``; and how to drive a simulator (MuJoCo, pybullet) with ``resolve``.
"""

from . import moveit as moveit  # MoveIt planning scenes and motion requests (rmptree.interop.moveit)
from .export import StepLog, resolved_arrays, resolved_columns, trajectory_arrays, trajectory_columns
from .isaac import (
    Ignored,
    IsaacConfigWarning,
    RmpflowConfig,
    RobotDescription,
    load_rmpflow_config,
    load_robot_description,
    reach_from_isaac,
    robot_description_from,
    robot_from_isaac,
)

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
    "trajectory_arrays",
    "trajectory_columns",
    "resolved_arrays",
    "resolved_columns",
    "StepLog",
]
