"""A triangle-mesh obstacle: unsigned distance from python-fcl's BVH, sign from trimesh.

fcl meshes are hollow shells (a point inside a closed mesh gets the positive distance to the surface), so
the sign is decided separately:

- a watertight mesh is a solid: inside is ``trimesh.Trimesh.contains`` (ray parity), d = −‖x − w‖ there;
- a mesh that is not watertight (an open scan, a soup of triangles) has no inside: it is replaced by its
  convex hull, which is watertight, for the distance and the sign alike (``uses_hull`` says so, the repr
  shows it, and a warning is given once at construction).

fcl is asked only for the nearest triangle (``DistanceResult.b1``/``b2``: its nearest points come back in
the mesh's own frame and in an order that does not follow the arguments); the closest point on that
triangle is then computed here, exactly, for all pairs at once. Cost: one fcl call per (point, mesh) pair,
plus one trimesh ``contains`` per mesh per query: meshes are for a few large obstacles; prune them with
``max_distance``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from .checks import fmt
from .checks import pose as parse_pose
from .errors import ObstacleError
from .obstacle import Obstacle

_TINY = 1e-12  # [m]: a point this close to the surface takes the face normal


def _dot(u, v):
    return np.einsum("...i,...i->...", u, v)


def closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The closest point (M, 3) of each triangle (a, b, c) (M, 3 each) to p (M, 3) (Ericson's regions)."""
    ab, ac, ap, bp, cp = b - a, c - a, p - a, p - b, p - c
    d1, d2, d3 = _dot(ab, ap), _dot(ac, ap), _dot(ab, bp)
    d4, d5, d6 = _dot(ac, bp), _dot(ab, cp), _dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2

    def ratio(num, den):  # den > 0 wherever the region applies; guarded so no NaN arises elsewhere
        return (num / np.where(den > 0, den, 1.0))[:, None]

    total = va + vb + vc
    out = a + ab * ratio(vb, total) + ac * ratio(vc, total)  # the face interior, overwritten below
    e1, e2 = d4 - d3, d5 - d6
    regions = [  # first match wins, so apply in reverse
        ((d1 <= 0) & (d2 <= 0), a),
        ((d3 >= 0) & (d4 <= d3), b),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * ratio(d1, d1 - d3)),
        ((d6 >= 0) & (d5 <= d6), c),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * ratio(d2, d2 - d6)),
        ((va <= 0) & (e1 >= 0) & (e2 >= 0), b + (c - b) * ratio(e1, e1 + e2)),
    ]
    for mask, point in reversed(regions):
        out = np.where(mask[:, None], point, out)
    return out


def _load(mesh_or_path):
    import trimesh  # 0.9 s to import: only when a mesh is made

    if isinstance(mesh_or_path, str | Path):
        path = Path(mesh_or_path)
        if not path.is_file():
            raise ObstacleError(f"Mesh: no such file {str(path)!r}")
        try:
            loaded = trimesh.load(path, force="mesh")
        except Exception as exc:  # trimesh raises many types for an unreadable file
            raise ObstacleError(f"Mesh: cannot load {str(path)!r}: {exc}") from exc
        return loaded, str(path)
    if isinstance(mesh_or_path, trimesh.Trimesh):
        return mesh_or_path.copy(), None
    raise ObstacleError(f"Mesh: expected a trimesh.Trimesh or a file path, got {type(mesh_or_path).__name__}")


class Mesh(Obstacle):
    """Any triangle mesh (a ``trimesh.Trimesh`` or a file trimesh reads: STL, OBJ, PLY, ...) at ``pose``
    (4x4 T_world_mesh, identity if None). Signed distance: see the module docstring; n = ∇ₓd is
    (x − w)/d for the closest surface point w, the face normal on the surface itself.
    """

    kind = "mesh"

    def __init__(self, mesh_or_path, pose=None, **kwargs):
        """mesh_or_path: a trimesh.Trimesh (copied) or a path; pose (4, 4) or None. Raises ObstacleError for
        an empty mesh, non-finite vertices, or a non-watertight mesh whose convex hull is flat."""
        p, R = (np.zeros(3), np.eye(3)) if pose is None else parse_pose(pose, "Mesh.pose")
        super().__init__(p, R, **kwargs)
        mesh, self._source = _load(mesh_or_path)
        if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
            raise ObstacleError(f"{self._what('mesh')}: the mesh is empty (no faces)")
        if not np.isfinite(mesh.vertices).all():
            raise ObstacleError(f"{self._what('mesh')}: vertices contain NaN or infinity")
        self.watertight = bool(mesh.is_watertight)
        self.faces_in = len(mesh.faces)
        if self.watertight:
            if mesh.volume < 0:  # inside-out: flip so face normals point out
                mesh.invert()
        else:
            hull = self._hull(mesh)
            warnings.warn(
                f"{self._what('mesh')}: the mesh is not watertight; its convex hull is used "
                "(distance and inside test)",
                stacklevel=2,
            )
            mesh = hull
        self.uses_hull = not self.watertight
        keep = mesh.nondegenerate_faces()  # zero-area faces carry no surface
        if not keep.any():
            raise ObstacleError(f"{self._what('mesh')}: every face has zero area")
        self.geometry = mesh  # in the mesh frame
        self._triangles = np.ascontiguousarray(mesh.triangles[keep])  # (F, 3, 3)
        self._face_normals = np.ascontiguousarray(mesh.face_normals[keep])
        self._build_fcl(mesh.vertices, mesh.faces[keep])
        lo, hi = mesh.bounds
        self._center_local = (lo + hi) / 2.0
        self._radius = float(np.linalg.norm(mesh.vertices - self._center_local, axis=1).max())
        self.geometry.contains(self._center_local[None])  # builds the ray tree now, not in the first step

    def _hull(self, mesh):
        try:
            hull = mesh.convex_hull
        except Exception as exc:  # qhull on a flat or degenerate point set
            raise ObstacleError(
                f"{self._what('mesh')}: not watertight, and its convex hull fails: {exc}"
            ) from exc
        if len(hull.faces) == 0 or not hull.volume > 1e-15 * max(1.0, float(np.ptp(mesh.vertices))) ** 3:
            raise ObstacleError(
                f"{self._what('mesh')}: not watertight, and its convex hull is flat (no inside can be decided)"
            )
        return hull

    def _build_fcl(self, vertices, faces) -> None:
        import fcl

        bvh = fcl.BVHModel()
        bvh.beginModel(len(vertices), len(faces))
        bvh.addSubModel(np.asarray(vertices, dtype=float), np.asarray(faces, dtype=np.int32))
        bvh.endModel()
        # The mesh stays at the identity and points are brought into its frame, so fcl's frame
        # conventions for nearest points never matter.
        self._fcl_mesh = fcl.CollisionObject(bvh, fcl.Transform())
        # A query sphere of radius exactly 0: with 1e-12, a point on the surface came back with uninitialised
        # nearest points (~1e-310) from the signed request.
        self._fcl_point = fcl.CollisionObject(fcl.Sphere(0.0), fcl.Transform())
        self._fcl_request = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=True)
        self._fcl = fcl

    @property
    def bounding_radius(self) -> float:
        return self._radius

    def local_center(self) -> np.ndarray:
        return self._center_local

    def shape_parameters(self):
        return {"geometry": self.geometry}

    def collision_mesh(self):
        return self.geometry

    def parameters(self):
        cell = np.empty((), dtype=object)
        cell[()] = self
        return {"position": self._p, "rotation": self._R, "mesh": cell}

    def nearest_triangles(self, q: np.ndarray) -> np.ndarray:
        """The index (M,) of the triangle nearest to each point q (M, 3) of the mesh frame (fcl BVH)."""
        fcl, point, mesh, request = self._fcl, self._fcl_point, self._fcl_mesh, self._fcl_request
        tri = np.empty(len(q), dtype=np.intp)
        for i, qi in enumerate(q):
            point.setTranslation(qi)
            result = fcl.DistanceResult()
            fcl.distance(point, mesh, request, result)
            # The mesh's triangle index lands in b1 or b2 (whatever the argument order); the other is -1.
            tri[i] = max(result.b1, result.b2)
        return tri

    def local_signed_distance(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(d (M,), ∇d (M, 3)) in the mesh frame for points q (M, 3)."""
        tri = self.nearest_triangles(q)
        lost = tri < 0
        if lost.any():  # fcl found nothing: brute force over every triangle
            tri[lost] = [self._brute_nearest(qi) for qi in q[lost]]
        T = self._triangles[tri]
        w = closest_on_triangles(q, T[:, 0], T[:, 1], T[:, 2])
        diff = q - w
        u = np.sqrt(_dot(diff, diff))
        inside = self.geometry.contains(q)
        sign = np.where(inside, -1.0, 1.0)
        far = u > _TINY
        g = np.where(far[:, None], diff * (sign / np.where(far, u, 1.0))[:, None], self._face_normals[tri])
        return sign * u, g

    def _brute_nearest(self, qi) -> int:
        T = self._triangles
        w = closest_on_triangles(np.broadcast_to(qi, (len(T), 3)), T[:, 0], T[:, 1], T[:, 2])
        return int(np.argmin(_dot(w - qi, w - qi)))

    @classmethod
    def distance(cls, x, cols):
        q = np.einsum("...j,...ji->...i", x - cols["position"], cols["rotation"])
        shape = q.shape[:-1]
        qf = q.reshape(-1, 3)
        meshes = np.broadcast_to(cols["mesh"], shape).ravel()
        Rf = np.broadcast_to(cols["rotation"], shape + (3, 3)).reshape(-1, 3, 3)
        d, g = np.empty(len(qf)), np.empty((len(qf), 3))
        groups: dict[int, list[int]] = {}
        for i, m in enumerate(meshes):  # one contains() call per mesh, for all its pairs
            groups.setdefault(id(m), []).append(i)
        for idx in groups.values():
            d[idx], g[idx] = meshes[idx[0]].local_signed_distance(qf[idx])
        n = np.einsum("mij,mj->mi", Rf, g)
        return d.reshape(shape), n.reshape(shape + (3,))

    def describe(self):
        what = repr(self._source) if self._source else f"<{self.faces_in} faces>"
        parts = [what]
        if not (np.array_equal(self._R, np.eye(3)) and not self._p.any()):
            parts.append(f"pose={fmt(self.pose)}")
        if self.uses_hull:
            parts.append("uses_hull=True")
        return parts
