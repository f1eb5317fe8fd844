"""Following a planned path inside the tree: a map to the configuration error from a point that moves along the
path, a leaf that pulls it to zero, and a gate that lets the pose target take over near the end.

**The map** (:class:`PathError`), for a path γ(s) of length S (:class:`~rmptree.plan.path.ConfigurationPath`),
a progress s ∈ [0, S] and a look-ahead L (both rad of arc length):

    y = q − γ(σ),   σ = min(s + L, S),   J = I,   J̇q̇ = 0,   ẏ = q̇

The point γ(σ) is a parameter of the map, like the goal of ``Affine(I, −p_goal)``: it moves between
evaluations (:meth:`PathError.advance`), not within one, so ẏ = q̇ and the leaf's damping sets a speed along
the path. The progress only grows: ``advance(q)`` sets s ← max(s, s*), s* the arc length of the point of the
path nearest q among s* ∈ [s, s + W] (W = ``window``, a few look-aheads: a path that passes near itself
cannot make the progress jump). A point L ahead of the robot's own projection pulls it along the path (pure
pursuit) and back onto it when pushed off; at the end σ = S and the map is q − q_goal.

**The leaf** (:class:`PathAttractor`), on y, with r = ‖y‖ and a robust threshold θ:

    metric w·I,   potential Φ = w·k·θ²(√(1 + r²/θ²) − 1),   f = −w·k·y/√(1 + r²/θ²) − w·d·ẏ

Its own acceleration −k·y/√(1 + r²/θ²) − d·q̇ saturates at k·θ; pursuing a point L ≥ θ ahead, the arm
settles at a speed of about k·θ/d along the path (1.2 rad/s with the defaults). ``weight`` w is settable; at
0 the leaf is silent.

**The gate** (:class:`Gated`) scales another leaf's metric and force (and potential) by g ∈ [0, 1]: the
pose target's leaves are gated by the progress, g = h((B − (S − s))/B) with h(x) = 3x² − 2x³ on [0, 1] and B
the blend length, so the pose target is off while the path still has more than B to go and takes over over
its last B (:func:`blend`).
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import positive
from ..errors import ParameterError, ShapeError
from ..leaves import Leaf, silent
from ..maps import Map
from ..plan.path import ConfigurationPath

LOOKAHEAD = 0.3  # rad: how far ahead of the robot's projection the pulling point runs
WINDOW = 3.0  # look-aheads: how far ahead of the progress the projection searches


def blend(remaining: float, length: float) -> float:
    """The gate g ∈ [0, 1] of the pose target with ``remaining`` arc length to go and a blend ``length``:
    h((B − r)/B), h(x) = 3x² − 2x³ clipped to [0, 1]; 1 for a blend length of 0."""
    if length <= 0:
        return 1.0
    x = min(1.0, max(0.0, (length - remaining) / length))
    return x * x * (3.0 - 2.0 * x)


class PathError(Map):
    """y = q − γ(min(s + L, S)): the configuration error to a point L ahead of the progress s on a path
    (see the module docstring). R^dof → R^dof, J = I.

    - ``path``: the :class:`~rmptree.plan.path.ConfigurationPath` (settable: a new plan; the progress
      goes back to 0)
    - ``progress`` s (rad of arc length, settable), ``lookahead`` L (rad), ``window`` W (rad)
    - ``advance(q)`` → (s, d): moves the progress to q's projection (never back) and returns it with q's
      distance d (rad) to the path point at s: how far the robot is from its corridor
    - ``point`` γ(σ), the pulling point; ``remaining`` S − s
    """

    is_linear = True
    identity_jacobian = True

    def __init__(
        self, path: ConfigurationPath, lookahead: float = LOOKAHEAD, window: float | None = None, name=None
    ):
        self.lookahead = positive(lookahead, "PathError.lookahead", allow_zero=True)
        self.window = positive(window, "PathError.window") if window is not None else None
        self.name = name
        self.path = path

    @property
    def path(self) -> ConfigurationPath:
        return self._path

    @path.setter
    def path(self, value: ConfigurationPath) -> None:
        if not isinstance(value, ConfigurationPath):
            raise ParameterError(f"PathError.path must be a ConfigurationPath, got {type(value).__name__}")
        if getattr(self, "_path", None) is not None and value.dof != self._path.dof:
            raise ShapeError(f"PathError: the new path has {value.dof} joints, the old one {self._path.dof}")
        self._path = value
        self.input_dim = self.output_dim = value.dof
        self._zeros = np.zeros(value.dof)
        self._eye = np.eye(value.dof)
        self.progress = 0.0

    @property
    def progress(self) -> float:
        """s, rad of arc length along the path."""
        return self._progress

    @progress.setter
    def progress(self, value: float) -> None:
        self._progress = min(max(0.0, float(value)), self._path.length)
        self._point = self._path.point(min(self._progress + self.lookahead, self._path.length))
        self._offset = -self._point
        self.version += 1

    @property
    def point(self) -> np.ndarray:
        """γ(σ) (dof,): the point the leaf pulls towards."""
        return self._point.copy()

    @property
    def remaining(self) -> float:
        """S − s, rad of arc length still to go."""
        return self._path.length - self._progress

    def advance(self, q) -> tuple[float, float]:
        """(s, d): the progress after moving it to q's projection within [s, s + W] (never back), and q's
        distance (rad) to γ(s)."""
        window = self.window if self.window is not None else max(WINDOW * self.lookahead, 0.5)
        s, _ = self._path.project(q, self._progress, self._progress + window)
        if s > self._progress:
            self.progress = s
        return self._progress, float(
            np.linalg.norm(np.asarray(q, dtype=float) - self._path.point(self._progress))
        )

    def output_dim_for(self, n: int) -> int:
        self.check_input_dim(n)
        return self.output_dim

    def evaluate(self, x, xd):
        return x + self._offset, self._eye, self._zeros

    def __repr__(self) -> str:
        return (
            f"PathError({len(self._path)} vertices, length={self._path.length:.3f}, progress={self._progress:.3f}, "
            f"lookahead={self.lookahead:g})"
        )

    @classmethod
    def example(cls, rng):
        n = 3
        path = ConfigurationPath(np.cumsum(rng.normal(size=(4, n)), axis=0))
        m = cls(path, lookahead=0.3)
        m.progress = rng.uniform(0.0, path.length)
        return m, n


class PathAttractor(Leaf):
    """Pulls y = q − γ(σ) (a :class:`PathError` node) to zero: metric w·I, force −w·k·y/√(1 + ‖y‖²/θ²) −
    w·d·ẏ, potential w·k·θ²(√(1 + ‖y‖²/θ²) − 1) (module docstring).

    Units: y in rad, ``gain`` k [1/s²], ``damping`` d [1/s], ``threshold`` θ [rad]; ``weight`` w
    (dimensionless, settable: the guided tree lowers it as the pose target takes over; 0 silences the leaf).
    Defaults: weight 1, gain 30, damping 5, threshold 0.2 (a pull of at most 6 rad/s², a speed along the path
    of about 1.2 rad/s).
    """

    def __init__(self, weight=1.0, gain=30.0, damping=5.0, threshold=0.2, name=None):
        self.gain = positive(gain, "PathAttractor.gain", allow_zero=True)
        self.damping = positive(damping, "PathAttractor.damping", allow_zero=True)
        self.threshold = positive(threshold, "PathAttractor.threshold")
        self.name = name
        self.weight = weight

    @property
    def weight(self) -> float:
        return self._weight

    @weight.setter
    def weight(self, value) -> None:
        self._weight = positive(value, "PathAttractor.weight", allow_zero=True)
        self._diagonal: dict[int, np.ndarray] = {}

    def params(self):
        return dict(weight=self._weight, gain=self.gain, damping=self.damping, threshold=self.threshold)

    def __repr__(self) -> str:
        body = ", ".join(f"{k}={v:g}" for k, v in self.params().items())
        return f"PathAttractor({body})" + (f" '{self.name}'" if self.name else "")

    def _metric(self, m: int) -> np.ndarray:
        M = self._diagonal.get(m)
        if M is None:
            M = self._diagonal[m] = np.full(m, self._weight)
        return M

    def _scale(self, y: np.ndarray) -> float:
        return 1.0 / math.sqrt(1.0 + float(y @ y) / self.threshold**2)

    def evaluate(self, x, xd):
        w = self._weight
        if w == 0.0:
            return silent(x.shape[0])
        return self._metric(x.shape[0]), (-w * self.gain * self._scale(x)) * x - (w * self.damping) * xd

    def evaluate_first_order(self, x):
        if self._weight == 0.0:
            return silent(x.shape[0])
        return self._metric(x.shape[0]), self.gradient(x)

    def gradient(self, x):
        x = np.asarray(x, dtype=float)
        return (self._weight * self.gain * self._scale(x)) * x

    def potential(self, x) -> float:
        x = np.asarray(x, dtype=float)
        th2 = self.threshold**2
        return self._weight * self.gain * th2 * (math.sqrt(1.0 + float(x @ x) / th2) - 1.0)


class Gated(Leaf):
    """Another leaf with its metric, force, gradient and potential scaled by ``gate`` g ∈ [0, 1] (settable):
    (g·M, g·f); silent at g = 0. ``inner`` is the leaf; ``target`` reads and sets the inner leaf's target
    (an axis leaf's world direction), so a gated leaf stands where the inner one stood."""

    def __init__(self, inner: Leaf, gate: float = 1.0):
        if not isinstance(inner, Leaf):
            raise ParameterError(f"Gated needs a Leaf, got {type(inner).__name__}")
        self.inner = inner
        self.dim = inner.dim
        self.has_potential = inner.has_potential
        self.gate = gate

    @property
    def gate(self) -> float:
        return self._gate

    @gate.setter
    def gate(self, value) -> None:
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"Gated.gate must be a number in [0, 1], got {value!r}") from None
        if not 0.0 <= value <= 1.0:
            raise ParameterError(f"Gated.gate must lie in [0, 1], got {value!r}")
        self._gate = value

    @property
    def name(self):
        return self.inner.name

    @name.setter
    def name(self, value) -> None:
        self.inner.name = value

    @property
    def target(self):
        return self.inner.target

    @target.setter
    def target(self, value) -> None:
        self.inner.target = value

    def check_dim(self, m: int) -> None:
        self.inner.check_dim(m)

    def params(self):
        return {"gate": round(self._gate, 3)}

    def __repr__(self) -> str:
        return f"Gated({self.inner!r}, gate={self._gate:.3g})"

    def evaluate(self, x, xd):
        g = self._gate
        if g == 0.0:
            return silent(x.shape[0])
        M, f = self.inner.evaluate(x, xd)
        if g == 1.0:
            return M, f
        return g * M, g * f

    def evaluate_first_order(self, x):
        g = self._gate
        if g == 0.0:
            return silent(x.shape[0])
        B, grad = self.inner.evaluate_first_order(x)
        return g * B, g * grad

    def gradient(self, x):
        return self._gate * self.inner.gradient(x)

    def potential(self, x) -> float:
        return self._gate * self.inner.potential(x)
