"""Leaves that are not RMPflow's: a quadratic potential, and a user's own leaf from callables."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .._validate import check_psd, gain_matrix
from ..errors import MetricError, NoPotentialError, ParameterError, ShapeError
from .base import Leaf


class Quadratic(Leaf):
    """ψ = ½xᵀKx with a constant metric: ∇ψ = Kx, M = ``metric``, f = −Kx − Dẋ.

    ``stiffness`` K, ``metric`` and ``damping`` D are each a scalar (times I), a vector (a diagonal) or a
    symmetric PSD matrix. A constant metric has no curvature term, so this is a geometric dynamical system.
    """

    def __init__(self, stiffness=1.0, metric=1.0, damping=0.0, name=None):
        dim = None
        self.stiffness, dim = gain_matrix(stiffness, "Quadratic.stiffness", dim)
        self.metric_param, dim = gain_matrix(metric, "Quadratic.metric", dim)
        self.damping, dim = gain_matrix(damping, "Quadratic.damping", dim)
        self.dim = dim
        self.name = name
        self._M: dict[int, np.ndarray] = {}

    def params(self):
        def show(v):
            return v if isinstance(v, float) else f"{v.shape[0]}x{v.shape[1]} matrix"

        return dict(
            stiffness=show(self.stiffness), metric=show(self.metric_param), damping=show(self.damping)
        )

    def _metric(self, n):
        M = self._M.get(n)
        if M is None:
            M = self._M[n] = (
                self.metric_param * np.eye(n) if isinstance(self.metric_param, float) else self.metric_param
            )
        return M

    def gradient(self, x):
        x = np.asarray(x, dtype=float)
        return self.stiffness @ x if isinstance(self.stiffness, np.ndarray) else self.stiffness * x

    def potential(self, x) -> float:
        x = np.asarray(x, dtype=float)
        return 0.5 * float(x @ self.gradient(x))

    def evaluate(self, x, xd):
        D = self.damping
        damp = D @ xd if isinstance(D, np.ndarray) else D * xd
        return self._metric(x.shape[0]), -self.gradient(x) - damp

    def evaluate_first_order(self, x):
        return self._metric(x.shape[0]), self.gradient(x)

    def batch_key(self):
        def key(v):
            return v if isinstance(v, float) else v.tobytes()

        return ("Quadratic", key(self.stiffness), key(self.metric_param), key(self.damping))

    @classmethod
    def batched(cls, leaves):
        return _QuadraticBatch(leaves[0])


class _QuadraticBatch:
    def __init__(self, leaf: Quadratic):
        self.leaf = leaf

    @staticmethod
    def _apply(P, X):
        return X @ P.T if isinstance(P, np.ndarray) else P * X

    def evaluate(self, X, Xd):
        k, m = X.shape
        a = self.leaf
        return np.broadcast_to(a._metric(m), (k, m, m)), -self._apply(a.stiffness, X) - self._apply(
            a.damping, Xd
        )

    def evaluate_first_order(self, X):
        k, m = X.shape
        return np.broadcast_to(self.leaf._metric(m), (k, m, m)), self._apply(self.leaf.stiffness, X)


class Function(Leaf):
    """A user's leaf from callables, each optional:

    - ``metric(x, xd) -> (m, m)`` symmetric PSD (default: the identity)
    - ``force(x, xd) -> (m,)`` (default: −∇ψ(x))
    - ``potential(x) -> float`` and ``gradient(x) -> (m,)`` (default gradient: central finite differences of
      the potential) for the first-order solver

    At least a force, a potential or a gradient is required. With ``validate=True`` (the default) every
    metric and force is checked (shape, finite, symmetric PSD) and a bad one raises an error naming the leaf.
    """

    def __init__(
        self,
        metric: Callable | None = None,
        force: Callable | None = None,
        potential: Callable | None = None,
        gradient: Callable | None = None,
        *,
        dim: int | None = None,
        name: str | None = None,
        validate: bool = True,
    ):
        for label, fn in (
            ("metric", metric),
            ("force", force),
            ("potential", potential),
            ("gradient", gradient),
        ):
            if fn is not None and not callable(fn):
                raise ParameterError(f"leaves.Function: {label} must be callable, got {fn!r}")
        if force is None and potential is None and gradient is None:
            raise ParameterError("leaves.Function needs at least one of force, potential or gradient")
        self._metric_fn, self._force_fn = metric, force
        self._potential_fn, self._gradient_fn = potential, gradient
        self.dim = None if dim is None else int(dim)
        self.name = name
        self.validate = validate
        self.has_potential = potential is not None or gradient is not None

    def params(self):
        given = [
            k
            for k, v in (
                ("metric", self._metric_fn),
                ("force", self._force_fn),
                ("potential", self._potential_fn),
                ("gradient", self._gradient_fn),
            )
            if v
        ]
        return dict(given="+".join(given))

    def _metric_at(self, x, xd):
        m = x.shape[0]
        if self._metric_fn is None:
            return np.eye(m)
        M = np.asarray(self._metric_fn(x, xd), dtype=float)
        if self.validate:
            if M.shape != (m, m):
                raise ShapeError(f"{self!r}: metric returned shape {M.shape}, expected {(m, m)}")
            if not np.all(np.isfinite(M)):
                raise MetricError(f"{self!r}: metric is not finite at x={x}, xd={xd}")
            check_psd(M, f"{self!r} at x={x}")
        return M

    def _vector(self, v, label, m, x):
        v = np.asarray(v, dtype=float).reshape(-1)
        if self.validate:
            if v.shape != (m,):
                raise ShapeError(f"{self!r}: {label} returned shape {v.shape}, expected {(m,)}")
            if not np.all(np.isfinite(v)):
                from ..errors import NonFiniteError

                raise NonFiniteError(f"{self!r}: {label} is not finite at x={x}")
        return v

    def gradient(self, x):
        x = np.asarray(x, dtype=float)
        if self._gradient_fn is not None:
            return self._vector(self._gradient_fn(x), "gradient", x.shape[0], x)
        if self._potential_fn is None:
            raise NoPotentialError(f"{self!r} has no potential or gradient")
        h = 1e-6 * (1.0 + np.abs(x))
        eye = np.eye(x.shape[0])
        grad = [
            (float(self._potential_fn(x + h[i] * eye[i])) - float(self._potential_fn(x - h[i] * eye[i])))
            / (2 * h[i])
            for i in range(x.shape[0])
        ]
        return self._vector(grad, "gradient", x.shape[0], x)

    def potential(self, x) -> float:
        if self._potential_fn is None:
            raise NoPotentialError(f"{self!r} has no potential")
        return float(self._potential_fn(np.asarray(x, dtype=float)))

    def evaluate(self, x, xd):
        M = self._metric_at(x, xd)
        if self._force_fn is not None:
            f = self._vector(self._force_fn(x, xd), "force", x.shape[0], x)
        else:
            f = -self.gradient(x)
        return M, f

    def evaluate_first_order(self, x):
        return self._metric_at(x, np.zeros_like(x)), self.gradient(x)
