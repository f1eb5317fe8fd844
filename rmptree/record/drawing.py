"""Drawing on a recording: points, lines, arrows, circles, ellipses, text, the leaves' root-space geometry and
the viewer layout."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import ShapeError
from .errors import RecorderError
from .geometry import PALETTE, compress, ellipse_points, lift3, quaternion_xyzw

# What the viewer's fonts (Inter, JetBrains Mono) draw: ASCII, Latin-1, Greek and box drawing; the rest of the
# seed's notation is spelled out, anything else becomes "?".
_SPELLED = {
    "⊥": "_perp", "∥": "_par", "ᵀ": "^T", "⁺": "^+", "⁻": "^-", "¹": "1", "∇": "grad ", "‖": "||",
    "←": "<-", "→": "->", "≤": "<=", "≥": ">=", "≈": "~", "≠": "!=", "·": ".", "−": "-", "∈": "in",
    "×": "x", "√": "sqrt", "∂": "d", "Σ": "sum ", "∑": "sum ", "ẋ": "xdot", "ẍ": "xddot", "q̇": "qdot",
    "q̈": "qddot", "–": "-", "—": "-", "’": "'", "“": '"', "”": '"', "…": "...", "°": " deg", "µ": "u",
}  # fmt: skip


def _drawable(ch: str) -> bool:
    o = ord(ch)
    return o < 0x80 or ch in "\n\t" or 0xA0 <= o < 0x100 or 0x391 <= o <= 0x3C9 or 0x2500 <= o <= 0x257F


def viewer_text(text: str) -> str:
    """``text`` with every character the viewer cannot draw spelled out in ASCII (ᵀ → ^T, ⊥ → _perp, ...),
    superscripts and subscripts by their compatibility forms (² → 2), the rest "?"."""
    import unicodedata

    for k, v in _SPELLED.items():
        if k in text:
            text = text.replace(k, v)
    if all(_drawable(c) for c in text):
        return text
    out = []
    for c in text:
        if _drawable(c):
            out.append(c)
            continue
        plain = "".join(
            d for d in unicodedata.normalize("NFKD", c) if _drawable(d) and not unicodedata.combining(d)
        )
        out.append(plain or "?")
    return "".join(out)


def entity_path(path: str | Sequence[str]) -> str | list[str]:
    """An entity path as rerun takes it: a string as is, a sequence as a list of its parts (str)."""
    # A list of parts lets rerun escape characters such as '#' (the tree's suffix for repeated names).
    return path if isinstance(path, str) else [str(p) for p in path]


class DrawingMixin:
    """The :class:`~rmptree.record.Recorder` methods that draw (they use the recorder's stream)."""

    def log(self, entity: str | Sequence[str], archetype, *, static: bool = False) -> None:
        """Log any rerun archetype at the current time (or as static)."""
        self._check_open()
        self.rec.log(entity_path(entity), archetype, static=static)

    def text(self, entity: str | Sequence[str], text: str, *, static: bool = True) -> None:
        """A markdown document, with the characters the viewer's fonts lack spelled out (:func:`viewer_text`):
        the viewer (0.41) panics on a glyph its fonts do not have."""
        self.log(entity, self._rr.TextDocument(viewer_text(text), media_type="text/markdown"), static=static)

    def log_leaf_geometry(
        self,
        result,
        origin=None,
        *,
        force_scale: float = 0.1,
        metric_scale: float = 0.05,
        entity: str = "tree",
    ) -> None:
        """Each leaf's share of ``result`` drawn at ``origin`` (default: the root point q), for a root that is
        the plane or space (dimension 2 or 3): ``tree/<leaf path>/force`` an arrow along the root force
        Jᵀ(f − MJ̇ẋ) of length force_scale·log(1 + ‖f‖), and ``tree/<leaf path>/metric`` the root metric JᵀMJ
        as an ellipse (2-D, :func:`ellipse_points`) or ellipsoid (3-D) of semi-axes metric_scale·log(1 + λᵢ).
        """
        self._check_open()
        rr = self._rr
        origin = np.asarray(result.q if origin is None else origin, dtype=float)
        dim = origin.shape[0]
        if dim not in (2, 3):
            raise RecorderError(
                f"log_leaf_geometry draws in the plane or space; this root has dimension {dim}"
            )
        o3 = lift3(origin)
        for i, term in enumerate(self._terms(result, root=True)):
            base = [entity, *term.path.split("/")]
            color = PALETTE[i % len(PALETTE)]
            f = np.asarray(term.root_force, dtype=float)
            norm = float(np.linalg.norm(f))
            vec = f * (force_scale * float(compress(norm)) / norm) if norm > 0 else np.zeros_like(f)
            self.rec.log(base + ["force"], rr.Arrows3D(origins=o3, vectors=lift3(vec), colors=[color]))
            M = np.asarray(term.root_metric, dtype=float)
            if dim == 2:
                outline = lift3(ellipse_points(origin, M, metric_scale))
                self.rec.log(base + ["metric"], rr.LineStrips3D([outline], colors=[color], radii=0.005))
            else:
                lam, V = np.linalg.eigh(0.5 * (M + M.T))
                if np.linalg.det(V) < 0:
                    V[:, 0] = -V[:, 0]
                half = np.maximum(metric_scale * compress(lam), 1e-4)  # a flat ellipsoid still shows
                self.rec.log(
                    base + ["metric"],
                    rr.Ellipsoids3D(
                        centers=o3,
                        half_sizes=[half],
                        quaternions=[rr.Quaternion(xyzw=quaternion_xyzw(V))],
                        colors=[color],
                    ),
                )

    def points(
        self, entity, positions, *, radii=0.03, colors=None, labels=None, static: bool = False
    ) -> None:
        """Points (N, 2) or (N, 3); planar ones lie in z = 0. ``radii`` in the scene's units (m)."""
        self.log(
            entity,
            self._rr.Points3D(lift3(positions), radii=radii, colors=colors, labels=labels),
            static=static,
        )

    def line_strips(
        self, entity, strips, *, radii=0.01, colors=None, labels=None, static: bool = False
    ) -> None:
        """Polylines: a list of (N, 2) or (N, 3) arrays (or one array)."""
        if isinstance(strips, np.ndarray) and strips.ndim == 2:
            strips = [strips]
        self.log(
            entity,
            self._rr.LineStrips3D([lift3(s) for s in strips], radii=radii, colors=colors, labels=labels),
            static=static,
        )

    def trail(self, entity, point, *, radii=0.01, colors=None) -> None:
        """Append a point to the path drawn at ``entity`` and log the path so far as one line strip.

        Each call re-sends the whole path (rerun shows the latest value of an entity), so the data grows as
        the square of the calls: call it at a display rate (e.g. on :meth:`log_step`'s steps), not per step.
        """
        pts = self._trails.setdefault(entity if isinstance(entity, str) else "/".join(entity), [])
        pts.append(lift3(point)[0])
        self.line_strips(entity, np.asarray(pts), radii=radii, colors=colors)

    def arrows(
        self, entity, origins, vectors, *, colors=None, labels=None, radii=None, static: bool = False
    ) -> None:
        """Arrows from ``origins`` along ``vectors`` (N, 2) or (N, 3)."""
        self.log(
            entity,
            self._rr.Arrows3D(
                origins=lift3(origins), vectors=lift3(vectors), colors=colors, labels=labels, radii=radii
            ),
            static=static,
        )

    def circles(
        self,
        entity,
        centers,
        radii,
        *,
        colors=None,
        labels=None,
        line_radii=0.01,
        segments: int = 64,
        static: bool = False,
    ) -> None:
        """Circles of the given radii in the z = 0 plane (around 3-D centres: in their horizontal plane)."""
        C = lift3(centers)
        r = np.broadcast_to(np.asarray(radii, dtype=float), (C.shape[0],))
        a = np.linspace(0.0, 2.0 * np.pi, segments + 1)
        ring = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
        self.line_strips(
            entity,
            [c + ri * ring for c, ri in zip(C, r, strict=True)],
            radii=line_radii,
            colors=colors,
            labels=labels,
            static=static,
        )

    def ellipses(
        self,
        entity,
        centers,
        metrics,
        *,
        scale: float = 0.1,
        colors=None,
        labels=None,
        line_radii=0.005,
        static: bool = False,
    ) -> None:
        """Ellipses drawing 2×2 PSD metrics at planar centres (semi-axes scale·log(1 + λᵢ), see
        :func:`ellipse_points`). ``metrics``: (N, 2, 2) or one 2×2 matrix."""
        C = np.atleast_2d(np.asarray(centers, dtype=float))
        Ms = np.asarray(metrics, dtype=float).reshape(-1, 2, 2)
        if Ms.shape[0] != C.shape[0]:
            raise ShapeError(f"ellipses: {C.shape[0]} centres but {Ms.shape[0]} metrics")
        self.line_strips(
            entity,
            [ellipse_points(c[:2], M, scale) for c, M in zip(C, Ms, strict=True)],
            radii=line_radii,
            colors=colors,
            labels=labels,
            static=static,
        )
