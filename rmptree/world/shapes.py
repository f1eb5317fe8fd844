"""The analytic obstacles: spheres, boxes, capsules, cylinders and planes, each declared once.

A kind names its compiled formula (``formula``, :mod:`rmptree.world.primitives`) and packs its parameters
for it (``pack``): its distance, normal and curvature come from that one formula wherever they are asked
for (``distance`` with points x (..., 3) against parameters whose leading axes broadcast against x's, the
World's queries, the tree's obstacle pairs, the planner). It returns d (...) [m] (negative inside) and
n = ∇ₓd (..., 3), unit everywhere: where ∇ₓd does not exist (the centre of a sphere, the axis of a capsule,
a box's medial planes, exact edges) a fixed one-sided choice is returned. For these exact distances the
closest surface point is x − d n. A kind also says what it is to the consumers of solids
(:meth:`~rmptree.world.Obstacle.geometry`: the contact check, MuJoCo, MoveIt, the drawings).
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np

from . import primitives
from .checks import fmt, positive, vec3
from .errors import ObstacleError
from .obstacle import Obstacle
from .solid import Solid

_EYE = np.eye(3)


def frame_from_axis(z: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``z`` (the first column is a fixed choice)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - (helper @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _get_radius(self) -> float:
    return self._r


def _set_radius(self, value) -> None:
    self._r = positive(value, self._what("radius"))
    self.notify_changed(shape=True)


# The radius of a sphere, capsule or cylinder: validated, and the world told when it changes.
_radius = property(_get_radius, _set_radius, doc="r [m].")


class AnalyticShape(Obstacle):
    """An obstacle whose distance is one of the compiled formulas (:mod:`rmptree.world.primitives`): a
    subclass sets ``formula`` (the formula's code) and writes ``pack``; distance, normal and curvature then
    come from that formula, and the World, the tree and the planner evaluate it compiled."""

    formula: ClassVar[int]

    @classmethod
    @abc.abstractmethod
    def pack(cls, params: dict[str, np.ndarray]) -> np.ndarray:
        """The formula's table (..., 16) of obstacles with :meth:`parameters`' arrays, leading axes (...)."""

    @classmethod
    def distance(cls, x, params):
        return primitives.evaluate(x, cls.pack(params), cls.formula)

    @classmethod
    def pair_terms(cls, x, params, v):
        return primitives.evaluate(x, cls.pack(params), cls.formula, v)

    @classmethod
    def curvature(cls, x, params, v):
        return cls.pair_terms(x, params, v)[2]

    def kernel_row(self):
        """(formula, packed column), or None for a subclass with a distance of its own."""
        if type(self).distance.__func__ is not AnalyticShape.distance.__func__:
            return None
        return self.formula, self.pack(self.parameters())


class Sphere(AnalyticShape):
    """A ball: d = ‖x − c‖ − r, n = (x − c)/‖x − c‖ (+z at the exact centre)."""

    kind = "sphere"
    formula = primitives.ROUNDED

    def __init__(self, center, radius: float, **kwargs):
        """center (3,) [m], radius r > 0 [m]; keywords: name, trajectory, velocity, angular_velocity."""
        super().__init__(center, None, **kwargs)
        self._r = positive(radius, self._what("radius"))

    center = Obstacle.position

    radius = _radius

    @property
    def bounding_radius(self) -> float:
        return self._r

    def parameters(self):
        return {"position": self._p, "radius": np.asarray(self._r)}

    def rounded_box(self):
        return np.zeros(3), self._r

    @classmethod
    def pack(cls, params):
        r = params["radius"]
        return primitives.table(
            params["position"], _EYE, np.stack(np.broadcast_arrays(0 * r, 0 * r, 0 * r, r), -1)
        )

    def solid(self):
        return Solid("sphere", (self._r,))

    def shape_parameters(self):
        return {"radius": self._r}

    def describe(self):
        return [f"center={fmt(self._p)}", f"radius={fmt(self._r)}"]


class Box(AnalyticShape):
    """An oriented box of full side lengths s, half sizes h = s/2, in its own frame q = Rᵀ(x − c):
    with a = |q| − h, d = ‖max(a, 0)‖ + min(maxᵢ aᵢ, 0).

    Outside, ∇d = R (sign(q) ⊙ max(a, 0)) / ‖max(a, 0)‖; inside (and on the surface) it is R sign(qᵢ) eᵢ for
    the face i = argmax aᵢ (the lowest axis index on a tie; at qᵢ = ±0 the sign bit of qᵢ picks the side).
    """

    kind = "box"
    formula = primitives.ROUNDED

    def __init__(self, center, size, rotation=None, **kwargs):
        """center (3,) [m], size (3,) full side lengths > 0 [m], rotation (3, 3) or None (axis-aligned)."""
        super().__init__(center, rotation, **kwargs)
        self._h = self._check_size(size) / 2.0

    def _check_size(self, value) -> np.ndarray:
        s = vec3(value, self._what("size"))
        if (s <= 0).any():
            raise ObstacleError(f"{self._what('size')}: every side must be > 0, got {fmt(s)}")
        return s

    center = Obstacle.position

    @property
    def size(self) -> np.ndarray:
        """s (3,) [m]: the full side lengths along the box's own axes."""
        return 2.0 * self._h

    @size.setter
    def size(self, value) -> None:
        self._h = self._check_size(value) / 2.0
        self.notify_changed(shape=True)

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self._h))

    def parameters(self):
        return {"position": self._p, "rotation": self._R, "half": self._h}

    def rounded_box(self):
        return self._h, 0.0

    @classmethod
    def pack(cls, params):
        half = params["half"]
        return primitives.table(params["position"], params["rotation"], half)  # rounding 0

    def solid(self):
        return Solid("box", tuple(2.0 * self._h))

    def shape_parameters(self):
        return {"size": 2.0 * self._h}

    def describe(self):
        parts = [f"center={fmt(self._p)}", f"size={fmt(2 * self._h)}"]
        if not np.array_equal(self._R, np.eye(3)):
            parts.append(f"rotation={fmt(self._R)}")
        return parts


class Capsule(AnalyticShape):
    """The points within r of the segment [a, b]. Its frame: origin the midpoint, z along b − a, half
    length L, so q = Rᵀ(x − p), t = clip(q_z, −L, L), d = ‖q − t e_z‖ − r and n = R (q − t e_z)/‖q − t e_z‖
    (R e_x on the segment itself). a = b is allowed (a ball).
    """

    kind = "capsule"
    formula = primitives.ROUNDED

    def __init__(self, a, b, radius: float, **kwargs):
        """a, b (3,) [m] the segment's ends, radius r > 0 [m]."""
        a = vec3(a, "Capsule.a")
        b = vec3(b, "Capsule.b")
        super().__init__((a + b) / 2.0, self._frame(a, b), **kwargs)
        self._L = float(np.linalg.norm(b - a)) / 2.0
        self._r = positive(radius, self._what("radius"))

    @staticmethod
    def _frame(a, b) -> np.ndarray:
        axis = b - a
        length = np.linalg.norm(axis)
        return frame_from_axis(axis / length) if length > 0 else np.eye(3)

    def _set_segment(self, a, b) -> None:
        self._p, self._R, self._L = (a + b) / 2.0, self._frame(a, b), float(np.linalg.norm(b - a)) / 2.0
        self.notify_changed(shape=True)

    @property
    def a(self) -> np.ndarray:
        """The first end (3,) [m]; setting it keeps b."""
        return self._p - self._L * self._R[:, 2]

    @a.setter
    def a(self, value) -> None:
        self._set_segment(vec3(value, self._what("a")), self.b)

    @property
    def b(self) -> np.ndarray:
        """The second end (3,) [m]; setting it keeps a."""
        return self._p + self._L * self._R[:, 2]

    @b.setter
    def b(self, value) -> None:
        self._set_segment(self.a, vec3(value, self._what("b")))

    radius = _radius

    @property
    def bounding_radius(self) -> float:
        return self._L + self._r

    def parameters(self):
        return {
            "position": self._p,
            "rotation": self._R,
            "half_length": np.asarray(self._L),
            "radius": np.asarray(self._r),
        }

    def rounded_box(self):
        return np.array([0.0, 0.0, self._L]), self._r

    @classmethod
    def pack(cls, params):
        L, r = np.broadcast_arrays(params["half_length"], params["radius"])
        return primitives.table(params["position"], params["rotation"], np.stack([0 * L, 0 * L, L, r], -1))

    def solid(self):
        return Solid("capsule", (self._r, 2.0 * self._L))

    def shape_parameters(self):
        return {"length": 2.0 * self._L, "radius": self._r}  # along its own z, centred on its origin

    def describe(self):
        return [f"a={fmt(self.a)}", f"b={fmt(self.b)}", f"radius={fmt(self._r)}"]


class Cylinder(AnalyticShape):
    """A finite solid cylinder with flat caps, axis its own z. With q = Rᵀ(x − c), ρ = ‖(q_x, q_y)‖,
    a_r = ρ − r, a_z = |q_z| − h/2: d = ‖(max(a_r, 0), max(a_z, 0))‖ + min(max(a_r, a_z), 0).

    ∇d = R (w_r u + w_z sign(q_z) e_z), u = (q_x, q_y, 0)/ρ (e_x on the axis): outside (w_r, w_z) =
    max((a_r, a_z), 0)/‖·‖; inside (and on the surface) the nearer of side (a_r ≥ a_z) or cap.
    """

    kind = "cylinder"
    formula = primitives.CYLINDER

    def __init__(self, center, radius: float, height: float, rotation=None, **kwargs):
        """center (3,) [m], radius r > 0 [m], height h > 0 [m] (cap to cap), rotation (3, 3) or None (axis z)."""
        super().__init__(center, rotation, **kwargs)
        self._r = positive(radius, self._what("radius"))
        self._hh = positive(height, self._what("height")) / 2.0

    center = Obstacle.position

    radius = _radius

    @property
    def height(self) -> float:
        """h [m], cap to cap."""
        return 2.0 * self._hh

    @height.setter
    def height(self, value) -> None:
        self._hh = positive(value, self._what("height")) / 2.0
        self.notify_changed(shape=True)

    @property
    def axis(self) -> np.ndarray:
        """The unit axis R e_z (3,)."""
        return self._R[:, 2].copy()

    @property
    def bounding_radius(self) -> float:
        return float(np.hypot(self._r, self._hh))

    def parameters(self):
        return {
            "position": self._p,
            "rotation": self._R,
            "radius": np.asarray(self._r),
            "half_height": np.asarray(self._hh),
        }

    @classmethod
    def pack(cls, params):
        r, hh = np.broadcast_arrays(params["radius"], params["half_height"])
        return primitives.table(params["position"], params["rotation"], np.stack([r, hh], -1))

    def solid(self):
        return Solid("cylinder", (self._r, 2.0 * self._hh))

    def shape_parameters(self):
        return {"radius": self._r, "height": 2.0 * self._hh}

    def describe(self):
        parts = [f"center={fmt(self._p)}", f"radius={fmt(self._r)}", f"height={fmt(2 * self._hh)}"]
        if not np.array_equal(self._R, np.eye(3)):
            parts.append(f"rotation={fmt(self._R)}")
        return parts


class Plane(AnalyticShape):
    """The half-space behind a plane: d = (x − p)·n̂, normal n̂ everywhere; the solid is d < 0.

    Its frame has z = n̂ (so ``rotation`` and ``pose`` turn the normal). It is never pruned by bounding
    spheres (its bounding radius is infinite): each point pays one dot product per plane.
    """

    kind = "plane"
    formula = primitives.PLANE

    def __init__(self, point, normal, **kwargs):
        """point (3,) [m] on the plane; normal (3,), any non-zero length, pointing out of the solid."""
        super().__init__(point, None, **kwargs)
        self._set_rotation(frame_from_axis(self._unit(normal)))

    def _unit(self, value) -> np.ndarray:
        n = vec3(value, self._what("normal"))
        length = float(np.linalg.norm(n))
        if not length > 1e-12 or not np.isfinite(length):
            raise ObstacleError(f"{self._what('normal')}: must be a non-zero vector, got {fmt(n)}")
        return n / length

    point = Obstacle.position

    def _set_rotation(self, R) -> None:
        self._R = R
        self._n = R[:, 2].copy()

    @property
    def normal(self) -> np.ndarray:
        """n̂ (3,), unit, pointing out of the solid."""
        return self._n.copy()

    @normal.setter
    def normal(self, value) -> None:
        self._set_rotation(frame_from_axis(self._unit(value)))
        self.notify_changed()

    @property
    def bounding_radius(self) -> float:
        return float("inf")

    def parameters(self):
        return {"position": self._p, "normal": self._n}

    @classmethod
    def pack(cls, params):
        n = params["normal"]  # the formula reads R's z column: the normal
        R = np.zeros(n.shape[:-1] + (3, 3))
        R[..., 2] = n
        return primitives.table(params["position"], R, np.zeros(n.shape[:-1] + (0,)))

    def solid(self):
        return Solid("plane")

    def shape_parameters(self):
        return {}  # nothing in its own frame: the normal is the rotation's z axis

    def describe(self):
        return [f"point={fmt(self._p)}", f"normal={fmt(self._n)}"]
