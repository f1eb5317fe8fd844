"""Joint limits as robot data: position, velocity, acceleration and jerk per joint, checked where they enter.

A real arm refuses a command beyond any of them (a Franka Panda stops with a reflex error). The limit-aware
resolve (:mod:`rmptree.feasible`) keeps position, velocity and acceleration; the command stage
(:mod:`rmptree.command_stage`) keeps jerk too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import LimitError


def per_joint(
    value, what: str, names: Sequence[str], *, unit: str, infinite: bool = False
) -> np.ndarray | None:
    """``value`` as one positive number per joint (n,), finite unless ``infinite`` (no limit), or None for
    None: a scalar (every joint), a sequence in joint order, or a mapping {joint name: value} naming every
    joint. Anything else raises LimitError naming the joint and what was wrong."""
    if value is None:
        return None
    n = len(names)
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(names))
        missing = [j for j in names if j not in value]
        if unknown or missing:
            raise LimitError(
                f"{what}: the mapping must name every joint once; "
                + (f"unknown {unknown}; " if unknown else "")
                + (f"missing {missing}; " if missing else "")
                + f"the joints are {list(names)}"
            )
        value = [value[j] for j in names]
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise LimitError(f"{what}: expected numbers ({unit}), got {value!r}") from exc
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise LimitError(f"{what}: expected one value per joint ({n}: {list(names)}), got shape {arr.shape}")
    bad = [i for i in range(n) if not ((infinite or np.isfinite(arr[i])) and arr[i] > 0.0)]
    if bad:
        raise LimitError(
            f"{what}: must be positive{'' if infinite else ' and finite'} ({unit}); "
            + ", ".join(f"joint {names[i]!r} has {float(arr[i]):g}" for i in bad)
        )
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class Limits:
    """Box limits per joint: positions in [lower, upper] (rad or m; infinite for an unbounded joint),
    |q̇| ≤ velocity (per s), |q̈| ≤ acceleration (per s²) and |q⃛| ≤ jerk (per s³), the last two None where
    unknown; ``names`` label the joints in reports and errors. Checked on construction (LimitError naming the
    joint): equal lengths, lower ≤ upper, positive velocity, acceleration and jerk."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    names: tuple[str, ...] = ()
    acceleration: np.ndarray | None = field(default=None)
    jerk: np.ndarray | None = field(default=None)
    # τ = 2a/j [s] per joint: how long a jerk-limited command takes to turn a full acceleration around (0
    # where either is unknown); the viable position bound brakes that much earlier (rmptree.feasible).
    reaction: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        lower, upper = np.asarray(self.lower, dtype=float), np.asarray(self.upper, dtype=float)
        n = lower.shape[0] if lower.ndim == 1 else -1
        names = tuple(self.names) or tuple(f"q[{i}]" for i in range(max(n, 0)))
        if lower.shape != (len(names),) or upper.shape != (len(names),):
            raise LimitError(
                f"Limits: lower {lower.shape} and upper {upper.shape} must be one value per joint ({len(names)})"
            )
        if np.isnan(lower).any() or np.isnan(upper).any():
            nan = np.flatnonzero(np.isnan(lower) | np.isnan(upper))
            raise LimitError(f"Limits: a position limit is NaN at {[names[i] for i in nan]}")
        crossed = np.flatnonzero(lower > upper)
        if crossed.size:
            raise LimitError(
                "Limits: lower above upper at "
                + ", ".join(f"{names[i]} ({lower[i]:g} > {upper[i]:g})" for i in crossed)
            )
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "names", names)
        for key, unit in (("velocity", "per s"), ("acceleration", "per s²"), ("jerk", "per s³")):
            values = getattr(self, key)
            if values is not None or key == "velocity":
                checked = per_joint(values, f"Limits.{key}", names, unit=unit, infinite=key == "velocity")
                object.__setattr__(self, key, checked)
        a, j = self.acceleration, self.jerk
        object.__setattr__(self, "reaction", np.zeros(len(names)) if a is None or j is None else 2.0 * a / j)

    @classmethod
    def of(cls, robot) -> Limits:
        """A robot's limits (``lower``, ``upper``, ``velocity_limit``, ``acceleration_limit``,
        ``jerk_limit``); a URDF speed limit of 0 or inf (unspecified) counts as none (inf)."""
        v = np.asarray(robot.velocity_limit, dtype=float)
        v = np.where(np.isfinite(v) & (v > 0), v, np.inf)
        return cls(
            robot.lower,
            robot.upper,
            v,
            tuple(robot.joint_names),
            robot.acceleration_limit,
            robot.jerk_limit,
        )

    @property
    def dof(self) -> int:
        return self.lower.shape[0]

    def ratios(self, q: np.ndarray, dt: float) -> dict[str, float]:
        """The largest |value| / limit over joints and time of the velocity, acceleration and jerk of the
        positions ``q`` (T, n) sampled every ``dt`` s, by finite differences (first, second and third); a
        ratio is None where its limit is unknown or there are too few samples."""
        q = np.asarray(q, dtype=float)
        out = {}
        for order, key in ((1, "velocity"), (2, "acceleration"), (3, "jerk")):
            limit = getattr(self, key)
            if limit is None or q.shape[0] <= order:
                out[key] = None
                continue
            d = np.diff(q, n=order, axis=0) / dt**order
            out[key] = float(np.max(np.abs(d) / limit))
        return out
