"""Distance to a point: the obstacle map of the reference RMPflow."""

from __future__ import annotations

import math

import numpy as np

from .._validate import positive, vector
from .base import Map


class Distance(Map):
    """d = ‖x − c‖ / R − 1: the scaled distance from a ball of radius R around c (any dimension), negative
    inside the ball.

    With u = (x − c)/‖x − c‖: J = uᵀ/R (1 × n) and J̇ẋ = (‖ẋ‖² − (uᵀẋ)²) / (R‖x − c‖).
    At x = c the direction is undefined; J and J̇ẋ are then zero (no push either way).
    """

    def __init__(self, center, radius: float = 1.0, name: str | None = None):
        self.center = vector(center, "Distance.center")
        self.radius = positive(radius, "Distance.radius")
        self.input_dim = self.center.shape[0]
        self.name = name

    def output_dim_for(self, n: int) -> int:
        self._check_input_dim(n)
        return 1

    def evaluate(self, x, xd):
        diff = x - self.center
        r = math.sqrt(diff @ diff)
        R = self.radius
        y = np.array([r / R - 1.0])
        if r < 1e-12:
            return y, np.zeros((1, x.shape[0])), np.zeros(1)
        J = diff * (1.0 / (r * R))
        radial = J @ xd * R
        jdx = np.array([(xd @ xd - radial * radial) / (r * R)])
        return y, J.reshape(1, -1), jdx

    def __repr__(self) -> str:
        return f"Distance(center={self.center.tolist()}, radius={self.radius:g})"

    @classmethod
    def example(cls, rng):
        return cls(rng.normal(size=3), 0.5 + rng.random()), 3
