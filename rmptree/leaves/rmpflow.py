"""The leaves of RMPflow (Cheng et al. 2018, appendix), with the published parameter names and defaults.

All three are geometric dynamical systems: f = −∇Φ − Bẋ − ξ with the curvature term
ξ = Ṁẋ − ½∇ₓ(ẋᵀMẋ) of their position-dependent metric.
"""

from __future__ import annotations

import math

import numpy as np
from numba import types

from .._jit import In1, In2, Out1, Out2, f8, i8, kernel
from .._validate import positive
from ..errors import ShapeError
from ..layout import Compiled, Layout, LeafKind
from .base import Leaf

GOAL = Layout(LeafKind.GOAL, floats="w_u w_l sigma alpha eta gain tol")
COLLISION = Layout(LeafKind.COLLISION, floats="epsilon alpha eta", elementwise=True)
DAMPER = Layout(LeafKind.DAMPER, floats="w eta", elementwise=True)

# Gauss-Legendre nodes for the goal attractor's potential (an integral with no closed form).
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(48)


class GoalAttractor(Leaf):
    """Pulls x = y − y_goal to zero with a metric that grows near the goal.

    With r = ‖x‖, β = exp(−r²/2σ²), w = (w_u − w_l)β + w_l, s = tanh(αr):

    - metric M = w·I
    - potential gradient ∇Φ = gain·w·s·x/r (0 when r ≤ tol); Φ(r) = gain ∫_tol^r w(ρ) tanh(αρ) dρ
    - damping Bẋ = η·w·ẋ; ∇w = −β(w_u − w_l)x/σ²; ξ = −½(‖ẋ‖²∇w − 2ẋ(ẋᵀ∇w))
    - force f = −∇Φ − Bẋ − ξ

    Units: x in the node's units (m for a position); gain in force per unit of x. Compiled: :func:`attract`.
    """

    compiled = Compiled(GOAL, formula=("stacked",))

    def __init__(self, w_u=10.0, w_l=1.0, sigma=1.0, alpha=1.0, eta=2.0, gain=1.0, tol=0.005, name=None):
        self.w_u, self.w_l = positive(w_u, "GoalAttractor.w_u"), positive(w_l, "GoalAttractor.w_l")
        self.sigma, self.alpha = (
            positive(sigma, "GoalAttractor.sigma"),
            positive(alpha, "GoalAttractor.alpha"),
        )
        self.eta = positive(eta, "GoalAttractor.eta", allow_zero=True)
        self.gain = positive(gain, "GoalAttractor.gain", allow_zero=True)
        self.tol = positive(tol, "GoalAttractor.tol", allow_zero=True)
        self.name = name
        self._eye: dict[int, np.ndarray] = {}

    def params(self):
        return dict(
            w_u=self.w_u,
            w_l=self.w_l,
            sigma=self.sigma,
            alpha=self.alpha,
            eta=self.eta,
            gain=self.gain,
            tol=self.tol,
        )

    def evaluate(self, x, xd):
        w, F = self.stacked(x.reshape(1, -1), xd.reshape(1, -1))
        return self._identity(x.shape[0]) * w[0], F[0]

    def evaluate_first_order(self, x):
        x = np.asarray(x, dtype=float)
        w, G = self.stacked(x.reshape(1, -1), None)
        return self._identity(x.shape[0]) * w[0], G[0]

    def stacked(self, X: np.ndarray, Xd: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """The formulas on k stacked states X, Ẋ (k, m), compiled (:func:`attract`): (w (k,), F (k, m)), F the
        forces, or with ``Xd`` None the potential gradients (``evaluate`` is the case k = 1, fused batches
        the others)."""
        if Xd is not None and Xd.shape != X.shape:
            raise ShapeError(f"GoalAttractor: x {X.shape} and ẋ {Xd.shape} differ in shape")
        w, F = np.empty(X.shape[0]), np.empty(X.shape)
        first = Xd is None
        attract(
            X,
            X if first else Xd,
            first,
            self.w_u,
            self.w_l,
            self.sigma,
            self.alpha,
            self.eta,
            self.gain,
            self.tol,
            w,
            F,
        )
        return w, F

    def gradient(self, x):
        return self.evaluate_first_order(np.asarray(x, dtype=float))[1]

    def potential(self, x) -> float:
        r = float(np.linalg.norm(x))
        if r <= self.tol:
            return 0.0
        a, lo = self.alpha, self.tol
        # w_l part in closed form: ∫ tanh(aρ) dρ = log cosh(aρ)/a.
        phi = self.w_l * (_log_cosh(a * r) - _log_cosh(a * lo)) / a
        # Gaussian part by quadrature over where it is not negligible (≤ 12σ past tol).
        hi = min(r, lo + 12.0 * self.sigma)
        half = 0.5 * (hi - lo)
        rho = lo + half * (_GL_NODES + 1.0)
        gauss = np.exp(-(rho**2) / (2.0 * self.sigma**2)) * np.tanh(a * rho)
        phi += (self.w_u - self.w_l) * half * float(_GL_WEIGHTS @ gauss)
        return self.gain * phi

    def _identity(self, n: int) -> np.ndarray:  # kept per dimension: handed out, never written
        eye = self._eye.get(n)
        if eye is None:
            eye = self._eye[n] = np.eye(n)
        return eye

    def batch_key(self):
        return ("GoalAttractor", *self.params().values())

    @classmethod
    def batched(cls, leaves):
        return _GoalAttractorBatch(leaves[0])


@kernel(i8(In2, In2, types.boolean, f8, f8, f8, f8, f8, f8, f8, Out1, Out2))
def attract(X, Xd, first, w_u, w_l, sigma, alpha, eta, gain, tol, w, F):
    """The goal attractor at k states (rows of X, Ẋ): w into ``w`` (k,), the force (or with ``first`` the
    potential gradient, Ẋ unread) into ``F`` (k, m); see the class docstring. Returns k."""
    k, n = X.shape
    for i in range(k):
        r2 = 0.0
        for j in range(n):
            r2 += X[i, j] * X[i, j]
        r = math.sqrt(r2)
        beta = math.exp(-r2 / (2.0 * sigma * sigma))
        wi = (w_u - w_l) * beta + w_l
        w[i] = wi
        coef = gain * wi * math.tanh(alpha * r) / r if r > tol else 0.0  # ∇Φ = coef·x, 0 within tol
        if first:
            for j in range(n):
                F[i, j] = coef * X[i, j]
            continue
        gw = -beta * (w_u - w_l) / (sigma * sigma)  # ∇w = gw·x
        vv = vx = 0.0
        for j in range(n):
            vv += Xd[i, j] * Xd[i, j]
            vx += Xd[i, j] * X[i, j]
        # f = −coef·x − ηwẋ − ξ with ξ = −½gw(‖ẋ‖²x − 2(ẋ·x)ẋ), grouped on x and ẋ
        cx = -coef + 0.5 * gw * vv
        cxd = -eta * wi - gw * vx
        for j in range(n):
            F[i, j] = cx * X[i, j] + cxd * Xd[i, j]
    return k


class _GoalAttractorBatch:
    """k goal attractors of equal parameters on stacked states (k, m): ``GoalAttractor.stacked``."""

    def __init__(self, leaf: GoalAttractor):
        self.leaf = leaf

    def evaluate(self, X, Xd):
        w, F = self.leaf.stacked(X, Xd)
        return w[:, None, None] * np.eye(X.shape[1]), F

    def evaluate_first_order(self, X):
        w, G = self.leaf.stacked(X, None)
        return w[:, None, None] * np.eye(X.shape[1]), G


def _log_cosh(z: float) -> float:
    z = abs(z)
    return z + math.log1p(math.exp(-2.0 * z)) - math.log(2.0)


# Below this distance x⁻⁵ overflows; the metric and force are clipped there anyway.
_TINY = 1e-6


class CollisionAvoidance(Leaf):
    """Pushes a distance x (e.g. ``Distance``'s ‖y − c‖/R − 1) away from zero, only while approaching.

    Elementwise on each coordinate of the node (a diagonal metric), so one leaf serves many distances:

    - w = x⁻⁴, ∇w = −4x⁻⁵ for x > 0; w = 1e10, ∇w = 0 for x ≤ 0 (touching or inside)
    - u = ε + min(0, ẋ)ẋ, g = w·u, ∂u/∂ẋ = 2min(0, ẋ)
    - metric M = g + ½ẋ·w·∂u/∂ẋ, clipped to [−1e5, 1e5]
    - ∇Φ = α·w·∇w (Φ = ½αw²), ξ = ½ẋ²·u·∇w, Bẋ = η·g·ẋ
    - force f = −∇Φ − ξ − Bẋ, clipped to [−1e10, 1e10]

    Compiled: :func:`collision_avoidance`.
    """

    compiled = Compiled(COLLISION)

    def __init__(self, epsilon=0.2, alpha=1e-5, eta=0.0, name=None):
        self.epsilon = positive(epsilon, "CollisionAvoidance.epsilon", allow_zero=True)
        self.alpha = positive(alpha, "CollisionAvoidance.alpha", allow_zero=True)
        self.eta = positive(eta, "CollisionAvoidance.eta", allow_zero=True)
        self.name = name

    def params(self):
        return dict(epsilon=self.epsilon, alpha=self.alpha, eta=self.eta)

    def evaluate(self, x, xd):
        return self._arrays(x, xd)  # the diagonal: the tree pulls it back without the m × m matrix

    def _arrays(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The formulas elementwise on arrays of any shape (compiled, :func:`collision_avoidance`):
        (metric diagonal, force)."""
        if xd.shape != x.shape:
            raise ShapeError(f"CollisionAvoidance: x {x.shape} and ẋ {xd.shape} differ in shape")
        m, f = np.empty(x.shape), np.empty(x.shape)
        collision_avoidance(
            x.reshape(-1), xd.reshape(-1), self.epsilon, self.alpha, self.eta, m.reshape(-1), f.reshape(-1)
        )
        return m, f

    def evaluate_first_order(self, x):
        M, _ = self.evaluate(x, np.zeros_like(x))
        return M, self.gradient(x)

    def batch_key(self):
        return ("CollisionAvoidance", *self.params().values())

    @classmethod
    def batched(cls, leaves):
        return _CollisionAvoidanceBatch(leaves[0])

    def gradient(self, x):
        x = np.asarray(x, dtype=float)
        xs = np.where(x <= 0.0, 1.0, np.maximum(x, _TINY))
        return np.where(x <= 0.0, 0.0, -4.0 * self.alpha * xs**-9)

    def potential(self, x) -> float:
        x = np.asarray(x, dtype=float)
        w = np.where(x <= 0.0, 1e10, np.maximum(x, _TINY) ** -4)
        return float(0.5 * self.alpha * np.sum(w * w))


@kernel(i8(In1, In1, f8, f8, f8, Out1, Out1))
def collision_avoidance(x, xd, epsilon, alpha, eta, m, f):
    """The collision leaf elementwise (see the class docstring) into ``m`` (metric diagonal) and ``f``;
    returns n."""
    for i in range(x.shape[0]):
        if x[i] <= 0.0:
            w, grad_w = 1e10, 0.0
        else:
            xs = max(x[i], _TINY)
            w, grad_w = xs**-4, -4.0 * xs**-5
        v = xd[i]
        approach = min(0.0, v)
        u = epsilon + approach * v
        g = w * u
        m[i] = min(max(g + v * w * approach, -1e5), 1e5)
        force = -alpha * w * grad_w - 0.5 * v * v * u * grad_w - eta * g * v
        f[i] = min(max(force, -1e10), 1e10)
    return x.shape[0]


class _CollisionAvoidanceBatch:
    def __init__(self, leaf: CollisionAvoidance):
        self.leaf = leaf

    def evaluate(self, X, Xd):
        m, f = self.leaf._arrays(X, Xd)
        return m[:, :, None] * np.eye(X.shape[1]), f

    def evaluate_first_order(self, X):
        m, _ = self.leaf._arrays(X, np.zeros_like(X))
        return m[:, :, None] * np.eye(X.shape[1]), self.leaf.gradient(X)


class Damper(Leaf):
    """Damps velocity: metric M = w·I, force f = −η·w·ẋ (compiled, :func:`damper`). No potential (∇ψ = 0), so
    in the first-order solver it only adds w·I to the metric (a regulariser)."""

    has_potential = False  # ψ = 0: beside leaves with a potential it regularises; alone, nothing to descend
    compiled = Compiled(DAMPER)

    def __init__(self, w=1.0, eta=1.0, name=None):
        self.w = positive(w, "Damper.w", allow_zero=True)
        self.eta = positive(eta, "Damper.eta", allow_zero=True)
        self.name = name

    def params(self):
        return dict(w=self.w, eta=self.eta)

    def evaluate(self, x, xd):
        # The metric as its diagonal: the tree adds it on a diagonal, and a diagonal on the root certifies the
        # solve's conditioning (λ_min ≥ w) so it skips LAPACK's estimate.
        m, f = np.empty(xd.shape[0]), np.empty(xd.shape[0])
        damper(xd, self.w, self.eta, m, f)
        return m, f

    def evaluate_first_order(self, x):
        x = np.asarray(x, dtype=float)
        return self.evaluate(x, np.zeros_like(x))[0], np.zeros_like(x)

    def potential(self, x) -> float:
        return 0.0

    def gradient(self, x):
        return np.zeros_like(np.asarray(x, dtype=float))

    def batch_key(self):
        return ("Damper", self.w, self.eta)

    @classmethod
    def batched(cls, leaves):
        return _DamperBatch(leaves[0])


@kernel(i8(In1, f8, f8, Out1, Out1), shared=True)
def damper(xd, w, eta, m, f):
    """The damper elementwise: the metric's diagonal w into ``m`` and the force −η·w·ẋ into ``f``; returns n."""
    for i in range(xd.shape[0]):
        m[i], f[i] = w, -(eta * w) * xd[i]
    return xd.shape[0]


class _DamperBatch:
    """k dampers of equal parameters on stacked states (k, m): the leaf's formula on every row at once."""

    def __init__(self, leaf: Damper):
        self.leaf = leaf

    def evaluate(self, X, Xd):
        m, f = self.leaf.evaluate(X.ravel(), Xd.ravel())
        return m.reshape(X.shape)[:, :, None] * np.eye(X.shape[1]), f.reshape(X.shape)

    def evaluate_first_order(self, X):
        m = self.leaf.evaluate(X.ravel(), np.zeros(X.size))[0]
        return m.reshape(X.shape)[:, :, None] * np.eye(X.shape[1]), np.zeros_like(X)
