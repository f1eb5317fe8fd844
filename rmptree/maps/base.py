"""The base of every map: a smooth φ: Rⁿ → Rᵐ with its Jacobian and curvature term J̇ẋ."""

from __future__ import annotations

import abc
import inspect
import operator
from typing import ClassVar

import numpy as np

from ..errors import ShapeError
from ..layout import Compiled

_REGISTRY: list[type[Map]] = []
VERSION = operator.attrgetter("version")  # a map's count of parameter changes, read by fused batches


class Map(abc.ABC):
    """A smooth map φ: Rⁿ → Rᵐ, a child edge of the task tree.

    What a map must write (two methods):

    - ``output_dim_for(n)``: the output dimension m for an input of dimension n (None when it varies per
      evaluation, as with active pairs); raise ShapeError when n does not fit
    - ``evaluate(x, xd)``: ``(y, J, J̇ẋ)`` at a point x (n,) with velocity ẋ (n,): y = φ(x) (m,),
      J = ∂φ/∂x (m, n) and the curvature term J̇ẋ = d²/dt² φ(x + tẋ)|₀ (m,). The tree calls it once per
      evaluation.

    Optional fast paths, all declared here with defaults that are always correct (a map overrides only what
    is true of it):

    - ``is_linear = True``: J̇ẋ ≡ 0, so the pullback skips the term f − M J̇ẋ
    - ``identity_jacobian = True``: J = I (Identity, Affine(I, b)): metrics and forces go up unchanged
    - ``signed_rows = (columns, signs)`` on a linear map whose Jacobian rows are each ±1 at one column (a
      selection, joint-limit gaps): a diagonal metric goes up as sums per column, still diagonal
    - ``evaluate_with_rate(x, xd)`` → ``(y, J, J̇ẋ, ẏ)``: a map that gives its velocity itself (from the same
      products as J̇ẋ, or including a moving world's ∂y/∂t, as ``ObstacleDistances`` does); the default is
      ẏ = J ẋ
    - ``reads_kinematics = True`` with ``robot`` and ``evaluate_from(state, x, xd)``: a map of a robot's
      configuration that reads the robot's :class:`~rmptree.robot.KinematicState`, computed once per
      evaluation for every such map of that robot (see :class:`~rmptree.maps.kinematics.RobotMap`)
    - ``batch_key()`` and ``batched(maps)``: isomorphic siblings evaluated as one batch (``rmptree.fusion``)
    - ``compiled``: a :class:`~rmptree.layout.Compiled` naming the compiled kernel that is the map's formula
      and where its parameters come from; a tree of such maps and leaves runs as one compiled plan. The plan
      reads the parameters once, and again after ``version`` moved. A subclass inherits it, and keeps it as
      long as it overrides none of ``FORMULA`` (then it takes the Python passes, and ``Tree.compiled_plan()``
      says so)

    ``value(x)``, ``jacobian(x)`` and ``jdot_xdot(x, xd)`` give the three parts one at a time, for users and
    tests. Every map class defined inside rmptree is registered and provides ``example(rng)`` (a random
    instance and its input dimension): one parametrised test checks every registered map's J and J̇ẋ against
    finite differences. Users check their own maps with :func:`rmptree.check_map`.
    """

    input_dim: int | None = None
    is_linear: ClassVar[bool] = False
    identity_jacobian: bool = False
    signed_rows: tuple[np.ndarray, np.ndarray] | None = None
    reads_kinematics: ClassVar[bool] = False
    compiled: ClassVar[Compiled | None] = None
    # The methods a map's formula lives in: a subclass overriding one is not its base's compiled term.
    FORMULA: ClassVar[tuple[str, ...]] = ("evaluate", "evaluate_with_rate", "evaluate_from")
    name: str | None = None
    # Parameter changes so far (setters count them): a fused batch re-reads its members' parameters only
    # when the sum of their versions moved.
    version: int = 0

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__module__.startswith("rmptree.") and not cls.__name__.startswith("_"):
            _REGISTRY.append(cls)

    # --- what a map writes ------------------------------------------------------------------------------
    @abc.abstractmethod
    def output_dim_for(self, n: int) -> int | None:
        """The output dimension m when the input is Rⁿ (None: it varies); raises ShapeError when n does not
        fit."""

    @abc.abstractmethod
    def evaluate(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(φ(x), J(x), J̇ẋ) at once."""

    # --- optional fast paths ----------------------------------------------------------------------------
    def evaluate_with_rate(self, x: np.ndarray, xd: np.ndarray):
        """(φ(x), J, J̇ẋ, ẏ): ``evaluate`` and the velocity ẏ = J ẋ (ẋ itself when J = I)."""
        y, J, a = self.evaluate(x, xd)
        return y, J, a, (xd if self.identity_jacobian else J @ xd)

    def batch_key(self):
        """A hashable key: maps with equal keys (and ``batched``) are evaluated together; None opts out."""
        return None

    @classmethod
    def batched(cls, maps: list[Map]):
        """An object whose ``evaluate(X, Xd)`` evaluates ``maps`` on stacked inputs (k, n), returning
        Y (k, m), J (k, m, n), J̇ẋ (k, m). Only called on maps of equal ``batch_key``."""
        raise NotImplementedError(f"{cls.__name__} gives a batch_key but no batched()")

    # --- one part at a time -----------------------------------------------------------------------------
    def value(self, x: np.ndarray) -> np.ndarray:
        """y = φ(x), shape (m,)."""
        return self.evaluate(x, np.zeros_like(x))[0]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """J = ∂φ/∂x at x, shape (m, n)."""
        return self.evaluate(x, np.zeros_like(x))[1]

    def jdot_xdot(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """The curvature term J̇ẋ at (x, ẋ), shape (m,)."""
        return self.evaluate(x, xd)[2]

    def __call__(self, x) -> np.ndarray:
        return self.value(np.asarray(x, dtype=float))

    # --- helpers for subclasses -------------------------------------------------------------------------
    def check_input_dim(self, n: int) -> None:
        """Raise ShapeError when ``input_dim`` is fixed and differs from n."""
        if self.input_dim is not None and n != self.input_dim:
            raise ShapeError(
                f"{self!r} takes inputs of dimension {self.input_dim}, but its parent has dimension {n}"
            )

    @classmethod
    def example(cls, rng: np.random.Generator) -> tuple[Map, int]:
        """A random instance and its input dimension, for the Jacobian check over every registered map."""
        raise NotImplementedError(f"{cls.__name__} has no example(): the map registry test needs one")

    def label(self) -> str:
        """The name the tree gives its node by default: ``name``, else the class name."""
        return self.name or type(self).__name__


def registered_maps() -> list[type[Map]]:
    """Every map class rmptree defines (the set the parametrised Jacobian test checks)."""
    return [cls for cls in _REGISTRY if not inspect.isabstract(cls)]
