"""MuJoCo in the loop: a tree drives a robot with real dynamics (gravity, inertia, torque limits, contacts).

Needs the optional extra ``sim`` (``pip install 'rmptree[sim]'``, the package ``mujoco`` ≥ 3.2); importing
this package does not, and without MuJoCo a model build or a simulation raises
:class:`~rmptree.sim.errors.MissingSimulatorError` (an ``ImportError``) naming the extra.

>>> import rmptree as rt
>>> from rmptree.sim import simulate
>>> robot = rt.robots.load("panda")
>>> tree = rt.presets.reach(robot, [0.5, 0.2, 0.4], world=world)
>>> traj = simulate(tree, robot.q0, dt=1 / 80, steps=320, contact=True)
>>> print(traj.contact_summary()); print(traj.sim_summary())

- :class:`SimModel` (:mod:`.model`): the MuJoCo model built in code (``MjSpec``) from the robot's URDF
  (:mod:`.robot_spec`: bodies, the URDF's inertias, joints with limits and damping, locked joints welded at
  their values, collision meshes as STL, :mod:`.meshes`, one torque motor per joint within the URDF's effort
  limits) and the world (:mod:`.world_spec`: static obstacles as geoms, moving ones as mocap bodies).
- :func:`simulate` (:mod:`.loop`): the controller loop at the robot's control rate, computed torque
  (:mod:`.control`; through the jerk-limited command stage with ``execute=True``), MuJoCo's own
  robot–obstacle contacts counted (:mod:`.contacts`); the result, :class:`SimTrajectory`
  (:mod:`.trajectory`), is a :class:`~rmptree.Trajectory`.
- :mod:`.reach`: the benchmark's seeded scenarios in MuJoCo (``python -m rmptree.sim.reach reach-3 --seeds 20``).
"""

from .backend import mujoco
from .contacts import ContactPoint, ContactTally, SimContact
from .control import KD, KP, RESET, Command, ComputedTorque
from .errors import EXTRA, MissingSimulatorError, SimError
from .loop import control_period, simulate
from .model import SimModel
from .trajectory import SimTrajectory

__all__ = [
    "EXTRA",
    "KD",
    "KP",
    "RESET",
    "Command",
    "ComputedTorque",
    "ContactPoint",
    "ContactTally",
    "MissingSimulatorError",
    "SimContact",
    "SimError",
    "SimModel",
    "SimTrajectory",
    "control_period",
    "mujoco",
    "simulate",
]
