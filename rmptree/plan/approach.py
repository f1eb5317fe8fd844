"""The last stretch to a grasp: backing the hand out of the goal along its own approach axis.

A goal deep in a shelf, a cage or under a table sits in a narrow pocket of configuration space (few of the
configurations within a tenth of a radian of it are free), where a
sampling planner grows its goal tree slowly. A grasp is approached along the hand's axis, so the planner
plans to the **pre-grasp** instead: the configuration with the frame moved back by up to ``distance`` along
its own −axis, the orientation held, and the path ends with that straight retreat reversed. The retreat is
differential IK from the goal configuration in steps of δ = ``step`` m, each

    q ← q + J⁺(q)·[p* − p(q); log(R* R(q)ᵀ)],   p* = p_goal − k·δ·a,  R* = R_goal

(J the frame's 6 × dof Jacobian in the world's axes, J⁺ its damped pseudoinverse, a the world direction of
the frame's axis at the goal; two corrections per step, clipped into the joint limits), kept as long as the
states stay within POSE_TOLERANCE of the straight line and the motion through them is valid.
"""

from __future__ import annotations

import numpy as np

from .._pinocchio import pinocchio

DISTANCE = 0.12  # m: how far the hand backs out at most
STEP = 0.005  # m per retreat state
DAMPING = 1e-4  # of the pseudoinverse, (JJᵀ + λI)⁻¹: keeps a step finite near a singularity
MIN_DISTANCE = 0.02  # m: a retreat shorter than this is not worth a detour
POSE_TOLERANCE = 1e-3  # m (and 10x in rad): a retreat state farther than this from the straight line ends it


class FramePoses:
    """A frame's pose and world-aligned Jacobian on pinocchio data of its own."""

    def __init__(self, robot, frame: str | None = None):
        self.robot, self.pin = robot, pinocchio()
        self.frame = robot.frame_id(frame or robot.ee_frame)
        self.data = robot.model.createData()

    def pose(self, q) -> np.ndarray:
        pin, model, data = self.pin, self.robot.model, self.data
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        return np.array(data.oMf[self.frame].homogeneous)

    def jacobian(self, q) -> np.ndarray:
        pin, model, data = self.pin, self.robot.model, self.data
        J = pin.computeFrameJacobian(
            model, data, np.asarray(q, dtype=float), self.frame, pin.LOCAL_WORLD_ALIGNED
        )
        return np.asarray(J)


def retreat(
    robot, q_goal, validity, *, frame=None, axis: str = "z", distance=DISTANCE, step=STEP
) -> np.ndarray:
    """The retreat states (M, dof) from ``q_goal`` (row 0) backing ``frame`` out along its −``axis`` by up
    to ``distance`` m (module docstring): the longest prefix that stays within the limits and is a valid
    motion for ``validity``. One row (the goal alone) when even the first ``MIN_DISTANCE`` is blocked."""
    pin = pinocchio()
    poses = FramePoses(robot, frame)
    q = np.asarray(q_goal, dtype=float).copy()
    T_goal = poses.pose(q)
    a = T_goal[:3, "xyz".index(axis)].copy()
    R_goal = T_goal[:3, :3]
    states = [q.copy()]
    for k in range(1, int(round(distance / step)) + 1):
        p_want = T_goal[:3, 3] - k * step * a
        for _ in range(2):
            T = poses.pose(q)
            error = np.concatenate([p_want - T[:3, 3], pin.log3(R_goal @ T[:3, :3].T)])
            J = poses.jacobian(q)
            q = q + J.T @ np.linalg.solve(J @ J.T + DAMPING * np.eye(6), error)
        q = np.clip(
            q, robot.lower, robot.upper
        )  # a joint at its limit stays there; the others make up for it
        T = poses.pose(q)
        if (
            np.linalg.norm(T[:3, 3] - p_want) > POSE_TOLERANCE
            or np.linalg.norm(pin.log3(R_goal @ T[:3, :3].T)) > 10 * POSE_TOLERANCE
        ):
            break  # the limits leave no straight retreat from here
        states.append(q.copy())
    Q = np.array(states)
    # The longest valid prefix: every checked state of the motion through the retreat states, in one batch.
    pieces = [validity.motion_states(x, y)[1:] for x, y in zip(Q[:-1], Q[1:])]
    if not pieces:
        return Q[:1]
    ok = validity.valid_many(np.concatenate(pieces))
    counts = np.cumsum([len(p) for p in pieces])
    bad = np.flatnonzero(~ok)
    last = len(pieces) if not len(bad) else int(np.searchsorted(counts, bad[0], side="right"))
    keep = Q[: last + 1]
    if (len(keep) - 1) * step < MIN_DISTANCE:
        return Q[:1]
    return keep
