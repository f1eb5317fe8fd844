"""The feasible joint acceleration closest to the tree's, in the tree's own metric.

The RMP acceleration q̈* = M⁺f may ask more of a joint than it can give. Over one control step of h seconds
(semi-implicit Euler: q̇' = q̇ + h q̈, q' = q + h q̇'), joint i must keep

- its acceleration:  |q̈ᵢ| ≤ aᵢ
- its velocity:      |q̇ᵢ + h q̈ᵢ| ≤ vᵢ
- its position, viably: after the step it can still stop before its limit, braking at aᵢ after a reaction
  time τᵢ (the time a jerk-limited command needs to turn its acceleration around, 2aᵢ/jᵢ; 0 without a jerk
  limit). With x the distance to the upper limit, stopping needs q̇'τ + q̇'²/(2a) ≤ x − h q̇', so

      q̇' ≤ −a(h + τ) + √(a²(h + τ)² + 2a x)

  (and the mirror image at the lower limit). From a viable state the braking acceleration −a always meets
  all three, so the set never empties while the state is inside its limits.

These bounds lᵢ ≤ q̈ᵢ ≤ uᵢ (:func:`step_bounds`) are a box. The limit-aware resolve replaces q̈* by

    q̈ = argmin ½(q̈ − q̈*)ᵀ M (q̈ − q̈*)  subject to  l ≤ q̈ ≤ u

(:func:`project`): the directions the metric weighs most are bent least, so the tree's priorities hold. It is
solved by DAQP, a dual active-set solver made for small dense QPs (exact, a few µs for 7 joints); when q̈*
is inside the box it is returned as it is, without a solve. A state outside the viable set (outside its
limits, or too fast to stop) makes some joint's box empty: that joint brakes (its box shrinks to the
braking acceleration), the rest is solved as above, and the result says which bounds conflicted.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .errors import LimitError
from .limits import Limits

# Which bound is the tightest, per joint and side (Bounds.lower_kind, upper_kind).
ACCELERATION, VELOCITY, POSITION = 0, 1, 2
KINDS = ("acceleration", "velocity", "position")


class Bounds(NamedTuple):
    """The acceleration box of one step: ``lower``, ``upper`` (n,) [rad/s²]; ``lower_kind``, ``upper_kind``
    (n,) which limit each comes from (indices into ``KINDS``); ``conflict`` (n,) bool, the joints whose box
    was empty (their bounds now both hold the braking acceleration)."""

    lower: np.ndarray
    upper: np.ndarray
    lower_kind: np.ndarray
    upper_kind: np.ndarray
    conflict: np.ndarray


class ActiveBound(NamedTuple):
    """A bound the projected acceleration sits on: the joint (name and index), the limit it comes from
    ("acceleration", "velocity" or "position") and the side ("lower" or "upper"); ``conflict`` when the
    joint's box was empty and it brakes."""

    joint: str
    index: int
    kind: str
    side: str
    conflict: bool = False


class Projection(NamedTuple):
    """:func:`project`'s result: ``qdd`` the feasible acceleration, ``active`` its active bounds, ``solved``
    whether the QP ran (False: q̈* was feasible as it was)."""

    qdd: np.ndarray
    active: tuple[ActiveBound, ...]
    solved: bool


def step_bounds(limits: Limits, q: np.ndarray, qd: np.ndarray, h: float, tau: np.ndarray) -> Bounds:
    """The box of accelerations that keep every joint within its limits over one step of ``h`` s from
    (q, q̇), with reaction times ``tau`` (n,) [s] (``limits.reaction``; see the module docstring); a joint
    whose box is empty gets the braking acceleration, clipped to ±a, on both sides, and ``conflict``."""
    a, v = limits.acceleration, limits.velocity
    ht = h + tau
    c = a * ht

    def viable_speed(x):  # the largest q̇' towards a limit x away that still stops in time (−c if x < −c²/2a)
        with np.errstate(invalid="ignore"):  # x = inf (an unbounded joint): inf, as it should be
            return np.sqrt(np.maximum(c * c + 2.0 * a * x, 0.0)) - c

    upper_candidates = np.stack([a, (v - qd) / h, (viable_speed(limits.upper - q) - qd) / h])
    lower_candidates = np.stack([-a, (-v - qd) / h, (-viable_speed(q - limits.lower) - qd) / h])
    upper_kind = np.argmin(upper_candidates, axis=0)
    lower_kind = np.argmax(lower_candidates, axis=0)
    upper = np.min(upper_candidates, axis=0)
    lower = np.max(lower_candidates, axis=0)
    conflict = lower > upper
    if conflict.any():
        # Brake: towards inside if beyond a position limit or too fast to stop, else to rest, within ±a.
        brake = np.clip(np.where(upper < -a, -a, np.where(lower > a, a, -qd / h)), -a, a)
        lower = np.where(conflict, brake, lower)
        upper = np.where(conflict, brake, upper)
    return Bounds(lower, upper, lower_kind, upper_kind, conflict)


def project(M: np.ndarray, qdd: np.ndarray, bounds: Bounds, names=()) -> Projection:
    """argmin ½(x − q̈*)ᵀM(x − q̈*) over lower ≤ x ≤ upper (M symmetric positive definite, the tree's root
    metric), by DAQP; q̈* itself when it is inside the box. Raises LimitError if the solver fails (never
    returns NaN)."""
    lower, upper = bounds.lower, bounds.upper
    if (qdd >= lower).all() and (qdd <= upper).all() and not bounds.conflict.any():
        return Projection(qdd, (), False)
    import daqp

    n = qdd.shape[0]
    x, _, flag, info = daqp.solve(
        M, -(M @ qdd), np.zeros((0, n)), upper.copy(), lower.copy(), np.zeros(n, dtype=np.int32)
    )
    if flag < 1 or not np.isfinite(x).all():  # 1 optimal, 2 soft optimal; below: infeasible, iterations, ...
        raise LimitError(
            f"the limit-aware projection failed (DAQP exit flag {flag}) for bounds {lower} .. {upper}"
        )
    x = np.clip(x, lower, upper)  # within the solver's tolerance already; exactly inside now
    names = names or tuple(f"q[{i}]" for i in range(n))
    lam = info["lam"]
    active = []
    for i in range(n):
        on_upper = x[i] >= upper[i] - 1e-12 * max(1.0, abs(upper[i])) and (lam[i] > 0 or bounds.conflict[i])
        on_lower = x[i] <= lower[i] + 1e-12 * max(1.0, abs(lower[i])) and (lam[i] < 0 or bounds.conflict[i])
        if on_upper or on_lower:
            side, kind = ("upper", bounds.upper_kind[i]) if on_upper else ("lower", bounds.lower_kind[i])
            active.append(ActiveBound(names[i], i, KINDS[kind], side, bool(bounds.conflict[i])))
    return Projection(x, tuple(active), True)
