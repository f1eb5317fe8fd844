"""Obstacle avoidance in the RMPflow family: a geometric barrier on distances, with a finite range."""

from __future__ import annotations

import numpy as np

from .._validate import positive
from ..errors import ParameterError, ShapeError
from ..layout import Compiled
from . import barrier
from .base import Leaf


class ObstacleAvoidance(Leaf):
    """Keeps distances x (m) positive, e.g. ``ObstacleDistances`` (sphere surface to obstacle) or
    ``SelfDistances``: a barrier elementwise on the node (a diagonal metric, so one leaf serves all active
    pairs), acting mostly while a distance closes, and silent beyond its ``cutoff``.

    RMPflow's collision form (Cheng et al. 2018, appendix D) with a length scale, a softened wall and a window
    that takes it smoothly to zero at the cutoff r_c (so a pair entering or leaving the active set changes
    nothing abruptly). With s = x⁺/ℓ and h(x) = (1 − x/r_c)² for x < r_c (0 beyond):

    - position weight w(x) = μ·h(x)/(s + δ)⁴, continued linearly below x = 0 (past contact: finite, pushing)
    - velocity gate u(ẋ) = ε + min(0, ẋ)², g = w·u (ẋ in m/s)
    - metric m = g + ½ẋ·∂g/∂ẋ = w·(ε + 2·min(0, ẋ)²)
    - potential Φ = ¼κℓ²ε·w, so at rest near the wall the leaf alone asks for ẍ ≈ κℓ/(s + δ)
    - curvature ξ = ½ẋ²·u·w'(x): it brakes an approach; damping Bẋ = η·g·ẋ
    - force f = −∇Φ − ξ − Bẋ

    A geometric dynamical system: undriven, it never adds energy. Units: ``length_scale`` ℓ [m] (where the
    barrier starts to matter), ``cutoff`` r_c [m] (set it to the map's influence radius), ``gain`` κ [1/s²],
    ``damping`` η [1/s], ``epsilon`` ε [m²/s²] (the metric at rest), ``weight`` μ and ``soften`` δ
    dimensionless (μ·ε/δ⁴ is the metric at contact, at rest). Defaults: length_scale 0.085, cutoff 0.3,
    weight 300, epsilon 7e-4, gain 5, damping 0, soften 0.1: a heavy weight with a small metric at rest
    (μ·ε = 0.21), so an obstacle nearby barely weighs on the other leaves while the robot is still, and one
    closing in is braked early (the metric grows as μ·2ẋ²); the gentle potential (at rest, ẍ ≈ 1.3 m/s² at
    2 cm) lets the arm pass close to obstacles on its way to goals beside them.

    **Braking distance** (``brake`` b [m/s²], None by default: the form above). The form above asks a
    closing pair for about ẋ²/(x + δℓ), about twice the deceleration ẋ²/2x that just stops it, and weighs the
    ask by w(x), small until the pair is close. A robot whose acceleration is limited gives a pair less than
    it asks (other leaves compete, the limit-aware resolve clips, a point near the base can barely be moved
    at all), so a pair closing fast must weigh more, and from further out. With ``brake``, the barrier reads
    the distance left after braking at b, bounded to keep the wall at x = 0 (``lookahead`` λ, dimensionless,
    0 < λ < 1, default 0.4):

    - a = min(0, ẋ), D = a² + 2bλx⁺, ψ = λx⁺·a²/D (≈ a²/2b, the braking distance at b, while that is small
      next to λx; never more than λx⁺), x̃ = x − ψ ≥ (1 − λ)x (m)
    - position weight w(x̃) and g = w(x̃)·u(ẋ), a metric of (x, ẋ); the potential Φ(x) stays as above
    - metric m = g + ½ẋ·∂g/∂ẋ = w(x̃)(ε + 2a²) + ẋψ_ẋ·u·(−½w'(x̃)), with ẋψ_ẋ = 2ψ(1 − a²/D) ≥ 0 (m)
    - force f = −w'(x̃)·(¼κℓ²ε + ½ẋ²u) − η·g·ẋ: the form above's force at the distance x̃

    With b = 1 m/s² and λ = 0.4, a pair 10 cm away closing at 0.4 m/s is read at x̃ = 7.3 cm: its metric is
    5x the form above's, so it outweighs the goal and the posture sooner and keeps more of its share when the
    limit-aware resolve must clip (at 0.2 / 0.8 m/s, 2.4x / 7.6x), while it asks about as much (1.8 m/s²
    against 1.9; closer in more, 3.5 against 3.1 at 5 cm). A pair at rest or moving away (a = 0, x̃ = x),
    and one past contact, sees the form above exactly. It stays a geometric dynamical system with damping:
    f differs from the GDS force −∇Φ(x) − ½ẋ²u·w'(x̃)(1 − ψ_x) (ψ_x = ∂ψ/∂x = λa⁴/D² ∈ [0, λ]) by
    ¼κℓ²ε(w'(x) − w'(x̃)) + ½ẋ²u·(−w'(x̃))ψ_x, a push outwards (w is convex and decreasing) that acts only
    while closing: a damping Bẋ with B ≥ 0, so undriven E = ½w(x̃)·u·ẋ² + Φ(x) never increases.

    Compiled: the barrier of ``rmptree.leaves.barrier``.
    """

    compiled = Compiled(barrier.BARRIER, brake="braking")

    def __init__(
        self,
        length_scale=0.085,
        cutoff=0.3,
        weight=300.0,
        epsilon=7e-4,
        gain=5.0,
        damping=0.0,
        soften=0.1,
        brake=None,
        lookahead=0.4,
        name=None,
    ):
        self.length_scale = positive(length_scale, "ObstacleAvoidance.length_scale")
        self.cutoff = positive(cutoff, "ObstacleAvoidance.cutoff")
        if self.cutoff <= self.length_scale:
            raise ParameterError(
                f"ObstacleAvoidance: cutoff ({cutoff}) must exceed length_scale ({length_scale})"
            )
        self.weight = positive(weight, "ObstacleAvoidance.weight")
        self.epsilon = positive(epsilon, "ObstacleAvoidance.epsilon")
        self.gain = positive(gain, "ObstacleAvoidance.gain", allow_zero=True)
        self.damping = positive(damping, "ObstacleAvoidance.damping", allow_zero=True)
        self.soften = positive(soften, "ObstacleAvoidance.soften")
        self.brake = None if brake is None else positive(brake, "ObstacleAvoidance.brake")
        self.lookahead = positive(lookahead, "ObstacleAvoidance.lookahead")
        if self.lookahead >= 1.0:
            raise ParameterError(f"ObstacleAvoidance: lookahead ({lookahead}) must be below 1")
        self.name = name

    def params(self):
        return dict(
            length_scale=self.length_scale,
            cutoff=self.cutoff,
            weight=self.weight,
            epsilon=self.epsilon,
            gain=self.gain,
            damping=self.damping,
            soften=self.soften,
            brake=self.brake,
            lookahead=self.lookahead,
        )

    def _weights(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(w, ∂w/∂x) elementwise at x (compiled, ``rmptree.leaves.barrier``); below 0, w continues along its
        tangent at 0; beyond the cutoff, 0."""
        x = np.asarray(x, dtype=float)
        w, dw = np.empty(x.shape), np.empty(x.shape)
        barrier.weights(
            x.reshape(-1),
            np.array([self.length_scale]),
            self.soften,
            self.weight,
            self.cutoff,
            w.reshape(-1),
            dw.reshape(-1),
        )
        return w, dw

    def _phi_scale(self) -> float:
        """¼κℓ²ε: Φ = this·w."""
        return 0.25 * self.gain * self.epsilon * self.length_scale**2

    def evaluate(self, x, xd):
        if x.shape != xd.shape:
            raise ShapeError(f"ObstacleAvoidance: x {x.shape} and ẋ {xd.shape} differ in shape")
        m, f = np.empty(x.shape[0]), np.empty(x.shape[0])
        barrier.evaluate(
            x,
            xd,
            np.array([self.length_scale]),
            self.soften,
            self.weight,
            self.cutoff,
            self.epsilon,
            self.gain,
            self.damping,
            self.braking,
            self.lookahead,
            m,
            f,
        )
        return m, f  # the diagonal

    @property
    def braking(self) -> float:
        """b (m/s²) as the barrier reads it: ``brake``, 0 without one."""
        return self.brake or 0.0

    def evaluate_first_order(self, x):
        w, dw = self._weights(x)
        return self.epsilon * w, self._phi_scale() * dw

    def gradient(self, x):
        return self.evaluate_first_order(x)[1]

    def potential(self, x) -> float:
        w, _ = self._weights(x)
        return float(np.sum(self._phi_scale() * w))

    def batch_key(self):
        return ("ObstacleAvoidance", *self.params().values())

    @classmethod
    def batched(cls, leaves):
        return _Elementwise(leaves[0])


class _Elementwise:
    """An elementwise leaf on stacked node states (k, m): the same formulas; metrics (k, m, m)."""

    def __init__(self, leaf: Leaf):
        self.leaf = leaf

    def evaluate(self, X, Xd):
        m, f = self.leaf.evaluate(X.ravel(), Xd.ravel())
        return m.reshape(X.shape)[:, :, None] * np.eye(X.shape[1]), f.reshape(X.shape)

    def evaluate_first_order(self, X):
        m, g = self.leaf.evaluate_first_order(X.ravel())
        return m.reshape(X.shape)[:, :, None] * np.eye(X.shape[1]), g.reshape(X.shape)
