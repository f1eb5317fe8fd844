"""Shortening and smoothing a planned polyline: random shortcuts, then validated corner cutting.

**Shortcuts** (:func:`shortcut`): each round draws ``tries`` pairs of arc lengths s₁ < s₂ on the path γ and
replaces γ between them by the straight segment γ(s₁) → γ(s₂) where that segment is a valid motion and
shorter by more than ``MIN_SAVING``, the largest savings first, never two overlapping; a first round tries
the straight segments from the start to every later vertex, farthest first (string pulling).

**Corner cutting** (:func:`round_corners`, Chaikin's scheme): each pass replaces every interior vertex v_k by
two points on its segments,

    a_k = v_k + ¼(v_{k−1} − v_k),   b_k = v_k + ¼(v_{k+1} − v_k),

and keeps the cut only where the new segment a_k → b_k is a valid motion (a_k and b_k lie on segments already
valid). Repeated, the cuts converge to the quadratic B-spline of the vertices (Chaikin 1974), whose tangent is
continuous: the path follower's look-ahead point then turns smoothly instead of jumping at corners. A cut
that would touch an obstacle is left out, so the path stays valid whatever the scene. All the cuts of a pass
are checked in one batch.
"""

from __future__ import annotations

import numpy as np

from .path import ConfigurationPath

MIN_SAVING = 1e-3  # rad: a shortcut that saves less is not taken
SHORTCUT_ROUNDS = 4
SHORTCUT_TRIES = 10  # candidate shortcuts per round
CUT = 0.25  # the share of each segment a corner cut takes, from each side
PASSES = 3  # Chaikin passes: three turn a corner of angle θ into eight of about θ/8


def round_corners(vertices, validity, passes: int = PASSES) -> np.ndarray:
    """The polyline (K, dof) with its corners cut ``passes`` times (see the module docstring); ``validity``
    a :class:`~rmptree.plan.validity.StateValidity` (its ``motion_states`` and ``valid_many``)."""
    V = np.asarray(vertices, dtype=float)
    for _ in range(int(passes)):
        if len(V) < 3:
            break
        a = V[1:-1] + CUT * (V[:-2] - V[1:-1])  # (K − 2, dof), one cut per interior vertex
        b = V[1:-1] + CUT * (V[2:] - V[1:-1])
        states = [validity.motion_states(x, y) for x, y in zip(a, b)]
        owner = np.repeat(np.arange(len(states)), [len(s) for s in states])
        ok = validity.valid_many(np.concatenate(states))
        keep = np.ones(len(states), dtype=bool)
        keep[owner[~ok]] = False
        out = [V[:1]]
        for k in range(len(states)):
            out.append(np.stack([a[k], b[k]]) if keep[k] else V[k + 1 : k + 2])
        out.append(V[-1:])
        V = np.concatenate(out)
    return V


def shortcut(
    vertices, validity, rounds: int = SHORTCUT_ROUNDS, tries: int = SHORTCUT_TRIES, rng=None
) -> np.ndarray:
    """The polyline (K, dof) shortened by random validated shortcuts (module docstring); ``validity`` a
    :class:`~rmptree.plan.validity.StateValidity` (its ``motion_valid``), ``rng`` a numpy Generator or a
    seed (default 0)."""
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(0 if rng is None else rng)
    V = np.asarray(vertices, dtype=float)
    # String pulling from the start: the farthest vertex it sees directly.
    for j in range(len(V) - 1, 1, -1):
        if validity.motion_valid(V[0], V[j]):
            V = np.concatenate([V[:1], V[j:]])
            break
    for _ in range(int(rounds)):
        path = ConfigurationPath(V)
        if len(path) < 3 or path.length <= 0:
            break
        s = np.sort(rng.uniform(0.0, path.length, size=(int(tries), 2)), axis=1)
        a, b = path.points(s[:, 0]), path.points(s[:, 1])
        saving = (s[:, 1] - s[:, 0]) - np.linalg.norm(b - a, axis=1)
        chosen: list[tuple[float, float, np.ndarray, np.ndarray]] = []
        for i in np.argsort(-saving):
            if saving[i] <= MIN_SAVING:
                break
            s1, s2 = s[i]
            if any(s1 < t2 and t1 < s2 for t1, t2, _, _ in chosen):
                continue
            if validity.motion_valid(a[i], b[i]):
                chosen.append((s1, s2, a[i], b[i]))
        if not chosen:
            continue
        out, at = [], 0.0
        for s1, s2, p1, p2 in sorted(chosen, key=lambda c: c[0]):
            inside = (path.arc > at) & (path.arc < s1)
            out.extend([*path.vertices[inside], p1, p2])
            at = s2
        out = [path.vertices[0], *out, *path.vertices[path.arc > at]]
        V = np.array(out)
    return V
