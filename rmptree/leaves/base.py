"""The base of every leaf: a Riemannian metric and a policy (force, or potential and gradient) on a node."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..errors import NoPotentialError, ShapeError


class Silent(tuple):
    """(metric, force), both zero: what a leaf returns when it adds nothing at this state (a velocity cap
    below its onset). It unpacks like any (M, f); the tree, seeing it, skips adding zeros. See :func:`silent`."""

    __slots__ = ()


_SILENT: dict[int, Silent] = {}


def silent(n: int) -> Silent:
    """The :class:`Silent` (diagonal metric zeros(n), force zeros(n)), kept per n; its arrays are read-only."""
    terms = _SILENT.get(n)
    if terms is None:
        zeros = np.zeros(n)
        zeros.flags.writeable = False
        terms = _SILENT[n] = Silent((zeros, zeros))
    return terms


class Leaf:
    """A leaf on a node of task space Rᵐ: a metric B(x, ẋ) (m × m, symmetric PSD) and a policy.

    - Second order (RMPflow): ``evaluate(x, xd) -> (M, f)``, the metric and the force f(x, ẋ); the node's
      desired acceleration is M⁺f. Geometric (GDS) leaves write f = −∇Φ − Bẋ − ξ with the curvature term ξ.
    - First order (seed Section 5): ``evaluate_first_order(x) -> (B, ∇ψ)``, the metric at rest and the
      gradient
      of the potential ψ. Leaves without a potential set ``has_potential = False``.

    ``dim`` is the task-space dimension the leaf needs (None: any). ``metric``, ``force``, ``potential`` and
    ``gradient`` are the same quantities one at a time, for users and tests.
    """

    dim: int | None = None
    name: str | None = None
    has_potential: ClassVar[bool] = True

    def check_dim(self, m: int) -> None:
        """Raise ShapeError when the leaf cannot sit on a node of dimension m."""
        if self.dim is not None and m != self.dim:
            raise ShapeError(f"{self!r} needs a {self.dim}-D node, but it was added to a {m}-D node")

    def evaluate(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, f): the metric (m × m, or its diagonal (m,) when it is diagonal: the tree then pulls it back
        without forming the matrix) and the force (m,) at (x, ẋ); ``silent(m)`` when both are zero."""
        raise NotImplementedError

    def evaluate_first_order(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, ∇ψ): the metric at zero velocity and the potential's gradient at x."""
        return self.evaluate(x, np.zeros_like(x))[0], self.gradient(x)

    def metric(self, x, xd=None) -> np.ndarray:
        """The metric B(x, ẋ) as an m × m matrix."""
        x = np.asarray(x, dtype=float)
        M = self.evaluate(x, np.zeros_like(x) if xd is None else np.asarray(xd, dtype=float))[0]
        return np.diag(M) if M.ndim == 1 else M

    def force(self, x, xd=None) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return self.evaluate(x, np.zeros_like(x) if xd is None else np.asarray(xd, dtype=float))[1]

    def potential(self, x) -> float:
        """ψ(x), the potential whose gradient the first-order solver descends."""
        raise NoPotentialError(f"{self!r} has no potential")

    def gradient(self, x) -> np.ndarray:
        """∇ψ(x)."""
        raise NoPotentialError(f"{self!r} has no potential gradient")

    def batch_key(self):
        """A hashable key: leaves with equal keys act identically on stacked inputs; None opts out."""
        return None

    @classmethod
    def batched(cls, leaves: list[Leaf]):
        """An object with ``evaluate(X, Xd)`` → M (k, m, m), F (k, m) and ``evaluate_first_order(X)`` for
        stacked node states (k, m). Only called on leaves of equal ``batch_key``."""
        raise NotImplementedError

    def _label(self) -> str:
        return self.name or type(self).__name__

    def _params(self) -> dict:
        return {}

    def __repr__(self) -> str:
        args = ", ".join(
            f"{k}={v:g}" if isinstance(v, float) else f"{k}={v!r}" for k, v in self._params().items()
        )
        label = f"{type(self).__name__}({args})"
        return f"{label} '{self.name}'" if self.name else label
