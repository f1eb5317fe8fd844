"""The compiled barrier of RMPflow's collision form, elementwise on distances or gaps: the one implementation
behind :class:`~rmptree.leaves.ObstacleAvoidance` and :class:`~rmptree.leaves.JointLimitAvoidance` (their
docstrings give the formulas and units).

With s = x⁺/ℓ (x⁺ = min(max(x, 0), r_c)), the window h = (1 − x⁺/r_c)² (1 for r_c = ∞) and the weight
w(x) = μ·h/(s + δ)⁴, continued along its tangent below x = 0:

    ∂w/∂x = w·(−4/(ℓ(s + δ))) − μ·(s + δ)⁻⁴·2(1 − x⁺/r_c)/r_c          (0 beyond r_c)
    u = ε + a², a = min(0, ẋ);  m = w·(ε + 2a²);  f = −(Φₛ + ½ẋ²u)·∂w/∂x − η·w·u·ẋ,  Φₛ = ¼κℓ²ε

and, with a brake b > 0, w is read at x̃ = x − ψ, ψ = λx⁺a²/D, D = a² + 2bλx⁺, and m gains
2ψ(1 − a²/D)·u·(−½∂w/∂x(x̃)).

``ell`` is one length scale (1,) or one per element (n,).
"""

from __future__ import annotations

import math

from numba import types

from .._jit import In1, Out1, f8, i8, kernel
from ..layout import Layout, LeafKind

# The barrier's parameters, as :func:`evaluate` takes them (``length_scale``: one, or one per element).
BARRIER = Layout(
    LeafKind.BARRIER,
    floats="soften weight cutoff epsilon gain damping brake lookahead",
    vectors="length_scale",
    elementwise=True,
)
FLOOR = 1e-200  # the braking distance's floor on λx⁺, so that D = a² + 2bλx⁺ > 0


@kernel(types.UniTuple(f8, 2)(f8, f8, f8, f8, f8), inline=True)
def weight(x, ell, soften, mu, cutoff):
    """(w, ∂w/∂x) at x (see the module docstring)."""
    xp = min(max(x, 0.0), cutoff)
    sd = xp / ell + soften  # s + δ
    base = mu / (sd * sd * sd * sd)
    gap = 1.0 - xp / cutoff if cutoff < math.inf else 1.0
    w = base * gap * gap
    dw = base * gap * (-4.0 * gap / (ell * sd) - (2.0 / cutoff if cutoff < math.inf else 0.0))
    if x < 0.0:  # the tangent at 0
        w += dw * x
    return w, dw


@kernel(i8(In1, In1, In1, f8, f8, f8, f8, f8, f8, f8, f8, Out1, Out1))
def evaluate(x, xd, ell, soften, mu, cutoff, epsilon, gain, damping, brake, lookahead, m, f):
    """The metric's diagonal into ``m`` and the force into ``f`` at (x, ẋ) (n,); returns n."""
    n = x.shape[0]
    per = ell.shape[0] > 1
    for k in range(n):
        length = ell[k] if per else ell[0]
        v = xd[k]
        a = min(v, 0.0)
        a2 = a * a
        xt, psi, share = x[k], 0.0, 0.0
        if brake > 0.0:  # the distance left after braking at b
            lx = lookahead * max(x[k], FLOOR)
            share = a2 / (a2 + 2.0 * brake * lx)
            psi = lx * share
            xt = x[k] - psi
        w, dw = weight(xt, length, soften, mu, cutoff)
        u = a2 + epsilon
        half = -0.5 * dw
        m[k] = w * (a2 + u)
        f[k] = (v * v * u + 0.5 * gain * epsilon * length * length) * half - damping * w * u * v
        if brake > 0.0:
            m[k] += 2.0 * psi * (1.0 - share) * u * half
    return n


@kernel(i8(In1, In1, f8, f8, f8, Out1, Out1))
def weights(x, ell, soften, mu, cutoff, w, dw):
    """w and ∂w/∂x at x (n,) into ``w`` and ``dw``; returns n."""
    per = ell.shape[0] > 1
    for k in range(x.shape[0]):
        w[k], dw[k] = weight(x[k], ell[k] if per else ell[0], soften, mu, cutoff)
    return x.shape[0]
