"""Distance to a point: the obstacle map of the reference RMPflow."""

from __future__ import annotations

import math

import numpy as np

from .._jit import In1, In2, Out1, Out3, i8, kernel
from .._validate import positive, vector
from ..errors import ShapeError
from ..layout import Compiled, Layout, MapKind
from .base import VERSION, Map

DISTANCE = Layout(MapKind.DISTANCE, floats="radius", vectors="center")


class Distance(Map):
    """d = ‖x − c‖ / R − 1: the scaled distance from a ball of radius R around c (any dimension), negative
    inside the ball.

    With u = (x − c)/‖x − c‖: J = uᵀ/R (1 × n) and J̇ẋ = (‖ẋ‖² − (uᵀẋ)²) / (R‖x − c‖).
    At x = c the direction is undefined; J and J̇ẋ are then zero (no push either way). Compiled:
    :func:`distances`.
    """

    compiled = Compiled(DISTANCE)

    def __init__(self, center, radius: float = 1.0, name: str | None = None):
        self._center = vector(center, "Distance.center")
        self._radius = positive(radius, "Distance.radius")
        self.input_dim = self._center.shape[0]
        self.name = name

    @property
    def center(self) -> np.ndarray:
        """c (n,); set it to move the ball between steps."""
        return self._center

    @center.setter
    def center(self, value) -> None:
        self._center = vector(value, "Distance.center", self.input_dim)
        self.version += 1

    @property
    def radius(self) -> float:
        """R > 0."""
        return self._radius

    @radius.setter
    def radius(self, value) -> None:
        self._radius = positive(value, "Distance.radius")
        self.version += 1

    def output_dim_for(self, n: int) -> int:
        self.check_input_dim(n)
        return 1

    def evaluate(self, x, xd):
        y, J, a = np.empty(1), np.empty((1, self.input_dim)), np.empty(1)
        if x.shape != (self.input_dim,) or xd.shape != x.shape:  # the kernel does not check bounds
            raise ShapeError(
                f"Distance: expected x, ẋ of shape ({self.input_dim},), got {x.shape}, {xd.shape}"
            )
        distances(x[None], xd[None], self._center[None], np.array([self._radius]), y, J[None], a)
        return y, J, a

    def __repr__(self) -> str:
        return f"Distance(center={self.center.tolist()}, radius={self.radius:g})"

    def batch_key(self):
        return ("Distance", self.input_dim)

    @classmethod
    def batched(cls, maps):
        return _DistanceBatch(maps)

    @classmethod
    def example(cls, rng):
        return cls(rng.normal(size=3), 0.5 + rng.random()), 3


def stacked(X: np.ndarray, Xd: np.ndarray, C: np.ndarray, R: np.ndarray):
    """k distances at once: states X, Ẋ (k, n), centres C (k, n), radii R (k,) → d (k, 1), J (k, 1, n),
    J̇ẋ (k, 1) (compiled, :func:`distances`)."""
    k, n = X.shape
    y, J, a = np.empty((k, 1)), np.empty((k, 1, n)), np.empty((k, 1))
    distances(X, Xd, C, R, y.reshape(-1), J, a.reshape(-1))
    return y, J, a


@kernel(i8(In2, In2, In2, In1, Out1, Out3, Out1))
def distances(X, Xd, C, R, y, J, a):
    """For each row: d = ‖x − c‖/R − 1 into ``y``, J = uᵀ/R into ``J`` (k, 1, n) and J̇ẋ = (‖ẋ‖² − (uᵀẋ)²)/(R‖x − c‖)
    into ``a``; J and J̇ẋ zero at a centre (‖x − c‖ < 1e-12). Returns k."""
    k, n = X.shape
    for i in range(k):
        r2 = v2 = dv = 0.0
        for j in range(n):
            d = X[i, j] - C[i, j]
            r2 += d * d
            v2 += Xd[i, j] * Xd[i, j]
            dv += d * Xd[i, j]
        r = math.sqrt(r2)
        y[i] = r / R[i] - 1.0
        if r < 1e-12:
            for j in range(n):
                J[i, 0, j] = 0.0
            a[i] = 0.0
            continue
        rR = r * R[i]
        for j in range(n):
            J[i, 0, j] = (X[i, j] - C[i, j]) / rR
        radial = dv / r
        a[i] = (v2 - radial * radial) / rR
    return k


class _DistanceBatch:
    """k distances of one dimension (``stacked``), their centres and radii re-read after a change."""

    def __init__(self, maps):
        self.maps = maps
        self.versions = -1

    def evaluate(self, X, Xd):
        versions = sum(map(VERSION, self.maps))
        if versions != self.versions:  # a centre or radius moved: re-read them
            self.C = np.stack([m.center for m in self.maps])
            self.R = np.array([m.radius for m in self.maps])
            self.versions = versions
        return stacked(X, Xd, self.C, self.R)
