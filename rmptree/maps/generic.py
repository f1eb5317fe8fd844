"""Maps that need no robot: identity, affine, selection, composition, stacking and user callables."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .._jit import In1, In2, In3, Out1, Out2, i8, kernel
from .._validate import matrix, vector
from ..errors import ParameterError, ShapeError
from ..layout import Compiled, Layout, MapKind
from .base import VERSION, Map

IDENTITY = Layout(MapKind.IDENTITY)
AFFINE = Layout(MapKind.AFFINE, vectors="A b")


class Identity(Map):
    """y = x. ``dim`` fixes the input dimension (None: that of the parent node)."""

    is_linear = True
    identity_jacobian = True
    compiled = Compiled(IDENTITY)

    def __init__(self, dim: int | None = None, name: str | None = None):
        if dim is not None and (isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1):
            raise ShapeError(f"Identity(dim=...) must be a positive integer or None, got {dim!r}")
        self.input_dim = None if dim is None else int(dim)
        self.name = name
        self._eye: dict[int, np.ndarray] = {}

    def output_dim_for(self, n: int) -> int:
        self.check_input_dim(n)
        return n

    def _identity(self, n: int) -> np.ndarray:
        eye = self._eye.get(n)
        if eye is None:
            eye = self._eye[n] = np.eye(n)
        return eye

    def evaluate(self, x, xd):
        return x, self._identity(x.shape[0]), np.zeros_like(x)

    def __repr__(self) -> str:
        return "Identity()" if self.input_dim is None else f"Identity({self.input_dim})"

    def batch_key(self):
        return ("Identity",)

    @classmethod
    def batched(cls, maps):
        return _IdentityBatch()

    @classmethod
    def example(cls, rng):
        return cls(), 3


class Affine(Map):
    """y = A x + b, with A of shape (m, n) and b of shape (m,) (zero when omitted). J = A, J̇ẋ = 0 (compiled:
    :func:`affine`)."""

    is_linear = True
    compiled = Compiled(AFFINE)

    def __init__(self, A, b=None, name: str | None = None):
        self._A = matrix(A, "Affine.A")
        m, n = self._A.shape
        self._b = np.zeros(m) if b is None else vector(b, "Affine.b", m)
        self.input_dim, self.output_dim = n, m
        self.name = name
        self._zeros = np.zeros(m)
        # x − goal is the common case: skip the product and let the tree skip the pullback.
        self.identity_jacobian = m == n and np.array_equal(self._A, np.eye(n))

    @property
    def A(self) -> np.ndarray:
        """The matrix (m, n); fixed once built (it decides the map's shape)."""
        return self._A

    @property
    def b(self) -> np.ndarray:
        """The offset (m,); set it to move a target between steps (``goal.map.b = -new_goal``)."""
        return self._b

    @b.setter
    def b(self, value) -> None:
        self._b = vector(value, "Affine.b", self.output_dim)
        self.version += 1

    def output_dim_for(self, n: int) -> int:
        self.check_input_dim(n)
        return self.output_dim

    def evaluate(self, x, xd):
        return affine_map(self.A, self.b, x, self._zeros, self)

    def __repr__(self) -> str:
        return f"Affine({self.output_dim}x{self.input_dim})"

    def batch_key(self):
        return ("Affine", self.output_dim, self.input_dim, self.identity_jacobian)

    @classmethod
    def batched(cls, maps):
        return _AffineBatch(maps)

    @classmethod
    def example(cls, rng):
        return cls(rng.normal(size=(2, 3)), rng.normal(size=2)), 3


def affine_map(A: np.ndarray, b: np.ndarray, x, zeros: np.ndarray, owner) -> tuple:
    """(y, J = A, J̇ẋ = ``zeros``) of y = A x + b at x (:func:`affine`), its length checked (the kernel does
    not check bounds; ``owner`` names the map in the error)."""
    m, n = A.shape
    if len(x) != n:
        raise ShapeError(f"{owner!r}: expected x of shape ({n},), got {x.shape}")
    y = np.empty(m)
    affine(A, b, x, y)
    return y, A, zeros


@kernel(i8(In2, In1, In1, Out1), shared=True)
def affine(A, b, x, y):
    """y = A x + b (A (m, n), b (m,)) into ``y``: the affine map's formula (J = A, J̇ẋ = 0). Returns m."""
    m, n = A.shape
    for r in range(m):
        v = b[r]
        for c in range(n):
            v += A[r, c] * x[c]
        y[r] = v
    return m


class Select(Map):
    """y = x[indices]: a few coordinates of the parent (e.g. one robot's position in a formation)."""

    is_linear = True

    def __init__(self, indices: Sequence[int], name: str | None = None):
        try:
            idx = np.asarray(indices)
        except (TypeError, ValueError) as exc:  # a ragged list
            raise ShapeError(
                f"Select: indices must be a non-empty list of integers, got {indices!r}"
            ) from exc
        if idx.ndim != 1 or idx.size == 0 or not np.issubdtype(idx.dtype, np.integer):
            raise ShapeError(f"Select: indices must be a non-empty list of integers, got {indices!r}")
        if np.any(idx < 0):
            raise ShapeError(f"Select: indices must be non-negative, got {indices!r}")
        self.indices = idx.astype(np.intp)
        self.signed_rows = (self.indices, np.ones(idx.size))
        self.name = name
        self._jac: dict[int, np.ndarray] = {}
        self._zeros = np.zeros(idx.size)

    def output_dim_for(self, n: int) -> int:
        if int(self.indices.max()) >= n:
            raise ShapeError(
                f"{self!r}: index {int(self.indices.max())} is out of range for an input of dimension {n}"
            )
        return self.indices.size

    def _jacobian(self, n: int) -> np.ndarray:
        J = self._jac.get(n)
        if J is None:
            J = np.zeros((self.indices.size, n))
            J[np.arange(self.indices.size), self.indices] = 1.0
            self._jac[n] = J
        return J

    def evaluate(self, x, xd):
        return x[self.indices], self._jacobian(x.shape[0]), self._zeros

    def __repr__(self) -> str:
        return f"Select({self.indices.tolist()})"

    def batch_key(self):
        return ("Select", self.indices.size)

    @classmethod
    def batched(cls, maps):
        return _SelectBatch(np.stack([m.indices for m in maps]), maps)

    @classmethod
    def example(cls, rng):
        return cls([2, 0]), 4


class Compose(Map):
    """y = outer(inner(x)): a chain of two maps (seed Eq. 9). J = J_outer J_inner,
    J̇ẋ = J_outer (J̇ẋ)_inner + (J̇ẏ)_outer with ẏ = J_inner ẋ."""

    def __init__(self, outer: Map, inner: Map, name: str | None = None):
        if not isinstance(outer, Map) or not isinstance(inner, Map):
            raise ShapeError(f"Compose takes two maps, got {outer!r} and {inner!r}")
        self.outer, self.inner = outer, inner
        self.input_dim = inner.input_dim
        self.name = name
        self.is_linear = outer.is_linear and inner.is_linear
        # An inner robot map makes this one: it reads the robot's state the tree computes once.
        self.reads_kinematics = inner.reads_kinematics
        self.robot = getattr(inner, "robot", None)

    def output_dim_for(self, n: int) -> int:
        return self.outer.output_dim_for(self.inner.output_dim_for(n))

    def evaluate(self, x, xd):
        return self._chain(self.inner.evaluate(x, xd), xd)

    def evaluate_from(self, state, x, xd):
        """``evaluate`` from the inner robot map's kinematic state (``reads_kinematics``)."""
        z, J, a = self._chain(self.inner.evaluate_from(state, x, xd)[:3], xd)
        return z, J, a, J @ xd

    def _chain(self, inner, xd):
        y, Ji, ai = inner
        yd = Ji @ xd
        z, Jo, ao = self.outer.evaluate(y, yd)
        return z, Jo @ Ji, Jo @ ai + ao

    def __repr__(self) -> str:
        return f"Compose({self.outer!r}, {self.inner!r})"

    @classmethod
    def example(cls, rng):
        from .distance import Distance

        return cls(Distance(rng.normal(size=2), 0.7), Affine(rng.normal(size=(2, 3)))), 3


class Stack(Map):
    """y = (φ₁(x), φ₂(x), …): several maps of the same input side by side into one output."""

    def __init__(self, maps: Sequence[Map], name: str | None = None):
        maps = list(maps)
        if not maps or not all(isinstance(m, Map) for m in maps):
            raise ShapeError(f"Stack takes a non-empty list of maps, got {maps!r}")
        dims = {m.input_dim for m in maps} - {None}
        if len(dims) > 1:
            raise ShapeError(f"Stack: the maps take different input dimensions {sorted(dims)}")
        self.maps = maps
        self.input_dim = dims.pop() if dims else None
        self.name = name
        self.is_linear = all(m.is_linear for m in maps)
        # Robot maps of one robot side by side: they read the robot's state the tree computes once.
        robots = {id(m.robot): m.robot for m in maps if m.reads_kinematics}
        self.reads_kinematics = len(robots) == 1
        self.robot = next(iter(robots.values())) if self.reads_kinematics else None

    def output_dim_for(self, n: int) -> int:
        return sum(m.output_dim_for(n) for m in self.maps)

    def evaluate(self, x, xd):
        return self._stacked([m.evaluate(x, xd) for m in self.maps])

    def evaluate_from(self, state, x, xd):
        """``evaluate``, the robot maps among the parts reading the kinematic state (``reads_kinematics``)."""
        y, J, a = self._stacked(
            [
                m.evaluate_from(state, x, xd)[:3] if m.reads_kinematics else m.evaluate(x, xd)
                for m in self.maps
            ]
        )
        return y, J, a, J @ xd

    @staticmethod
    def _stacked(parts):
        return (
            np.concatenate([p[0] for p in parts]),
            np.concatenate([p[1] for p in parts], axis=0),
            np.concatenate([p[2] for p in parts]),
        )

    def __repr__(self) -> str:
        return f"Stack([{', '.join(map(repr, self.maps))}])"

    @classmethod
    def example(cls, rng):
        from .distance import Distance

        return cls([Affine(rng.normal(size=(2, 3))), Distance(rng.normal(size=3), 1.3)]), 3


class Function(Map):
    """A user's map from callables: ``value(x) -> (m,)``, ``jacobian(x) -> (m, n)``, and optionally
    ``jdot_xdot(x, xd) -> (m,)``.

    Without ``jdot_xdot`` the curvature term is a central directional finite difference of the Jacobian,
    J̇ẋ ≈ (J(x + hẋ) − J(x − hẋ)) ẋ / 2h: two extra Jacobian calls per evaluation, so slower and accurate to
    about 1e-8 relative. Check a hand-written Jacobian with :func:`rmptree.check_map`.
    """

    def __init__(
        self,
        value: Callable[[np.ndarray], np.ndarray],
        jacobian: Callable[[np.ndarray], np.ndarray],
        jdot_xdot: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
        *,
        input_dim: int | None = None,
        output_dim: int | None = None,
        name: str | None = None,
    ):
        for label, fn in (("value", value), ("jacobian", jacobian), ("jdot_xdot", jdot_xdot)):
            if fn is not None and not callable(fn):
                raise ParameterError(f"Function map: {label} must be callable, got {fn!r}")
        self._value, self._jacobian, self._jdot = value, jacobian, jdot_xdot
        self.input_dim = None if input_dim is None else int(input_dim)
        self.output_dim = None if output_dim is None else int(output_dim)
        self.name = name

    def output_dim_for(self, n: int) -> int:
        self.check_input_dim(n)
        if self.output_dim is None:
            try:
                y = np.asarray(self._value(np.zeros(n)), dtype=float)
            except Exception as exc:
                raise ShapeError(
                    f"{self!r}: could not infer the output dimension by evaluating at zero ({exc}); "
                    "pass output_dim="
                ) from exc
            self.output_dim = int(y.size)
        return self.output_dim

    def _call(self, fn, label, want, *args):
        out = np.asarray(fn(*args), dtype=float)
        if out.shape != want:
            if out.size == int(np.prod(want)):
                return out.reshape(want)
            raise ShapeError(f"{self!r}: {label} returned shape {out.shape}, expected {want}")
        return out

    def value(self, x):
        return self._call(self._value, "value", (self.output_dim_for(x.shape[0]),), x)

    def jacobian(self, x):
        return self._call(self._jacobian, "jacobian", (self.output_dim_for(x.shape[0]), x.shape[0]), x)

    def jdot_xdot(self, x, xd):
        m = self.output_dim_for(x.shape[0])
        if self._jdot is not None:
            return self._call(self._jdot, "jdot_xdot", (m,), x, xd)
        speed = float(np.linalg.norm(xd))
        if speed == 0.0:
            return np.zeros(m)
        h = 1e-5 * (1.0 + float(np.linalg.norm(x))) / speed
        return (self.jacobian(x + h * xd) - self.jacobian(x - h * xd)) @ xd / (2.0 * h)

    def evaluate(self, x, xd):
        return self.value(x), self.jacobian(x), self.jdot_xdot(x, xd)

    def __repr__(self) -> str:
        fn = getattr(self._value, "__name__", "value")
        return f"Function({self.name or fn})"

    @classmethod
    def example(cls, rng):
        a = rng.normal(size=3)

        def value(x):
            return np.array([np.sin(a @ x), x[0] * x[1] ** 2])

        def jacobian(x):
            return np.array([np.cos(a @ x) * a, [x[1] ** 2, 2 * x[0] * x[1], 0.0]])

        return cls(value, jacobian, input_dim=3, output_dim=2), 3


class _IdentityBatch:
    def evaluate(self, X, Xd):
        k, n = X.shape
        return X, np.broadcast_to(np.eye(n), (k, n, n)), np.zeros((k, n))


class _AffineBatch:
    """k affine maps of one shape on stacked inputs (k, n): their formula row by row (:func:`affines`)."""

    def __init__(self, maps):
        self.maps = maps
        self.A = np.stack([m.A for m in maps])
        self.zeros = np.zeros((len(maps), maps[0].output_dim))
        self.versions = -1

    def evaluate(self, X, Xd):
        versions = sum(map(VERSION, self.maps))
        if versions != self.versions:  # an offset moved: re-read them
            self.b = np.stack([m.b for m in self.maps])
            self.versions = versions
        Y = np.empty(self.zeros.shape)
        affines(self.A, self.b, np.ascontiguousarray(X, dtype=float), Y)
        return Y, self.A, self.zeros


@kernel(i8(In3, In2, In2, Out2), fast=True)
def affines(A, b, X, Y):
    """Y[i] = A[i] X[i] + b[i] for k stacked affine maps (A (k, m, n), b (k, m), X (k, n)): :func:`affine`
    on each. Returns k."""
    for i in range(A.shape[0]):
        affine(A[i], b[i], X[i], Y[i])
    return A.shape[0]


class _SelectBatch:
    def __init__(self, indices, maps):
        self.indices, self.maps = indices, maps
        self.rows = np.arange(indices.shape[0])[:, None]
        self.J: dict[int, np.ndarray] = {}
        self.zeros = np.zeros(indices.shape, dtype=float)

    def evaluate(self, X, Xd):
        n = X.shape[1]
        J = self.J.get(n)
        if J is None:
            J = self.J[n] = np.stack([m._jacobian(n) for m in self.maps])
        return X[self.rows, self.indices], J, self.zeros
