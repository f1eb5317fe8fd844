"""Leaves for arms in the RMPflow family: a posture target, joint-limit avoidance, a joint-velocity cap and an
axis target. The position target is :class:`~rmptree.leaves.GoalAttractor` on ``Affine(I, −target)`` under
a ``FramePosition`` node.

All four are geometric dynamical systems (GDS): f = −∇Φ − Bẋ − ξ, with the curvature term ξ of a metric
that depends on x, and M = G + Ξ for a metric G that depends on ẋ (RMPflow, Cheng et al. 2018, Sec. 3 and
appendix D: Ξ = ½Σᵢẋᵢ∂gᵢ/∂ẋ, ξ = G̊ẋ − ½∇ₓ(ẋᵀGẋ)). Their metric weights only set priorities: each leaf's
own acceleration M⁻¹f does not depend on its weight.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import floats, positive, vector
from ..errors import ParameterError, ShapeError
from .base import Leaf, silent

_ANY = np.logical_or.reduce  # ndarray.any() goes through a Python wrapper first


def _gain(value, name: str, *, allow_zero: bool = True) -> float:
    return positive(value, name, allow_zero=allow_zero)


class PostureTarget(Leaf):
    """Pulls a configuration q (the root, or an Identity node) to a posture q*, robustly.

    With δ = q − q*, r = ‖δ‖ and the robust threshold θ:

    - potential Φ = w·k·θ²(√(1 + r²/θ²) − 1): ½w·k·r² near q*, growing as w·k·θ·r beyond θ
      (``threshold=None``: exactly ½w·k·r²)
    - ∇Φ = w·k·δ/√(1 + r²/θ²); metric M = w·I (constant, so ξ = 0); damping B = w·d·I
    - force f = −∇Φ − Bq̇; the leaf's acceleration −kδ/√(1 + r²/θ²) − dq̇ saturates at k·θ far away

    Units: q in rad (m for prismatic joints); ``gain`` k [1/s²], ``damping`` d [1/s], ``threshold`` θ [rad],
    ``weight`` w dimensionless. Defaults: weight 0.1, gain 4, damping 4, threshold 0.5.
    ``target`` is settable between steps.
    """

    def __init__(self, target, weight=0.1, gain=4.0, damping=4.0, threshold=0.5, name=None):
        self._target = vector(target, "PostureTarget.target")
        self.dim = self._target.shape[0]
        self.weight = positive(weight, "PostureTarget.weight")
        self.gain = _gain(gain, "PostureTarget.gain")
        self.damping = _gain(damping, "PostureTarget.damping")
        self.threshold = None if threshold is None else positive(threshold, "PostureTarget.threshold")
        self.name = name
        self._M = np.full(self.dim, self.weight)  # w·I, handed over as its diagonal

    @property
    def target(self) -> np.ndarray:
        """q* (dof,), rad; set it to move the posture between steps."""
        return self._target

    @target.setter
    def target(self, value) -> None:
        self._target = vector(value, "PostureTarget.target", self.dim)

    def params(self):
        return dict(weight=self.weight, gain=self.gain, damping=self.damping, threshold=self.threshold)

    def _scale(self, delta: np.ndarray) -> float:
        if self.threshold is None:
            return 1.0
        return 1.0 / math.sqrt(1.0 + float(delta @ delta) / self.threshold**2)

    def gradient(self, x):
        delta = np.asarray(x, dtype=float) - self._target
        return (self.weight * self.gain * self._scale(delta)) * delta

    def potential(self, x) -> float:
        delta = np.asarray(x, dtype=float) - self._target
        r2 = float(delta @ delta)
        if self.threshold is None:
            return 0.5 * self.weight * self.gain * r2
        th2 = self.threshold**2
        return self.weight * self.gain * th2 * (math.sqrt(1.0 + r2 / th2) - 1.0)

    def evaluate(self, x, xd):
        delta = x - self._target
        w = self.weight
        return self._M, (-w * self.gain * self._scale(delta)) * delta - (w * self.damping) * xd

    def evaluate_first_order(self, x):
        return self._M, self.gradient(x)


class JointLimitAvoidance(Leaf):
    """A barrier on joint-limit gaps (``JointLimitGaps``: x = q − lower and upper − q, rad, positive inside),
    elementwise with a diagonal metric, acting mostly while a gap closes: RMPflow's collision form
    (Cheng et al. 2018, appendix D) with a length scale and a softened, finite wall.

    With s = x/ℓ and, for x ≥ 0, the position weight w(x) = μ/(s + δ)⁴ (continued linearly in x below 0,
    past the limit, so that every term stays finite and keeps pushing back in):

    - velocity gate u(ẋ) = ε + min(0, ẋ)² (ẋ in rad/s), g = w·u
    - metric m = g + ½ẋ·∂g/∂ẋ = w·(ε + 2·min(0, ẋ)²)
    - potential Φ = ¼κ·ℓ²·ε·w, so ∇Φ = ¼κ·ℓ²·ε·w'(x) = −κ·ℓ·ε·w/(s + δ): at rest the leaf alone asks for
      ẍ = κ·ℓ/(s + δ) away from the limit
    - curvature ξ = ½ẋ²·u·w'(x) (it brakes an approach: −ξ ≈ ẋ²/(x + δℓ) per unit metric),
      damping Bẋ = η·g·ẋ
    - force f = −∇Φ − ξ − Bẋ

    Units: ``length_scale`` ℓ [rad or m] (where the barrier starts to matter; scalar or one per gap),
    ``gain`` κ [1/s²], ``damping`` η [1/s], ``epsilon`` ε [rad²/s²] (the metric at rest), ``weight`` μ and
    ``soften`` δ dimensionless (w(0) = μ/δ⁴ is the metric scale at the wall).
    Defaults: length_scale 0.1, weight 1, epsilon 0.2, gain 20, damping 0, soften 0.1.
    """

    def __init__(
        self, length_scale=0.1, weight=1.0, epsilon=0.2, gain=20.0, damping=0.0, soften=0.1, name=None
    ):
        ell = floats(length_scale, "JointLimitAvoidance.length_scale")
        if ell.ndim > 1 or ell.size == 0 or not np.all(np.isfinite(ell)) or np.any(ell <= 0):
            raise ParameterError(
                f"JointLimitAvoidance.length_scale must be a positive number or vector, got {length_scale!r}"
            )
        self.length_scale = ell if ell.ndim == 1 else float(ell)
        self.dim = ell.shape[0] if ell.ndim == 1 else None
        self.weight = positive(weight, "JointLimitAvoidance.weight")
        self.epsilon = positive(epsilon, "JointLimitAvoidance.epsilon")
        self.gain = _gain(gain, "JointLimitAvoidance.gain")
        self.damping = _gain(damping, "JointLimitAvoidance.damping")
        self.soften = positive(soften, "JointLimitAvoidance.soften")
        self.name = name

    def params(self):
        ell = self.length_scale
        return dict(
            length_scale=ell if isinstance(ell, float) else [round(float(v), 4) for v in ell],
            weight=self.weight,
            epsilon=self.epsilon,
            gain=self.gain,
            damping=self.damping,
            soften=self.soften,
        )

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)
        if not name.startswith("_"):  # a parameter changed: the constants follow
            object.__setattr__(self, "_consts", None)

    def _constants(self) -> tuple:
        """0, 1/ℓ, δ, μ, −4/ℓ, 2/ℓ, ε, 2·¼κℓ²ε (twice the Φ scale): 0-d arrays (or one per gap), kept between
        calls (numpy converts a Python scalar operand on every call, ~0.15 µs)."""
        if self._consts is None:
            inv = 1.0 / np.asarray(self.length_scale, dtype=float)
            values = (
                0.0,
                inv,
                self.soften,
                self.weight,
                -4.0 * inv,
                2.0 * inv,
                self.epsilon,
                2.0 * self._phi_scale(),
            )
            object.__setattr__(self, "_consts", tuple(np.array(v) for v in values))
        return self._consts

    def _weights(self, x: np.ndarray, slope_scale: int = 4) -> tuple[np.ndarray, np.ndarray]:
        """(w, c·∂w/∂x) elementwise, c = 1 (``slope_scale`` 4) or −½ (2): with s + δ = x⁺/ℓ + δ,
        w = μ/(s + δ)⁴ and ∂w/∂x = −4w/(ℓ(s + δ)); below x = 0, w continues along its tangent at 0. Few numpy
        calls, in place: on an arm's ~14 gaps their count, not the arithmetic, is the cost."""
        c = self._constants()
        sd = np.maximum(x, c[0])
        sd *= c[1]
        sd += c[2]  # s + δ
        w = sd * sd
        w *= w
        np.divide(c[3], w, out=w)  # μ/(s + δ)⁴
        dw = w / sd
        dw *= c[4] if slope_scale == 4 else c[5]
        if x.size and np.minimum.reduce(x) < 0.0:  # the slope at 0 continues w there
            w = np.where(x < 0.0, w + dw * (x * (1.0 if slope_scale == 4 else -2.0)), w)
        return w, dw

    def _phi_scale(self):
        """¼κℓ²ε: Φ = this·w (a float or one per gap)."""
        return (0.25 * self.gain * self.epsilon) * self.length_scale * self.length_scale

    def evaluate(self, x, xd):
        w, half_slope = self._weights(x, 2)  # w and −½∂w/∂x
        c = self._consts
        a2 = np.minimum(xd, c[0])
        a2 *= a2  # min(0, ẋ)²
        u = a2 + c[6]
        m = u + a2
        m *= w  # w·(ε + 2·min(0, ẋ)²)
        # f = −∇Φ − ξ − Bẋ = −(¼κℓ²ε + ½ẋ²u)·∂w/∂x − η·w·u·ẋ, with ∇Φ = ¼κℓ²ε·∂w/∂x and ξ = ½ẋ²u·∂w/∂x.
        f = xd * xd
        f *= u
        f += c[7]
        f *= half_slope
        if self.damping:
            f -= self.damping * w * u * xd
        return m, f  # the diagonal

    def evaluate_first_order(self, x):
        w, dw = self._weights(np.asarray(x, dtype=float))
        return np.asarray(self.epsilon * w), self._phi_scale() * dw

    def gradient(self, x):
        return self.evaluate_first_order(x)[1]

    def potential(self, x) -> float:
        w, _ = self._weights(np.asarray(x, dtype=float))
        return float(np.sum(self._phi_scale() * w))


# Past this fraction of the damping region the cap's metric continues linearly (finite, C¹).
_CAP_KNEE = 0.95


class VelocityCap(Leaf):
    """Caps joint speeds (c-space, on the root): a damper whose metric rises steeply as |q̇ᵢ| nears its cap.

    Per joint, with the onset v₀ = ``onset``·v_max and σ = max(0, |q̇ᵢ| − v₀)/(v_max − v₀):

    - g(σ) = μ·σ²/(1 − σ) (it diverges at the cap; continued linearly past σ = 0.95 to stay finite)
    - metric m = g + ½q̇ᵢ·∂g/∂q̇ᵢ = g + ½|q̇ᵢ|·g'(σ)/(v_max − v₀)  (Ξ of a velocity-dependent metric)
    - force f = −k·g·q̇ᵢ: damping only (Φ = 0, and ξ = 0 as g does not depend on q), so the leaf only removes
      energy ½q̇ᵀGq̇; its pull −k·g·q̇ᵢ outgrows any bounded force before |q̇ᵢ| reaches v_max

    Below the onset the leaf is silent (metric and force zero). Units: ``max_velocity`` v_max [rad/s] (scalar
    or per joint; the preset uses the robot's ``velocity_limit``), ``gain`` k [1/s], ``onset`` a fraction in
    (0, 1), ``weight`` μ dimensionless. Defaults: onset 0.7, weight 10, gain 20. Potential: 0 (like Damper).
    """

    def __init__(self, max_velocity, onset=0.7, weight=10.0, gain=20.0, name=None):
        vmax = floats(max_velocity, "VelocityCap.max_velocity")
        if vmax.ndim > 1 or vmax.size == 0 or not np.all(np.isfinite(vmax)) or np.any(vmax <= 0):
            raise ParameterError(
                f"VelocityCap.max_velocity must be a positive number or vector, got {max_velocity!r}"
            )
        if vmax.ndim == 1:  # changed by assignment only, so that the cached onset speeds follow
            vmax = vmax.copy()
            vmax.flags.writeable = False
        self.max_velocity = vmax if vmax.ndim == 1 else float(vmax)
        self.dim = vmax.shape[0] if vmax.ndim == 1 else None
        self.onset = positive(onset, "VelocityCap.onset", allow_zero=True)
        if self.onset >= 1.0:
            raise ParameterError(f"VelocityCap.onset must be in [0, 1), got {onset!r}")
        self.weight = positive(weight, "VelocityCap.weight")
        self.gain = _gain(gain, "VelocityCap.gain")
        self.name = name

    def params(self):
        vmax = self.max_velocity
        shown = vmax if isinstance(vmax, float) else [round(float(v), 4) for v in vmax]
        return dict(max_velocity=shown, onset=self.onset, weight=self.weight, gain=self.gain)

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)
        if name in ("max_velocity", "onset"):
            object.__setattr__(self, "_cached", {})  # the onset speeds follow

    def _onsets(self, n: int) -> np.ndarray:
        """v₀ (n,) per joint, kept between calls (read-only)."""
        v0 = self._cached.get(n)
        if v0 is None:
            v0 = np.broadcast_to(self.onset * np.asarray(self.max_velocity, dtype=float), (n,)).copy()
            v0.flags.writeable = False
            self._cached[n] = v0
        return v0

    def evaluate(self, x, xd):
        speed = np.abs(xd)
        v0 = self._onsets(x.shape[0])
        if not _ANY(speed > v0):  # the common case: every joint below its onset
            return silent(x.shape[0])
        vmax = self.max_velocity
        span = vmax - v0
        sigma = np.maximum(speed - v0, 0.0) / span
        s = np.minimum(sigma, _CAP_KNEE)
        g = self.weight * s * s / (1.0 - s)
        dg = self.weight * s * (2.0 - s) / (1.0 - s) ** 2  # ∂g/∂σ
        g = g + dg * (sigma - s)  # the tangent continuation past the knee
        m = g + 0.5 * speed * dg / span
        return m, -self.gain * g * xd  # the diagonal

    def evaluate_first_order(self, x):
        n = np.asarray(x).shape[0]
        return np.zeros((n, n)), np.zeros(n)

    def potential(self, x) -> float:
        return 0.0

    def gradient(self, x):
        return np.zeros_like(np.asarray(x, dtype=float))


class AxisTarget(Leaf):
    """Turns a frame's axis a (a ``FrameAxis`` node, unit vector in R³) towards a target axis t.

    - potential Φ = ½w·k·‖a − t‖² (= w·k·(1 − aᵀt) on unit vectors), ∇Φ = w·k·(a − t)
    - metric M = w·I (constant: ξ = 0), damping B = w·d·I; force f = −∇Φ − Bȧ

    Only the part of ∇Φ normal to a moves the robot (the map's Jᵀ annihilates a), so the pull is
    w·k·sin∠(a, t); a = −t is an unstable equilibrium. Units: a, t dimensionless; ``gain`` k [1/s²],
    ``damping`` d [1/s], ``weight`` w dimensionless. Defaults: weight 3, gain 40, damping 12.
    ``target`` (3,) is settable between steps and normalised.
    """

    dim = 3

    def __init__(self, target=(0.0, 0.0, 1.0), weight=3.0, gain=40.0, damping=12.0, name=None):
        self.target = target
        self.weight = positive(weight, "AxisTarget.weight")
        self.gain = _gain(gain, "AxisTarget.gain")
        self.damping = _gain(damping, "AxisTarget.damping")
        self.name = name
        self._M = self.weight * np.eye(3)

    @property
    def target(self) -> np.ndarray:
        """The target axis t (3,), a unit vector in the world."""
        return self._target

    @target.setter
    def target(self, value) -> None:
        t = vector(value, "AxisTarget.target", 3)
        norm = float(np.linalg.norm(t))
        if norm < 1e-12:
            raise ShapeError("AxisTarget.target must not be the zero vector")
        self._target = t / norm

    def params(self):
        target = [round(float(v), 4) for v in self._target]
        return dict(target=target, weight=self.weight, gain=self.gain, damping=self.damping)

    def gradient(self, x):
        return (self.weight * self.gain) * (np.asarray(x, dtype=float) - self._target)

    def potential(self, x) -> float:
        d = np.asarray(x, dtype=float) - self._target
        return 0.5 * self.weight * self.gain * float(d @ d)

    def evaluate(self, x, xd):
        w = self.weight
        return self._M, (-w * self.gain) * (x - self._target) - (w * self.damping) * xd

    def evaluate_first_order(self, x):
        return self._M, self.gradient(x)
