"""04 · Rank loss: a surface that pinches into a thread, walked by the natural gradient through the pinch.

The seed's Figure 2 (right, Ratliff 2014 Section 4.1) shows a parameterised surface that is two-dimensional
almost everywhere but drops rank in a region, where it is a curve. Here

    φ(u, v) = (u, ρ(u) cos v, ρ(u) sin v),   ρ(u) = ½ max(0, |u| − ½)²,

a tube around the x-axis whose radius shrinks to zero for |u| < ½: there J_φ = [e_x, 0] has rank 1 and v
moves nothing. The walk is Eq. 8 through a tree (``rmptree.surfaces.walk_parametric``): the natural gradient
−(JᵀJ)⁺Jᵀ∇ψ of ψ(x) = ½‖x − goal‖², the goal off-axis on the far side of the pinch.

What to look at:

- ``plots/rank`` drops from 2 to 1 in the thread and ``plots/singular`` turns on: the metric JᵀJ is singular
  and the tree uses the pseudoinverse, which leaves v alone and moves along the thread;
- ``plots/sigma_min`` (the smallest singular value of J_φ) goes to 0 at the thread's ends, and
  ``plots/step_norm`` (‖J⁺v‖ in q) spikes there: the v-component of J⁺v grows like 1/σ as the tube closes
  (the seed's warning about singularities), until σ falls under the pseudoinverse's cut;
- the walk comes out the other side, back to rank 2, and stops where ∇ψ is normal to the tube.

Run it with ``rmptree demo rank-loss`` (or ``python examples/04_rank_loss.py``), then open
``.venv/bin/rerun logs/rank_loss.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree import surfaces
from rmptree.record import Recorder, announce, default_log_dir

# 1. The surface (m), the goal and the start.
PINCH, TAPER = 0.5, 0.5  # the thread is |u| < PINCH; the radius outside is TAPER·(|u| − PINCH)²
U_RANGE = 2.0  # the drawn surface: |u| ≤ 2
GOAL = np.array([1.8, 0.3, 0.2])
Q0 = np.array([-1.6, 0.3])
STEP = 0.02  # ε in q (m for u, rad for v)
MAX_STEPS = 3000  # it converges in about 750 steps
EVERY = 2

PATH_COLOR = [30, 110, 220]


def radius(u):
    """ρ(u) and ρ'(u): C¹, so φ is differentiable across the thread's ends."""
    d = max(0.0, abs(u) - PINCH)
    return TAPER * d * d, 2.0 * TAPER * d * np.sign(u)


def phi_value(q):
    r, _ = radius(q[0])
    return np.array([q[0], r * np.cos(q[1]), r * np.sin(q[1])])


def phi_jacobian(q):
    r, dr = radius(q[0])
    c, s = np.cos(q[1]), np.sin(q[1])
    return np.array([[1.0, 0.0], [dr * c, -r * s], [dr * s, r * c]])


SURFACE = rt.maps.Function(phi_value, phi_jacobian, input_dim=2, output_dim=3, name="pinched_tube")


def potential(x) -> float:
    return 0.5 * float((x - GOAL) @ (x - GOAL))


def gradient(x):
    return x - GOAL


# 2. The run (no recording): what the tests check.
def run(steps: int = MAX_STEPS, callback=None) -> surfaces.ParametricWalk:
    return surfaces.walk_parametric(
        SURFACE, Q0, gradient, potential=potential, step=STEP, max_steps=steps, callback=callback
    )


# 3. The recording: the surface and its thread once; per recorded step the point, its path in x and in
# (u, v), its ambient direction, and the plots (rank, σ_min, singular, ‖v‖, ψ).
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    import rerun as rr  # the mesh and 2-D views are not among Recorder's helpers

    out = Path(out) if out is not None else default_log_dir() / "rank_loss.rrd"
    if out.is_dir():
        out = out / "rank_loss.rrd"
    results = {}  # the tree's NaturalGradient at every step, for the leaf plots
    walk = run(MAX_STEPS if steps is None else steps, lambda t, q, res: results.update({t: res}))

    with Recorder(out, app_id="rmptree_rank_loss", every=EVERY) as rec:
        rec.log_tree(walk.tree)
        rec.text("description", f"```\n{__doc__.strip()}\n```")  # symbols render only in a code block
        verts, tris = surfaces.surface_mesh(
            SURFACE, np.linspace(-U_RANGE, U_RANGE, 161), np.linspace(-np.pi, np.pi, 49)
        )
        rec.log(
            "world/surface",
            rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, albedo_factor=[180, 180, 190, 120]),
            static=True,
        )
        thread = np.array([[-PINCH, 0.0, 0.0], [PINCH, 0.0, 0.0]])
        rec.line_strips(
            "world/thread", thread, radii=0.012, colors=[[200, 60, 60]], labels=["rank 1"], static=True
        )
        rec.points("world/goal", GOAL, radii=0.04, colors=[[40, 180, 60]], labels=["goal"], static=True)
        rec.points(
            "world/start", phi_value(Q0), radii=0.03, colors=[[120, 120, 120]], labels=["start"], static=True
        )
        # The parameter plane (u, v), with the thread's band where v does nothing.
        rec.log(
            "params/thread",
            rr.Boxes2D(mins=[[-PINCH, -np.pi]], sizes=[[2 * PINCH, 2 * np.pi]], colors=[[200, 60, 60, 60]]),
            static=True,
        )

        for k in range(len(walk)):
            if not (rec.due(k) or k == len(walk) - 1):
                continue
            q, x, res = walk.q[k], walk.path[k], results[k]
            rec.log_step(k, None, q, None, res, force=True)
            rec.points("world/point", x, radii=0.03, colors=[PATH_COLOR])
            rec.trail("world/path", x, radii=0.008, colors=[PATH_COLOR])
            direction = phi_jacobian(q) @ res.direction  # the ambient step direction J·δq
            norm = float(np.linalg.norm(direction))
            if norm > 0:
                rec.arrows("world/direction", x, 0.25 * direction / norm, colors=[[250, 170, 30]])
            rec.log("params/path", rr.LineStrips2D([walk.q[: k + 1]], colors=[PATH_COLOR]))
            rec.log("params/point", rr.Points2D([q], radii=0.03, colors=[PATH_COLOR]))
            rec.scalars(
                {
                    "rank": float(walk.rank[k]),
                    "sigma_min": walk.sigma_min[k],
                    "singular": float(walk.singular[k]),
                    "step_norm": walk.step_norm[k],
                    "potential": walk.potential[k],
                },
                prefix="plots",
            )

    inside = np.abs(walk.q[:, 0]) < PINCH
    print(
        f"rank-loss: {walk.iterations} steps (converged: {walk.converged}), {int(inside.sum())} in the "
        f"thread "
        f"(rank 1 on {int((walk.rank == 1).sum())}, pseudoinverse on {int(walk.singular.sum())}), "
        f"largest ‖J⁺v‖ {walk.step_norm.max():.0f}, final u = {walk.q[-1, 0]:.3f}"
    )
    announce(out)
    return out


if __name__ == "__main__":
    main()
