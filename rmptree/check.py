"""``check_map``: compare a map's Jacobian and J̇ẋ with finite differences, and say where they disagree."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import vector
from .errors import MapCheckError, ShapeError
from .maps.base import Map


@dataclass(frozen=True)
class MapCheck:
    """The outcome of :func:`check_map`.

    ``jacobian_error`` and ``jdot_error`` are the largest entrywise errors relative to max(1, |entry|);
    ``jacobian_worst`` is the (row, column) where J disagrees most and ``jdot_worst`` the output index.
    """

    map: Map
    x: np.ndarray
    xd: np.ndarray
    jacobian: np.ndarray
    jacobian_fd: np.ndarray
    jdot_xdot: np.ndarray
    jdot_xdot_fd: np.ndarray
    jacobian_error: float
    jdot_error: float
    jacobian_worst: tuple[int, int]
    jdot_worst: int
    value_consistent: bool
    tol: float

    @property
    def ok(self) -> bool:
        return self.jacobian_error <= self.tol and self.jdot_error <= self.tol and self.value_consistent

    def __bool__(self) -> bool:
        return self.ok

    def __str__(self) -> str:
        head = f"check_map({self.map!r}) at x={np.array2string(self.x, precision=4)}: "
        if self.ok:
            return head + f"ok (J error {self.jacobian_error:.2e}, J̇ẋ error {self.jdot_error:.2e})"
        parts = []
        if not self.value_consistent:
            parts.append("evaluate() and value()/jacobian()/jdot_xdot() disagree")
        if self.jacobian_error > self.tol:
            r, c = self.jacobian_worst
            parts.append(
                f"J[{r},{c}] = {self.jacobian[r, c]:.6g} but finite differences give "
                f"{self.jacobian_fd[r, c]:.6g} "
                f"(relative error {self.jacobian_error:.2e} > {self.tol:g})"
            )
        if self.jdot_error > self.tol:
            k = self.jdot_worst
            parts.append(
                f"J̇ẋ[{k}] = {self.jdot_xdot[k]:.6g} but finite differences give {self.jdot_xdot_fd[k]:.6g} "
                f"(relative error {self.jdot_error:.2e} > {self.tol:g})"
            )
        return head + "FAILED: " + "; ".join(parts)

    def raise_if_failed(self) -> MapCheck:
        if not self.ok:
            raise MapCheckError(str(self))
        return self


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(1.0, np.abs(b))


def check_map(map_: Map, x, xd, *, tol: float = 1e-5, h: float = 1e-6) -> MapCheck:
    """Compare ``map_``'s analytic Jacobian and J̇ẋ at (x, ẋ) with finite differences.

    - J: central differences of ``value`` along each coordinate, step h·max(1, |xᵢ|).
    - J̇ẋ: the second derivative d²/dt² φ(x + tẋ) at t = 0 by a central second difference of ``value``
      (independent of the analytic Jacobian), step scaled to ẋ.

    Returns a :class:`MapCheck` (truthy when it passed; ``str()`` says where it disagrees;
    ``raise_if_failed()`` raises :class:`~rmptree.errors.MapCheckError`).
    """
    if not isinstance(map_, Map):
        raise ShapeError(f"check_map expects a rmptree Map, got {type(map_).__name__}")
    x = vector(x, "check_map x")
    xd = vector(xd, "check_map xd", x.shape[0])
    m = map_.output_dim_for(x.shape[0])
    y, J, a = map_.evaluate(x, xd)
    y, J, a = np.asarray(y, float), np.asarray(J, float), np.asarray(a, float)
    if m is None:  # a map of varying output (active pairs): check it where its output keeps its size
        m = y.shape[0]
    if y.shape != (m,) or J.shape != (m, x.shape[0]) or a.shape != (m,):
        raise ShapeError(
            f"{map_!r}: evaluate() returned shapes {y.shape}, {J.shape}, {a.shape}; expected "
            f"{(m,)}, {(m, x.shape[0])}, {(m,)}"
        )
    consistent = bool(
        np.allclose(map_.value(x), y, atol=1e-12, rtol=1e-12)
        and np.allclose(map_.jacobian(x), J, atol=1e-12, rtol=1e-12)
        and np.allclose(map_.jdot_xdot(x, xd), a, atol=1e-10, rtol=1e-10)
    )
    n = x.shape[0]

    def value(z):
        v = map_.value(z)
        if v.shape != (m,):
            raise ShapeError(f"check_map: {map_!r} changed its output size near x (from {m} to {v.shape[0]})")
        return v

    J_fd = np.empty((m, n))
    for j in range(n):
        step = h * max(1.0, abs(x[j]))
        e = np.zeros(n)
        e[j] = step
        J_fd[:, j] = (value(x + e) - value(x - e)) / (2 * step)
    speed = float(np.linalg.norm(xd))
    if speed == 0.0:
        a_fd = np.zeros(m)
    else:
        t = 1e-4 * max(1.0, float(np.linalg.norm(x))) / speed
        a_fd = (value(x + t * xd) - 2.0 * y + value(x - t * xd)) / (t * t)
    # Scale J̇ẋ's error by the velocity's size too: it is quadratic in ẋ.
    jerr = _relative(J, J_fd)
    aerr = np.abs(a - a_fd) / np.maximum(max(1.0, speed**2), np.abs(a_fd))
    jw = np.unravel_index(int(np.argmax(jerr)), jerr.shape) if jerr.size else (0, 0)
    aw = int(np.argmax(aerr)) if aerr.size else 0
    return MapCheck(
        map_,
        x,
        xd,
        J,
        J_fd,
        a,
        a_fd,
        float(jerr.max()) if jerr.size else 0.0,
        float(aerr.max()) if aerr.size else 0.0,
        (int(jw[0]), int(jw[1])),
        aw,
        consistent,
        tol,
    )
