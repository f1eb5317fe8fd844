"""Named results of one evaluation of a tree: the first- and second-order solves and each leaf's share."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(slots=True)  # not frozen: a frozen dataclass's __init__ costs 2 µs more per leaf (recordings)
class LeafTerm:
    """One leaf's part of an evaluation.

    ``x``, ``xd``: the leaf's node state; ``metric``, ``force`` (or ``gradient`` for the first-order solver):
    what the leaf returned in its own space; ``root_metric`` = JᵀMJ and ``root_force`` = Jᵀ(f − MJ̇ẋ) (or
    ``root_gradient`` = Jᵀ∇ψ): the same pulled back to the root alone, where J is the Jacobian of the whole
    chain from the root to the leaf's node. The root terms of all leaves sum to the tree's result.
    """

    path: str
    leaf: object
    x: np.ndarray
    xd: np.ndarray
    metric: np.ndarray
    force: np.ndarray
    root_metric: np.ndarray | None
    root_force: np.ndarray | None

    @property
    def weight(self) -> float:
        """Largest eigenvalue of the leaf's metric: how strongly it speaks, in its own space."""
        return float(np.linalg.eigvalsh(self.metric)[-1]) if self.metric.size else 0.0

    @property
    def root_weight(self) -> float:
        """Largest eigenvalue of the leaf's pulled-back metric: how strongly it speaks at the root."""
        if self.root_metric is None:
            raise ValueError("this LeafTerm was made with root=False: no pulled-back metric")
        return float(np.linalg.eigvalsh(self.root_metric)[-1]) if self.root_metric.size else 0.0


@dataclass(slots=True)  # not frozen: a frozen dataclass costs 1 µs more per solve
class Resolved:
    """The second-order (RMPflow) solve at (q, q̇).

    ``metric`` M = Σ JᵢᵀMᵢJᵢ, ``force`` f = Σ Jᵢᵀ(fᵢ − MᵢJ̇ᵢq̇), ``qdd`` = M⁺f (``singular`` says whether M
    needed the pseudoinverse or damped fallback; ``method`` which one ran; ``clamped`` whether the tree's
    ``max_acceleration`` scaled q̈ down). ``evaluation``: the :class:`~rmptree.evaluation.Evaluation` it
    came from (every node's state, every leaf's output).

    A limit-aware resolve (``Tree.resolve(..., limits=...)``, :mod:`rmptree.feasible`) makes ``qdd`` the
    feasible acceleration closest to M⁺f in M: ``unconstrained_qdd`` is M⁺f, ``active`` the bounds ``qdd``
    sits on (:class:`~rmptree.feasible.ActiveBound`; empty when M⁺f was feasible, and then qdd is M⁺f
    itself), ``bounds`` the step's box when the projection ran (None when M⁺f was inside it). Without limits,
    ``unconstrained_qdd`` is ``qdd``. In an executed
    rollout, ``executed_qdd`` is the command stage's acceleration at this state.
    """

    q: np.ndarray
    qd: np.ndarray
    metric: np.ndarray
    force: np.ndarray
    qdd: np.ndarray
    singular: bool
    method: str
    evaluation: object = field(repr=False, compare=False, default=None)
    clamped: bool = False
    unconstrained_qdd: np.ndarray | None = field(repr=False, default=None)
    active: tuple = ()
    bounds: object = field(repr=False, compare=False, default=None)
    executed_qdd: np.ndarray | None = field(repr=False, default=None)

    def leaf_terms(self, root: bool = True) -> list[LeafTerm]:
        """Each leaf's metric and force in its own space and, with ``root``, pulled back to the root alone
        (a pass per leaf; ``root=False`` skips it and leaves ``root_metric``/``root_force`` None)."""
        return self.evaluation.leaf_terms(root) if self.evaluation is not None else []

    def states(self, paths=None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every node's (x, ẋ) by path (or only those of ``paths``): the pushforward of this evaluation."""
        return self.evaluation.states(paths) if self.evaluation is not None else {}


@dataclass(slots=True)
class NaturalGradient:
    """The first-order solve at q (seed Section 5 and Eq. 11).

    ``metric`` A = Σ JᵢᵀBᵢJᵢ (+ C), ``gradient`` g = Σ Jᵢᵀ∇ψᵢ and ``direction`` = −A⁺g, the steepest-descent
    direction under A. ``singular`` is True when A needed the pseudoinverse or damped fallback.
    ``evaluation``: the :class:`~rmptree.evaluation.Evaluation` it came from.
    """

    q: np.ndarray
    metric: np.ndarray
    gradient: np.ndarray
    direction: np.ndarray
    singular: bool
    method: str
    evaluation: object = field(repr=False, compare=False, default=None)

    @property
    def potential(self) -> float:
        """ψ(q) = Σ ψᵢ(xᵢ) over the leaves (computed on demand)."""
        return self.evaluation.potential() if self.evaluation is not None else 0.0

    def leaf_terms(self, root: bool = True) -> list[LeafTerm]:
        """Each leaf's metric and gradient (in the ``force`` field), own space and (``root``) pulled back."""
        return self.evaluation.leaf_terms(root) if self.evaluation is not None else []

    def states(self, paths=None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every node's (x, ẋ = 0) by path (or only those of ``paths``)."""
        return self.evaluation.states(paths) if self.evaluation is not None else {}


@dataclass(slots=True)
class ResolvedMany:
    """``Tree.resolve_many``'s answer at B states: each array has the states on its first axis.

    ``q``, ``qd`` (B, n) the states; ``metric`` (B, n, n) and ``force`` (B, n) the root's M and f;
    ``unconstrained_qdd`` (B, n) M⁺f; ``qdd`` (B, n) the resolved acceleration (the feasible one with limits);
    ``sides`` (B, n) each joint's bound in the projection: +1 on its upper bound, −1 on its lower, 0 free;
    ``python`` (B,) bool: the states resolved by ``Tree.resolve`` one by one (a tree or a world the compiled
    kernel does not take, a metric whose conditioning it cannot certify, an empty limit box)."""

    q: np.ndarray
    qd: np.ndarray
    metric: np.ndarray
    force: np.ndarray
    unconstrained_qdd: np.ndarray
    qdd: np.ndarray
    sides: np.ndarray
    python: np.ndarray

    def __len__(self) -> int:
        return self.q.shape[0]
