"""A run in plain arrays for other tools, and how to drive a simulator with ``resolve``.

**Arrays.** :func:`trajectory_arrays` gives a rollout's rows as a dict of numpy arrays (``t`` (T,), ``q``,
``qd``, ``qdd`` (T, n), and the per-row fields the run has: ``clearance``, ``contact_clearance`` (T,) m,
``position_limited``, ``velocity_limited`` (T, n) bool); :func:`resolved_arrays` one resolve's result (``q``,
``qd``, ``qdd``, ``force`` (n,), ``metric`` (n, n), and per leaf, by its path: its node state, metric
diagonal and trace, force, and the force pulled back to the root). The ``*_columns`` variants flatten the
same into 1-D columns of equal length with names such as ``q[0]`` (or ``q[panda_joint1]`` when given a robot
or joint names), which ``pandas.DataFrame(columns)`` takes as they are; :class:`StepLog` collects one row
per step of a rollout (``rollout(..., on_step=log)``). Nothing here needs pandas.

    >>> log = StepLog(robot)
    >>> traj = rmptree.rollout(tree, robot.q0, dt=1 / 240, steps=480, on_step=log)
    >>> steps = pandas.DataFrame(log.columns())           # per step: q, q̈, each leaf's weight and force
    >>> rows = pandas.DataFrame(trajectory_columns(traj, robot))
    >>> numpy.savez("run.npz", **trajectory_arrays(traj))

**Driving a simulator.** A tree is a controller: each control step, read (q, q̇) from the simulator in the
robot's joint order (``robot.joint_names``), ``res = tree.resolve(q, q̇)``, and send ``res.qdd`` on, either

- as a computed torque τ = M(q)·q̈ + c(q, q̇) + g(q) (the simulator's own inverse dynamics; a torque-
  controlled arm follows q̈ exactly when the simulator's model is the URDF's), or
- as position / velocity targets: integrate a reference (q_ref, q̇_ref) with q̈ in sub-steps of at most
  ``tree.max_step`` and send q_ref (and q̇_ref) to the joints' PD drives. This is how Isaac Sim runs RMPflow
  (its articulation follows the integrated targets); start the reference at the measured state and reset it
  to the measurement when the two drift apart (a contact stops the arm).

MuJoCo (``pip install mujoco``; a model of the same robot: its URDF loads as it is when its meshes are found,
or an MJCF such as MuJoCo Menagerie's), as a computed torque applied to the arm's joints (with motors of
gear 1 on them, ``data.ctrl[motors] = ...`` instead)::

    import mujoco, numpy as np
    model = mujoco.MjModel.from_xml_path(str(robot.urdf_path)); data = mujoco.MjData(model)
    qpos = [model.joint(j).qposadr[0] for j in robot.joint_names]   # the robot's joint order
    dofs = [model.joint(j).dofadr[0] for j in robot.joint_names]
    data.qpos[qpos] = robot.q0; mujoco.mj_forward(model, data)
    for _ in range(int(3 / model.opt.timestep)):
        q, qd = data.qpos[qpos].copy(), data.qvel[dofs].copy()
        res = tree.resolve(q, qd)
        data.qacc[:] = 0.0; data.qacc[dofs] = res.qdd
        mujoco.mj_inverse(model, data)                  # qfrc_inverse: the force that gives q̈
        data.qfrc_applied[:] = 0.0; data.qfrc_applied[dofs] = data.qfrc_inverse[dofs]
        mujoco.mj_step(model, data)

pybullet (``pip install pybullet``; the same URDF), with its inverse dynamics: its default velocity motors
must be switched off before torques act, and ``calculateInverseDynamics`` takes every movable joint (the
fingers too)::

    import pybullet as p, numpy as np
    p.connect(p.DIRECT); p.setGravity(0, 0, -9.81); p.setTimeStep(1 / 240)
    body = p.loadURDF(str(robot.urdf_path), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE)
    index = {p.getJointInfo(body, i)[1].decode(): i for i in range(p.getNumJoints(body))}
    movable = [i for i in range(p.getNumJoints(body)) if p.getJointInfo(body, i)[2] != p.JOINT_FIXED]
    arm = [movable.index(index[j]) for j in robot.joint_names]     # the robot's joints among the movable
    for j, q0 in zip(robot.joint_names, robot.q0):
        p.resetJointState(body, index[j], q0)
    p.setJointMotorControlArray(body, movable, p.VELOCITY_CONTROL, forces=[0.0] * len(movable))
    for _ in range(3 * 240):
        states = p.getJointStates(body, movable)
        q_all, qd_all = [s[0] for s in states], [s[1] for s in states]
        qdd_all = np.zeros(len(movable))
        qdd_all[arm] = tree.resolve(np.array(q_all)[arm], np.array(qd_all)[arm]).qdd
        tau = p.calculateInverseDynamics(body, q_all, qd_all, qdd_all.tolist())
        p.setJointMotorControlArray(body, movable, p.TORQUE_CONTROL, forces=tau)
        p.stepSimulation()

Or, with position targets (either simulator): keep ``q_ref, qd_ref``, and each control step of ``dt`` run
``tree.substeps_for(dt)`` Euler sub-steps ``qd_ref += h * tree.resolve(q_ref, qd_ref).qdd; q_ref += h * qd_ref``
before sending ``q_ref`` (pybullet: ``POSITION_CONTROL`` with ``targetPositions``/``targetVelocities``;
MuJoCo: position actuators' ``ctrl``). A tree with a :class:`~rmptree.World` needs ``world.update(t)`` (or
the obstacles' new poses) before each resolve, as ``rollout`` does.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import ParameterError, ShapeError

_OPTIONAL_ROWS = ("clearance", "contact_clearance", "position_limited", "velocity_limited")


def _joint_labels(joints, n: int) -> list[str]:
    """Column labels for n joints: the robot's joint names, the names given, or 0..n-1."""
    if joints is None:
        return [str(i) for i in range(n)]
    names = list(getattr(joints, "joint_names", joints))
    if len(names) != n:
        raise ShapeError(f"export: {len(names)} joint names for {n} joints")
    return [str(name) for name in names]


def trajectory_arrays(traj) -> dict[str, np.ndarray]:
    """A :class:`~rmptree.Trajectory` as {name: array}: ``t`` (T,) s, ``q`` (T, n) rad, ``qd`` (T, n) rad/s,
    ``qdd`` (T, n) rad/s², and those of ``clearance`` (T,) m (when the run had a clearance function),
    ``contact_clearance`` (T,) m (with a contact check), ``position_limited``/``velocity_limited`` (T, n)
    bool (with limits) that the run has. Copies: changing them leaves the trajectory as it was."""
    for name in ("t", "q", "qd", "qdd"):
        if not hasattr(traj, name):
            raise ParameterError(
                f"trajectory_arrays needs a Trajectory (t, q, qd, qdd), got {type(traj).__name__}"
            )
    out = {name: np.array(getattr(traj, name), dtype=float) for name in ("t", "q", "qd", "qdd")}
    for name in _OPTIONAL_ROWS:
        value = getattr(traj, name, None)
        if value is None:
            continue
        value = np.array(value)
        if name == "clearance" and np.isnan(value).all():  # rollout fills NaN without a clearance function
            continue
        out[name] = value
    return out


def _flatten(arrays: dict[str, np.ndarray], labels: list[str], n: int) -> dict[str, np.ndarray]:
    """(T, ...) arrays as 1-D columns: (T,) kept; (T, n) by joint label; (T, k) by index; (T, a, b) by [i,j]."""
    out = {}
    for name, arr in arrays.items():
        if arr.ndim == 1:
            out[name] = arr
        elif arr.ndim == 2:
            names = labels if arr.shape[1] == n else [str(i) for i in range(arr.shape[1])]
            for j, label in enumerate(names):
                out[f"{name}[{label}]"] = arr[:, j]
        elif arr.ndim == 3:
            for i in range(arr.shape[1]):
                for j in range(arr.shape[2]):
                    out[f"{name}[{i},{j}]"] = arr[:, i, j]
        else:
            raise ShapeError(f"export: cannot flatten {name} of shape {arr.shape}")
    return out


def trajectory_columns(traj, joints=None) -> dict[str, np.ndarray]:
    """:func:`trajectory_arrays` as 1-D columns of length T: ``t``, ``q[0]``, ..., ``qd[0]``, ... (or
    ``q[panda_joint1]``, ... when ``joints`` is a Robot or a list of joint names), for
    ``pandas.DataFrame(columns)``."""
    arrays = trajectory_arrays(traj)
    n = arrays["q"].shape[1]
    return _flatten(arrays, _joint_labels(joints, n), n)


def _terms(result, root: bool):
    if not hasattr(result, "leaf_terms"):
        raise ParameterError(f"export needs a Resolved (tree.resolve) result, got {type(result).__name__}")
    return result.leaf_terms(root)


def resolved_arrays(result, root: bool = True) -> dict[str, np.ndarray]:
    """One :class:`~rmptree.Resolved` (``tree.resolve(q, qd)``) as {name: array}:

    - ``q``, ``qd``, ``qdd``, ``force`` (n,) and ``metric`` (n, n) at the root; ``singular``, ``clamped`` (0-d)
    - per leaf, by its path P (as in ``print(tree)``): ``P.x``, ``P.xd`` (m,) its node's state, ``P.metric_diag``
      (m,) and ``P.metric_trace`` (0-d) its metric, ``P.weight`` (0-d) the metric's largest eigenvalue,
      ``P.force`` (m,) in its own space, and with ``root``: ``P.root_force`` (n,) Jᵀ(f − MJ̇ẋ) and
      ``P.root_metric_trace`` (0-d) tr(JᵀMJ), its own share of the root's (a pass per leaf)

    A leaf on a node of varying dimension (the active obstacle pairs) gives arrays of varying length."""
    terms = _terms(result, root)
    out = {
        "q": np.array(result.q, dtype=float),
        "qd": np.array(result.qd, dtype=float),
        "qdd": np.array(result.qdd, dtype=float),
        "force": np.array(result.force, dtype=float),
        "metric": np.array(result.metric, dtype=float),
        "singular": np.array(bool(result.singular)),
        "clamped": np.array(bool(getattr(result, "clamped", False))),
    }
    for term in terms:
        p = term.path
        M = np.asarray(term.metric, dtype=float)
        out[f"{p}.x"] = np.array(term.x, dtype=float)
        out[f"{p}.xd"] = np.array(term.xd, dtype=float)
        out[f"{p}.metric_diag"] = np.diag(M).copy()
        out[f"{p}.metric_trace"] = np.array(float(np.trace(M)))
        out[f"{p}.weight"] = np.array(term.weight)
        out[f"{p}.force"] = np.array(term.force, dtype=float)
        if root and term.root_force is not None:
            out[f"{p}.root_force"] = np.array(term.root_force, dtype=float)
            out[f"{p}.root_metric_trace"] = np.array(float(np.trace(term.root_metric)))
    return out


def _row(result, labels: list[str], root: bool) -> dict[str, float | bool]:
    """One resolve as scalar fields (the columns of one row)."""
    arrays = resolved_arrays(result, root)
    row: dict[str, float | bool] = {}
    for name in ("q", "qd", "qdd", "force"):
        for label, v in zip(labels, arrays.pop(name)):
            row[f"{name}[{label}]"] = float(v)
    for label, v in zip(labels, np.diag(arrays.pop("metric"))):
        row[f"metric_diag[{label}]"] = float(v)
    row["singular"] = bool(arrays.pop("singular"))
    row["clamped"] = bool(arrays.pop("clamped"))
    for name, arr in arrays.items():
        path, field = name.rsplit(".", 1)
        if arr.ndim == 0:
            row[name] = float(arr)
        elif field == "force":  # of varying length on some nodes: its norm
            row[f"{path}.force_norm"] = float(np.linalg.norm(arr))
        elif field == "root_force":
            for label, v in zip(labels, arr):
                row[f"{name}[{label}]"] = float(v)
    return row


def _columns(rows: list[dict]) -> dict[str, np.ndarray]:
    """Rows as columns of equal length; a field a row lacks (a leaf added later) is NaN there."""
    names = list(dict.fromkeys(name for row in rows for name in row))
    out = {}
    for name in names:
        values = [row.get(name, np.nan) for row in rows]
        boolean = all(isinstance(v, bool) for v in values)
        out[name] = np.array(values, dtype=bool if boolean else float)
    return out


def resolved_columns(results, joints=None, root: bool = True) -> dict[str, np.ndarray]:
    """One :class:`~rmptree.Resolved` or a sequence of them (one per step) as 1-D columns of equal length:
    ``q[j]``, ``qd[j]``, ``qdd[j]``, ``force[j]``, ``metric_diag[j]`` per joint j (its index, or its name when
    ``joints`` is a Robot or a list of names), ``singular``, ``clamped``, and per leaf path P: ``P.weight``,
    ``P.metric_trace``, ``P.force_norm`` and, with ``root``, ``P.root_metric_trace`` and ``P.root_force[j]``
    (which joints each leaf drives). For ``pandas.DataFrame(columns)``."""
    if not isinstance(results, Sequence) or hasattr(results, "leaf_terms"):
        results = [results]
    if not results:
        return {}
    n = np.asarray(results[0].q).shape[0]
    labels = _joint_labels(joints, n)
    return _columns([_row(r, labels, root) for r in results])


class StepLog:
    """Collects one row of :func:`resolved_columns` per rollout step: pass it as ``rollout(..., on_step=log)``
    (or call ``log(k, t, q, qd, result)`` from a simulator loop), then ``log.columns()`` (with a ``t`` column,
    s). The row is taken at the step, so the results themselves are not kept."""

    def __init__(self, joints=None, root: bool = True):
        self.joints, self.root = joints, root
        self._rows: list[dict] = []
        self._labels: list[str] | None = None

    def __call__(self, k, t, q, qd, result) -> None:
        if self._labels is None:
            self._labels = _joint_labels(self.joints, np.asarray(result.q).shape[0])
        self._rows.append({"t": float(t), **_row(result, self._labels, self.root)})

    def __len__(self) -> int:
        return len(self._rows)

    def columns(self) -> dict[str, np.ndarray]:
        """The rows so far as 1-D columns of equal length."""
        return _columns(self._rows)

    def __repr__(self) -> str:
        return f"StepLog({len(self)} steps)"
