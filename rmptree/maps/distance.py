"""Distance to a point: the obstacle map of the reference RMPflow."""

from __future__ import annotations

import math
from operator import mul

import numpy as np

from .._validate import positive, vector
from .base import Map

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
        Map.generation += 1

    @property
    def radius(self) -> float:
        """R > 0."""
        return self._radius

    @radius.setter
    def radius(self, value) -> None:
        self._radius = positive(value, "Distance.radius")
        Map.generation += 1

    def output_dim_for(self, n: int) -> int:
        self._check_input_dim(n)
        return 1

    def evaluate(self, x, xd):
        R = self.radius
        if x.shape[0] > _SMALL:
            diff = x - self.center
            r = math.sqrt(float(diff @ diff))
            d2v, v2 = float(diff @ xd), float(xd @ xd)
        else:  # small vectors in Python floats: 3x faster than numpy's per-call overhead
            d, v = (x - self.center).tolist(), xd.tolist()
            r = math.sqrt(sum(map(mul, d, d)))
            d2v, v2 = sum(map(mul, d, v)), sum(map(mul, v, v))
            diff = None
        y = np.array([r / R - 1.0])
        if r < 1e-12:
            return y, np.zeros((1, x.shape[0])), np.zeros(1)
        rR = r * R
        J = (x - self.center if diff is None else diff) * (1.0 / rR)
        radial = d2v / r
        return y, J[None], np.array([(v2 - radial * radial) / rR])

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


class _DistanceBatch:
    """k distances at once: centres C (k, n), radii R (k,)."""

    def __init__(self, maps):
        self.maps = maps
        self.generation = -1

    def evaluate(self, X, Xd):
        if self.generation != Map.generation:  # a centre or radius moved somewhere: re-read ours
            self.C = np.stack([m.center for m in self.maps])
            self.R = np.array([m.radius for m in self.maps])
            self.generation = Map.generation
        diff = X - self.C
        r = np.sqrt(np.einsum("ki,ki->k", diff, diff))
        R = self.R
        y = (r / R - 1.0)[:, None]
        rR = r * R
        safe = np.where(r < 1e-12, np.inf, rR)  # at the centre J and J̇ẋ are zero, as for one Distance
        J = diff / safe[:, None]
        radial = np.einsum("ki,ki->k", J, Xd) * R
        jdx = (np.einsum("ki,ki->k", Xd, Xd) - radial * radial) / safe
        return y, J[:, None, :], jdx[:, None]
