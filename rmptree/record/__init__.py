"""Recording runs to Rerun ``.rrd`` files: the tree, each leaf's weight, force and metric, and the scene.

Rerun is imported only when a :class:`Recorder` is made, so ``import rmptree`` stays fast (rerun takes ~0.7 s
to import). A recording is saved to a file (no viewer, no network); open it with ``rmptree replay FILE.rrd``
(or ``rerun FILE.rrd``).

>>> with Recorder("logs/run.rrd", every=4) as recorder:
...     recorder.log_tree(tree)
...     rollout(tree, q0, on_step=recorder.log_step)

A robot's run, with its meshes, spheres and the leaves drawn where they act:

>>> with Recorder("logs/reach.rrd", every=display_every(dt)) as rec:
...     rollout(tree, robot.q0, dt=dt, steps=n, on_step=rec.robot_logger(robot, tree))

Entity layout: ``tree`` holds the declared tree as text, ``tree/<leaf path>/weight`` each leaf's largest
metric eigenvalue, ``tree/<leaf path>/force`` and ``.../metric`` its root-space force arrow and metric
ellipse (:meth:`Recorder.log_leaf_geometry`), ``state/q``, ``state/qd`` the root state. Timelines: ``step``
(the rollout's step index) and ``sim_time`` (simulated seconds).

Robots (:meth:`Recorder.log_robot`, :meth:`Recorder.log_robot_state`): ``world/robot/<link>/visual`` each link's
mesh from the URDF (static, in the link frame), ``world/robot/<link>`` the link's world transform at every
recorded step, ``world/robot/spheres`` the collision spheres, ``robot/limits/margin`` and ``.../active`` the
distance of each joint to its nearer limit and how many joints are within a threshold of one. A robot's tree
draws in task space (:meth:`Recorder.log_task_geometry`): each leaf under a frame's position, axis or pose
gets ``tree/<leaf path>/force`` (an arrow at the frame) and ``tree/<leaf path>/metric`` (an ellipsoid).

Worlds (:meth:`Recorder.log_world`, :meth:`Recorder.log_world_state`, :meth:`Recorder.world_logger`):
``world/<obstacle>`` each obstacle's shape and pose (moving ones at every recorded step, removed ones cleared),
``world/robot/spheres`` coloured by clearance (:meth:`Recorder.log_clearance`: red touching, green from 0.15 m),
``tree/<leaf path>/force`` the pushing forces of the leaves on ObstacleDistances nodes as arrows at the spheres
(:meth:`Recorder.log_avoidance`); their weights join the others (0 while no pair is active).

What changes every recorded step is buffered and sent as columns (``send_columns``), not logged call by call:
a ``log`` call costs 25-50 µs, a buffered row ~1 µs; eigendecompositions, quaternions and poses are computed
when the rows are sent, batched over the frames. Record at a display rate (:func:`display_every`: ~30 frames
per simulated second), so the recorder's work stays small next to the control loop; the rest is paid at close,
when the columns are sent and the file written (``rmptree bench record`` measures both).

The package: :mod:`.recorder` (the Recorder: stream, timelines, steps, scalars), :mod:`.columns` (buffers sent
as columns), :mod:`.drawing` (points, lines, ellipses, leaf geometry, layout), :mod:`.robot` (robots and
targets), :mod:`.task` (a robot's tree in task space), :mod:`.world` (obstacles, clearance, avoidance forces),
:mod:`.guidance` (a guided tree's plan), :mod:`.meshes` (URDF link meshes), :mod:`.geometry` (helpers without
rerun), :mod:`.files` (where recordings go, how to open them), :mod:`.errors`.
"""

from .drawing import DrawingMixin
from .errors import RecorderError
from .files import announce, default_log_dir, viewer_command
from .geometry import PALETTE, compress, ellipse_points, lift3
from .guidance import GuidanceMixin
from .meshes import LinkMesh, link_meshes
from .recorder import DISPLAY_FPS, Recorder, display_every
from .robot import RobotMixin
from .sequence import record_sequence
from .task import TaskGeometryMixin
from .world import CLEARANCE_SCALE, WorldMixin, clearance_colors

__all__ = [
    "record_sequence",
    "CLEARANCE_SCALE",
    "DISPLAY_FPS",
    "PALETTE",
    "DrawingMixin",
    "GuidanceMixin",
    "LinkMesh",
    "Recorder",
    "RecorderError",
    "RobotMixin",
    "TaskGeometryMixin",
    "WorldMixin",
    "announce",
    "clearance_colors",
    "compress",
    "default_log_dir",
    "display_every",
    "ellipse_points",
    "lift3",
    "link_meshes",
    "viewer_command",
]
