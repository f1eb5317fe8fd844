"""The obstacle base: a rigid pose, a velocity, an optional trajectory, a name, a bounding sphere, and the
extension points a new kind of obstacle implements.

Frames: ``rotation`` R and ``position`` p map the obstacle's own frame to the world, x = R q + p. Velocities
are in the world frame: ``velocity`` v [m/s] of the point p and ``angular_velocity`` ω [rad/s], so the
obstacle's material point at x moves at v + ω × (x − p).
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import ClassVar, NamedTuple

import numpy as np

from . import primitives, rounded
from .checks import as_points, fmt, pose, rotation, vec3
from .errors import ObstacleError, TrajectoryError
from .solid import Solid

# The curvature term's default central difference: a step of this length [m] along the relative velocity
# (~1e-8 relative error for shapes whose curvature radius is a few cm or more).
_CURVATURE_STEP = 1e-6
# The parameters that place an obstacle rather than shape it: left out of the default shape_parameters().
_PLACEMENT = ("position", "rotation")


class ObstacleSnapshot(NamedTuple):
    """An obstacle's state at one moment (:meth:`Obstacle.snapshot`), read-only: its arrays cannot be
    written into, and the obstacle replaces (never edits) the ones it holds, so a snapshot stays as it was
    taken. Two snapshots of an obstacle are the same object until it changes; ``shape`` is the same object
    until a shape parameter changes (a recorder redraws on that alone)."""

    kind: str  # "sphere", "box", ... (the class's ``kind``)
    name: str | None
    position: np.ndarray  # p (3,) [m]
    rotation: np.ndarray  # R (3, 3), the obstacle's axes in the world
    velocity: np.ndarray  # v (3,) [m/s] of the point p
    angular_velocity: np.ndarray  # ω (3,) [rad/s], world frame
    shape: Mapping[
        str, object
    ]  # the shape's parameters by name, in its own frame (Obstacle.shape_parameters)

    @property
    def pose(self) -> np.ndarray:
        """T_world_obstacle (4, 4)."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.rotation, self.position
        return T


class Obstacle(abc.ABC):
    """A rigid obstacle; a subclass defines its shape.

    **What a new kind writes** (abstract; the built-in kinds in :mod:`rmptree.world.shapes` are examples):

    - ``kind``: a class attribute naming the kind ("torus"), used in default names (``torus_0``) and reprs.
    - ``bounding_radius`` (property) → ρ [m]: every point of the obstacle lies within ρ of
      ``bounding_center`` (inf if unbounded). The World prunes pairs with it: ‖x − c‖ ≥ ρ + m implies d ≥ m.
    - ``parameters()`` → ``{name: array}``: this obstacle's parameters for :meth:`distance`, by name (e.g.
      ``{"position": p, "rotation": R, "radius": np.asarray(r)}``). A World stacks the obstacles of one kind
      into columns, one row each, so every obstacle of a kind has the same names and shapes (or, with the
      class attribute ``stackable = False``, packs each obstacle on its own: large arrays of its own, such
      as a point cloud's points, are then never gathered); it writes the column "position" directly in
      ``set_positions`` (a kind without one has its rows rewritten instead).
    - ``distance(x, params)`` (classmethod) → (d (...) [m], n (..., 3)): signed distances (negative inside)
      and unit normals n = ∇ₓd of points x (..., 3), vectorised over points and obstacles: ``params`` holds
      :meth:`parameters`' arrays with leading axes that broadcast against x's, e.g. (N, 1, 3) points against
      (1, K, ...) parameters for the dense table, (M, 3) against (M, ...) for gathered pairs, (N, 3) against
      one obstacle's own (...) row. Where ∇d does not exist, return a fixed one-sided unit choice.
    - ``describe()`` → ``["center=[0, 0, 1]", "radius=0.1"]``: the shape's part of the repr.

    **Optional** (declared here, with these defaults):

    - ``curvature(x, params, v)`` (classmethod) → vᵀ(∇ₓn)v (M,) [1/s² for v in m/s] for gathered pairs,
      points x (M, 3) moving at v (M, 3) relative to the obstacle: the normal's rate ṅᵀv, which enters the
      obstacle map's J̇q̇. Default: a central difference of the normal along v (a 1 µm step, ~1e-8 relative,
      two more :meth:`distance` calls); write the exact formula where there is one.
    - ``pair_terms(x, params, v)`` (classmethod) → (d, n, vᵀ(∇ₓn)v): all three for gathered pairs. Default:
      :meth:`distance` then :meth:`curvature`; override to share work between them.
    - ``rounded_box()`` → (half sizes h (3,) [m], radius r [m]) or None (the default): an obstacle that is the
      set of points within r of a box of half sizes h in its own frame takes the compiled rounded-box
      formula (:mod:`rmptree.world.rounded`) everywhere: the World's queries, the tree's obstacle pairs, the
      planner. All obstacles of a kind return a rounded box or all return None.
    - ``kernel_row()`` → (formula code, packed column (16,)) or None: the obstacle as one of the compiled
      formulas (:mod:`rmptree.world.primitives`); by default from ``rounded_box()``. The analytic kinds
      (:class:`~rmptree.world.shapes.AnalyticShape`) give theirs; a kind without one is evaluated by its
      own ``distance``/``pair_terms``, one vectorised call per kind.
    - ``local_center()`` → the bounding sphere's centre (3,) [m] in the obstacle's frame. Default: the origin.
    - ``shape_parameters()`` → ``{name: value}``: the shape's parameters as a user reads them, for
      :meth:`snapshot`. Default: :meth:`parameters` without position and rotation.
    - ``solid()`` → the obstacle as a :class:`~rmptree.world.solid.Solid` in its own frame (a sphere, box,
      capsule, cylinder, plane or mesh): what the contact check, MuJoCo, MoveIt files and the drawings take.
      Default: the ``collision_mesh()`` as a mesh (kept until a shape parameter changes), or None when there
      is none; each consumer then refuses the obstacle with an error that names its kind.
    - ``collision_mesh()`` → a ``trimesh.Trimesh`` of the obstacle in its own frame (a solid's surface, or a
      tight mesh of it), or None (the default).
    - A shape parameter's setter stores the checked value and calls ``self.notify_changed(shape=True)``.

    **State.** Set ``pose``, ``position``, ``rotation``, ``velocity``, ``angular_velocity`` (or a shape
    parameter) between steps; each value is checked where it enters, and the worlds holding the obstacle see
    the change at their next query. ``trajectory(t)`` returns ``(position (3,) or pose (4, 4), velocity (3,))``
    or ``(..., angular_velocity (3,))``; :meth:`update` (or ``World.update``) applies it. The obstacle replaces
    its arrays when it changes, never writes into them, so :meth:`snapshot` can hand them out read-only.

    **Listeners.** The worlds holding an obstacle are its listeners (:meth:`attach`, :meth:`detach`): it calls
    ``listener.on_obstacle_changed(self)`` after every change of state or shape, and
    ``listener.on_trajectory_changed(self)`` when its trajectory is set.
    """

    kind: ClassVar[str] = "obstacle"
    # False for a kind whose parameters differ in shape from one obstacle to the next (a point cloud's
    # points): a World then packs and evaluates each such obstacle on its own, calling ``distance`` and
    # ``pair_terms`` with the obstacle's own parameters (no leading axis, nothing gathered or copied).
    stackable: ClassVar[bool] = True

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
        self._listeners: list = []  # the worlds holding this obstacle, told of every change
        self._snapshot: ObstacleSnapshot | None = None  # until the next change
        self._shape: Mapping | None = None  # the snapshot's shape parameters, until a shape change
        self._solid: Solid | bool | None = None  # the default solid (False: none), until a shape change
        if name is not None and (not isinstance(name, str) or not name):
            raise ObstacleError(f"{self.kind}: name must be a non-empty string, got {name!r}")
        self.name = name  # a World names an unnamed obstacle <kind>_<i> when it is added
        self._p = vec3(position, self._what("position"))
        self._R = rotation(rotation_, self._what("rotation"))
        self._v = np.zeros(3) if velocity is None else vec3(velocity, self._what("velocity"))
        w = angular_velocity
        self._w = np.zeros(3) if w is None else vec3(w, self._what("angular_velocity"))
        self.trajectory = trajectory

    # -- what a new kind writes ------------------------------------------------------------------------------

    @property
    @abc.abstractmethod
    def bounding_radius(self) -> float:
        """ρ [m]: every point of the obstacle lies within ρ of ``bounding_center`` (inf for a plane)."""

    @abc.abstractmethod
    def parameters(self) -> dict[str, np.ndarray]:
        """This obstacle's parameters by name, as arrays (a World stacks them into per-kind columns)."""

    @classmethod
    @abc.abstractmethod
    def distance(cls, x: np.ndarray, params: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances d (...) [m] and unit normals ∇ₓd (..., 3) of points x (..., 3) to obstacles whose
        parameters ``params`` broadcast against x's leading axes."""

    @abc.abstractmethod
    def describe(self) -> list[str]:
        """The shape's part of the repr, as ``name=value`` strings."""

    # -- optional, with defaults -----------------------------------------------------------------------------

    @classmethod
    def curvature(cls, x: np.ndarray, params: dict[str, np.ndarray], v: np.ndarray) -> np.ndarray:
        """vᵀ(∇ₓn)v (M,) for points x (M, 3) moving at v (M, 3): by default a central difference of the normal
        along v, (n(x + hv) − n(x − hv))ᵀv / 2h with h = 1 µm/‖v‖ (0 where ‖v‖ ≤ 1e-12 m/s)."""
        speed = np.sqrt(np.einsum("mi,mi->m", v, v))
        h = _CURVATURE_STEP / np.maximum(speed, 1e-300)
        step = h[:, None] * v
        n_plus, n_minus = cls.distance(x + step, params)[1], cls.distance(x - step, params)[1]
        rate = np.einsum("mi,mi->m", n_plus - n_minus, v) / (2 * h)
        return np.where(speed > 1e-12, rate, 0.0)

    @classmethod
    def pair_terms(cls, x: np.ndarray, params: dict[str, np.ndarray], v: np.ndarray):
        """(d (M,) [m], n (M, 3), vᵀ(∇ₓn)v (M,)) for gathered pairs: points x (M, 3) moving at v (M, 3)
        relative to the obstacle, against parameters (M, ...): :meth:`distance`, then :meth:`curvature`."""
        d, n = cls.distance(x, params)
        return d, n, cls.curvature(x, params, v)

    def rounded_box(self) -> tuple[np.ndarray, float] | None:
        """(half sizes (3,) [m], radius [m]) if the obstacle is a rounded box, else None."""
        return None

    def kernel_row(self) -> tuple[int, np.ndarray] | None:
        """(formula code, packed column (16,)) of the compiled formula that evaluates this obstacle, or None."""
        box = self.rounded_box()
        return None if box is None else (primitives.ROUNDED, rounded.row(self._p, self._R, *box))

    def solid(self) -> Solid | None:
        """The obstacle as a solid in its own frame: by default its ``collision_mesh()``, or None."""
        if self._solid is None:
            mesh = self.collision_mesh()
            self._solid = False if mesh is None else Solid("mesh", mesh=mesh)
        return self._solid or None

    def local_center(self) -> np.ndarray:
        """The bounding sphere's centre (3,) [m] in the obstacle's frame."""
        return np.zeros(3)

    def shape_parameters(self) -> dict[str, object]:
        """The shape's parameters by name, for :meth:`snapshot`."""
        return {k: v for k, v in self.parameters().items() if k not in _PLACEMENT}

    def collision_mesh(self):
        """A ``trimesh.Trimesh`` of the obstacle in its own frame, for the contact check; None if it has none."""
        return None

    # -- listeners -------------------------------------------------------------------------------------------

    def attach(self, listener) -> None:
        """Tell ``listener`` (a World) of every change from now on (see the class docstring)."""
        self._listeners.append(listener)

    def detach(self, listener) -> None:
        """Stop telling ``listener``."""
        self._listeners = [w for w in self._listeners if w is not listener]

    @property
    def listeners(self) -> tuple:
        """The worlds told of this obstacle's changes."""
        return tuple(self._listeners)

    def notify_changed(self, shape: bool = False) -> None:
        """Tell the listeners that the obstacle changed (its pose or velocity, or with ``shape=True`` a shape
        parameter): every setter calls it after storing the checked value."""
        self._snapshot = None
        if shape:
            self._shape = self._solid = None
        for listener in self._listeners:
            listener.on_obstacle_changed(self)

    # -- checked state ---------------------------------------------------------------------------------------

    def _what(self, field: str) -> str:
        who = type(self).__name__
        return f"{who} {self.name!r}.{field}" if self.name else f"{who}.{field}"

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
        for listener in self._listeners:
            listener.on_trajectory_changed(self)

    @property
    def position(self) -> np.ndarray:
        """p (3,) [m]: the origin of the obstacle's frame in the world (a copy)."""
        return self._p.copy()

    @position.setter
    def position(self, value) -> None:
        self._p = vec3(value, self._what("position"))
        self.notify_changed()

    @property
    def rotation(self) -> np.ndarray:
        """R (3, 3): the obstacle's axes in the world (a copy)."""
        return self._R.copy()

    @rotation.setter
    def rotation(self, value) -> None:
        self._set_rotation(rotation(value, self._what("rotation")))
        self.notify_changed()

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
        self.notify_changed()

    @property
    def velocity(self) -> np.ndarray:
        """v (3,) [m/s]: the world velocity of the point ``position``."""
        return self._v.copy()

    @velocity.setter
    def velocity(self, value) -> None:
        self._v = vec3(value, self._what("velocity"))
        self.notify_changed()

    @property
    def angular_velocity(self) -> np.ndarray:
        """ω (3,) [rad/s], world frame."""
        return self._w.copy()

    @angular_velocity.setter
    def angular_velocity(self, value) -> None:
        self._w = vec3(value, self._what("angular_velocity"))
        self.notify_changed()

    def set_state(self, position: np.ndarray, velocity: np.ndarray | None = None, *, source=None) -> None:
        """Set p (3,) [m] and, if given, v (3,) [m/s] as they are (stored, not copied, not checked: the caller
        has checked them, as ``World.set_positions`` does for all its obstacles at once, and never writes into
        them), then tell every listener but ``source`` (the world that set them, which updates itself)."""
        self._p = position
        if velocity is not None:
            self._v = velocity
        self._snapshot = None
        for listener in self._listeners:
            if listener is not source:
                listener.on_obstacle_changed(self)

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
        self.notify_changed()

    def snapshot(self) -> ObstacleSnapshot:
        """The obstacle as it is now (:class:`ObstacleSnapshot`): the same object until it changes, so a
        reader that keeps the last one can tell a change by identity."""
        snap = self._snapshot
        if snap is None or snap.name is not self.name:  # the name is a plain attribute: checked here
            shape = self._shape
            if shape is None:
                shape = self._shape = MappingProxyType(
                    {k: _read_only(v) for k, v in self.shape_parameters().items()}
                )
            for own in (self._p, self._R, self._v, self._w):  # replaced on change, never written into
                own.setflags(False)  # write=False; positional, ~3x cheaper than the keyword
            snap = self._snapshot = ObstacleSnapshot(
                self.kind, self.name, self._p, self._R, self._v, self._w, shape
            )
        return snap

    # -- geometry --------------------------------------------------------------------------------------------

    @property
    def bounding_center(self) -> np.ndarray:
        """The centre (3,) [m] of the bounding sphere, world frame."""
        return self._p + self._R @ self.local_center()

    def signed_distance(self, points) -> tuple[np.ndarray, np.ndarray]:
        """(d (N,) [m], n (N, 3)) for points (N, 3): negative inside, n = ∇ₓd unit, pointing away from the
        obstacle. For many obstacles use ``World.signed_distance``."""
        x = as_points(points)
        d, n = type(self).distance(x, self.parameters())
        return np.array(d, dtype=float), np.array(n, dtype=float)

    def surface_velocity(self, points) -> np.ndarray:
        """v + ω × (x − p) (N, 3) [m/s]: the velocity of the obstacle's material point at each x."""
        x = as_points(points)
        return self._v + np.cross(self._w, x - self._p)

    # -- repr ------------------------------------------------------------------------------------------------

    def __repr__(self) -> str:
        parts = self.describe()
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


def _read_only(value):
    """A snapshot's copy of a shape parameter: arrays copied and frozen (a kind may hand out its own)."""
    if isinstance(value, np.ndarray):
        value = value.copy()
        value.setflags(False)  # write=False
    return value
