"""The base of every leaf: a Riemannian metric and a policy (force, or potential and gradient) on a node."""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np

from ..errors import NoPotentialError, ShapeError
from ..layout import Compiled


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


class Leaf(abc.ABC):
    """A leaf on a node of task space Rᵐ: a metric B(x, ẋ) (m × m, symmetric PSD) and a policy.

    What a leaf must write (one method):

    - ``evaluate(x, xd) -> (M, f)``, the second-order (RMPflow) terms at (x, ẋ): the metric M, an m × m
      matrix or, when it is diagonal, its diagonal (m,) (the tree then pulls it back without forming the
      matrix), and the force f (m,); the node's desired acceleration is M⁺f. Geometric (GDS) leaves write
      f = −∇Φ − Bẋ − ξ with the curvature term ξ. A leaf that adds nothing at this state returns
      ``silent(m)``.

    For the first-order solver (seed Section 5), a leaf with a potential ψ also writes ``potential(x)`` and
    ``gradient(x)`` (∇ψ); ``evaluate_first_order(x) -> (B, ∇ψ)`` (the metric at rest and the gradient) is
    built from them, and a leaf may override it to share work. A leaf without a potential sets
    ``has_potential = False``.

    Optional: ``dim`` (the task-space dimension the leaf needs; None: any), ``params()`` (its parameters by
    name, for ``repr``), ``batch_key()`` and ``batched(leaves)`` (isomorphic siblings evaluated as one batch,
    ``rmptree.fusion``). ``metric(x, xd)`` and ``force(x, xd)`` give the terms one at a time.

    ``compiled``: a :class:`~rmptree.layout.Compiled` naming the compiled kernel that is the leaf's formula
    and where its parameters come from (read at every call, so a gain set between calls takes effect); a tree
    of such leaves and maps runs as one compiled plan. A subclass inherits it, and keeps it as long as it
    overrides none of ``FORMULA`` (then it takes the Python passes, and ``Tree.compiled_plan()`` says so).
    """

    dim: int | None = None
    name: str | None = None
    has_potential: ClassVar[bool] = True
    compiled: ClassVar[Compiled | None] = None
    # The methods a leaf's formula lives in: a subclass overriding one is not its base's compiled term.
    FORMULA: ClassVar[tuple[str, ...]] = ("evaluate",)

    @abc.abstractmethod
    def evaluate(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, f): the metric (m × m, or its diagonal (m,)) and the force (m,) at (x, ẋ); ``silent(m)``
        when both are zero."""

    def evaluate_first_order(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, ∇ψ): the metric at zero velocity and the potential's gradient at x."""
        return self.evaluate(x, np.zeros_like(x))[0], self.gradient(x)

    def potential(self, x) -> float:
        """ψ(x), the potential whose gradient the first-order solver descends."""
        raise NoPotentialError(f"{self!r} has no potential")

    def gradient(self, x) -> np.ndarray:
        """∇ψ(x)."""
        raise NoPotentialError(f"{self!r} has no potential gradient")

    def check_dim(self, m: int) -> None:
        """Raise ShapeError when the leaf cannot sit on a node of dimension m."""
        if self.dim is not None and m != self.dim:
            raise ShapeError(f"{self!r} needs a {self.dim}-D node, but it was added to a {m}-D node")

    def metric(self, x, xd=None) -> np.ndarray:
        """The metric B(x, ẋ) as an m × m matrix."""
        x = np.asarray(x, dtype=float)
        M = self.evaluate(x, np.zeros_like(x) if xd is None else np.asarray(xd, dtype=float))[0]
        return np.diag(M) if M.ndim == 1 else M

    def force(self, x, xd=None) -> np.ndarray:
        """The force f(x, ẋ) (m,)."""
        x = np.asarray(x, dtype=float)
        return self.evaluate(x, np.zeros_like(x) if xd is None else np.asarray(xd, dtype=float))[1]

    def batch_key(self):
        """A hashable key: leaves with equal keys act identically on stacked inputs; None opts out."""
        return None

    @classmethod
    def batched(cls, leaves: list[Leaf]):
        """An object with ``evaluate(X, Xd)`` → M (k, m, m), F (k, m) and ``evaluate_first_order(X)`` for
        stacked node states (k, m). Only called on leaves of equal ``batch_key``."""
        raise NotImplementedError(f"{cls.__name__} gives a batch_key but no batched()")

    def label(self) -> str:
        """The name the tree shows for this leaf: ``name``, else the class name."""
        return self.name or type(self).__name__

    def params(self) -> dict:
        """The leaf's parameters by name (``repr`` prints them)."""
        return {}

    def __repr__(self) -> str:
        args = ", ".join(
            f"{k}={v:g}" if isinstance(v, float) else f"{k}={v!r}" for k, v in self.params().items()
        )
        label = f"{type(self).__name__}({args})"
        return f"{label} '{self.name}'" if self.name else label
