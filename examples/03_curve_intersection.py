"""03 · A curve as the intersection of two surfaces, walked implicitly: drift with and without re-projection.

The curve is the zero set of g: R³ → R², g(x) = (‖x‖² − 1, (x − 0.3)² + y² − 0.5²): the unit sphere cut by a
vertical cylinder, two closed loops (Ratliff 2014, Figure 1 top right). J_g has rank 2 on the curve, so the
tangent space, its null space, is a line (Section 2.1), and the Section 2.2 walk
x ← x − ε_t V⊥V⊥ᵀ∇ψ follows ψ(x) = ½‖x − goal‖² along it (``rmptree.surfaces.walk_implicit``).

Four walks from the same start with the same step ε = 0.05:

- ``euler``: the seed's update as written. It follows tangents, so it drifts off the curved loop (footnote 3):
  ‖g‖ grows to ~0.07;
- ``reprojected``: the same, pulled back onto the curve after every step by Gauss-Newton x ← x − J_g⁺g(x),
  which keeps ‖g‖ ≤ 1e-12;
- ``rk4``: the same field integrated by Runge-Kutta, which drifts less than 1e-6;
- ``parametric``: the reference, the upper loop as x = c(t) walked in t by Eq. 8 through a tree.

Run it with ``rmptree demo curve-intersection`` (or ``python examples/03_curve_intersection.py``), then open
``.venv/bin/rerun logs/curve_intersection.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rmptree as rt
from rmptree import surfaces
from rmptree.record import Recorder, announce, default_log_dir

# 1. The surfaces (m), the goal and the start.
CYL_X, CYL_R = 0.3, 0.5  # the cylinder's axis (x = 0.3, y = 0) and radius
GOAL = np.array([-0.5, 0.3, 1.2])
T0 = 0.0  # the start on the upper loop: c(0) = (0.8, 0, 0.6)
STEP = 0.05  # large enough to see the drift; every walk converges in 170-190 steps
MAX_STEPS = 1000
EVERY = 1

COLORS = {
    "euler": [230, 120, 20],
    "reprojected": [40, 170, 70],
    "rk4": [150, 80, 200],
    "parametric": [30, 110, 220],
}


def g_value(x):
    return np.array([x @ x - 1.0, (x[0] - CYL_X) ** 2 + x[1] ** 2 - CYL_R**2])


def g_jacobian(x):
    return np.array([2.0 * x, [2.0 * (x[0] - CYL_X), 2.0 * x[1], 0.0]])


def curve_value(t):
    """The upper loop: on the cylinder by construction, z = √(1 − x² − y²) > 0 puts it on the sphere."""
    c = np.cos(t[0])
    return np.array([CYL_X + CYL_R * c, CYL_R * np.sin(t[0]), np.sqrt(_z2(c))])


def curve_jacobian(t):
    s, c = np.sin(t[0]), np.cos(t[0])
    return np.array([[-CYL_R * s], [CYL_R * c], [CYL_X * CYL_R * s / np.sqrt(_z2(c))]])


def _z2(c):
    # 1 − x² − y² on the cylinder: 1 − (0.3 + 0.5c)² − 0.25(1 − c²) = 0.66 − 0.3c ≥ 0.36.
    return 1.0 - CYL_X**2 - CYL_R**2 - 2.0 * CYL_X * CYL_R * c


CURVE = rt.maps.Function(g_value, g_jacobian, input_dim=3, output_dim=2, name="sphere_and_cylinder")
LOOP = rt.maps.Function(curve_value, curve_jacobian, input_dim=1, output_dim=3, name="upper_loop")


def potential(x) -> float:
    return 0.5 * float((x - GOAL) @ (x - GOAL))


def gradient(x):
    return x - GOAL


# 2. The run (no recording): what the tests check.
def run(steps: int = MAX_STEPS, callback=None) -> dict:
    x0 = curve_value(np.array([T0]))
    common = dict(potential=potential, step=STEP, max_steps=steps)
    return {
        "euler": surfaces.walk_implicit(CURVE, x0, gradient, **common),
        "reprojected": surfaces.walk_implicit(CURVE, x0, gradient, reproject=True, **common),
        "rk4": surfaces.walk_implicit(CURVE, x0, gradient, method="rk4", **common),
        "parametric": surfaces.walk_parametric(LOOP, np.array([T0]), gradient, callback=callback, **common),
    }


# 3. The recording: the sphere, the cylinder and the exact curve once; per step each walk's point and path,
# and the plots (drift ‖g‖, the re-projection's correction, ψ and ‖v‖ for each walk).
def main(steps: int | None = None, out: str | Path | None = None) -> Path:
    import rerun as rr  # meshes are not among Recorder's helpers

    out = Path(out) if out is not None else default_log_dir() / "curve_intersection.rrd"
    if out.is_dir():
        out = out / "curve_intersection.rrd"
    results = {}  # the tree's NaturalGradient at every parametric step, for the leaf plots
    walks = run(MAX_STEPS if steps is None else steps, lambda t, q, res: results.update({t: res}))
    drift_param = np.array([np.linalg.norm(g_value(x)) for x in walks["parametric"].path])

    with Recorder(out, app_id="rmptree_curve_intersection", every=EVERY) as rec:
        rec.log_tree(walks["parametric"].tree)
        rec.text("description", f"```\n{__doc__.strip()}\n```")  # symbols render only in a code block
        a, b = np.linspace(0.0, np.pi, 33), np.linspace(-np.pi, np.pi, 65)
        sphere = surfaces.surface_mesh(
            lambda p: np.array([np.sin(p[0]) * np.cos(p[1]), np.sin(p[0]) * np.sin(p[1]), np.cos(p[0])]), a, b
        )
        cylinder = surfaces.surface_mesh(
            lambda p: np.array([CYL_X + CYL_R * np.cos(p[0]), CYL_R * np.sin(p[0]), p[1]]),
            b,
            np.linspace(-1.1, 1.1, 3),
        )
        for name, (verts, tris), color in (
            ("sphere", sphere, [170, 170, 180, 70]),
            ("cylinder", cylinder, [200, 170, 120, 70]),
        ):
            rec.log(
                f"world/{name}",
                rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, albedo_factor=color),
                static=True,
            )
        loop = np.array([curve_value(np.array([t])) for t in np.linspace(0.0, 2.0 * np.pi, 200)])
        lower = loop * np.array([1.0, 1.0, -1.0])  # the lower loop, by symmetry in z
        rec.line_strips("world/curve", [loop, lower], radii=0.004, colors=[[60, 60, 60]], static=True)
        rec.points("world/goal", GOAL, radii=0.04, colors=[[40, 180, 60]], labels=["goal"], static=True)
        rec.points(
            "world/start", loop[0], radii=0.03, colors=[[120, 120, 120]], labels=["start"], static=True
        )

        longest = max(len(w) for w in walks.values())
        for k in range(longest):
            for name, w in walks.items():
                if k >= len(w) or not (rec.due(k) or k == len(w) - 1):
                    continue
                x = w.path[k]
                if name == "parametric":
                    rec.log_step(k, None, w.q[k], None, results[k], force=True)
                    drift = drift_param[k]
                else:
                    rec.set_time(step=k)
                    drift = w.drift[k]
                rec.points(f"world/{name}/point", x, radii=0.02, colors=[COLORS[name]], labels=[name])
                rec.trail(f"world/{name}/path", x, radii=0.006, colors=[COLORS[name]])
                rec.scalars(
                    {
                        f"drift/{name}": drift,
                        f"potential/{name}": w.potential[k],
                        f"step_norm/{name}": w.step_norm[k],
                    },
                    prefix="plots",
                )
                if name == "reprojected":
                    rec.scalar("plots/reprojection_correction", w.correction[k])

    summary = ", ".join(
        f"{name} {w.iterations} steps, max ‖g‖ {np.max(w.drift):.1e}"
        for name, w in walks.items()
        if name != "parametric"
    )
    print(
        f"curve-intersection: {summary}; parametric {walks['parametric'].iterations} steps "
        f"(max ‖g‖ {drift_param.max():.1e})"
    )
    announce(out)
    return out


if __name__ == "__main__":
    main()
