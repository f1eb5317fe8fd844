"""MoveIt planning scenes in and out, and motion requests: the formats the motion-planning field shares its
problems in (MotionBenchMaker's ``sceneNNNN.yaml`` and ``requestNNNN.yaml`` among them).

    >>> from rmptree.interop import moveit
    >>> world = moveit.load_scene("scene0001.yaml")                 # a World, obstacles named by object id
    >>> request = moveit.load_request("request0001.yaml", robot)    # start, goal configuration or pose
    >>> moveit.save_scene(world, "out.yaml")                        # read back as the same World

- :func:`load_scene` / :func:`read_scene` (:mod:`.scene`): a moveit_msgs/PlanningScene (YAML, in ROS
  message or robowflex spelling, or the dict) into a World; ``read_scene`` also gives the object ids, the
  robot state, the planning frame and what was not read (:class:`PlanningScene`).
- :func:`load_request` (:mod:`.request`): a moveit_msgs/MotionPlanRequest for a robot (:class:`MotionRequest`).
- :func:`save_scene` / :func:`scene_dict` (:mod:`.writer`): a World as a planning scene.
- Errors (:mod:`.errors`): :class:`MoveItError` (a :class:`~rmptree.errors.ConfigError`) names the file, the
  object and the field; :class:`UnsupportedShapeError` for shapes without an exact counterpart (a cone, a
  MoveIt plane, an octomap; an rmptree Plane on the way out).

ROS quaternions are (x, y, z, w); a quaternion is normalised when its norm is within 1e-6 of 1, else refused.
"""

from .errors import MoveItError, MoveItWarning, UnsupportedShapeError
from .request import MotionRequest, load_request
from .scene import PlanningScene, load_scene, read_scene
from .writer import save_scene, scene_dict

__all__ = [
    "load_scene",
    "read_scene",
    "load_request",
    "save_scene",
    "scene_dict",
    "PlanningScene",
    "MotionRequest",
    "MoveItError",
    "MoveItWarning",
    "UnsupportedShapeError",
]
