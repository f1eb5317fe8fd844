"""The seed's two surface walks, runnable in any dimension (Ratliff 2014, Sections 2.2 and 4.2).

A surface in an ambient space Rⁿ is given either

* implicitly, as the zero set of a map g: Rⁿ → Rᵏ (Section 2): its tangent space at x is the null space of
  J_g (Section 2.1), so :func:`walk_implicit` steps along −V⊥V⊥ᵀ∇ψ in the ambient space; or
* parametrically, as the image of a map φ: Rᵈ → Rⁿ (Section 4): its tangent space is the column space of J_φ
  (Eq. 6), so :func:`walk_parametric` steps in q along J_φ⁺v, v = −∇ψ (Eq. 8), which is the natural
  gradient under the pulled-back metric A = J_φᵀJ_φ (Sections 5, 6). It runs through :class:`rmptree.Tree`.

Both follow the same ambient curve to first order in the step (the end of Section 4.2): the ambient
displacement is the orthogonal projection of v onto the same tangent space, V⊥V⊥ᵀ = U∥U∥ᵀ. Both use the
seed's step rule ε_t = ε·min(1, 1/‖v‖) and stop when ‖v‖ ≤ tol (Section 2.2); note that ‖v‖ is measured in
the space that is stepped in: the ambient space for the implicit walk, q for the parametric one, so the two
walks trace the same curve at different speeds and are compared at equal arc length
(:func:`path_distance`), not at equal iteration.

The implicit walk leaves the surface: Euler integration follows tangents and drifts off a curved surface
(footnote 3). :func:`walk_implicit` measures that drift ‖g(x_t)‖ at every point and can re-project onto the
surface after each step (Gauss-Newton, :func:`project_to_surface`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import leaves, linalg
from ._validate import positive, vector
from .errors import NoPotentialError, ParameterError, ShapeError
from .leaves.base import Leaf
from .maps.base import Map
from .rollout import Descent
from .tree import Tree

__all__ = [
    "ImplicitWalk",
    "ParametricWalk",
    "walk_implicit",
    "walk_parametric",
    "project_to_surface",
    "tangent_basis",
    "normal_basis",
    "resample_by_arc_length",
    "arc_length",
    "path_distance",
    "surface_mesh",
]

_METHODS = ("euler", "rk4")
_RCOND = linalg.DEFAULT_RCOND


# ----------------------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ImplicitWalk:
    """A walk across the implicit surface g(x) = 0 (seed Section 2.2).

    Row t of every array is the point x_t after step t (row 0 is the start, after re-projection if enabled):

    - ``path`` (T, n): x_t in the ambient space
    - ``drift`` (T,): ‖g(x_t)‖, how far off the surface the walk is (seed footnote 3)
    - ``step_norm`` (T,): ‖v_t‖ with v_t = −V⊥V⊥ᵀ∇ψ(x_t), the projected direction; the walk stops when it
      is ≤ tol
    - ``potential`` (T,): ψ(x_t) when a potential was given (or the leaf has one), else NaN
    - ``rank`` (T,): rank of J_g(x_t); the tangent space has dimension n − rank (Section 2.1)
    - ``correction`` (T,): distance the re-projection moved x_t (0 without re-projection)
    - ``converged``: the stop rule ‖v‖ ≤ tol ended the walk; ``iterations``: steps taken
    """

    path: np.ndarray
    drift: np.ndarray
    step_norm: np.ndarray
    converged: bool
    iterations: int
    potential: np.ndarray = field(repr=False, default=None)
    rank: np.ndarray = field(repr=False, default=None)
    correction: np.ndarray = field(repr=False, default=None)

    def __len__(self) -> int:
        return len(self.path)


@dataclass(frozen=True)
class ParametricWalk:
    """A walk across the parameterised surface x = φ(q) (seed Eq. 8): a tree's natural-gradient descent.

    - ``q`` (T, d): the parameter path; ``path`` (T, n): the ambient path φ(q_t)
    - ``step_norm`` (T,): ‖J_φ⁺v_t‖ (or ‖J_φᵀv_t‖ with ``metric="euclidean"``), the direction in q
    - ``potential`` (T,): ψ(φ(q_t)) when a potential was given, else NaN
    - ``singular`` (T,): the pulled-back metric JᵀJ needed the pseudoinverse fallback (rank loss)
    - ``sigma_min`` (T,), ``rank`` (T,): the smallest singular value and the rank of J_φ(q_t) (Section 4.1)
    - ``converged``, ``iterations``: as in :class:`rmptree.Descent`; ``descent`` is the tree's own result and
      ``tree`` the tree that ran (:func:`surface_tree`)
    """

    q: np.ndarray
    path: np.ndarray
    step_norm: np.ndarray
    converged: bool
    iterations: int
    potential: np.ndarray = field(repr=False, default=None)
    singular: np.ndarray = field(repr=False, default=None)
    sigma_min: np.ndarray = field(repr=False, default=None)
    rank: np.ndarray = field(repr=False, default=None)
    descent: Descent = field(repr=False, default=None)
    tree: Tree = field(repr=False, default=None)

    def __len__(self) -> int:
        return len(self.q)


# ----------------------------------------------------------------------------------------------------
# Input handling
# ----------------------------------------------------------------------------------------------------


def _check_map(m, name: str) -> Map:
    if not isinstance(m, Map):
        raise ShapeError(
            f"{name} must be a rmptree Map (e.g. rmptree.maps.Function(value, jacobian)), got {m!r}"
        )
    return m


def _potential_field(gradient, potential) -> tuple[Callable, Callable | None]:
    """(∇ψ, ψ or None) from a callable gradient or a Leaf (whose metric is ignored: the seed's B = I)."""
    if isinstance(gradient, Leaf):
        leaf = gradient
        if potential is None and leaf.has_potential:

            def potential(x, _leaf=leaf):
                # A leaf may have a gradient without a potential (leaves.Function(gradient=...)).
                try:
                    return _leaf.potential(x)
                except NoPotentialError:
                    return np.nan

        gradient = leaf.gradient
    if not callable(gradient):
        raise ParameterError(f"gradient must be a callable ∇ψ(x) or a rmptree Leaf, got {gradient!r}")
    if potential is not None and not callable(potential):
        raise ParameterError(f"potential must be a callable ψ(x), got {potential!r}")
    return gradient, potential


def _check_common(method: str, step, tol, max_steps) -> tuple[float, float, int]:
    if method not in _METHODS:
        raise ParameterError(f"method must be one of {_METHODS}, got {method!r}")
    if int(max_steps) < 0:
        raise ParameterError(f"max_steps must be >= 0, got {max_steps!r}")
    return positive(step, "step"), positive(tol, "tol", allow_zero=True), int(max_steps)


def _scaled(v: np.ndarray) -> np.ndarray:
    # The seed's ε_t = ε·min(1, 1/‖v‖) without the ε: steps of length at most ε, shrinking as v → 0.
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1.0 else v


# ----------------------------------------------------------------------------------------------------
# Local geometry (Sections 2.1 and 4.1)
# ----------------------------------------------------------------------------------------------------


def tangent_basis(surface: Map, x, *, kind: str = "implicit", rcond: float = _RCOND) -> np.ndarray:
    """An orthonormal basis (as columns) of the surface's tangent space.

    ``kind="implicit"``: ``surface`` is g: Rⁿ → Rᵏ and x a point of Rⁿ; the tangent space is the null space of
    J_g, V⊥ (Section 2.1), of dimension n − rank J_g. ``kind="parametric"``: ``surface`` is φ: Rᵈ → Rⁿ and x a
    parameter q; the tangent space at φ(q) is the column space of J_φ, U∥ (Section 4.1, Eq. 6).
    """
    J = _check_map(surface, "surface").jacobian(np.asarray(x, dtype=float))
    if kind == "implicit":
        return linalg.null_space(J, rcond)
    if kind == "parametric":
        return linalg.column_space(J, rcond)
    raise ParameterError(f"kind must be 'implicit' or 'parametric', got {kind!r}")


def normal_basis(surface: Map, x, *, kind: str = "implicit", rcond: float = _RCOND) -> np.ndarray:
    """An orthonormal basis of the normal space, the tangent space's orthogonal complement: the row space V∥
    of J_g (implicit, Section 2.1) or the left null space U⊥ of J_φ (parametric)."""
    J = _check_map(surface, "surface").jacobian(np.asarray(x, dtype=float))
    if kind == "implicit":
        return linalg.row_space(J, rcond)
    if kind == "parametric":
        return linalg.left_null_space(J, rcond)
    raise ParameterError(f"kind must be 'implicit' or 'parametric', got {kind!r}")


def project_to_surface(
    g: Map, x, *, iterations: int = 10, tol: float = 1e-12, rcond: float = _RCOND
) -> np.ndarray:
    """Pull x back onto g(x) = 0 by Gauss-Newton, x ← x − J_g⁺ g(x), until ‖g(x)‖ ≤ tol or ``iterations``.

    J_g⁺g is the smallest step that cancels g to first order (it lies in the row space, the normal space), so
    each iteration moves straight back towards the surface; convergence is quadratic near a regular point.
    """
    g = _check_map(g, "g")
    x = np.array(x, dtype=float)
    for _ in range(int(iterations)):
        value, J, _ = g.evaluate(x, np.zeros_like(x))
        if float(np.linalg.norm(value)) <= tol:
            break
        x = x - linalg.pinv(J, rcond) @ value
    return x


# ----------------------------------------------------------------------------------------------------
# Section 2.2: the implicit walk
# ----------------------------------------------------------------------------------------------------


def walk_implicit(
    g: Map,
    x0,
    gradient,
    *,
    potential: Callable | None = None,
    step: float = 0.01,
    tol: float = 1e-6,
    max_steps: int = 10_000,
    method: str = "euler",
    reproject: bool = False,
    reproject_iterations: int = 10,
    reproject_tol: float = 1e-12,
    rcond: float = _RCOND,
    callback: Callable | None = None,
) -> ImplicitWalk:
    """Walk the implicit surface g(x) = 0 following the potential field v = −∇ψ (seed Section 2.2).

    The step is the seed's x_{t+1} = x_t − ε_t V⊥V⊥ᵀ∇ψ(x_t), where V⊥ (the right singular vectors of J_g(x_t)
    with zero singular value) spans the tangent space, with ε_t = ε·min(1, 1/‖v‖) (``step`` = ε) and the stop
    rule ‖v‖ ≤ tol on the projected vector v = −V⊥V⊥ᵀ∇ψ. Where J_g loses rank the tangent space grows
    (Section 2.1, Figure 1 bottom) and so does the projection; singular values ≤ ``rcond``·σ_max count as 0.

    ``g`` is a rmptree Map Rⁿ → Rᵏ; ``gradient`` is ∇ψ(x) as a callable or a rmptree Leaf evaluated at x (its
    ``gradient``, and its ``potential`` if it has one; not its metric: the seed projects orthogonally, B = I).
    ``method="euler"`` is the seed's update; ``"rk4"`` integrates the same normalised field with one classical
    Runge-Kutta step of size ε (footnote 3). With ``reproject`` each new point is pulled back onto the surface
    by :func:`project_to_surface`. ``callback(t, x, v)`` runs at every recorded point.

    The drift ‖g(x_t)‖ is recorded at every point: Euler steps along a tangent leave a curved surface by
    O(ε²) per step (footnote 3), so O(ε) over a path of fixed length.
    """
    g = _check_map(g, "g")
    x = vector(x0, "walk_implicit x0").copy()
    n = x.shape[0]
    g.output_dim_for(n)  # raises ShapeError when g does not take Rⁿ
    grad, pot = _potential_field(gradient, potential)
    eps, tol, max_steps = _check_common(method, step, tol, max_steps)
    zeros = np.zeros(n)

    def field_at(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        value, J, _ = g.evaluate(p, zeros)
        Vperp = linalg.null_space(J, rcond)
        d = np.asarray(grad(p), dtype=float).reshape(-1)
        if d.shape != (n,):
            raise ShapeError(f"walk_implicit: gradient returned shape {d.shape}, expected ({n},)")
        # −V⊥V⊥ᵀ∇ψ: expansion coefficients in the tangent basis, then back to the ambient space.
        return -(Vperp @ (Vperp.T @ d)), value, n - Vperp.shape[1]

    def move(p: np.ndarray) -> tuple[np.ndarray, float]:
        if not reproject:
            return p, 0.0
        projected = project_to_surface(g, p, iterations=reproject_iterations, tol=reproject_tol, rcond=rcond)
        return projected, float(np.linalg.norm(projected - p))

    x, moved = move(x)
    path, drift, norms, pots, ranks, corrections = [], [], [], [], [], []
    converged = False
    t = 0
    for t in range(max_steps + 1):
        v, value, r = field_at(x)
        norm = float(np.linalg.norm(v))
        path.append(x.copy())
        drift.append(float(np.linalg.norm(value)))
        norms.append(norm)
        pots.append(float(pot(x)) if pot is not None else np.nan)
        ranks.append(r)
        corrections.append(moved)
        if callback is not None:
            callback(t, x, v)
        if norm <= tol:
            converged = True
            break
        if t == max_steps:
            break
        if method == "euler":
            x = x + eps * _scaled(v)
        else:
            k1 = _scaled(v)
            k2 = _scaled(field_at(x + 0.5 * eps * k1)[0])
            k3 = _scaled(field_at(x + 0.5 * eps * k2)[0])
            k4 = _scaled(field_at(x + eps * k3)[0])
            x = x + eps / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        x, moved = move(x)
    return ImplicitWalk(
        np.array(path),
        np.array(drift),
        np.array(norms),
        converged,
        t,
        np.array(pots),
        np.array(ranks, dtype=int),
        np.array(corrections),
    )


# ----------------------------------------------------------------------------------------------------
# Section 4.2: the parametric walk, through the tree
# ----------------------------------------------------------------------------------------------------


def surface_tree(
    phi: Map,
    dim: int,
    gradient,
    *,
    potential: Callable | None = None,
    rcond: float = 1e-10,
    damping: float = 0.0,
) -> Tree:
    """The seed's Eq. 8 as a tree: root q ∈ R^dim, one edge φ, one leaf with metric B = I and gradient ∇ψ.

    Its natural gradient −(JᵀJ)⁺Jᵀ∇ψ is Eq. 8's step direction J⁺v (Section 6: the pullback of B = I).
    """
    grad, pot = _potential_field(gradient, potential)
    # rmptree's descend records ψ at every point, so a gradient-only field gets a NaN potential.
    psi = pot if pot is not None else (lambda x: np.nan)
    leaf = leaves.Function(potential=psi, gradient=grad, name="potential")
    tree = Tree(dim=int(dim), rcond=rcond, damping=damping)
    tree.root.add(_check_map(phi, "phi"), name="surface").add(leaf)
    return tree


def walk_parametric(
    phi: Map,
    q0,
    gradient,
    *,
    potential: Callable | None = None,
    step: float = 0.01,
    tol: float = 1e-6,
    max_steps: int = 10_000,
    method: str = "euler",
    metric: str = "natural",
    rcond: float = 1e-10,
    damping: float = 0.0,
    callback: Callable | None = None,
) -> ParametricWalk:
    """Walk the parameterised surface x = φ(q) following v = −∇ψ(x) (seed Section 4.2, Eq. 8):

        q_{t+1} = q_t + ε_t J_φ⁺ v_t = q_t − ε_t (J_φᵀJ_φ)⁻¹ J_φᵀ ∇ψ(φ(q_t)).

    It runs on the core: a :class:`rmptree.Tree` rooted at q with the map φ and a leaf of identity metric
    whose gradient is ∇ψ (:func:`surface_tree`), descended by :meth:`rmptree.Tree.descend`. Its direction is
    the natural gradient −A⁺g with A = J_φᵀJ_φ, g = J_φᵀ∇ψ (Sections 5-6); ``metric="euclidean"`` takes the
    plain parametric gradient −J_φᵀ∇ψ that Section 5 warns against. Step and stop rules are the seed's, with
    ‖v‖ the length of the direction in q (that is how :func:`rmptree.descend` measures it).

    ``gradient`` is ∇ψ(x) at the ambient point x = φ(q), a callable or a Leaf (its metric replaced by B = I).

    Where J_φ loses rank (Section 4.1, Figure 2 right) the metric is singular and the tree falls back to the
    pseudoinverse (or the damped solve with ``damping`` > 0); ``singular``, ``rank`` and ``sigma_min`` record
    it. ``callback(t, q, result)`` runs at every recorded point with the tree's NaturalGradient.
    """
    phi = _check_map(phi, "phi")
    q0 = vector(q0, "walk_parametric q0")
    eps, tol, max_steps = _check_common(method, step, tol, max_steps)
    tree = surface_tree(phi, q0.shape[0], gradient, potential=potential, rcond=rcond, damping=damping)
    ambient, singular, sigma, ranks = [], [], [], []
    zeros = np.zeros(q0.shape[0])

    def record(t, q, res):
        x, J, _ = phi.evaluate(q, zeros)
        s = np.linalg.svd(J, compute_uv=False)
        ambient.append(np.array(x, dtype=float))
        singular.append(bool(res.singular))
        sigma.append(float(s[-1]) if s.size else 0.0)
        ranks.append(int(np.count_nonzero(s > rcond * s[0])) if s.size and s[0] > 0 else 0)
        if callback is not None:
            callback(t, q, res)

    d = tree.descend(
        q0, step=eps, tol=tol, max_steps=max_steps, method=method, metric=metric, callback=record
    )
    pots = np.asarray(d.potential, dtype=float)
    return ParametricWalk(
        d.q,
        np.array(ambient),
        d.step_norm,
        d.converged,
        d.iterations,
        pots,
        np.array(singular),
        np.array(sigma),
        np.array(ranks, dtype=int),
        d,
        tree,
    )


# ----------------------------------------------------------------------------------------------------
# Comparing paths (the seed's "same behaviour to first order" claims)
# ----------------------------------------------------------------------------------------------------


def arc_length(path) -> np.ndarray:
    """Cumulative arc length s_t along a polyline path (T, n): s_0 = 0, s_t = Σ‖x_{i+1} − x_i‖."""
    path = np.asarray(path, dtype=float)
    if path.ndim != 2:
        raise ShapeError(f"path must have shape (T, n), got {path.shape}")
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def resample_by_arc_length(path, s) -> np.ndarray:
    """Points of the polyline ``path`` (T, n) at arc lengths ``s``, by linear interpolation (clipped)."""
    path = np.asarray(path, dtype=float)
    cum = arc_length(path)
    s = np.clip(np.asarray(s, dtype=float), 0.0, cum[-1])
    # Drop zero-length segments (a walk that stopped moving) so np.interp sees increasing abscissae.
    keep = np.concatenate([[True], np.diff(cum) > 0])
    cum, pts = cum[keep], path[keep]
    if cum.size == 1:
        return np.repeat(pts, s.size, axis=0)
    return np.stack([np.interp(s, cum, pts[:, j]) for j in range(pts.shape[1])], axis=1)


def path_distance(a, b, *, samples: int = 200, length: float | None = None) -> float:
    """Largest distance between two paths compared at equal arc length, over the first ``length`` of both
    (default: the shorter one's length).

    Two walks that trace the same curve at different speeds (different step rules or parameterisations) have
    distance ~0 here while an index-by-index comparison would not; a different curve shows up directly.
    """
    la, lb = arc_length(a)[-1], arc_length(b)[-1]
    length = min(la, lb) if length is None else float(length)
    s = np.linspace(0.0, length, int(samples))
    return float(np.max(np.linalg.norm(resample_by_arc_length(a, s) - resample_by_arc_length(b, s), axis=1)))


def surface_mesh(phi, u, v) -> tuple[np.ndarray, np.ndarray]:
    """A triangle mesh of the parameterised surface φ(u, v) over the grid ``u`` × ``v`` (1-D arrays), for
    drawing: vertices (len(u)·len(v), n) and triangles (2(len(u) − 1)(len(v) − 1), 3) indexing them.

    ``phi`` is a rmptree Map R² → Rⁿ or a callable. Where φ loses rank (Section 4.1) triangles collapse
    to segments or points, which is how the seed's Figure 2 (right) shows a surface thinning into a curve.
    """
    f = phi.value if isinstance(phi, Map) else phi
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    verts = np.array([np.asarray(f(np.array([a, b])), dtype=float) for a in u for b in v])
    nu, nv = u.size, v.size
    i, j = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
    a = (i * nv + j).ravel()  # the quad (i, j) .. (i + 1, j + 1) as two triangles
    b, c, d = a + nv, a + nv + 1, a + 1
    return verts, np.concatenate([np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)])
