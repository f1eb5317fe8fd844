"""A tree driving a robot in MuJoCo: the controller loop at the robot's control rate, torques by computed
torque, contacts judged by MuJoCo, and a result shaped like :func:`~rmptree.rollout`'s.

>>> tree = rt.presets.reach(robot, goal, world=world)
>>> traj = simulate(tree, robot.q0, dt=1 / 80, steps=240, contact=True)   # 3 s simulated
>>> traj.reached, traj.sim_contact_steps, traj.max_torque_ratio, traj.summary()

Each control cycle (period T = 1/``rate``, the robot's ``control_rate`` by default: 1 kHz for the Panda,
shortened so that a whole number of cycles fills each step ``dt``, and to the tree's ``max_step``):

1. the world moves to t (``world.update(t)``) and MuJoCo's mocap bodies follow it;
2. q, q̇ are read from MuJoCo (in ``robot.joint_names`` order);
3. the tree resolves there, limit-aware over T when it has limits (``tree.resolve(q, q̇, dt=T)``, as
   ``presets.reach`` trees are);
4. :class:`~rmptree.sim.control.ComputedTorque` turns q̈ into τ = M(q)q̈_cmd + C(q, q̇)q̇ + g(q) + Dq̇ (with its
   small PD on a reference integrated from q̈), clipped to the URDF's effort limits; with ``execute=True`` the
   q̈ passes through the jerk-limited command stage first (:mod:`rmptree.command_stage`, as on a real arm) and the
   torque tracks the stage's command;
5. MuJoCo steps ``substeps`` physics steps of T/substeps with τ on the joints' motors (≤ 1 ms each by default),
   the mocap bodies moved before each; its robot–obstacle contacts are counted after every physics step.

The result is a :class:`SimTrajectory`, a :class:`~rmptree.Trajectory` (one row per step of ``dt``: ``t``,
``q``, ``qd`` measured in MuJoCo, ``qdd`` the tree's q̈ there, ``stopped``, the mesh contact check's fields
with ``contact=``, ``reached_at``, ``cycles`` the positions at every control cycle for :meth:`ratios`) plus
the torques, their ratio to the effort limits, the realised against the commanded q̈, and MuJoCo's contacts.
The recorder and anything that reads a rollout's result read it unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .. import running
from ..errors import RmpTreeError
from ..limits import Limits
from ..rollout import Cycles
from ..running import RowJudge, command_stage, contact_checker, moving_worlds, stop_and_goal, whole
from ..world import World
from .contacts import ContactTally
from .control import KD, KP, RESET, ComputedTorque
from .errors import SimError
from .model import SimModel
from .trajectory import SimTrajectory

MAX_PHYSICS_STEP = 1e-3  # s: the longest MuJoCo step by default (a control period longer than this is split)
WHERE = "rmptree.sim.simulate"


def _robot_of(tree, robot):
    found = robot if robot is not None else tree.find_robot()
    if found is None:
        raise SimError(
            "rmptree.sim.simulate: the tree names no robot (no tree.robot and not one robot in its maps); "
            "pass robot="
        )
    if tree.dim != found.dof:
        raise SimError(
            f"rmptree.sim.simulate: the tree's root has {tree.dim} coordinates, the robot {found.name!r} "
            f"{found.dof} joints"
        )
    return found


def _world_of(tree, world):
    if isinstance(world, str):
        if world != "auto":
            raise SimError(f"rmptree.sim.simulate: world must be 'auto', a World or None, got {world!r}")
        return tree.world
    if world is not None and not isinstance(world, World):
        raise SimError(f"rmptree.sim.simulate: world must be 'auto', a World or None, got {world!r}")
    return world


def control_period(robot, tree, dt: float, rate: float | None = None) -> tuple[float, int]:
    """(T s, cycles per step) of a run of ``tree`` on ``robot`` at steps of ``dt`` s, with ``rate`` (Hz) checked:
    :func:`rmptree.running.control_period`."""
    if rate is not None and (
        isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate <= 0
    ):
        raise SimError(f"rmptree.sim.simulate: rate must be a positive number of Hz, got {rate!r}")
    return running.control_period(robot, tree, dt, rate)


def simulate(
    tree,
    q0=None,
    qd0=None,
    dt: float = 0.01,
    steps: int = 100,
    *,
    robot=None,
    world="auto",
    model: SimModel | None = None,
    rate: float | None = None,
    substeps: int | None = None,
    stop: Callable | str | None = None,
    on_step: Callable | None = None,
    limits="auto",
    clearance: Callable | None = None,
    contact=None,
    stop_on_contact: bool = False,
    execute=False,
    kp: float = KP,
    kd: float = KD,
    reset: float = RESET,
    dynamics: str = "pinocchio",
    integrator: str = "euler",
    mesh_dir=None,
    moving=(),
) -> SimTrajectory:
    """Drive the robot in MuJoCo with ``tree`` from (q0, q̇0) (default robot.q0, 0) for ``steps`` steps of ``dt``
    s (the module docstring gives the loop); returns a :class:`SimTrajectory`.

    ``tree``: any :class:`~rmptree.Controller`. ``robot``: default the tree's (``tree.find_robot()``: its
    ``robot``, or the one robot its maps are on); ``world``: "auto" (the
    tree's ``world``, as ``presets.reach(world=...)`` sets it), a World, or None; ``model``: a
    :class:`~rmptree.sim.SimModel` to reuse (else one is built from the robot and world, with ``integrator``,
    ``mesh_dir`` and ``moving``); ``rate`` [Hz] the control rate (default the robot's); ``substeps`` the
    physics steps per control cycle (default enough for ≤ 1 ms each); ``kp`` [1/s²], ``kd`` [1/s], ``reset``
    [rad], ``dynamics`` ("pinocchio" or "mujoco"): the computed torque's (:mod:`rmptree.sim.control`).
    ``execute``: True (or a :class:`~rmptree.command_stage.CommandStage` of the run's period) passes the tree's q̈
    through the jerk-limited command stage each cycle, as ``rollout(..., execute=True)`` and a real arm do,
    and the computed torque tracks the stage's command (needs limits with acceleration and jerk).

    As in :func:`~rmptree.rollout`: ``stop(t, q, qd, result)`` a truthy value ends the run (or "reached");
    ``on_step(k, t, q, qd, result)`` after every row (a recorder's logger; ``result.executed_qdd`` is the
    commanded q̈ of the computed torque, ``model.data.ctrl[model.actuators]`` the torque about to be applied,
    ``model.contacts()`` MuJoCo's contacts at the row); ``limits`` "auto" (the robot's), a Robot, a Limits or None: the
    limit-aware resolve's; ``clearance(q)`` recorded per row; ``contact`` a ContactChecker or True (the
    robot's collision meshes against the world after every row); ``stop_on_contact`` ends the run at the
    first row in contact by the mesh check or by MuJoCo (``stopped="contact"``). A start outside the
    position limits raises LimitError; an rmptree error mid-run propagates with the rows so far attached
    as ``error.trajectory``.
    """
    tree = running.controller_of(tree, WHERE)
    bot = _robot_of(tree, robot)
    scene = _world_of(tree, world)
    dt = float(dt)
    if not (math.isfinite(dt) and dt > 0):
        raise SimError(f"rmptree.sim.simulate: dt must be a positive number of seconds, got {dt!r}")
    steps = whole(steps, "steps", WHERE)
    if steps < 0:
        raise SimError(f"rmptree.sim.simulate: steps must be >= 0, got {steps}")
    q = np.array(bot.q0 if q0 is None else q0, dtype=float)
    qd = np.zeros(bot.dof) if qd0 is None else np.array(qd0, dtype=float)
    if q.shape != (bot.dof,) or qd.shape != (bot.dof,):
        raise SimError(
            f"rmptree.sim.simulate: q0 and qd0 must have shape ({bot.dof},), got {q.shape}, {qd.shape}"
        )
    bot.check_within_limits(q, "simulate start q0")
    period, cycles = control_period(bot, tree, dt, rate)
    n_sub = (
        max(1, math.ceil(period / MAX_PHYSICS_STEP - 1e-9))
        if substeps is None
        else whole(substeps, "substeps", WHERE)
    )
    if n_sub < 1:
        raise SimError(f"rmptree.sim.simulate: substeps must be >= 1, got {n_sub}")
    if model is None:
        model = SimModel(bot, scene, integrator=integrator, mesh_dir=mesh_dir, moving=moving)
    elif model.robot is not bot:
        raise SimError("rmptree.sim.simulate: model= was built for another robot than the tree's")
    elif scene is None:
        scene = model.world
    elif model.world is not scene:
        raise SimError(
            "rmptree.sim.simulate: model= was built with another World than the run's (the tree's or world=); "
            "build it with the same World, whose obstacles MuJoCo then follows"
        )
    h = period / n_sub
    model.timestep = h
    mj, m, data = model.mj, model.model, model.data
    box = running.run_limits(limits, bot, bot.dof, WHERE, SimError)
    resolve = running.resolver(tree, box, period)
    checker = contact_checker(contact, bot, scene, WHERE, SimError)
    worlds = moving_worlds(tree, checker, scene)
    stop, goal = stop_and_goal(tree, stop, "rmptree.sim.simulate")
    controller = ComputedTorque(model, kp=kp, kd=kd, reset=reset, dynamics=dynamics)
    stage = command_stage(execute, box, period, WHERE, SimError)
    if stage is not None and abs(stage.period - period) > 1e-12 * period:
        raise SimError(
            f"{WHERE}(execute=stage): the stage's period {stage.period:g} s is not the run's control period "
            f"{period:g} s (control_period(robot, tree, dt) gives it)"
        )
    lower, upper = bot.lower, bot.upper
    vmax = np.where(np.isfinite(bot.velocity_limit) & (bot.velocity_limit > 0), bot.velocity_limit, np.inf)
    effort = model.effort
    finite_effort = np.isfinite(effort) & (effort > 0)
    tally = ContactTally()

    def move(time: float) -> None:
        for w in worlds:
            w.update(time)
        model.sync_world()

    rows: dict[str, list] = {
        k: [] for k in ("t", "q", "qd", "qdd", "eqdd", "cmd", "tau", "ratio", "ref", "pl", "vl", "cl", "sc")
    }
    fine_q = [q.copy()]
    errors_sq, error_max, ratio_max = 0.0, 0.0, 0.0
    error_count = clipped = guard = singular = 0
    judge = RowJudge(checker, stop, stop_on_contact)
    reached_at: float | None = None
    reason = "steps"

    def ratio_of(demand: np.ndarray) -> np.ndarray:
        return np.where(finite_effort, np.abs(demand) / np.where(finite_effort, effort, 1.0), 0.0)

    def result(why: str) -> SimTrajectory:
        n = bot.dof
        arr = {k: np.array(v, dtype=float) for k, v in rows.items() if k not in ("pl", "vl", "sc")}
        T = len(rows["t"])
        # The last row's cycle may not have run (the run stopped there): pad with what is known.
        for k in ("eqdd", "cmd", "tau", "ratio"):
            arr[k] = np.array(rows[k] + [np.full(n, np.nan)] * (T - len(rows[k])), dtype=float).reshape(-1, n)
        mc = np.array(judge.clearances, dtype=float) if checker is not None else None
        return SimTrajectory(
            t=arr["t"],
            q=arr["q"].reshape(-1, n),
            qd=arr["qd"].reshape(-1, n),
            qdd=arr["qdd"].reshape(-1, n),
            stopped=why,
            singular_steps=singular,
            position_limited=np.array(rows["pl"], dtype=bool).reshape(-1, n),
            velocity_limited=np.array(rows["vl"], dtype=bool).reshape(-1, n),
            clearance=arr["cl"],
            limits=box if box is not None else Limits.of(bot),
            contact_clearance=mc,
            min_clearance=(float(mc.min()) if mc.size else None) if mc is not None else None,
            first_contact=judge.first,
            start_in_collision=judge.start_hit,
            executed_qdd=arr["eqdd"],
            cycles=Cycles(period, np.array(fine_q).reshape(-1, n)),
            guard_steps=guard,
            reached_at=reached_at,
            commanded_qdd=arr["cmd"],
            qdd_error=arr["eqdd"] - arr["cmd"],
            rms_qdd_error=math.sqrt(errors_sq / error_count) if error_count else 0.0,
            max_qdd_error=error_max,
            reference_error=arr["ref"].reshape(-1, n),
            reference_resets=controller.resets,
            torque=arr["tau"],
            torque_ratio=arr["ratio"],
            max_torque_ratio=ratio_max,
            clipped_cycles=clipped,
            effort=effort.copy(),
            sim_contacts=np.array(rows["sc"], dtype=int),
            sim_contact_steps=tally.steps,
            sim_contact_total=tally.total,
            sim_contact_pairs=tally.pairs(),
            period=period,
            substeps=n_sub,
            timestep=h,
        )

    t = 0.0
    mj.mj_resetData(m, data)  # a fresh start (time 0, no warm start, no control) whatever ran before
    model.set_state(q, qd)
    controller.reset(q, qd)
    if stage is not None:
        stage.reset(q, qd)

    def cycle(q, qd, qdd):
        """The torque command of one cycle at the measured (q, q̇) for the tree's q̈."""
        if stage is None:
            return controller.command(q, qd, qdd, period, n_sub)
        q_s, qd_s, a_s = stage.q, stage.qd, stage.qdd
        drifted = bool(np.max(np.abs(q_s - q), initial=0.0) > controller.reset_threshold)
        if drifted:  # the arm was held off the command (a contact, a clipped torque): start again from it
            stage.reset(q, qd, a_s)
            controller.resets += 1
            q_s, qd_s = stage.q, stage.qd
        new = stage.step(qdd)
        return controller.track(q, qd, 0.5 * (a_s + new.qdd), q_s, qd_s, drifted)

    sim_touched = False  # a MuJoCo contact since the last row
    try:
        for k in range(steps + 1):
            move(t)
            mj.mj_forward(m, data)
            q, qd = model.state()
            res = resolve(q, qd)
            now = model.contacts()
            sim_touched = sim_touched or bool(now)
            rows["t"].append(t), rows["q"].append(q), rows["qd"].append(qd), rows["qdd"].append(res.qdd)
            rows["sc"].append(len(now))
            rows["pl"].append((q < lower - 1e-9) | (q > upper + 1e-9)), rows["vl"].append(np.abs(qd) > vmax)
            rows["cl"].append(clearance(q) if clearance is not None else math.nan)
            rows["ref"].append((stage.q if stage is not None else controller.q_ref) - q)
            singular += bool(res.singular)
            if goal is not None and reached_at is None and goal.within(q):
                reached_at = t
            touched = judge.contact(k, t, q) or sim_touched
            last = k == steps
            command = None
            if not last:  # the first cycle's torque, on the motors before on_step sees the row
                command = cycle(q, qd, res.qdd)
                res.executed_qdd = command.qdd
                data.ctrl[model.actuators] = command.torque
            if on_step is not None:
                on_step(k, t, q, qd, res)
            why = judge.end(touched, t, q, qd, res)
            if why:
                reason = why
                break
            if last:
                break
            sim_touched = False
            for c in range(cycles):
                tc = t + c * period
                if c:
                    move(tc)
                    q, qd = model.state()
                    command = cycle(q, qd, resolve(q, qd).qdd)
                data.ctrl[model.actuators] = command.torque
                for s in range(n_sub):
                    if s and model.mocap:
                        move(tc + s * h)
                    mj.mj_step(m, data)
                    if tally.add(tc + s * h, model.contacts()):
                        sim_touched = True
                q_after, qd_after = model.state()
                realised = (qd_after - qd) / period
                err = realised - command.qdd
                errors_sq += float(err @ err)
                error_count += err.size
                error_max = max(error_max, float(np.max(np.abs(err))))
                ratio = ratio_of(command.demand)
                ratio_max = max(ratio_max, float(ratio.max(initial=0.0)))
                clipped += command.clipped
                beyond = (q_after < lower - 1e-9) | (q_after > upper + 1e-9) | (np.abs(qd_after) > vmax)
                guard += bool(beyond.any())
                fine_q.append(q_after)
                if c == 0:
                    rows["eqdd"].append(realised), rows["cmd"].append(command.qdd)
                    rows["tau"].append(command.torque), rows["ratio"].append(ratio)
            t = (k + 1) * dt
    except RmpTreeError as exc:
        exc.trajectory = result("error")
        raise
    return result(reason)
