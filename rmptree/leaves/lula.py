"""The Isaac Sim / Lula-style leaf set, with the Franka defaults of Isaac Sim's public RMPflow YAML.

These are acceleration policies: each leaf asks for a desired acceleration a(x, ẋ) with a metric M(x, ẋ)
and returns the force f = M·a. They carry no curvature term ξ, so they are not geometric dynamical systems
(no stability guarantee by construction; the RMPflow-family leaves in ``rmptree.leaves.arm`` are). None has
a potential, so the first-order solver does not take them.

Every argument is named after its key in the YAML's ``rmp_params`` section (given in each docstring);
the formulas are rmptree's reading of the public descriptions and reimplementations, not Lula's code.

    lula.TargetAttractor  target_rmp            on x = p − p_goal (FramePosition → Affine(I, −goal))
    lula.AxisTarget       axis_target_rmp       on a FrameAxis node, or on [p − p_goal, a] (R⁶) for the boost
    lula.CSpaceTarget     cspace_target_rmp     on the root
    lula.JointLimits      joint_limit_rmp       on JointLimitGaps(robot, buffer=joint_limit_buffers)
    lula.VelocityCap      joint_velocity_cap_rmp on the root
    lula.Damping          damping_rmp           on the root
    lula.CollisionAvoidance collision_rmp       on ObstacleDistances (or any distances, m)
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import floats, positive, vector
from ..errors import ParameterError, ShapeError
from .base import Leaf, silent

_ANY = np.logical_or.reduce  # ndarray.any() and np.any go through Python wrappers

# The Franka's joint_limit_buffers (rad), for JointLimitGaps(robot, buffer=FRANKA_JOINT_LIMIT_BUFFERS).
FRANKA_JOINT_LIMIT_BUFFERS = (0.01, 0.03, 0.01, 0.01, 0.01, 0.01, 0.01)
# The Franka's default configuration (cspace_target_rmp's target), rad.
FRANKA_DEFAULT_Q = (0.0, -1.3, 0.0, -2.87, 0.0, 2.0, 0.75)


def _nonneg(value, name):
    return positive(value, name, allow_zero=True)


def _gaussian(r: float, length: float) -> float:
    z = r / length
    return math.exp(-0.5 * z * z)


class _Acceleration(Leaf):
    """An acceleration policy: no potential. Printed as ``lula.<Name>(...)`` to tell the families apart."""

    has_potential = False

    def __repr__(self) -> str:
        return f"lula.{super().__repr__()}"


class TargetAttractor(_Acceleration):
    """``target_rmp``: pulls a point to its goal; on x = p − p_goal (m), so δ = −x points at the goal.

    With r = ‖δ‖ and δ̂ = δ/r:

    - a = kp·δ/(r + ε) − kd·ẋ  (saturates at kp m/s² far away; a spring of kp/ε near the goal)
    - α = (1 − α_min)·exp(−½(r/ℓ_α)²) + α_min
    - M = b·(α·m_max·I + (1 − α)·m_min·δ̂δ̂ᵀ): directional far away, isotropic near the goal
    - boost b = β·s + (1 − β), β = exp(−½(r/ℓ_b)²); f = M·a

    Arguments (YAML key, Franka value, unit): ``kp`` accel_p_gain 30 [m/s²], ``kd`` accel_d_gain 85 [1/s],
    ``eps`` accel_norm_eps 0.075 [m], ``alpha_length`` metric_alpha_length_scale 0.05 [m],
    ``min_alpha`` min_metric_alpha 0.01, ``max_metric`` max_metric_scalar 10000, ``min_metric``
    min_metric_scalar 2500, ``boost`` proximity_metric_boost_scalar 20, ``boost_length``
    proximity_metric_boost_length_scale 0.02 [m]. (xi_estimator_gate_std_dev is not used: no ξ here.)
    """

    def __init__(
        self,
        kp=30.0,
        kd=85.0,
        eps=0.075,
        alpha_length=0.05,
        min_alpha=0.01,
        max_metric=10000.0,
        min_metric=2500.0,
        boost=20.0,
        boost_length=0.02,
        name=None,
    ):
        self.kp, self.kd = _nonneg(kp, "lula.TargetAttractor.kp"), _nonneg(kd, "lula.TargetAttractor.kd")
        self.eps = positive(eps, "lula.TargetAttractor.eps")
        self.alpha_length = positive(alpha_length, "lula.TargetAttractor.alpha_length")
        self.min_alpha = _nonneg(min_alpha, "lula.TargetAttractor.min_alpha")
        if self.min_alpha > 1.0:
            raise ParameterError(f"lula.TargetAttractor.min_alpha must be in [0, 1], got {min_alpha!r}")
        self.max_metric = _nonneg(max_metric, "lula.TargetAttractor.max_metric")
        self.min_metric = _nonneg(min_metric, "lula.TargetAttractor.min_metric")
        self.boost = _nonneg(boost, "lula.TargetAttractor.boost")
        self.boost_length = positive(boost_length, "lula.TargetAttractor.boost_length")
        self.name = name

    def params(self):
        return dict(
            kp=self.kp,
            kd=self.kd,
            eps=self.eps,
            alpha_length=self.alpha_length,
            min_alpha=self.min_alpha,
            max_metric=self.max_metric,
            min_metric=self.min_metric,
            boost=self.boost,
            boost_length=self.boost_length,
        )

    def evaluate(self, x, xd):
        delta = -x
        r = math.sqrt(float(delta @ delta))
        a = (self.kp / (r + self.eps)) * delta - self.kd * xd
        alpha = (1.0 - self.min_alpha) * _gaussian(r, self.alpha_length) + self.min_alpha
        beta = _gaussian(r, self.boost_length)
        b = beta * self.boost + (1.0 - beta)
        n = x.shape[0]
        M = (b * alpha * self.max_metric) * np.eye(n)
        if r > 1e-12:  # at the goal the direction is undefined, but its weight (1 − α) is 0 there anyway
            d = delta / r
            M += (b * (1.0 - alpha) * self.min_metric) * np.outer(d, d)
        return M, M @ a


class AxisTarget(_Acceleration):
    """``axis_target_rmp``: turns a frame's axis a towards a target axis t (unit vectors).

    On a 3-D ``FrameAxis`` node x = a; on a 6-D node x = [p − p_goal, a] (a ``Stack`` of the position
    target's node and the axis) the metric is boosted as the point nears its goal, so orientation takes
    over once the position is almost reached:

    - a_des = kp·(t − a) − kd·ȧ
    - metric on the axis m·b·I₃ with b = β·s + (1 − β), β = exp(−½(‖p − p_goal‖/ℓ_b)²) (b = 1 on a 3-D node);
      the position block of a 6-D node gets metric and force zero; f = M·a_des

    Arguments (YAML key, Franka value, unit): ``target`` the axis t (3,), settable; ``kp`` accel_p_gain 210
    [1/s²], ``kd`` accel_d_gain 60 [1/s], ``metric`` metric_scalar 10, ``boost`` proximity_metric_boost_scalar
    3000, ``boost_length`` proximity_metric_boost_length_scale 0.08 [m].
    """

    def __init__(
        self,
        target=(0.0, 0.0, 1.0),
        kp=210.0,
        kd=60.0,
        metric=10.0,
        boost=3000.0,
        boost_length=0.08,
        name=None,
    ):
        self.target = target
        self.kp, self.kd = _nonneg(kp, "lula.AxisTarget.kp"), _nonneg(kd, "lula.AxisTarget.kd")
        self.metric_scalar = _nonneg(metric, "lula.AxisTarget.metric")
        self.boost = _nonneg(boost, "lula.AxisTarget.boost")
        self.boost_length = positive(boost_length, "lula.AxisTarget.boost_length")
        self.name = name

    @property
    def target(self) -> np.ndarray:
        """The target axis t (3,), a unit vector in the world."""
        return self._target

    @target.setter
    def target(self, value) -> None:
        t = vector(value, "lula.AxisTarget.target", 3)
        norm = float(np.linalg.norm(t))
        if norm < 1e-12:
            raise ShapeError("lula.AxisTarget.target must not be the zero vector")
        self._target = t / norm

    def check_dim(self, m: int) -> None:
        if m not in (3, 6):
            raise ShapeError(f"{self!r} needs a 3-D axis node or a 6-D [p − p_goal, axis] node, got {m}-D")

    def params(self):
        return dict(
            target=[round(float(v), 4) for v in self._target],
            kp=self.kp,
            kd=self.kd,
            metric=self.metric_scalar,
            boost=self.boost,
            boost_length=self.boost_length,
        )

    def evaluate(self, x, xd):
        n = x.shape[0]
        axis, axis_d = x[n - 3 :], xd[n - 3 :]
        a = self.kp * (self._target - axis) - self.kd * axis_d
        b = 1.0
        if n == 6:
            p = x[:3]
            beta = _gaussian(math.sqrt(float(p @ p)), self.boost_length)
            b = beta * self.boost + (1.0 - beta)
        m = b * self.metric_scalar
        if n == 3:
            return m * np.eye(3), m * a
        M = np.zeros((6, 6))
        M[3, 3] = M[4, 4] = M[5, 5] = m
        return M, np.concatenate([np.zeros(3), m * a])


class CSpaceTarget(_Acceleration):
    """``cspace_target_rmp``: pulls the configuration q (the root) to a default posture q*.

    With δ = q − q*, r = ‖δ‖ and the robust threshold θ:

    - a = −kp·δ when r ≤ θ, else −kp·θ·δ/r (the pull saturates at kp·θ), minus kd·q̇
    - M = (m + i)·I, f = m·a: ``inertia`` i adds weight to a zero acceleration (it resists any change)

    Arguments (YAML key, Franka value, unit): ``target`` q* (default_q [0, −1.3, 0, −2.87, 0, 2.0, 0.75]
    rad), ``metric`` metric_scalar 50, ``kp`` position_gain 100 [1/s²], ``kd`` damping_gain 50 [1/s],
    ``robust_threshold`` robust_position_term_thresh 0.5 [rad], ``inertia`` inertia 1.
    """

    def __init__(self, target, metric=50.0, kp=100.0, kd=50.0, robust_threshold=0.5, inertia=1.0, name=None):
        self._target = vector(target, "lula.CSpaceTarget.target")
        self.dim = self._target.shape[0]
        self.metric_scalar = _nonneg(metric, "lula.CSpaceTarget.metric")
        self.kp, self.kd = _nonneg(kp, "lula.CSpaceTarget.kp"), _nonneg(kd, "lula.CSpaceTarget.kd")
        self.robust_threshold = positive(robust_threshold, "lula.CSpaceTarget.robust_threshold")
        self.inertia = _nonneg(inertia, "lula.CSpaceTarget.inertia")
        self.name = name
        self._M = (self.metric_scalar + self.inertia) * np.eye(self.dim)

    @property
    def target(self) -> np.ndarray:
        """q* (dof,), rad; settable between steps."""
        return self._target

    @target.setter
    def target(self, value) -> None:
        self._target = vector(value, "lula.CSpaceTarget.target", self.dim)

    def params(self):
        return dict(
            metric=self.metric_scalar,
            kp=self.kp,
            kd=self.kd,
            robust_threshold=self.robust_threshold,
            inertia=self.inertia,
        )

    def evaluate(self, x, xd):
        delta = x - self._target
        r = math.sqrt(float(delta @ delta))
        th = self.robust_threshold
        pull = self.kp if r <= th else self.kp * th / r
        return self._M, self.metric_scalar * (-pull * delta - self.kd * xd)


def _sigmoid_neg(z: np.ndarray) -> np.ndarray:
    """1 − sigmoid(z) = 1/(1 + eᶻ), without overflow."""
    return 1.0 / (1.0 + np.exp(np.minimum(z, 500.0)))


class JointLimits(_Acceleration):
    """``joint_limit_rmp``: pushes joints off their limits; on ``JointLimitGaps(robot, buffer=...)`` (x the gaps
    to the buffered limits, rad), elementwise with a diagonal metric. With x⁺ = max(x, 0):

    - metric m = μ/(x⁺/ℓ + ε_m) · (1 − sigmoid(ẋ/ℓ_v)): large near a limit, and only while approaching it
    - a = κ/((x⁺/ℓ_p)² + ε_p) − c·ẋ (a push that grows near the limit, and a damper); f = m·a

    Arguments (YAML key, Franka value, unit): ``metric`` metric_scalar 1000, ``length_scale``
    metric_length_scale 0.01 [rad], ``exploder_eps`` metric_exploder_eps 1e-3, ``velocity_gate_length``
    metric_velocity_gate_length_scale 0.01 [rad/s], ``damper`` accel_damper_gain 200 [1/s],
    ``potential_gain`` accel_potential_gain 1 [rad/s²], ``potential_length`` accel_potential_exploder_length_scale
    0.1 [rad], ``potential_eps`` accel_potential_exploder_eps 0.01. The buffers (joint_limit_buffers, Franka
    [.01, .03, .01, .01, .01, .01, .01] rad) belong to the map: ``FRANKA_JOINT_LIMIT_BUFFERS``.

    The gate is nearly a switch and the metric reaches 10⁶ at a limit: integrate with sub-steps of ≤ 1/960 s
    (at 240 Hz the leaf can chatter, and strong task metrics then push a joint past its limit).
    """

    def __init__(
        self,
        metric=1000.0,
        length_scale=0.01,
        exploder_eps=1e-3,
        velocity_gate_length=0.01,
        damper=200.0,
        potential_gain=1.0,
        potential_length=0.1,
        potential_eps=1e-2,
        name=None,
    ):
        self.metric_scalar = _nonneg(metric, "lula.JointLimits.metric")
        self.length_scale = positive(length_scale, "lula.JointLimits.length_scale")
        self.exploder_eps = positive(exploder_eps, "lula.JointLimits.exploder_eps")
        self.velocity_gate_length = positive(velocity_gate_length, "lula.JointLimits.velocity_gate_length")
        self.damper = _nonneg(damper, "lula.JointLimits.damper")
        self.potential_gain = _nonneg(potential_gain, "lula.JointLimits.potential_gain")
        self.potential_length = positive(potential_length, "lula.JointLimits.potential_length")
        self.potential_eps = positive(potential_eps, "lula.JointLimits.potential_eps")
        self.name = name

    def params(self):
        return dict(
            metric=self.metric_scalar,
            length_scale=self.length_scale,
            exploder_eps=self.exploder_eps,
            velocity_gate_length=self.velocity_gate_length,
            damper=self.damper,
            potential_gain=self.potential_gain,
            potential_length=self.potential_length,
            potential_eps=self.potential_eps,
        )

    def evaluate(self, x, xd):
        xp = np.maximum(x, 0.0)
        gate = _sigmoid_neg(xd / self.velocity_gate_length)
        m = self.metric_scalar / (xp / self.length_scale + self.exploder_eps) * gate
        s = xp / self.potential_length
        a = self.potential_gain / (s * s + self.potential_eps) - self.damper * xd
        return np.diag(m), m * a


class VelocityCap(_Acceleration):
    """``joint_velocity_cap_rmp``: brakes joints whose speed enters the damping region below the cap (root).

    Per joint, with Δ = |q̇ᵢ| − (v_max − r) and, where Δ > 0, ρ = min(Δ, 0.999·r)/r:

    - a = −k·Δ·sign(q̇ᵢ)
    - m = w·ρ²/(1 − ρ²): zero at the region's start (continuous), w at ρ = 1/√2, unbounded towards the cap
    - below the region the leaf is silent (m = 0, f = 0); f = m·a

    Arguments (YAML key, Franka value, unit): ``max_velocity`` max_velocity 4.0 [rad/s], ``region``
    velocity_damping_region 1.5 [rad/s] (each a scalar or per joint), ``gain`` damping_gain 1000 [1/s], ``weight``
    metric_weight 100. (Lula's metric is read as w/(1 − ρ²), which jumps from 0 to w at the region's start;
    this one subtracts w so the resolved acceleration stays continuous.)
    """

    def __init__(self, max_velocity=4.0, region=1.5, gain=1000.0, weight=100.0, name=None):
        vmax = floats(max_velocity, "lula.VelocityCap.max_velocity")
        if vmax.ndim > 1 or vmax.size == 0 or not np.all(np.isfinite(vmax)) or np.any(vmax <= 0):
            raise ParameterError(
                f"lula.VelocityCap.max_velocity must be a positive number or vector, got {max_velocity!r}"
            )
        self.max_velocity = vmax if vmax.ndim == 1 else float(vmax)
        self.dim = vmax.shape[0] if vmax.ndim == 1 else None
        reg = floats(region, "lula.VelocityCap.region")
        if reg.ndim > 1 or reg.size == 0 or not np.all(np.isfinite(reg)) or np.any(reg <= 0):
            raise ParameterError(
                f"lula.VelocityCap.region must be a positive number or vector, got {region!r}"
            )
        if reg.ndim == 1 and self.dim is not None and reg.shape[0] != self.dim:
            raise ParameterError("lula.VelocityCap.region: one value, or one per joint like max_velocity")
        if np.any(reg > vmax):
            raise ParameterError(f"lula.VelocityCap.region ({region!r}) must not exceed max_velocity")
        self.region = reg if reg.ndim == 1 else float(reg)
        self.dim = self.dim if self.dim is not None else (reg.shape[0] if reg.ndim == 1 else None)
        self.gain = _nonneg(gain, "lula.VelocityCap.gain")
        self.weight = _nonneg(weight, "lula.VelocityCap.weight")
        self.name = name

    def params(self):
        def show(v):
            return v if isinstance(v, float) else [round(float(e), 4) for e in v]

        return dict(
            max_velocity=show(self.max_velocity), region=show(self.region), gain=self.gain, weight=self.weight
        )

    def evaluate(self, x, xd):
        speed = np.abs(xd)
        excess = speed - (self.max_velocity - self.region)
        if not _ANY(excess > 0.0):
            return silent(x.shape[0])
        excess = np.maximum(excess, 0.0)
        rho = np.minimum(excess, 0.999 * self.region) / self.region
        m = self.weight * rho * rho / (1.0 - rho * rho)
        a = -self.gain * excess * np.sign(xd)
        return np.diag(m), m * a


class Damping(_Acceleration):
    """``damping_rmp``: damps joint velocities (root): a = −kd·q̇, M = (m + i)·I, f = m·a, where ``inertia``
    i weights a zero acceleration (it smooths changes of motion).

    Arguments (YAML key, Franka value, unit): ``kd`` accel_d_gain 30 [1/s], ``metric`` metric_scalar 50,
    ``inertia`` inertia 100.
    """

    def __init__(self, kd=30.0, metric=50.0, inertia=100.0, name=None):
        self.kd = _nonneg(kd, "lula.Damping.kd")
        self.metric_scalar = _nonneg(metric, "lula.Damping.metric")
        self.inertia = _nonneg(inertia, "lula.Damping.inertia")
        self.name = name
        self._M: dict[int, np.ndarray] = {}

    def params(self):
        return dict(kd=self.kd, metric=self.metric_scalar, inertia=self.inertia)

    def evaluate(self, x, xd):
        n = x.shape[0]
        M = self._M.get(n)
        if M is None:
            M = self._M[n] = (self.metric_scalar + self.inertia) * np.eye(n)
        return M, (-self.metric_scalar * self.kd) * xd


class CollisionAvoidance(_Acceleration):
    """``collision_rmp``: pushes distances x (m, e.g. ``ObstacleDistances``) away from zero; elementwise with a
    diagonal metric, so one leaf serves every active pair. With x⁺ = max(x, 0):

    - a = κ_r·exp(−½(x⁺/σ_r)²) + κ_d·exp(−½(x⁺/σ_d)²)·max(0, −ẋ): a short-range push, and a damper that
      only brakes an approach
    - metric m = μ·(1 − x⁺/r)²₊ / (x⁺/σ_m + ε_m) · (1 − sigmoid(ẋ/ℓ_v)): it grows as 1/x near the obstacle,
      vanishes at the modulation radius r (beyond it the pair is silent) and while moving away; f = m·a

    Arguments (YAML key, Franka value, unit): ``repulsion_gain`` repulsion_gain 800 [m/s²],
    ``repulsion_length`` repulsion_std_dev 0.01 [m], ``damping_gain`` damping_gain 50 [1/s],
    ``damping_length`` damping_std_dev 0.04 [m], ``velocity_gate_length``
    damping_velocity_gate_length_scale 0.01 [m/s], ``modulation_radius`` metric_modulation_radius 0.5 [m],
    ``metric`` metric_scalar 10000, ``exploder_length`` metric_exploder_std_dev 0.02 [m], ``exploder_eps``
    metric_exploder_eps 0.001. ``presets.reach`` sets the modulation radius to its obstacle influence, so no
    pair is cut off while its metric is non-zero.
    The YAML's damping_robustness_eps has no counterpart in this form.
    """

    def __init__(
        self,
        repulsion_gain=800.0,
        repulsion_length=0.01,
        damping_gain=50.0,
        damping_length=0.04,
        velocity_gate_length=0.01,
        modulation_radius=0.5,
        metric=10000.0,
        exploder_length=0.02,
        exploder_eps=0.001,
        name=None,
    ):
        self.repulsion_gain = _nonneg(repulsion_gain, "lula.CollisionAvoidance.repulsion_gain")
        self.repulsion_length = positive(repulsion_length, "lula.CollisionAvoidance.repulsion_length")
        self.damping_gain = _nonneg(damping_gain, "lula.CollisionAvoidance.damping_gain")
        self.damping_length = positive(damping_length, "lula.CollisionAvoidance.damping_length")
        self.velocity_gate_length = positive(
            velocity_gate_length, "lula.CollisionAvoidance.velocity_gate_length"
        )
        self.modulation_radius = positive(modulation_radius, "lula.CollisionAvoidance.modulation_radius")
        self.metric_scalar = _nonneg(metric, "lula.CollisionAvoidance.metric")
        self.exploder_length = positive(exploder_length, "lula.CollisionAvoidance.exploder_length")
        self.exploder_eps = positive(exploder_eps, "lula.CollisionAvoidance.exploder_eps")
        self.name = name

    def params(self):
        return dict(
            repulsion_gain=self.repulsion_gain,
            repulsion_length=self.repulsion_length,
            damping_gain=self.damping_gain,
            damping_length=self.damping_length,
            velocity_gate_length=self.velocity_gate_length,
            modulation_radius=self.modulation_radius,
            metric=self.metric_scalar,
            exploder_length=self.exploder_length,
            exploder_eps=self.exploder_eps,
        )

    def evaluate(self, x, xd):
        xp = np.maximum(x, 0.0)
        zr, zd = xp / self.repulsion_length, xp / self.damping_length
        closing = np.maximum(-xd, 0.0)
        a = (
            self.repulsion_gain * np.exp(-0.5 * zr * zr)
            + self.damping_gain * np.exp(-0.5 * zd * zd) * closing
        )
        fade = np.maximum(1.0 - xp / self.modulation_radius, 0.0)
        m = (
            self.metric_scalar
            * fade
            * fade
            / (xp / self.exploder_length + self.exploder_eps)
            * _sigmoid_neg(xd / self.velocity_gate_length)
        )
        return m, m * a  # the diagonal
