"""A planned path: a polyline in configuration space, parameterised by its arc length.

With vertices v₀ … v_{K−1} (rad; m for prismatic joints) and the cumulative lengths s₀ = 0,
s_k = s_{k−1} + ‖v_k − v_{k−1}‖ (the Euclidean norm in joint space, the distance OMPL plans with), the path is

    γ(s) = v_k + (s − s_k)·t_k  for s ∈ [s_k, s_{k+1}],   t_k = (v_{k+1} − v_k)/‖v_{k+1} − v_k‖

for 0 ≤ s ≤ S = s_{K−1}, its length. ``project(q, lo, hi)`` finds the arc length of the path point nearest q
among s ∈ [lo, hi] (on segment k the foot is s_k + clip((q − v_k)·t_k, 0, ‖v_{k+1} − v_k‖)).
"""

from __future__ import annotations

import numpy as np

from .._validate import matrix, positive, vector
from ..errors import ShapeError

DUPLICATE = 1e-12  # rad: consecutive vertices closer than this are one


class ConfigurationPath:
    """A polyline q = γ(s) in configuration space, s ∈ [0, length] its arc length (see the module docstring).

    - ``vertices`` (K, dof), ``arc`` (K,): the vertices and their arc lengths s_k; ``length`` S
    - ``point(s)`` (dof,), ``points(s)`` (M, dof); ``tangent(s)`` the unit direction t_k of the segment at s
    - ``project(q, lo=0, hi=length)``: (s*, ‖q − γ(s*)‖) the nearest point within [lo, hi]
    - ``resampled(step)``: the configurations every ≤ ``step`` along it (vertices kept), for dense checks
    - ``samples(count)``: ``count`` configurations at evenly spaced arc lengths, ends included (ghost arms)
    """

    def __init__(self, vertices):
        V = matrix(np.atleast_2d(np.asarray(vertices, dtype=float)), "ConfigurationPath vertices")
        if len(V) == 0:
            raise ShapeError("ConfigurationPath: a path needs at least one vertex")
        keep = np.ones(len(V), dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(V, axis=0), axis=1) > DUPLICATE
        self.vertices = V[keep].copy()
        self.vertices.flags.writeable = False
        steps = np.diff(self.vertices, axis=0)
        self._lengths = np.linalg.norm(steps, axis=1)  # (K − 1,)
        self._tangents = steps / np.where(self._lengths > 0, self._lengths, 1.0)[:, None]
        self.arc = np.concatenate([[0.0], np.cumsum(self._lengths)])
        self.arc.flags.writeable = False
        self.length = float(self.arc[-1])
        self.dof = self.vertices.shape[1]

    def __repr__(self) -> str:
        return f"ConfigurationPath({len(self.vertices)} vertices, dof={self.dof}, length={self.length:.3f})"

    def __len__(self) -> int:
        return len(self.vertices)

    @property
    def start(self) -> np.ndarray:
        return self.vertices[0].copy()

    @property
    def end(self) -> np.ndarray:
        return self.vertices[-1].copy()

    def _segment(self, s: np.ndarray) -> np.ndarray:
        """The segment index k of each arc length s (clipped to [0, S]): s_k ≤ s ≤ s_{k+1}."""
        if len(self.vertices) == 1:
            return np.zeros(np.shape(s), dtype=np.intp)
        return np.clip(np.searchsorted(self.arc, s, side="right") - 1, 0, len(self.vertices) - 2)

    def points(self, s) -> np.ndarray:
        """γ(s) (M, dof) at arc lengths s (M,), each clipped to [0, S]."""
        s = np.clip(np.asarray(s, dtype=float).reshape(-1), 0.0, self.length)
        if len(self.vertices) == 1:
            return np.repeat(self.vertices, len(s), axis=0)
        k = self._segment(s)
        return self.vertices[k] + (s - self.arc[k])[:, None] * self._tangents[k]

    def point(self, s: float) -> np.ndarray:
        """γ(s) (dof,), s clipped to [0, S]."""
        return self.points([s])[0]

    def tangent(self, s: float) -> np.ndarray:
        """The unit direction (dof,) of the segment at arc length s (zeros for a one-vertex path)."""
        if len(self.vertices) == 1:
            return np.zeros(self.dof)
        return self._tangents[int(self._segment(np.array(float(s))))].copy()

    def project(self, q, lo: float = 0.0, hi: float | None = None) -> tuple[float, float]:
        """(s*, d): the arc length s* ∈ [lo, hi] of the path point nearest q (dof,), and d = ‖q − γ(s*)‖."""
        q = vector(q, "ConfigurationPath.project q", self.dof)
        hi = self.length if hi is None else min(float(hi), self.length)
        lo = min(max(0.0, float(lo)), hi)
        if len(self.vertices) == 1 or hi <= lo:
            p = self.point(lo)
            return lo, float(np.linalg.norm(q - p))
        first, last = int(self._segment(np.array(lo))), int(self._segment(np.array(hi)))
        k = np.arange(first, last + 1)
        start, t = self.arc[k], self._tangents[k]
        a = np.maximum(start, lo)  # each segment's part within [lo, hi]
        b = np.minimum(self.arc[k + 1], hi)
        foot = np.clip(start + np.einsum("kd,kd->k", q - self.vertices[k], t), a, b)
        P = self.vertices[k] + (foot - start)[:, None] * t
        d = np.linalg.norm(P - q, axis=1)
        i = int(np.argmin(d))
        return float(foot[i]), float(d[i])

    def resampled(self, step: float) -> np.ndarray:
        """Configurations (M, dof) along the path, no two consecutive farther apart than ``step`` (rad), every
        vertex among them."""
        step = positive(step, "ConfigurationPath.resampled step")
        out = [self.vertices[:1]]
        for k, length in enumerate(self._lengths):
            n = max(1, int(np.ceil(length / step - 1e-12)))
            t = np.arange(1, n + 1)[:, None] / n
            out.append(self.vertices[k] + t * (self.vertices[k + 1] - self.vertices[k]))
        return np.concatenate(out)

    def samples(self, count: int) -> np.ndarray:
        """``count`` ≥ 1 configurations (count, dof) at evenly spaced arc lengths, the ends included."""
        if int(count) < 1:
            raise ShapeError(f"ConfigurationPath.samples: count must be >= 1, got {count!r}")
        if int(count) == 1:
            return self.vertices[-1:].copy()
        return self.points(np.linspace(0.0, self.length, int(count)))
