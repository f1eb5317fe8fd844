"""A still picture of one benchmark state: the robot's collision meshes at a configuration among the world's
obstacles, with the goal frame, drawn with matplotlib (``pip install 'rmptree[plots]'``) for reports and the
README. The Rerun recordings show the motion; this shows where a run ended, on a page.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROBOT_COLOR = (0.35, 0.45, 0.75, 0.9)
OBSTACLE_COLOR = (0.75, 0.55, 0.35, 0.15)
GOAL_COLORS = ("tab:red", "tab:green", "tab:blue")  # the goal frame's x, y, z axes


def _transformed(vertices: np.ndarray, T: np.ndarray) -> np.ndarray:
    return vertices @ T[:3, :3].T + T[:3, 3]


def _shape_mesh(obstacle):
    """A trimesh of the obstacle's solid (``Obstacle.solid()``) in its own frame (z the axis of a cylinder or
    capsule); None for a plane (unbounded) or an obstacle without a solid."""
    import trimesh

    s = obstacle.solid()
    if s is None or s.type == "plane":
        return None
    if s.type == "box":
        return trimesh.creation.box(extents=s.size)
    if s.type == "sphere":
        return trimesh.creation.icosphere(subdivisions=2, radius=s.size[0])
    if s.type == "cylinder":
        return trimesh.creation.cylinder(radius=s.size[0], height=s.size[1], sections=32)
    if s.type == "capsule":
        return trimesh.creation.capsule(height=s.size[1], radius=s.size[0])
    return s.mesh


def _meshes(robot, world, q) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(robot triangles, obstacle triangles), each a list of (F, 3, 3) arrays in the world frame."""
    from ...record.meshes import link_meshes

    arm = []
    for link, mesh in link_meshes(robot, collision=True).items():
        T = robot.frame_pose(link, q)
        arm.append(_transformed(np.asarray(mesh.vertices, dtype=float), T)[mesh.triangles])
    scene = []
    for obstacle in world.obstacles if world is not None else ():
        mesh = _shape_mesh(obstacle)
        if mesh is not None:
            scene.append(_transformed(np.asarray(mesh.vertices, dtype=float), obstacle.pose)[mesh.faces])
    return arm, scene


VIEWS = (("side", 0, 2), ("top", 0, 1), ("front", 1, 2))  # (name, horizontal axis, vertical axis)


def draw_state(robot, world, q, path, *, goal=None, title: str | None = None) -> Path:
    """Write a PNG at ``path`` of ``robot`` at configuration ``q`` (dof,) among ``world``'s obstacles (their
    meshes), in three orthographic views (side x-z, top x-y, front y-z), with ``goal`` (a 4x4 pose: its
    frame's x, y, z axes in red, green, blue, 10 cm; or a 3-vector: a point) and ``title``. Each view is
    framed on the robot and the goal; obstacles are drawn see-through, the robot over them. Returns the
    path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    arm, scene = _meshes(robot, world, np.asarray(q, dtype=float))
    points = [np.concatenate(arm).reshape(-1, 3)] if arm else [np.zeros((1, 3))]
    p = axes = None
    if goal is not None:
        goal = np.asarray(goal, dtype=float)
        p = goal[:3, 3] if goal.shape == (4, 4) else goal
        axes = goal[:3, :3].T if goal.shape == (4, 4) else ()
        points.append(p[None])
    points = np.concatenate(points)
    lo, hi = points.min(axis=0) - 0.1, points.max(axis=0) + 0.1
    fig, panels = plt.subplots(1, 3, figsize=(11.0, 4.0))
    for ax, (name, i, j) in zip(panels, VIEWS):
        for triangles, color in ((scene, OBSTACLE_COLOR), (arm, ROBOT_COLOR)):
            if triangles:
                flat = np.concatenate(triangles)[:, :, [i, j]]
                ax.add_collection(PolyCollection(flat, facecolors=[color], edgecolors="none"))
        if p is not None:
            for axis, color in zip(axes, GOAL_COLORS):
                ax.plot([p[i], p[i] + 0.1 * axis[i]], [p[j], p[j] + 0.1 * axis[j]], color=color, lw=2)
            ax.plot(p[i], p[j], "k.", ms=6)
        ax.set_xlim(lo[i], hi[i]), ax.set_ylim(lo[j], hi[j])
        ax.set_aspect("equal")
        ax.set_title(f"{name}", fontsize=9)
        ax.set_xlabel("xyz"[i] + " m"), ax.set_ylabel("xyz"[j] + " m")
    if title:
        fig.suptitle(title, fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
