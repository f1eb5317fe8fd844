"""Distance to a point: the obstacle map of the reference RMPflow."""

from __future__ import annotations

import math
from operator import mul

import numpy as np

from .._validate import positive, vector
from .base import VERSION, Map

_SMALL = 16  # up to this dimension, Python float arithmetic beats numpy calls


class Distance(Map):
    """d = ‖x − c‖ / R − 1: the scaled distance from a ball of radius R around c (any dimension), negative
    inside the ball.

    With u = (x − c)/‖x − c‖: J = uᵀ/R (1 × n) and J̇ẋ = (‖ẋ‖² − (uᵀẋ)²) / (R‖x − c‖).
    At x = c the direction is undefined; J and J̇ẋ are then zero (no push either way).
    """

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
        if x.shape[0] > _SMALL:  # the numpy formula (the batch's), on one state
            y, J, a = stacked(x[None], xd[None], self.center[None], np.array([self.radius]))
            return y[0], J[0], a[0]
        # Small vectors in Python floats, 3-8x faster than numpy's per-call overhead (a property test ties
        # this twin to ``stacked``).
        R = self.radius
        d, v = (x - self.center).tolist(), xd.tolist()
        r = math.sqrt(sum(map(mul, d, d)))
        d2v, v2 = sum(map(mul, d, v)), sum(map(mul, v, v))
        y = np.array([r / R - 1.0])
        if r < 1e-12:
            return y, np.zeros((1, x.shape[0])), np.zeros(1)
        rR = r * R
        radial = d2v / r
        return y, ((x - self.center) * (1.0 / rR))[None], np.array([(v2 - radial * radial) / rR])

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
    """k distances at once, in numpy: states X, Ẋ (k, n), centres C (k, n), radii R (k,) → d (k, 1),
    J (k, 1, n), J̇ẋ (k, 1). At a centre (‖x − c‖ < 1e-12) J and J̇ẋ are zero, as for one Distance."""
    diff = X - C
    r = np.sqrt(np.einsum("ki,ki->k", diff, diff))
    y = (r / R - 1.0)[:, None]
    safe = np.where(r < 1e-12, np.inf, r * R)
    J = diff / safe[:, None]
    radial = np.einsum("ki,ki->k", J, Xd) * R
    jdx = (np.einsum("ki,ki->k", Xd, Xd) - radial * radial) / safe
    return y, J[:, None, :], jdx[:, None]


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
