"""The analytic obstacles: exact signed distances and normals, vectorised over points and obstacles.

Each ``distance(x, cols)`` (:meth:`Obstacle.distance`) takes points x (..., 3) and per-obstacle columns that
broadcast against x's leading axes: a World passes (N, 1, 3) against (1, K, ...) for the dense N×K table, or
gathered (M, ...) pairs for the sparse one; an obstacle alone passes (N, 3) against its own row. It returns d (...) [m]
(negative inside) and n = ∇ₓd (..., 3), unit everywhere: where ∇ₓd does not exist (the centre of a sphere,
the axis of a capsule, a box's medial planes, exact edges) a fixed one-sided choice is returned. For these
exact distances the closest surface point is x − d n.
"""

from __future__ import annotations

import numpy as np

from ._numeric import dot, matvec, vecmat
from .checks import fmt, positive, vec3
from .errors import ObstacleError
from .obstacle import Obstacle

_TINY = 1e-100  # below this length [m] a direction is taken as undefined (its square would underflow)
_EZ = np.array([0.0, 0.0, 1.0])


def _to_local(x: np.ndarray, cols) -> np.ndarray:
    """q = Rᵀ(x − p) (..., 3), for the three layouts a kernel sees: one obstacle (R (3, 3)), gathered pairs
    (R (M, 3, 3), x (M, 3)), or the dense block (R (1, K, 3, 3), x (N, 1, 3)). Broadcasting einsum is
    ~10x slower than these products on the dense block."""
    R, p = cols["rotation"], cols["position"]
    if R.ndim == 4:
        Rk = R[0]
        q = (x[:, 0] @ Rk.transpose(1, 0, 2).reshape(3, -1)).reshape(x.shape[0], -1, 3)
        q -= np.einsum("kj,kji->ki", p[0], Rk)
        return q
    if R.ndim == 3:
        return vecmat(x - p, R)
    return (x - p) @ R


def _to_world(g: np.ndarray, cols) -> np.ndarray:
    """n = R g (..., 3), in the layouts of :func:`_to_local`."""
    R = cols["rotation"]
    if R.ndim == 4:
        return np.matmul(g.transpose(1, 0, 2), R[0].transpose(0, 2, 1)).transpose(1, 0, 2)
    if R.ndim == 3:
        return matvec(R, g)
    return g @ R.T


def _dir_local(v: np.ndarray, cols) -> np.ndarray:
    """Rᵀv (M, 3) for directions v (M, 3) of gathered pairs (R (M, 3, 3)) or one obstacle (R (3, 3))."""
    R = cols["rotation"]
    return vecmat(v, R) if R.ndim == 3 else v @ R


def _over(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """num/den, 0 where den is below _TINY (a direction without curvature there, e.g. on an axis)."""
    return np.divide(num, den, out=np.zeros(np.broadcast_shapes(num.shape, den.shape)), where=den > _TINY)


def _max3(a: np.ndarray) -> np.ndarray:
    """max over the last axis of length 3 (numpy's reduction over a short last axis is ~10x slower)."""
    return np.maximum(np.maximum(a[..., 0], a[..., 1]), a[..., 2])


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


class Sphere(Obstacle):
    """A ball: d = ‖x − c‖ − r, n = (x − c)/‖x − c‖ (+z at the exact centre)."""

    kind = "sphere"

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

    @classmethod
    def distance(cls, x, cols):
        diff = x - cols["position"]
        r = np.sqrt(dot(diff, diff))
        n = diff / np.maximum(r, _TINY)[..., None]
        centre = r < _TINY
        if centre.any():
            n[centre] = _EZ
        return r - cols["radius"], n

    def rounded_box(self):
        return np.zeros(3), self._r

    @classmethod
    def curvature(cls, x, cols, v):
        """vᵀ(∇n)v for gathered pairs: ∇n = (I − nnᵀ)/‖x − c‖."""
        diff = x - cols["position"]
        r2 = dot(diff, diff)
        r = np.sqrt(r2)
        nv = _over(dot(diff, v), r)
        return _over(dot(v, v) - nv * nv, r)

    def shape_parameters(self):
        return {"radius": self._r}

    def describe(self):
        return [f"center={fmt(self._p)}", f"radius={fmt(self._r)}"]


class Box(Obstacle):
    """An oriented box of full side lengths s, half sizes h = s/2, in its own frame q = Rᵀ(x − c):
    with a = |q| − h, d = ‖max(a, 0)‖ + min(maxᵢ aᵢ, 0).

    Outside, ∇d = R (sign(q) ⊙ max(a, 0)) / ‖max(a, 0)‖; inside (and on the surface) it is R sign(qᵢ) eᵢ for
    the face i = argmax aᵢ (the lowest axis index on a tie; at qᵢ = ±0 the sign bit of qᵢ picks the side).
    """

    kind = "box"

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

    @classmethod
    def distance(cls, x, cols):
        q = _to_local(x, cols)
        a = np.abs(q) - cols["half"]
        o = np.maximum(a, 0.0)
        out = np.sqrt(dot(o, o))
        d = out + np.minimum(_max3(a), 0.0)
        inside = out <= 0.0
        g = o / np.where(inside, 1.0, out)[..., None]
        if inside.any():
            ai = a[inside]  # the nearest face: the largest aᵢ, the lowest index on a tie
            first = (ai[:, 0] >= ai[:, 1]) & (ai[:, 0] >= ai[:, 2])
            face = np.where(first, 0, np.where(ai[:, 1] >= ai[:, 2], 1, 2))
            gi = np.zeros(ai.shape)
            gi[np.arange(len(face)), face] = 1.0
            g[inside] = gi
        return d, _to_world(np.copysign(g, q), cols)  # sign(qᵢ) from its sign bit: q = ±0 picks a side

    def rounded_box(self):
        return self._h, 0.0

    def shape_parameters(self):
        return {"size": 2.0 * self._h}

    @classmethod
    def curvature(cls, x, cols, v):
        """vᵀ(∇n)v: outside, (Σ over the axes past the faces of v_i² − (n·v)²)/‖max(a, 0)‖ (0 off a face,
        along an edge the edge's line, at a corner a point); inside, 0 (n is a face's constant normal)."""
        q = _to_local(x, cols)
        vl = _dir_local(v, cols)
        a = np.abs(q) - cols["half"]
        o = np.maximum(a, 0.0)
        out = np.sqrt(dot(o, o))
        nv = _over(dot(np.copysign(o, q), vl), out)
        past = dot(np.where(a > 0.0, vl, 0.0), vl)
        return _over(past - nv * nv, out)

    def describe(self):
        parts = [f"center={fmt(self._p)}", f"size={fmt(2 * self._h)}"]
        if not np.array_equal(self._R, np.eye(3)):
            parts.append(f"rotation={fmt(self._R)}")
        return parts


class Capsule(Obstacle):
    """The points within r of the segment [a, b]. Its frame: origin the midpoint, z along b − a, half
    length L, so q = Rᵀ(x − p), t = clip(q_z, −L, L), d = ‖q − t e_z‖ − r and n = R (q − t e_z)/‖q − t e_z‖
    (R e_x on the segment itself). a = b is allowed (a ball).
    """

    kind = "capsule"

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

    @classmethod
    def distance(cls, x, cols):
        q = _to_local(x, cols)
        L = cols["half_length"]
        q[..., 2] -= np.clip(q[..., 2], -L, L)
        r = np.sqrt(dot(q, q))
        g = q / np.maximum(r, _TINY)[..., None]
        axis = r < _TINY
        if axis.any():
            g[axis] = (1.0, 0.0, 0.0)
        return r - cols["radius"], _to_world(g, cols)

    def rounded_box(self):
        return np.array([0.0, 0.0, self._L]), self._r

    def shape_parameters(self):
        return {"length": 2.0 * self._L, "radius": self._r}  # along its own z, centred on its origin

    @classmethod
    def curvature(cls, x, cols, v):
        """vᵀ(∇n)v = (‖v‖² − [v_z² beside the segment] − (n·v)²)/r, r the distance to the segment."""
        q = _to_local(x, cols)
        vl = _dir_local(v, cols)
        L = cols["half_length"]
        beside = np.abs(q[..., 2]) < L
        q[..., 2] -= np.clip(q[..., 2], -L, L)
        r = np.sqrt(dot(q, q))
        nv = _over(dot(q, vl), r)
        free = dot(vl, vl) - np.where(beside, vl[..., 2] * vl[..., 2], 0.0)
        return _over(free - nv * nv, r)

    def describe(self):
        return [f"a={fmt(self.a)}", f"b={fmt(self.b)}", f"radius={fmt(self._r)}"]


class Cylinder(Obstacle):
    """A finite solid cylinder with flat caps, axis its own z. With q = Rᵀ(x − c), ρ = ‖(q_x, q_y)‖,
    a_r = ρ − r, a_z = |q_z| − h/2: d = ‖(max(a_r, 0), max(a_z, 0))‖ + min(max(a_r, a_z), 0).

    ∇d = R (w_r u + w_z sign(q_z) e_z), u = (q_x, q_y, 0)/ρ (e_x on the axis): outside (w_r, w_z) =
    max((a_r, a_z), 0)/‖·‖; inside (and on the surface) the nearer of side (a_r ≥ a_z) or cap.
    """

    kind = "cylinder"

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
    def distance(cls, x, cols):
        q = _to_local(x, cols)
        rho = np.hypot(q[..., 0], q[..., 1])
        ar, az = rho - cols["radius"], np.abs(q[..., 2]) - cols["half_height"]
        orr, oz = np.maximum(ar, 0.0), np.maximum(az, 0.0)
        out = np.hypot(orr, oz)
        d = out + np.minimum(np.maximum(ar, az), 0.0)
        inside = out <= 0.0
        side = (ar >= az).astype(float)
        safe = np.where(inside, 1.0, out)
        wr = np.where(inside, side, orr / safe)
        wz = np.where(inside, 1.0 - side, oz / safe)
        g = np.empty(q.shape)
        on_axis = rho < _TINY
        scale = wr / np.where(on_axis, 1.0, rho)
        g[..., 0] = np.where(on_axis, wr, q[..., 0] * scale)
        g[..., 1] = np.where(on_axis, 0.0, q[..., 1] * scale)
        g[..., 2] = np.copysign(wz, q[..., 2])
        return d, _to_world(g, cols)

    @classmethod
    def curvature(cls, x, cols, v):
        """vᵀ(∇n)v, with t = e_z × u the direction around the axis: beside the side (outside, or inside
        nearer the side) (t·v)²/ρ; past a cap 0; off the rim (‖v‖² − (n·v)² − (r/ρ)(t·v)²)/D, D the distance
        to the rim circle."""
        q = _to_local(x, cols)
        vl = _dir_local(v, cols)
        rho = np.hypot(q[..., 0], q[..., 1])
        r = cols["radius"]
        ar, az = rho - r, np.abs(q[..., 2]) - cols["half_height"]
        tv = _over(q[..., 0] * vl[..., 1] - q[..., 1] * vl[..., 0], rho)  # t·v
        side = _over(tv * tv, rho)
        rim = (ar > 0.0) & (az > 0.0)
        if rim.any():
            D = np.hypot(ar, az)
            nv = _over(ar * _over(q[..., 0] * vl[..., 0] + q[..., 1] * vl[..., 1], rho), D)
            nv = nv + _over(az * np.sign(q[..., 2]) * vl[..., 2], D)
            off_rim = _over(dot(vl, vl) - nv * nv - _over(r * tv * tv, rho), D)
            side = np.where(rim, off_rim, side)
        cap = (az > 0.0) & (ar <= 0.0) | ((ar <= 0.0) & (az <= 0.0) & (az > ar))  # past a cap, or nearer it
        return np.where(cap, 0.0, side)

    def shape_parameters(self):
        return {"radius": self._r, "height": 2.0 * self._hh}

    def describe(self):
        parts = [f"center={fmt(self._p)}", f"radius={fmt(self._r)}", f"height={fmt(2 * self._hh)}"]
        if not np.array_equal(self._R, np.eye(3)):
            parts.append(f"rotation={fmt(self._R)}")
        return parts


class Plane(Obstacle):
    """The half-space behind a plane: d = (x − p)·n̂, normal n̂ everywhere; the solid is d < 0.

    Its frame has z = n̂ (so ``rotation`` and ``pose`` turn the normal). It is never pruned by bounding
    spheres (its bounding radius is infinite): each point pays one dot product per plane.
    """

    kind = "plane"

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
    def distance(cls, x, cols):
        diff = x - cols["position"]
        n = np.broadcast_to(cols["normal"], diff.shape)
        return dot(diff, n), n

    @classmethod
    def pair_terms(cls, x, cols, v):
        """(d, n, 0): the normal is constant, so is its rate."""
        n = cols["normal"]
        return dot(x - cols["position"], n), n, np.zeros(len(x))

    @classmethod
    def curvature(cls, x, cols, v):
        """0: a plane's normal is constant."""
        return np.zeros(x.shape[:-1])

    def shape_parameters(self):
        return {}  # nothing in its own frame: the normal is the rotation's z axis

    def describe(self):
        return [f"point={fmt(self._p)}", f"normal={fmt(self._n)}"]
