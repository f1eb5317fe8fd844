"""A MuJoCo model of an rmptree robot and world, compiled from an ``MjSpec`` built in code, with the maps
between rmptree's names and MuJoCo's indices.

>>> sim = SimModel(rt.robots.load("panda"), world)
>>> sim.set_state(robot.q0)
>>> q, qd = sim.state()                      # rad, rad/s, in robot.joint_names order
>>> sim.contacts()                           # MuJoCo's robot–obstacle contacts now

The robot comes from its URDF (:mod:`rmptree.sim.robot_spec`), the obstacles from the world
(:mod:`rmptree.sim.world_spec`). Gravity is the robot's pinocchio model's (−9.81 m/s² along z by default),
so the simulator and the controller's inverse dynamics agree; the physics step is ``timestep`` [s]
(:func:`~rmptree.sim.simulate` sets it from the control period). The integrator is MuJoCo's semi-implicit
Euler by default, with the joints' damping integrated explicitly (``mjDSBL_EULERDAMP``): MuJoCo's implicit
damping solves (M + hD)q̈ = τ − c − Dq̇, which a computed torque from M q̈ + c + Dq̇ misses by hD/M (0.4 % of
q̈ on the small test arm); explicit, the realised q̈ is the commanded one to round-off when a control cycle
is one physics step, and it is stable while hD ≪ M (URDF damping: h·D/M ~ 1e-4 on the Panda).
"implicitfast" and "rk4" on request.
"""

from __future__ import annotations

import numpy as np

from .backend import mujoco
from .contacts import robot_contacts
from .errors import SimError
from .robot_spec import add_robot
from .world_spec import WorldParts, add_world

INTEGRATORS = {"euler": "mjINT_EULER", "implicitfast": "mjINT_IMPLICITFAST", "rk4": "mjINT_RK4"}
DEFAULT_TIMESTEP = 1e-3  # s: the physics step when the robot has no control rate


class SimModel:
    """A compiled MuJoCo model (``model``, ``data``) of ``robot`` among ``world``'s obstacles.

    Index maps (arrays of ints, in ``robot.joint_names`` order): ``qpos`` the joints' addresses in
    ``data.qpos``, ``dofs`` in ``data.qvel``/``qacc``/``qfrc_*``, ``actuators`` the motors' indices in
    ``data.ctrl``. ``robot_geoms`` {geom id: (geom name, link)}, ``obstacle_geoms`` {geom id: (geom name,
    obstacle)}; ``effort`` (dof,) [N·m or N] the motors' limits (inf for none), ``damping`` (dof,) the joints'
    viscous damping [N·m·s/rad or N·s/m]; ``parts`` and ``world_parts`` what the builders added; ``spec`` the
    MjSpec (``spec.to_xml()`` shows the model as MJCF).

    ``mesh_dir``: where converted meshes go (default a cache in the system's temporary folder); ``visual``:
    add the URDF's visual geometry (never colliding); ``moving``: obstacle names to put on mocap bodies besides
    those with a trajectory. SimError for a robot without a URDF or a model MuJoCo refuses (its message);
    MissingSimulatorError without MuJoCo.
    """

    def __init__(
        self,
        robot,
        world=None,
        *,
        timestep: float | None = None,
        integrator: str = "euler",
        mesh_dir=None,
        visual: bool = False,
        moving=(),
    ):
        mj = self.mj = mujoco()
        if integrator not in INTEGRATORS:
            raise SimError(
                f"rmptree.sim: integrator must be one of {sorted(INTEGRATORS)}, got {integrator!r}"
            )
        if timestep is None:
            rate = getattr(robot, "control_rate", None)
            timestep = 1.0 / rate if rate else DEFAULT_TIMESTEP
        if not (isinstance(timestep, (int, float)) and np.isfinite(timestep) and timestep > 0):
            raise SimError(f"rmptree.sim: timestep must be a positive number of seconds, got {timestep!r}")
        self.robot, self.world = robot, world
        spec = self.spec = mj.MjSpec()
        spec.modelname = str(robot.name)
        spec.compiler.degree = False  # radians, as the URDF
        # The URDF's inertias only: geoms never add mass.
        spec.compiler.inertiafromgeom = mj.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
        spec.option.timestep = float(timestep)
        spec.option.integrator = getattr(mj.mjtIntegrator, INTEGRATORS[integrator])
        spec.option.gravity = np.array(robot.model.gravity.linear, dtype=float)
        if integrator == "euler":  # damping explicit, as the controller's inverse dynamics has it (see above)
            spec.option.disableflags |= int(mj.mjtDisableBit.mjDSBL_EULERDAMP)
        self.parts = add_robot(mj, spec, robot, mesh_dir=mesh_dir, visual=visual)
        self.world_parts = add_world(mj, spec, world, moving) if world is not None else WorldParts({}, ())
        try:
            model = self.model = spec.compile()
        except Exception as exc:  # MuJoCo's compiler raises ValueError with its own message
            raise SimError(f"rmptree.sim: MuJoCo cannot compile the model of {robot.name!r}: {exc}") from exc
        self.data = mj.MjData(model)
        self.qpos = np.array([model.joint(j).qposadr[0] for j in self.parts.joints], dtype=int)
        self.dofs = np.array([model.joint(j).dofadr[0] for j in self.parts.joints], dtype=int)
        self.actuators = np.array([model.actuator(a).id for a in self.parts.actuators], dtype=int)
        self.robot_geoms = {model.geom(g).id: (g, link) for g, link in self.parts.geoms.items()}
        self.obstacle_geoms = {model.geom(g).id: (g, o) for g, o in self.world_parts.geoms.items()}
        self.mocap = self.world_parts.bind(model)
        self.effort, self.damping = self.parts.effort, self.parts.damping
        self.sync_world()
        mj.mj_forward(model, self.data)

    @property
    def timestep(self) -> float:
        """The physics step [s] (``model.opt.timestep``); settable."""
        return float(self.model.opt.timestep)

    @timestep.setter
    def timestep(self, value: float) -> None:
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise SimError(f"rmptree.sim: timestep must be a positive number of seconds, got {value!r}")
        self.model.opt.timestep = float(value)

    def set_state(self, q, qd=None) -> None:
        """Put the robot at (q, q̇) (rad or m, and per s; robot.joint_names order; q̇ = 0 if None), time 0
        kept as it is, and recompute everything that depends on it (``mj_forward``)."""
        q = np.asarray(q, dtype=float)
        qd = np.zeros_like(q) if qd is None else np.asarray(qd, dtype=float)
        if q.shape != (self.robot.dof,) or qd.shape != (self.robot.dof,):
            raise SimError(
                f"rmptree.sim: set_state needs q and qd of shape ({self.robot.dof},), got {q.shape}, {qd.shape}"
            )
        self.data.qpos[self.qpos] = q
        self.data.qvel[self.dofs] = qd
        self.mj.mj_forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) now, copies, in robot.joint_names order."""
        return self.data.qpos[self.qpos].copy(), self.data.qvel[self.dofs].copy()

    def sync_world(self) -> None:
        """Move the mocap bodies to their obstacles' current poses (call after ``world.update(t)``)."""
        if self.mocap:
            self.world_parts.sync(self.mj, self.data, self.mocap)

    def contacts(self) -> list:
        """MuJoCo's robot–obstacle contacts now (after a step or ``mj_forward``), as
        :class:`~rmptree.sim.contacts.ContactPoint`."""
        return robot_contacts(self.mj, self.model, self.data, self.robot_geoms, self.obstacle_geoms)

    def mass_matrix(self) -> np.ndarray:
        """MuJoCo's joint-space mass matrix M(q) (dof, dof) at the current state (after ``mj_forward``)."""
        mj, n = self.mj, self.model.nv
        M = np.zeros((n, n))
        try:
            mj.mj_fullM(self.model, self.data, M)  # MuJoCo ≥ 4
        except TypeError:
            mj.mj_fullM(self.model, M, self.data.qM)  # MuJoCo 3
        return M[np.ix_(self.dofs, self.dofs)]

    def inverse_dynamics(self, qdd) -> np.ndarray:
        """τ (dof,) [N·m or N] that gives q̈ = ``qdd`` at the current (q, q̇), by MuJoCo's ``mj_inverse``:
        τ = M(q)q̈ + c(q, q̇) + g(q) − f_passive − f_constraint, f_passive = −Dq̇ the joints' damping and
        f_constraint the contact and limit forces MuJoCo's soft constraints give at that q̈."""
        data = self.data
        data.qacc[:] = 0.0
        data.qacc[self.dofs] = qdd
        self.mj.mj_inverse(self.model, data)
        return data.qfrc_inverse[self.dofs].copy()

    def __repr__(self) -> str:
        m = self.model
        return (
            f"SimModel('{self.robot.name}', dof={self.robot.dof}, {len(self.robot_geoms)} robot geoms, "
            f"{len(self.obstacle_geoms)} obstacles ({len(self.mocap)} moving), timestep={m.opt.timestep:g} s)"
        )
