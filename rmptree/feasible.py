"""The feasible joint acceleration closest to the tree's, in the tree's own metric.

The RMP acceleration q̈* = M⁺f may ask more of a joint than it can give. Over one control step of h seconds
(semi-implicit Euler: q̇' = q̇ + h q̈, q' = q + h q̇'), joint i must keep

- its acceleration:  |q̈ᵢ| ≤ aᵢ
- its velocity:      |q̇ᵢ + h q̈ᵢ| ≤ vᵢ
- its position, viably: after the step it can still stop before its limit, braking at aᵢ after a reaction
  time τᵢ (the time a jerk-limited command needs to turn its acceleration around, 2aᵢ/jᵢ; 0 without a jerk
  limit), plus h/2: stepped as above, braking from q̇' covers q̇'²/(2a) − q̇'h/2, while the command stage's
  exact cubic (and the arm) covers q̇'²/(2a); the h/2 makes up the difference, without which a joint braking
  at full acceleration ends ~q̇'h/2 past its limit (1e-5 rad on the Panda at 1 kHz). With x the distance to the
  upper limit, stopping needs q̇'(τ + h/2) + q̇'²/(2a) ≤ x − h q̇', so

      q̇' ≤ −a(3h/2 + τ) + √(a²(3h/2 + τ)² + 2a x)

  (and the mirror image at the lower limit). From a viable state the braking acceleration −a always meets
  all three, so the set never empties while the state is inside its limits.

These bounds lᵢ ≤ q̈ᵢ ≤ uᵢ (:class:`StepBox`) are a box. The limit-aware resolve replaces q̈* by

    q̈ = argmin ½(q̈ − q̈*)ᵀ M (q̈ − q̈*)  subject to  l ≤ q̈ ≤ u

(:func:`project`): the directions the metric weighs most are bent least, so the tree's priorities hold. It is
solved exactly by a compiled primal active-set method (:mod:`rmptree.boxqp`, 1-3 iterations for 7 joints), with
DAQP, a dual active-set solver made for small dense QPs, as its fallback and its tests' reference; when q̈*
is inside the box it is returned as it is, without a solve. A state outside the viable set (outside its
limits, or too fast to stop) makes some joint's box empty: that joint brakes (its box shrinks to the
braking acceleration), the rest is solved as above, and the result says which bounds conflicted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import types

from ._jit import In1, In2, Out2, f8, kernel
from .boxqp import box_qp
from .errors import LimitError
from .limits import Limits

# The limits a bound comes from (Bounds.candidates' first axis).
KINDS = ("acceleration", "velocity", "position")


class Bounds(NamedTuple):
    """The acceleration box of one step: ``lower``, ``upper`` (n,) [rad/s²]; ``conflict`` (n,) bool, the joints
    whose box was empty (their bounds now both hold the braking acceleration); ``box`` (the
    :class:`StepBox`, q, q̇) it came from, for :meth:`kinds`."""

    lower: np.ndarray
    upper: np.ndarray
    conflict: np.ndarray
    box: tuple

    def kinds(self) -> list[list[int]]:
        """(2, n) indices into ``KINDS``: which limit gives each joint's upper (row 0) and lower (row 1) bound."""
        box, q, qd = self.box
        return np.argmin(np.stack(box.parts(q, qd)), axis=0).tolist()


class ActiveBound(NamedTuple):
    """A bound the projected acceleration sits on: the joint (name and index), the limit it comes from
    ("acceleration", "velocity" or "position") and the side ("lower" or "upper"); ``conflict`` when the
    joint's box was empty and it brakes."""

    joint: str
    index: int
    kind: str
    side: str
    conflict: bool = False


class ActiveBounds(Sequence):
    """The bounds a projected acceleration sits on, as a sequence of :class:`ActiveBound` (joint order), made
    when first read: a control loop that does not look at them does not pay for them. From the solver's working
    set (``sides``: +1 at an upper bound, −1 at a lower one, 0 free); a conflicted joint always."""

    __slots__ = ("_sides", "_bounds", "_names", "_made")

    def __init__(self, sides: np.ndarray, bounds: Bounds, names):
        self._sides, self._bounds, self._names, self._made = sides, bounds, names, None

    def _items(self) -> tuple[ActiveBound, ...]:
        if self._made is None:
            sides, bounds = self._sides.tolist(), self._bounds
            conflict = bounds.conflict.tolist()
            sides = [-1.0 if c and not s else s for s, c in zip(sides, conflict)]
            kinds = bounds.kinds() if any(sides) else None
            names = self._names or tuple(f"q[{i}]" for i in range(len(sides)))
            self._made = tuple(
                ActiveBound(names[i], i, KINDS[kinds[s < 0][i]], "upper" if s > 0 else "lower", conflict[i])
                for i, s in enumerate(sides)
                if s
            )
        return self._made

    def __getitem__(self, k):
        return self._items()[k]

    def __len__(self) -> int:
        return len(self._items())

    def __eq__(self, other) -> bool:
        return tuple(self) == tuple(other) if isinstance(other, (tuple, list, Sequence)) else NotImplemented

    __hash__ = None

    def __repr__(self) -> str:
        return repr(self._items())


class Projection(NamedTuple):
    """:func:`project`'s result: ``qdd`` the feasible acceleration, ``active`` its active bounds, ``solved``
    whether the QP ran (False: q̈* was feasible as it was)."""

    qdd: np.ndarray
    active: Sequence[ActiveBound]
    solved: bool


class StepBox:
    """The acceleration box of a step of ``h`` s for ``limits`` (see the module docstring), with everything
    that does not depend on the state computed once: both sides are rows of (2, n) arrays (upper, and minus
    lower, of the mirrored joint), so a box costs about a dozen numpy calls."""

    def __init__(self, limits: Limits, h: float):
        self.limits, self.h = limits, float(h)
        a = limits.acceleration
        two = np.ones((2, 1))
        self.sign = np.array([[1.0], [-1.0]])
        self.edge = np.stack([limits.upper, -limits.lower])  # (2, n): the limits, the lower one mirrored
        self.a2 = two * a
        self.two_a = 2.0 * self.a2
        self.c = two * (a * (1.5 * self.h + limits.reaction))  # a(3h/2 + τ) [rad/s]
        self.c2 = self.c * self.c
        self.v2 = two * limits.velocity
        self.inv_h = np.array(1.0 / self.h)
        self.zero = np.zeros(())

    def raw(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The box at (q, q̇) as (2, n): the upper bound, and minus the lower one (compiled, :func:`step_box`)."""
        return self.check(q, qd, _NO_QDD)[0]

    def check(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, bool]:
        """(the box at (q, q̇) as :meth:`raw` gives it, whether q̈ lies in it) in one compiled call; q, q̇, q̈
        float arrays (n,) (q̈ may be empty: then False)."""
        raw = np.empty((2, q.shape[0]))
        inside = step_box(q, qd, qdd, self.edge, self.a2[0], self.c[0], self.v2[0], float(self.inv_h), raw)
        return raw, inside

    def contains(self, raw: np.ndarray, qdd: np.ndarray) -> bool:
        """Whether q̈ lies in the box ``raw`` (an empty box holds none: then there is a conflict)."""
        return bool(_MIN(raw - self.sign * qdd, axis=None) >= 0.0)

    def bounds(self, raw: np.ndarray, qd: np.ndarray) -> Bounds:
        """The :class:`Bounds` of the box ``raw`` at velocity q̇; a joint whose box is empty gets the braking
        acceleration, clipped to ±a, on both sides, and ``conflict``."""
        upper, lower = raw[0], -raw[1]
        conflict = lower > upper
        if _ANY(conflict):
            # Brake: towards inside if beyond a position limit or too fast to stop, else to rest, within ±a.
            a = self.limits.acceleration
            brake = np.clip(np.where(upper < -a, -a, np.where(lower > a, a, -qd / self.h)), -a, a)
            lower, upper = np.where(conflict, brake, lower), np.where(conflict, brake, upper)
        return Bounds(lower, upper, conflict, self)

    def parts(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each limit's own bound at (q, q̇), each (2, n) (upper, minus lower): acceleration, velocity and
        position (viable), the box being their minimum."""
        sqd = self.sign * qd
        x = self.edge - self.sign * q
        speed = np.sqrt(np.maximum(x * self.two_a + self.c2, 0.0)) - self.c
        return self.a2, (self.v2 - sqd) * self.inv_h, (speed - sqd) * self.inv_h


_NO_QDD = np.zeros(0)


@kernel(types.boolean(In1, In1, In1, In2, In1, In1, In1, f8, Out2))
def step_box(q, qd, qdd, edge, a, c, v, inv_h, raw):
    """The box of one step into ``raw`` (2, n): row 0 the upper bound, row 1 minus the lower one, each
    min(a, (min(v, √max(0, 2a·x + c²) − c) ∓ q̇)/h) with x the distance to the limit (``edge`` (2, n): the
    upper limit and minus the lower one) and c = a(3h/2 + τ); returns whether q̈ (n,) lies in it (False when
    q̈ is empty)."""
    inside = qdd.shape[0] > 0
    for side in range(2):
        sign = 1.0 if side == 0 else -1.0
        for i in range(q.shape[0]):
            x = (edge[side, i] - sign * q[i]) * (2.0 * a[i]) + c[i] * c[i]
            speed = min(math.sqrt(max(x, 0.0)) - c[i], v[i])  # the largest q̇' towards the limit that stops
            bound = min((speed - sign * qd[i]) * inv_h, a[i])
            raw[side, i] = bound
            if inside and bound - sign * qdd[i] < 0.0:
                inside = False
    return inside


def step_bounds(limits: Limits, q: np.ndarray, qd: np.ndarray, h: float) -> Bounds:
    """The acceleration box of one step of ``h`` s from (q, q̇)."""
    box = StepBox(limits, h)
    bounds = box.bounds(box.raw(q, qd), qd)
    return bounds._replace(box=(box, q, qd))


def project(M: np.ndarray, qdd: np.ndarray, bounds: Bounds, names=()) -> Projection:
    """argmin ½(x − q̈*)ᵀM(x − q̈*) over lower ≤ x ≤ upper (M symmetric positive definite, the tree's root
    metric), by the compiled active-set method of :mod:`rmptree.boxqp` (DAQP should it not converge); q̈*
    itself when it is inside the box. Raises LimitError if both fail (never returns NaN)."""
    lower, upper = bounds.lower, bounds.upper
    inside = _ALL(qdd >= lower) and _ALL(qdd <= upper)  # (a conflicted joint's box is a point: rarely inside)
    if inside and not _ANY(bounds.conflict):
        return Projection(qdd, (), False)
    x, sides, iterations = box_qp(M, qdd, lower, upper)
    if iterations < 0 or not math.isfinite(_SUM(x)):
        n = qdd.shape[0]
        x, _, flag, info = _daqp().solve(M, -(M @ qdd), _NO_ROWS[n], upper.copy(), lower.copy(), _SENSES[n])
        if flag < 1:  # 1 optimal, 2 soft optimal; below: infeasible, iteration limit, ... (then x may be NaN)
            raise LimitError(
                f"the limit-aware projection failed (DAQP exit flag {flag}) for bounds {lower} .. {upper}"
            )
        np.minimum(np.maximum(x, lower, out=x), upper, out=x)  # within DAQP's tolerance: now on or inside
        sides = np.sign(info["lam"])
    return Projection(x, ActiveBounds(sides, bounds, names), True)


def _daqp():
    import daqp  # imported at the first projection: most trees never need it

    return daqp


_ALL, _ANY = np.logical_and.reduce, np.logical_or.reduce  # ndarray.all/any go through a Python wrapper
_MIN, _SUM = np.minimum.reduce, np.add.reduce


class _PerSize(dict):
    """DAQP's empty constraint rows (0, n) and its senses (n,) per size n, made once."""

    def __init__(self, make):
        super().__init__()
        self.make = make

    def __missing__(self, n):
        value = self[n] = self.make(n)
        return value


_NO_ROWS = _PerSize(lambda n: np.zeros((0, n)))
_SENSES = _PerSize(lambda n: np.zeros(n, dtype=np.int32))
