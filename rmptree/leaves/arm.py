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
from numba import types

from .._jit import In1, Out1, f8, i8, kernel
from .._validate import floats, positive, vector
from ..errors import ParameterError, ShapeError
from ..layout import Compiled, Layout, LeafKind
from . import barrier
from .base import Leaf, silent

POSTURE = Layout(LeafKind.POSTURE, floats="weight gain damping theta", vectors="target[dim]")
CAP = Layout(LeafKind.CAP, floats="weight gain onset", vectors="max_velocity")
AXIS_TARGET = Layout(LeafKind.AXIS_TARGET, floats="weight gain damping", vectors="target[3]")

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
    ``target`` is settable between steps. Compiled: :func:`robust_pull`.
    """

    compiled = Compiled(POSTURE)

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

    def gradient(self, x):
        x = np.asarray(x, dtype=float)
        g = np.empty(self.dim)
        robust_pull(self._checked(x), x, self.target, True, self.weight, self.gain, 0.0, self.theta, g)
        return g

    def potential(self, x) -> float:
        delta = np.asarray(x, dtype=float) - self._target
        r2 = float(delta @ delta)
        if self.threshold is None:
            return 0.5 * self.weight * self.gain * r2
        th2 = self.threshold**2
        return self.weight * self.gain * th2 * (math.sqrt(1.0 + r2 / th2) - 1.0)

    def evaluate(self, x, xd):
        f = np.empty(self.dim)
        robust_pull(
            self._checked(x), xd, self.target, False, self.weight, self.gain, self.damping, self.theta, f
        )
        return self._metric(), f

    def evaluate_first_order(self, x):
        return self._metric(), self.gradient(x)

    def _metric(self) -> np.ndarray:
        """w·I as its diagonal, kept while the weight stays (a weight set between calls takes effect)."""
        if self._M[0] != self.weight:
            self._M = np.full(self.dim, self.weight)
        return self._M

    @property
    def theta(self) -> float:
        """θ (rad) as the formula reads it: ``threshold``, ∞ without one (exactly quadratic)."""
        return math.inf if self.threshold is None else self.threshold

    def _checked(self, x: np.ndarray) -> np.ndarray:
        if x.shape != (self.dim,):  # the kernel does not check bounds
            raise ShapeError(f"PostureTarget: expected a configuration of shape ({self.dim},), got {x.shape}")
        return x


@kernel(i8(In1, In1, In1, types.boolean, f8, f8, f8, f8, Out1))
def robust_pull(x, xd, target, first, w, k, d, theta, out):
    """The posture target's force −w·k·σ·δ − w·d·ẋ into ``out`` (or with ``first`` its gradient w·k·σ·δ, ẋ
    unread), δ = x − x*, σ = 1/√(1 + ‖δ‖²/θ²) (1 for θ = ∞); weight w, gain k [1/s²], damping d [1/s]. Returns
    n."""
    wk, wd = w * k, w * d
    n = x.shape[0]
    r2 = 0.0
    for i in range(n):
        r2 += (x[i] - target[i]) * (x[i] - target[i])
    sigma = 1.0 / math.sqrt(1.0 + r2 / (theta * theta)) if theta < math.inf else 1.0
    for i in range(n):
        if first:
            out[i] = wk * sigma * (x[i] - target[i])
        else:
            out[i] = -wk * sigma * (x[i] - target[i]) - wd * xd[i]
    return n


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
    Defaults: length_scale 0.1, weight 1, epsilon 0.2, gain 20, damping 0, soften 0.1. Compiled: the barrier
    (``rmptree.leaves.barrier``) with no cutoff and no brake.
    """

    compiled = Compiled(
        barrier.BARRIER, formula=("length_scales",), cutoff=math.inf, brake=0.0, lookahead=0.0
    )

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

    def length_scales(self, n: int) -> np.ndarray:
        """The length scale as the barrier kernel reads it: (1,), or (n,) one per gap (checked: the kernel
        does not check bounds)."""
        ell = np.atleast_1d(np.asarray(self.length_scale, dtype=float))
        if ell.shape[0] > 1 and ell.shape[0] != n:
            raise ShapeError(f"JointLimitAvoidance: {ell.shape[0]} length scales for {n} gaps")
        return ell

    def _weights(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(w, ∂w/∂x) elementwise (compiled, ``rmptree.leaves.barrier``): w = μ/(s + δ)⁴ with s + δ = x⁺/ℓ + δ,
        ∂w/∂x = −4w/(ℓ(s + δ)); below x = 0, w continues along its tangent at 0."""
        x = np.asarray(x, dtype=float).reshape(-1)
        w, dw = np.empty(x.shape), np.empty(x.shape)
        barrier.weights(x, self.length_scales(x.shape[0]), self.soften, self.weight, math.inf, w, dw)
        return w, dw

    def _phi_scale(self):
        """¼κℓ²ε: Φ = this·w (a float or one per gap)."""
        return (0.25 * self.gain * self.epsilon) * self.length_scale * self.length_scale

    def evaluate(self, x, xd):
        # f = −∇Φ − ξ − Bẋ = −(¼κℓ²ε + ½ẋ²u)·∂w/∂x − η·w·u·ẋ, with ∇Φ = ¼κℓ²ε·∂w/∂x and ξ = ½ẋ²u·∂w/∂x.
        n = x.shape[0]
        if xd.shape != x.shape:
            raise ShapeError(f"JointLimitAvoidance: x {x.shape} and ẋ {xd.shape} differ in shape")
        m, f = np.empty(n), np.empty(n)
        barrier.evaluate(
            x,
            xd,
            self.length_scales(n),
            self.soften,
            self.weight,
            math.inf,
            self.epsilon,
            self.gain,
            self.damping,
            0.0,
            0.0,
            m,
            f,
        )
        return m, f  # the diagonal

    def evaluate_first_order(self, x):
        w, dw = self._weights(x)
        return np.asarray(self.epsilon * w), self._phi_scale() * dw

    def gradient(self, x):
        return self.evaluate_first_order(x)[1]

    def potential(self, x) -> float:
        w, _ = self._weights(x)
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
    Compiled: :func:`velocity_cap`.
    """

    compiled = Compiled(CAP)

    def __init__(self, max_velocity, onset=0.7, weight=10.0, gain=20.0, name=None):
        vmax = floats(max_velocity, "VelocityCap.max_velocity")
        if vmax.ndim > 1 or vmax.size == 0 or not np.all(np.isfinite(vmax)) or np.any(vmax <= 0):
            raise ParameterError(
                f"VelocityCap.max_velocity must be a positive number or vector, got {max_velocity!r}"
            )
        if vmax.ndim == 1:  # changed by assignment only, so that the kernel's vector follows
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
        if name == "max_velocity":  # the kernel's vector (1,) or (n,) follows
            object.__setattr__(self, "_vmax", np.atleast_1d(np.asarray(value, dtype=float)))

    def evaluate(self, x, xd):
        n = x.shape[0]
        if xd.shape != (n,) or (self.dim is not None and n != self.dim):  # the kernel does not check bounds
            raise ShapeError(f"VelocityCap: expected q̇ of shape ({self.dim or n},), got {xd.shape}")
        m, f = np.empty(n), np.empty(n)
        if not velocity_cap(xd, self._vmax, self.onset, self.weight, self.gain, m, f):  # all below the onset
            return silent(n)
        return m, f  # the diagonal

    def evaluate_first_order(self, x):
        n = np.asarray(x).shape[0]
        return np.zeros((n, n)), np.zeros(n)

    def potential(self, x) -> float:
        return 0.0

    def gradient(self, x):
        return np.zeros_like(np.asarray(x, dtype=float))


@kernel(types.boolean(In1, In1, f8, f8, f8, Out1, Out1))
def velocity_cap(xd, max_velocity, onset, mu, k, m, f):
    """The cap's metric diagonal into ``m`` and force into ``f`` at joint speeds q̇ (n,), v_max one (1,) or
    one per joint (n,), v₀ = onset·v_max (see the class docstring); returns whether some joint is past its
    onset (else m and f are left unwritten: the leaf is silent)."""
    n = xd.shape[0]
    per = max_velocity.shape[0] > 1
    past = False
    for i in range(n):
        if abs(xd[i]) > onset * max_velocity[i if per else 0]:
            past = True
    if not past:
        return False
    for i in range(n):
        vmax = max_velocity[i if per else 0]
        speed, v0 = abs(xd[i]), onset * vmax
        span = vmax - v0
        sigma = max(speed - v0, 0.0) / span
        s = min(sigma, _CAP_KNEE)
        g = mu * s * s / (1.0 - s)
        dg = mu * s * (2.0 - s) / ((1.0 - s) * (1.0 - s))  # ∂g/∂σ
        g = g + dg * (sigma - s)  # the tangent continuation past the knee
        m[i] = g + 0.5 * speed * dg / span
        f[i] = -k * g * xd[i]
    return True


class AxisTarget(Leaf):
    """Turns a frame's axis a (a ``FrameAxis`` node, unit vector in R³) towards a target axis t.

    - potential Φ = ½w·k·‖a − t‖² (= w·k·(1 − aᵀt) on unit vectors), ∇Φ = w·k·(a − t)
    - metric M = w·I (constant: ξ = 0), damping B = w·d·I; force f = −∇Φ − Bȧ

    Only the part of ∇Φ normal to a moves the robot (the map's Jᵀ annihilates a), so the pull is
    w·k·sin∠(a, t); a = −t is an unstable equilibrium. Units: a, t dimensionless; ``gain`` k [1/s²],
    ``damping`` d [1/s], ``weight`` w dimensionless. Defaults: weight 3, gain 40, damping 12.
    ``target`` (3,) is settable between steps and normalised. Compiled: :func:`axis_pull`.
    """

    dim = 3
    compiled = Compiled(AXIS_TARGET)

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
        if x.shape != (3,) or xd.shape != (3,):  # the kernel does not check bounds
            raise ShapeError(
                f"AxisTarget: expected an axis and its rate of shape (3,), got {x.shape}, {xd.shape}"
            )
        m, f = np.empty(3), np.empty(3)
        axis_pull(x, xd, self.target, self.weight, self.gain, self.damping, m, f)
        return np.diag(m), f  # w·I as a matrix: the dense pullback through the axis map

    def evaluate_first_order(self, x):
        return self._M, self.gradient(x)


@kernel(i8(In1, In1, In1, f8, f8, f8, Out1, Out1), shared=True)
def axis_pull(x, xd, target, w, k, d, m, f):
    """The axis target at a (``x``, unit vector) with rate ȧ (``xd``): the metric's diagonal w into ``m`` and
    the force f = −w·k·(a − t) − w·d·ȧ into ``f`` (t the target axis, k [1/s²], d [1/s]); returns 3."""
    for r in range(x.shape[0]):
        m[r], f[r] = w, -(w * k) * (x[r] - target[r]) - (w * d) * xd[r]
    return x.shape[0]
