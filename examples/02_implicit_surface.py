"""02 · One torus, two representations: the seed's implicit and parametric walks side by side.

The torus of radii R = 1 and r = 0.4 is given twice (Ratliff 2014, Sections 2 and 4):

- implicitly, as the zero set of g(x) = (√(x² + y²) − R)² + z² − r², walked with the Section 2.2 update
  x ← x − ε_t V⊥V⊥ᵀ∇ψ (``rmptree.surfaces.walk_implicit``, Euler, no re-projection);
- parametrically, as φ(u, v) = ((R + r cos v) cos u, (R + r cos v) sin u, r sin v), walked with Eq. 8,
  q ← q + ε_t J⁺v, which runs as a tree's natural-gradient descent (``walk_parametric``).

Both follow the same ambient potential ψ(x) = ½‖x − goal‖² from the same start. The seed says they trace the
same path to first order in the step; the implicit walk also drifts off the torus (footnote 3), which the
parametric one cannot do. Plots: the drift ‖g‖ of each, their gap at equal arc length, ψ, and ‖v‖ (in x for
the implicit walk, in q for the parametric one: each measures its step where it steps).

Run it with ``rmptree demo implicit-surface`` (or ``python examples/02_implicit_surface.py``), then open
``.venv/bin/rerun logs/implicit_surface.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree import surfaces
from rmptree.record import Recorder, announce, default_log_dir

# 1. The torus (m), the goal and the start.
R_MAJOR, R_MINOR = 1.0, 0.4
GOAL = np.array([1.0, 1.3, 0.9])  # off the torus: the walks stop where ∇ψ is normal to it
Q0 = np.array([-2.4, -1.0])  # (u, v): the walk wraps a third of the way round, over the top
STEP = 0.02  # ε (m in x for the implicit walk, rad in q for the parametric one)
MAX_STEPS = 2000  # they converge in about 630 (implicit) and 740 (parametric) steps
EVERY = 2

IMPLICIT_COLOR, PARAMETRIC_COLOR = [230, 120, 20], [30, 110, 220]


def g_value(x):
    rho = np.hypot(x[0], x[1])
    return np.array([(rho - R_MAJOR) ** 2 + x[2] ** 2 - R_MINOR**2])


def g_jacobian(x):
    rho = np.hypot(x[0], x[1])
    c = 2.0 * (rho - R_MAJOR) / rho  # the torus never meets the z-axis, where ρ = 0
    return np.array([[c * x[0], c * x[1], 2.0 * x[2]]])


def phi_value(q):
    u, v = q
    w = R_MAJOR + R_MINOR * np.cos(v)
    return np.array([w * np.cos(u), w * np.sin(u), R_MINOR * np.sin(v)])


def phi_jacobian(q):
    u, v = q
    w = R_MAJOR + R_MINOR * np.cos(v)
    return np.array(
        [
            [-w * np.sin(u), -R_MINOR * np.sin(v) * np.cos(u)],
            [w * np.cos(u), -R_MINOR * np.sin(v) * np.sin(u)],
            [0.0, R_MINOR * np.cos(v)],
        ]
    )


IMPLICIT = rt.maps.Function(g_value, g_jacobian, input_dim=3, output_dim=1, name="torus_implicit")
PARAMETRIC = rt.maps.Function(phi_value, phi_jacobian, input_dim=2, output_dim=3, name="torus")


def potential(x) -> float:
    return 0.5 * float((x - GOAL) @ (x - GOAL))


def gradient(x):
    return x - GOAL


# 2. The run (no recording): what the tests check.
def run(steps: int = MAX_STEPS, callback=None) -> tuple[surfaces.ImplicitWalk, surfaces.ParametricWalk]:
    implicit = surfaces.walk_implicit(
        IMPLICIT, phi_value(Q0), gradient, potential=potential, step=STEP, max_steps=steps
    )
    parametric = surfaces.walk_parametric(
        PARAMETRIC, Q0, gradient, potential=potential, step=STEP, max_steps=steps, callback=callback
    )
    return implicit, parametric


def gaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each point of path a, its distance to the point of path b at the same arc length (NaN past b's end:
    the walks move at different speeds, and a shortened run may stop one before the other gets there)."""
    s = surfaces.arc_length(a)
    out = np.linalg.norm(a - surfaces.resample_by_arc_length(b, s), axis=1)
    return np.where(s <= surfaces.arc_length(b)[-1] + 1e-12, out, np.nan)


# 3. The recording: the torus, goal and start once; per recorded step each walk's point and path, the
# parameter path (u, v), and the plots.
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    import rerun as rr  # the mesh and 2-D views are not among Recorder's helpers

    out = Path(out) if out is not None else default_log_dir() / "implicit_surface.rrd"
    if out.is_dir():
        out = out / "implicit_surface.rrd"
    results = {}  # the tree's NaturalGradient at every parametric step, for the leaf plots

    implicit, parametric = run(
        MAX_STEPS if steps is None else steps, lambda t, q, res: results.update({t: res})
    )
    gap = gaps(implicit.path, parametric.path)
    drift_param = np.abs([g_value(x)[0] for x in parametric.path])

    with Recorder(out, app_id="rmptree_implicit_surface", every=EVERY) as rec:
        rec.log_tree(parametric.tree)
        verts, tris = surfaces.surface_mesh(
            PARAMETRIC, np.linspace(-np.pi, np.pi, 97), np.linspace(-np.pi, np.pi, 41)
        )
        rec.log(
            "world/torus",
            rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, albedo_factor=[180, 180, 190, 110]),
            static=True,
        )
        rec.points("world/goal", GOAL, radii=0.04, colors=[[40, 180, 60]], labels=["goal"], static=True)
        rec.points(
            "world/start", phi_value(Q0), radii=0.03, colors=[[120, 120, 120]], labels=["start"], static=True
        )
        rec.text("description", f"```\n{__doc__.strip()}\n```")  # symbols render only in a code block

        # One step index for both walks; each is drawn until its own last step.
        for k in range(max(len(implicit), len(parametric))):
            if k < len(parametric) and (rec.due(k) or k == len(parametric) - 1):
                x = parametric.path[k]
                rec.log_step(k, None, parametric.q[k], None, results[k], force=True)
                rec.points(
                    "world/parametric/point", x, radii=0.025, colors=[PARAMETRIC_COLOR], labels=["parametric"]
                )
                rec.trail("world/parametric/path", x, colors=[PARAMETRIC_COLOR])
                rec.log("params/path", rr.LineStrips2D([parametric.q[: k + 1]], colors=[PARAMETRIC_COLOR]))
                rec.scalars(
                    {
                        "drift/parametric": drift_param[k],
                        "potential/parametric": parametric.potential[k],
                        "step_norm/parametric": parametric.step_norm[k],
                    },
                    prefix="plots",
                )
            if k < len(implicit) and (rec.due(k) or k == len(implicit) - 1):
                x = implicit.path[k]
                rec.set_time(step=k)
                rec.points(
                    "world/implicit/point", x, radii=0.025, colors=[IMPLICIT_COLOR], labels=["implicit"]
                )
                rec.trail("world/implicit/path", x, colors=[IMPLICIT_COLOR])
                rec.scalars(
                    {
                        "drift/implicit": implicit.drift[k],
                        "potential/implicit": implicit.potential[k],
                        "step_norm/implicit": implicit.step_norm[k],
                    },
                    prefix="plots",
                )
                if np.isfinite(gap[k]):
                    rec.scalar("plots/gap_at_equal_arc_length", gap[k])

    print(
        f"implicit-surface: implicit walk {implicit.iterations} steps (converged: {implicit.converged}), "
        f"parametric walk {parametric.iterations} steps (converged: {parametric.converged}); "
        f"largest gap at equal arc length {np.nanmax(gap):.4f} m, implicit drift up to ‖g‖ = "
        f"{implicit.drift.max():.4f} (parametric {drift_param.max():.1e})"
    )
    announce(out)
    return out


if __name__ == "__main__":
    main()
