"""The obstacle base: a rigid pose, a velocity, an optional trajectory, a name, a bounding sphere.

Frames: ``rotation`` R and ``position`` p map the obstacle's own frame to the world, x = R q + p. Velocities
are in the world frame: ``velocity`` v [m/s] of the point p and ``angular_velocity`` ω [rad/s], so the
obstacle's material point at x moves at v + ω × (x − p).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numpy as np

from .errors import ObstacleError, TrajectoryError

_ROTATION_TOL = 1e-6  # max |RᵀR − I| accepted; anything closer is re-orthonormalised
LIMIT = 1e100  # [m], [m/s]: larger coordinates and sizes are refused, as their squares would overflow


def vec3(value, what: str) -> np.ndarray:
    """``value`` as a finite float array of shape (3,), else ObstacleError."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ObstacleError(f"{what}: expected 3 numbers, got {value!r}") from exc
    if arr.shape != (3,):
        raise ObstacleError(f"{what}: expected shape (3,), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ObstacleError(f"{what}: contains NaN or infinity: {arr}")
    if np.abs(arr).max() > LIMIT:
        raise ObstacleError(f"{what}: beyond ±{LIMIT:g}: {arr}")
    return arr


def positive(value, what: str) -> float:
    """A finite length > 0 [m], else ObstacleError."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ObstacleError(f"{what}: expected a number, got {value!r}") from exc
    if not (0.0 < v <= LIMIT):
        raise ObstacleError(f"{what}: must be > 0 and at most {LIMIT:g} (finite), got {value!r}")
    return v


def rotation(value, what: str) -> np.ndarray:
    """A rotation matrix (3, 3): finite, orthonormal to 1e-6 and det +1 (re-orthonormalised exactly)."""
    if value is None:
        return np.eye(3)
    try:
        R = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ObstacleError(f"{what}: expected a 3x3 rotation matrix, got {value!r}") from exc
    if R.shape != (3, 3):
        raise ObstacleError(f"{what}: expected a 3x3 rotation matrix, got shape {R.shape}")
    if not np.isfinite(R).all():
        raise ObstacleError(f"{what}: contains NaN or infinity")
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > _ROTATION_TOL or np.linalg.det(R) < 0:
        raise ObstacleError(
            f"{what}: not a rotation (max |RᵀR − I| = {err:.3g}, det = {np.linalg.det(R):.3g})"
        )
    if err > 1e-13:  # the distance formulas assume an exact rotation
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
    return R


def pose(value, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(p (3,), R (3, 3)) from a 4x4 homogeneous transform T_world_obstacle (last row [0 0 0 1])."""
    try:
        T = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ObstacleError(f"{what}: expected a 4x4 transform, got {value!r}") from exc
    if T.shape != (4, 4):
        raise ObstacleError(f"{what}: expected a 4x4 transform, got shape {T.shape}")
    if not np.isfinite(T).all():
        raise ObstacleError(f"{what}: contains NaN or infinity")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], rtol=0.0, atol=1e-9):
        raise ObstacleError(f"{what}: the last row must be [0 0 0 1], got {T[3]}")
    return T[:3, 3].copy(), rotation(T[:3, :3], what)


def frame_from_axis(z: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``z`` (the first column is a fixed choice)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - (helper @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def fmt(values) -> str:
    """Numbers for a repr: ``[0.5, 0, 0.3]`` (6 significant digits)."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0:
        return f"{float(arr):.6g}"
    return "[" + ", ".join(fmt(v) for v in arr) + "]"


class Obstacle:
    """A rigid obstacle. Subclasses define the shape: ``_row`` (the arrays a World packs, one row per
    obstacle) and ``_evaluate`` (the batched distance over such rows), ``bounding_radius``, ``_shape_repr``;
    optionally ``_curvature`` (the exact vᵀ(∇n)v, else a difference of normals) and, for a rounded box (a
    sphere, a box, a capsule), ``_rounded()`` → (half sizes, radius), which puts it in the World's one-kernel
    family (:mod:`rmptree.world.rounded`).

    Set ``pose``, ``position``, ``rotation``, ``velocity``, ``angular_velocity`` (or a shape parameter)
    between steps; each value is checked where it enters, and the worlds holding the obstacle see the change
    at their next query. ``trajectory(t)`` returns ``(position (3,) or pose (4, 4), velocity (3,))`` or
    ``(..., angular_velocity (3,))``; :meth:`update` (or ``World.update``) applies it.
    """

    kind: ClassVar[str] = "obstacle"

    def __init__(
        self,
        position,
        rotation_=None,
        *,
        name: str | None = None,
        trajectory: Callable | None = None,
        velocity=None,
        angular_velocity=None,
    ):
        if name is not None and (not isinstance(name, str) or not name):
            raise ObstacleError(f"{self.kind}: name must be a non-empty string, got {name!r}")
        self.name = name
        self._owners: list = []  # worlds holding this obstacle, told of every change
        self._p = vec3(position, self._what("position"))
        self._R = rotation(rotation_, self._what("rotation"))
        self._v = np.zeros(3) if velocity is None else vec3(velocity, self._what("velocity"))
        w = angular_velocity
        self._w = np.zeros(3) if w is None else vec3(w, self._what("angular_velocity"))
        self.trajectory = trajectory

    # -- checked state ---------------------------------------------------------------------------------------

    def _what(self, field: str) -> str:
        who = type(self).__name__
        return f"{who} {self.name!r}.{field}" if self.name else f"{who}.{field}"

    def _changed(self) -> None:
        for world in self._owners:
            world._touch(self)

    @property
    def trajectory(self) -> Callable | None:
        """t [s] → (position (3,) or pose (4, 4), velocity (3,) [, angular velocity (3,)]), or None."""
        return self._trajectory

    @trajectory.setter
    def trajectory(self, value: Callable | None) -> None:
        if value is not None and not callable(value):
            raise ObstacleError(
                f"{self._what('trajectory')}: expected a callable t -> (pose, velocity), got {value!r}"
            )
        self._trajectory = value
        for world in getattr(self, "_owners", ()):
            world._timed = None  # its list of obstacles with trajectories

    @property
    def position(self) -> np.ndarray:
        """p (3,) [m]: the origin of the obstacle's frame in the world (a copy)."""
        return self._p.copy()

    @position.setter
    def position(self, value) -> None:
        self._p = vec3(value, self._what("position"))
        self._changed()

    @property
    def rotation(self) -> np.ndarray:
        """R (3, 3): the obstacle's axes in the world (a copy)."""
        return self._R.copy()

    @rotation.setter
    def rotation(self, value) -> None:
        self._set_rotation(rotation(value, self._what("rotation")))
        self._changed()

    def _set_rotation(self, R: np.ndarray) -> None:  # subclasses with derived axes (Plane) extend this
        self._R = R

    @property
    def pose(self) -> np.ndarray:
        """T_world_obstacle (4, 4) homogeneous transform (a copy); setting it moves and turns the obstacle."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self._R, self._p
        return T

    @pose.setter
    def pose(self, value) -> None:
        self._p, R = pose(value, self._what("pose"))
        self._set_rotation(R)
        self._changed()

    @property
    def velocity(self) -> np.ndarray:
        """v (3,) [m/s]: the world velocity of the point ``position``."""
        return self._v.copy()

    @velocity.setter
    def velocity(self, value) -> None:
        self._v = vec3(value, self._what("velocity"))
        self._changed()

    @property
    def angular_velocity(self) -> np.ndarray:
        """ω (3,) [rad/s], world frame."""
        return self._w.copy()

    @angular_velocity.setter
    def angular_velocity(self, value) -> None:
        self._w = vec3(value, self._what("angular_velocity"))
        self._changed()

    def update(self, t: float) -> None:
        """Move to ``trajectory(t)``; without a trajectory, nothing. Raises TrajectoryError (and keeps the
        last valid state) if the trajectory raises or returns something invalid."""
        if self._trajectory is None:
            return
        what = self._what(f"trajectory({t:g})")
        try:
            out = self._trajectory(t)
        except Exception as exc:  # the user's function: report which obstacle and which time
            raise TrajectoryError(f"{what} raised {type(exc).__name__}: {exc}") from exc
        try:
            if not isinstance(out, tuple | list) or len(out) not in (2, 3):
                raise ObstacleError(f"expected (position or pose, velocity[, angular velocity]), got {out!r}")
            where = np.asarray(out[0], dtype=float)
            if where.shape == (4, 4):
                p, R = pose(where, "pose")
            else:
                p, R = vec3(where, "position"), self._R
            v = vec3(out[1], "velocity")
            w = vec3(out[2], "angular velocity") if len(out) == 3 else np.zeros(3)
        except (ObstacleError, TypeError, ValueError) as exc:
            raise TrajectoryError(f"{what} returned an invalid state: {exc}") from exc
        self._p, self._v, self._w = p, v, w
        if R is not self._R:
            self._set_rotation(R)
        self._changed()

    # -- geometry --------------------------------------------------------------------------------------------

    @property
    def bounding_radius(self) -> float:
        """ρ [m]: every point of the obstacle lies within ρ of ``bounding_center`` (inf for a plane)."""
        raise NotImplementedError

    @property
    def bounding_center(self) -> np.ndarray:
        """The centre (3,) [m] of the bounding sphere, world frame."""
        return self._p + self._R @ self._local_center()

    def _local_center(self) -> np.ndarray:
        return np.zeros(3)

    def _row(self) -> dict[str, np.ndarray]:
        """This obstacle's parameters by name, as arrays (a World stacks them into per-kind columns)."""
        raise NotImplementedError

    @classmethod
    def _evaluate(cls, x: np.ndarray, cols: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances d (...) [m] and unit normals ∇ₓd (..., 3) of points x (..., 3) to obstacles whose
        columns ``cols`` broadcast against x's leading axes."""
        raise NotImplementedError

    @classmethod
    def _pair_terms(cls, x: np.ndarray, cols: dict[str, np.ndarray], v: np.ndarray):
        """(d (M,) [m], n (M, 3), vᵀ(∇ₓn)v (M,) [1/s² for v in m/s]) for gathered pairs: points x (M, 3) moving
        at v (M, 3) relative to the obstacle, against columns (M, ...). The curvature term is the rate ṅᵀv of
        the outward normal, from the shape's exact ``_curvature`` or, for shapes without one (meshes), a
        central difference of the normal along v (a 1 µm step, ~1e-8 relative). A plane overrides it (its
        normal is constant); a World evaluates spheres, boxes and capsules by the rounded-box kernel instead."""
        d, n = cls._evaluate(x, cols)
        exact = getattr(cls, "_curvature", None)
        if exact is not None:
            return d, n, exact(x, cols, v)
        speed = np.sqrt(np.einsum("mi,mi->m", v, v))
        h = 1e-6 / np.maximum(speed, 1e-300)
        step = h[:, None] * v
        n_plus, n_minus = cls._evaluate(x + step, cols)[1], cls._evaluate(x - step, cols)[1]
        rate = np.einsum("mi,mi->m", n_plus - n_minus, v) / (2 * h)
        return d, n, np.where(speed > 1e-12, rate, 0.0)

    def signed_distance(self, points) -> tuple[np.ndarray, np.ndarray]:
        """(d (N,) [m], n (N, 3)) for points (N, 3): negative inside, n = ∇ₓd unit, pointing away from the
        obstacle. For many obstacles use ``World.signed_distance``."""
        from .world import as_points  # the World's input check

        x = as_points(points)
        d, n = type(self)._evaluate(x, self._row())
        return np.array(d, dtype=float), np.array(n, dtype=float)

    def surface_velocity(self, points) -> np.ndarray:
        """v + ω × (x − p) (N, 3) [m/s]: the velocity of the obstacle's material point at each x."""
        from .world import as_points

        x = as_points(points)
        return self._v + np.cross(self._w, x - self._p)

    # -- repr ------------------------------------------------------------------------------------------------

    def _shape_repr(self) -> list[str]:
        raise NotImplementedError

    def __repr__(self) -> str:
        parts = self._shape_repr()
        if self.name is not None:
            parts.append(f"name={self.name!r}")
        if self._v.any():
            parts.append(f"velocity={fmt(self._v)}")
        if self._w.any():
            parts.append(f"angular_velocity={fmt(self._w)}")
        if self._trajectory is not None:
            fn = self._trajectory
            parts.append(f"trajectory={getattr(fn, '__name__', type(fn).__name__)}")
        return f"{type(self).__name__}({', '.join(parts)})"
