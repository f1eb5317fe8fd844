"""The base of every map: a smooth φ: Rⁿ → Rᵐ with its Jacobian and curvature term J̇ẋ."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..errors import ShapeError

_REGISTRY: list[type[Map]] = []


class Map:
    """A smooth map φ: Rⁿ → Rᵐ, a child edge of the task tree.

    A map gives, at a point x ∈ Rⁿ with velocity ẋ:

    - ``value(x)``: y = φ(x), shape (m,)
    - ``jacobian(x)``: J = ∂φ/∂x, shape (m, n)
    - ``jdot_xdot(x, xd)``: the curvature term J̇ẋ = (d/dt J(x(t))) ẋ = d²/dt² φ(x + tẋ)|₀, shape (m,)
    - ``evaluate(x, xd)``: the three at once, ``(y, J, J̇ẋ)``; maps override it to share work (the tree calls
      only this, once per map per evaluation).

    Subclasses set ``input_dim`` (None when any n works) and implement ``output_dim_for(n)``. A subclass whose
    J̇ẋ is identically zero sets ``is_linear = True`` so the tree skips the curvature term; one whose Jacobian
    is the identity sets ``identity_jacobian = True`` so the tree skips the pullback products. A linear map
    whose Jacobian rows are each ±1 at one column (a selection, joint-limit gaps) sets ``signed_rows =
    (columns, signs)``: the tree then pulls a diagonal metric back as sums, JᵀdJ = diag(Σ_{rows of column j} d)
    and Jᵀf = Σ sign·f per column, instead of matrix products.

    Every map class defined inside rmptree is registered, and must provide ``example(rng)`` (a random
    instance and its input dimension): one parametrised test checks every registered map's J and J̇ẋ against
    finite differences. Users check their own maps with :func:`rmptree.check_map`.
    """

    input_dim: int | None = None
    # Bumped by every parameter setter of any map (a moving goal, a moving obstacle): batched evaluations
    # compare it to re-read their members' parameters only after a change.
    generation: ClassVar[int] = 0
    is_linear: ClassVar[bool] = False
    identity_jacobian: bool = False
    signed_rows: tuple[np.ndarray, np.ndarray] | None = None
    name: str | None = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__module__.startswith("rmptree.") and not cls.__name__.startswith("_"):
            _REGISTRY.append(cls)

    # --- shape --------------------------------------------------------------------------------------------
    def output_dim_for(self, n: int) -> int:
        """The output dimension m when the input is Rⁿ; raises ShapeError when n does not fit."""
        raise NotImplementedError

    def _check_input_dim(self, n: int) -> None:
        if self.input_dim is not None and n != self.input_dim:
            raise ShapeError(
                f"{self!r} takes inputs of dimension {self.input_dim}, but its parent has dimension {n}"
            )

    # --- maths --------------------------------------------------------------------------------------------
    def value(self, x: np.ndarray) -> np.ndarray:
        """y = φ(x), shape (m,)."""
        return self.evaluate(x, np.zeros_like(x))[0]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """J = ∂φ/∂x at x, shape (m, n)."""
        return self.evaluate(x, np.zeros_like(x))[1]

    def jdot_xdot(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """The curvature term J̇ẋ at (x, ẋ), shape (m,)."""
        return self.evaluate(x, xd)[2]

    def evaluate(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(φ(x), J(x), J̇ẋ) at once. Subclasses override at least this or the three methods above."""
        if type(self).value is Map.value or type(self).jacobian is Map.jacobian:
            raise NotImplementedError(
                f"{type(self).__name__} must implement evaluate() or value()/jacobian()"
            )
        return self.value(x), self.jacobian(x), self.jdot_xdot(x, xd)

    def __call__(self, x) -> np.ndarray:
        return self.value(np.asarray(x, dtype=float))

    def batch_key(self):
        """A hashable key: maps with equal keys (and ``batched``) are evaluated together; None opts out."""
        return None

    @classmethod
    def batched(cls, maps: list[Map]):
        """An object whose ``evaluate(X, Xd)`` evaluates ``maps`` on stacked inputs (k, n), returning
        Y (k, m), J (k, m, n), J̇ẋ (k, m). Only called on maps of equal ``batch_key``."""
        raise NotImplementedError

    @classmethod
    def example(cls, rng: np.random.Generator) -> tuple[Map, int]:
        """A random instance and its input dimension, for the Jacobian check over every registered map."""
        raise NotImplementedError(f"{cls.__name__} has no example(): the map registry test needs one")

    def _label(self) -> str:
        return self.name or type(self).__name__


def registered_maps() -> list[type[Map]]:
    """Every map class rmptree defines (the set the parametrised Jacobian test checks)."""
    return list(_REGISTRY)
