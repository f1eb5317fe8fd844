"""Maps: the edges of a task tree. Each is a smooth φ: Rⁿ → Rᵐ with value, Jacobian and J̇ẋ."""

from .base import Map, registered_maps
from .distance import Distance
from .generic import Affine, Compose, Function, Identity, Select, Stack
from .grasp import GraspDistances
from .kinematics import FrameAxis, FramePose, FramePosition, JointLimitGaps, LinkSpheres, RobotMap
from .obstacles import ObstacleDistances
from .release import ReleasedDistances
from .self_collision import SelfDistances

__all__ = [
    "Map",
    "RobotMap",
    "registered_maps",
    "Identity",
    "Affine",
    "Select",
    "Compose",
    "Stack",
    "Distance",
    "Function",
    "FramePosition",
    "FrameAxis",
    "FramePose",
    "LinkSpheres",
    "JointLimitGaps",
    "ObstacleDistances",
    "GraspDistances",
    "ReleasedDistances",
    "SelfDistances",
]
