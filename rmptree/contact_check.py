"""Did the robot touch anything? An independent contact check on the robot's collision meshes.

The avoidance leaves see the robot as collision spheres; this check sees it as the URDF's collision meshes,
so a rollout can say whether, where and how deeply the real geometry touched (``rollout(..., contact=...)``).

Geometry, built once:

- each link's collision meshes are split into connected pieces, and each piece becomes the python-fcl
  ``Convex`` of its convex hull. A convex polytope is a solid in fcl (a BVH mesh is a hollow shell, which
  misses a link wholly inside an obstacle and reports −1 for any overlap), its signed distance comes out
  right on both sides, and it is faster.
  On the Panda every piece is convex: each hull lies within 0.35 mm of its link mesh, and each finger is
  four convex blocks. A piece that is not convex (hull volume above its own by more than
  ``convex_tolerance`` [m] × hull area) is still replaced by its hull, which over-approximates it (a contact
  is never missed, one may be reported early), with a warning naming the link. A flat piece (a stray
  triangle, a planar patch: no hull for qhull) is thickened to ``FLAT`` = 0.1 mm first;
- obstacles, as their kind gives them (``Obstacle.solid()``, :mod:`rmptree.world.solid`): boxes, cylinders
  and capsules become fcl primitives; a mesh's pieces (a ``Mesh``, or the ``collision_mesh()`` of a kind of
  your own) become ``Convex`` hulls when convex, BVH meshes otherwise; a kind without a solid is refused,
  with the kind named. A sphere (and a capsule of zero length) is not given to fcl, whose
  sphere-to-polytope signed distance took 20 s with the centre on a hull vertex: it is computed here
  exactly (the nearest face plane inside; outside, the nearest face foot or edge point). A plane is not
  given to fcl either (its Halfspace crashes): min
  over the hull vertices v of (v − p)·n̂, exact.

Each check reads every obstacle's pose again, and rebuilds an obstacle's geometry when its shape changed (a
radius, a size) or the world's set of obstacles did (added, removed). Broad phase: each piece's bounding
sphere (centre c, radius ρ); the world's exact signed distance of c to an obstacle, minus ρ, bounds the
pair's distance from below, and pairs are computed in order of that bound until it exceeds the closest
distance found (and 0, and ``margin``): far pairs cost one entry of a vectorised table, and the minimum is
still exact.

Signed distance and depth [m]: for a separated pair, the distance between the solids (fcl's GJK: within
1e-4 m of brute-force references, ~1e-5 m typically; exact for spheres and planes). For an overlapping
pair, minus the penetration depth: the length of the shortest translation that separates the two solids
(fcl's EPA on the convex pair: within ~3e-6 m of a support-function reference, shallow or deep; exact for
spheres and planes). ``fcl.collide`` is asked too whenever a pair comes within 0.1 mm, and a contact it
reports counts even where the distance said otherwise. Its own depths (libccd's MPR) can be
centimetres off, so they serve only where no signed distance exists: against a non-convex mesh obstacle (a BVH),
whose depth is therefore an estimate (the largest depth of fcl's triangle contacts; a lower bound from the
vertices when one solid lies wholly inside the other).

Cost per check: the broad phase keeps a few exact pair queries (fcl's GJK/EPA on convex pieces) besides one
vectorised table of the world's distances to the pieces' centres; a BVH mesh obstacle costs more per near
piece.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._validate import positive, vector
from .errors import NotSupportedError, ParameterError, RobotError
from .world import World
from .world.solid import solid_of, unsupported

_COLLIDE_BELOW = 1e-4  # [m]: pairs closer than this are also asked of fcl.collide
_ZERO_LENGTH = 1e-9  # [m]: a capsule this short is handled as the sphere it is (not given to fcl)


@dataclass(frozen=True)
class Contact:
    """The first contact of a rollout: at ``time`` [s], ``link`` touched ``obstacle`` ``depth`` [m] deep."""

    time: float
    link: str
    obstacle: str
    depth: float


# m: a link fixed to the world within this of a static obstacle's surface, either side, stands on it
# (ContactChecker); one that goes deeper into it is in collision with it.
SUPPORT = 2e-3


@dataclass(frozen=True, eq=False)
class ContactReport:
    """One check. ``clearance`` [m]: the smallest signed distance over all (link, obstacle) pairs (negative when
    penetrating; inf with no obstacle); ``in_contact``: clearance ≤ 0; ``link``, ``obstacle``: the closest (or
    deepest) pair; ``depth`` [m]: its penetration depth (−clearance) when in contact, else 0.

    ``distances`` (links × obstacles) [m]: each pair's signed distance where it was computed, NaN where the
    broad phase skipped it (its distance is then known to exceed ``clearance``, and ``margin``); ``links`` and
    ``obstacles`` name its rows and columns. ``pairs`` counts the exact pair queries made.
    """

    clearance: float
    in_contact: bool
    link: str | None
    obstacle: str | None
    depth: float
    distances: np.ndarray = field(repr=False)
    links: tuple[str, ...] = field(repr=False)
    obstacles: tuple[str, ...] = field(repr=False)
    pairs: int = 0

    def distance(self, link: str, obstacle: str) -> float:
        """The signed distance [m] of one pair (NaN if the broad phase skipped it)."""
        try:
            return float(self.distances[self.links.index(link), self.obstacles.index(obstacle)])
        except ValueError:
            raise ParameterError(
                f"ContactReport: no pair ({link!r}, {obstacle!r}); links {list(self.links)}, "
                f"obstacles {list(self.obstacles)}"
            ) from None


@dataclass
class _Part:
    """A convex piece of a link's collision geometry, in the link frame, with what exact point distances need:
    its face planes, each face's three in-plane edge planes, and its edges."""

    link: int  # index into ContactChecker.links
    frame: int  # pinocchio frame id
    vertices: np.ndarray  # (V, 3) [m] hull vertices
    normals: np.ndarray  # (F, 3) outward unit face normals
    offsets: np.ndarray  # (F,) [m]: inside ⇔ normals @ x ≤ offsets
    rims: np.ndarray  # (3F, 3) unit in-plane normals of each face's edges, pointing out of the face
    rim_offsets: np.ndarray  # (3F,) [m]: a face's foot point lies in it ⇔ rims @ x ≤ rim_offsets (its 3 rows)
    edge_start: np.ndarray  # (E, 3) [m] the hull's edges: start, unit direction, length
    edge_dir: np.ndarray  # (E, 3)
    edge_length: np.ndarray  # (E,) [m]
    center: np.ndarray  # (3,) [m] bounding-sphere centre
    radius: float  # [m] bounding-sphere radius
    obj: object  # fcl.CollisionObject

    @classmethod
    def of(cls, link: int, frame: int, hull, obj) -> _Part:
        V = np.asarray(hull.vertices, dtype=float)
        T = np.asarray(hull.triangles, dtype=float)  # (F, 3, 3), counter-clockwise seen from outside
        n = np.asarray(hull.face_normals, dtype=float)
        rims = np.cross(np.roll(T, -1, axis=1) - T, n[:, None, :])  # edge k: from corner k to corner k + 1
        rims /= np.linalg.norm(rims, axis=2, keepdims=True)
        edges = np.asarray(hull.edges_unique)
        a, b = V[edges[:, 0]], V[edges[:, 1]]
        length = np.linalg.norm(b - a, axis=1)
        c = (V.min(axis=0) + V.max(axis=0)) / 2.0
        return cls(
            link,
            frame,
            V,
            n,
            np.einsum("fi,fi->f", n, T[:, 0]),
            rims.reshape(-1, 3),
            np.einsum("fki,fki->fk", rims, T).ravel(),
            a,
            (b - a) / length[:, None],
            length,
            c,
            float(np.linalg.norm(V - c, axis=1).max()),
            obj,
        )


@dataclass
class _Piece:
    """An obstacle, or a connected piece of a mesh obstacle, as the check evaluates it."""

    obstacle: int  # world index
    how: str  # "sphere", "plane", "fcl" (a convex fcl shape) or "bvh" (a non-convex mesh piece)
    obj: object = None  # fcl.CollisionObject for "fcl" and "bvh"
    mesh: object = None  # the trimesh piece (mesh frame) for "bvh"
    radius: float = 0.0  # [m] for "sphere"


FLAT = 1e-4  # m: the thickness given to a collision piece that has none (a stray triangle, a flat patch)


def _hull(fcl, mesh):
    """(hull mesh, fcl.Convex, thickened) of a trimesh mesh. A piece thinner than ``FLAT`` along some direction (its
    points coplanar or collinear, which qhull refuses) is first thickened to ``FLAT`` along it."""
    import trimesh

    points = np.asarray(mesh.vertices, dtype=float)
    centred = points - points.mean(axis=0)
    axes = np.linalg.eigh(centred.T @ centred)[1]  # principal directions, as columns
    for u in axes.T:
        if np.ptp(points @ u) < FLAT:
            points = np.concatenate([points + 0.5 * FLAT * u, points - 0.5 * FLAT * u])
    thickened = len(points) > len(mesh.vertices)
    hull = trimesh.convex.convex_hull(points) if thickened else mesh.convex_hull
    faces = np.column_stack([np.full(len(hull.faces), 3), hull.faces]).ravel()
    return hull, fcl.Convex(np.asarray(hull.vertices, dtype=float), len(hull.faces), faces), thickened


def _pieces(trimesh, vertices, faces):
    mesh = trimesh.Trimesh(np.asarray(vertices, dtype=float), np.asarray(faces), process=True)
    return mesh.split(only_watertight=False)


# (hull, fcl.Convex, thickened, excess) per piece of a link's collision mesh, by the mesh (link_meshes caches
# those per URDF): splitting and hulling a robot's meshes is a checker's main cost, paid once per process.
_HULLS: dict[int, tuple[object, list]] = {}


def _link_hulls(fcl, trimesh, robot_name: str, link: str, mesh) -> list:
    """The convex pieces of one link's collision ``mesh`` (a LinkMesh), computed once per mesh."""
    cached = _HULLS.get(id(mesh))
    if cached is not None and cached[0] is mesh:
        return cached[1]
    out = []
    for piece in _pieces(trimesh, mesh.vertices, mesh.triangles):
        try:
            hull, convex, thickened = _hull(fcl, piece)
        except Exception as exc:  # qhull on a degenerate piece
            raise RobotError(
                f"{robot_name}: link {link!r}: no convex hull of a collision piece: {exc}"
            ) from exc
        out.append((hull, convex, thickened, 0.0 if thickened else _excess(piece, hull)))
    _HULLS[id(mesh)] = (mesh, out)  # the mesh held, so its id is not reused
    return out


def _excess(piece, hull) -> float:
    """The hull's volume beyond the piece's, per hull area [m]: ~0 for a convex piece."""
    if not piece.is_watertight:
        return math.inf
    return max(0.0, (hull.volume - abs(piece.volume)) / hull.area)


class ContactChecker:
    """Contact between a robot's collision meshes and a World's obstacles: ``checker.check(q)``.

    ``links``: the link names to check (default: every link with collision geometry); ``margin`` [m]: pairs
    whose broad-phase bound is below it are computed exactly even when farther than the closest pair (so that
    ``ContactReport.distances`` holds them); ``convex_tolerance`` [m]: see the module docstring.

    Pairs not judged (``excluded``, {(link, obstacle): why}): those in ``allowed`` ((link, obstacle name)
    pairs), and with ``supports`` the support a robot stands on: a link fixed to the world (moved by no joint,
    the base) within :data:`SUPPORT` of a static obstacle when that obstacle is first seen (a table top, a floor
    plane). Their distances are NaN in the reports; a moving obstacle is never a support.
    """

    def __init__(
        self,
        robot,
        world,
        links=None,
        *,
        margin: float = 0.0,
        convex_tolerance: float = 2e-4,
        allowed=(),
        supports: bool = True,
    ):
        import fcl  # imported here: the checker is optional, and trimesh costs 0.9 s to import
        import trimesh

        from ._pinocchio import pinocchio
        from .record.meshes import link_meshes

        if not isinstance(world, World):
            raise ParameterError(f"ContactChecker needs an rmptree World, got {type(world).__name__}")
        self.robot, self.world = robot, world
        self.margin = positive(margin, "ContactChecker margin", allow_zero=True)
        self.allowed = {(str(link), str(obstacle)) for link, obstacle in allowed}
        self.supports = bool(supports)
        self.excluded: dict[tuple[str, str], str] = {}
        tol = positive(convex_tolerance, "ContactChecker convex_tolerance", allow_zero=True)
        self._fcl, self._trimesh, self._pin = fcl, trimesh, pinocchio()
        self._request = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=True)
        self._collide_request = fcl.CollisionRequest(num_max_contacts=100, enable_contact=True)
        meshes = link_meshes(robot, collision=True)
        if not meshes:
            raise RobotError(
                f"{robot.name}: no collision meshes (the robot has no URDF with collision geometry)"
            )
        if links is None:
            names = [n for n in meshes if robot.model.existFrame(n)]
        else:
            names = [links] if isinstance(links, str) else list(links)
            for name in names:
                robot.frame_id(name)  # UnknownFrameError with the closest names
                if name not in meshes:
                    raise RobotError(
                        f"{robot.name}: link {name!r} has no collision geometry; links with some: {list(meshes)}"
                    )
        self.links = tuple(names)
        self.geometry: dict[str, str] = {}
        self._parts: list[_Part] = []
        hulled: list[str] = []  # links with a non-convex piece
        for li, name in enumerate(self.links):
            frame = robot.frame_id(name)
            pieces = _link_hulls(fcl, trimesh, robot.name, name, meshes[name])
            loose: list[str] = []
            flat = 0
            for hull, convex, thickened, excess in pieces:
                flat += thickened
                if excess > tol:
                    loose.append(f"{excess * 1e3:.2g} mm" if math.isfinite(excess) else "not watertight")
                self._parts.append(_Part.of(li, frame, hull, fcl.CollisionObject(convex, fcl.Transform())))
            self.geometry[name] = f"{len(pieces)} convex hull{'s' if len(pieces) > 1 else ''}"
            if flat:
                self.geometry[name] += f" ({flat} of a flat piece, {FLAT * 1e3:g} mm thick)"
            if loose:
                self.geometry[name] += f" ({len(loose)} over a non-convex piece: {', '.join(loose)})"
                hulled.append(name)
        if hulled:  # one line for the robot, the details per link in ``geometry``
            warnings.warn(
                f"ContactChecker: {robot.name}: {len(hulled)} link(s) have non-convex collision pieces, checked by "
                f"their convex hulls (a contact is never missed, one may be reported early): {', '.join(hulled)}; "
                "checker.geometry gives the excess thickness per link",
                stacklevel=2,
            )
        self._data = robot.model.createData()  # its own: the robot's shared kinematic state stays valid
        self._frames = sorted({p.frame for p in self._parts})
        self._part_frame = np.array([self._frames.index(p.frame) for p in self._parts], dtype=np.intp)
        self._link_starts = np.searchsorted([p.link for p in self._parts], np.arange(len(self.links)))
        self._centers = np.array([p.center for p in self._parts])
        self._radii = np.array([p.radius for p in self._parts])
        self._vertices = np.concatenate([p.vertices for p in self._parts])
        self._vertex_part = np.repeat(np.arange(len(self._parts)), [len(p.vertices) for p in self._parts])
        self._vertex_starts = np.searchsorted(self._vertex_part, np.arange(len(self._parts)))
        self._ids: tuple[int, ...] | None = None
        self._keys: list = []
        self._part_link = np.array([p.link for p in self._parts], dtype=np.intp)
        self._fixed = [li for li, name in enumerate(self.links) if robot.frame_on_joint(name)[0] == 0]
        self._skip: np.ndarray | None = None  # (links, obstacles) bool: pairs not judged
        self._judged_ids: tuple[int, ...] | None = None
        self._sync()  # the obstacles' pieces, and the pairs not judged (``excluded``), known from the start

    # -- obstacles -------------------------------------------------------------------------------------------

    def _solid_key(self, o) -> tuple:
        """(type, sizes, id of the mesh, the solid) of the obstacle's solid: its pieces are built again when
        the first three change (the solid is held so that its mesh's id is not reused meanwhile)."""
        s = solid_of(o, "ContactChecker", NotSupportedError)
        return (s.type, s.size, id(s.mesh), s)

    def _build(self, k: int, o, key) -> list[_Piece]:
        fcl = self._fcl
        kind, size, _, s = key
        if kind == "sphere" or (kind == "capsule" and size[1] < _ZERO_LENGTH):
            return [_Piece(k, "sphere", radius=size[0])]
        if kind == "plane":
            return [_Piece(k, "plane")]
        if kind == "box":
            return [_Piece(k, "fcl", fcl.CollisionObject(fcl.Box(*size), fcl.Transform()))]
        if kind == "capsule":
            return [_Piece(k, "fcl", fcl.CollisionObject(fcl.Capsule(*size), fcl.Transform()))]
        if kind == "cylinder":
            return [_Piece(k, "fcl", fcl.CollisionObject(fcl.Cylinder(*size), fcl.Transform()))]
        if kind != "mesh":
            raise unsupported(o, s, "ContactChecker", NotSupportedError)
        out = []
        g = s.mesh
        for piece in _pieces(self._trimesh, g.vertices, g.faces):
            hull, convex, _ = _hull(fcl, piece)
            if _excess(piece, hull) <= 1e-9 * max(1.0, float(np.ptp(hull.vertices))):
                out.append(_Piece(k, "fcl", fcl.CollisionObject(convex, fcl.Transform())))
                continue
            bvh = fcl.BVHModel()
            bvh.beginModel(len(piece.vertices), len(piece.faces))
            bvh.addSubModel(np.asarray(piece.vertices, dtype=float), np.asarray(piece.faces, dtype=np.int32))
            bvh.endModel()
            piece.contains(piece.vertices[:1])  # builds its ray tree now, not in the first check
            out.append(_Piece(k, "bvh", fcl.CollisionObject(bvh, fcl.Transform()), piece))
        return out

    def _sync(self) -> list[_Piece]:
        """The obstacles' pieces, rebuilt where the world or a shape changed, with their poses read again."""
        obstacles = self.world.obstacles
        ids = tuple(id(o) for o in obstacles)
        if ids != self._ids:
            self._ids, self._keys, self._by_obstacle = ids, [None] * len(obstacles), [[] for _ in obstacles]
        self._names = tuple(o.name for o in obstacles)
        for k, o in enumerate(obstacles):
            key = self._solid_key(o)
            if self._keys[k] is None or key[:3] != self._keys[k][:3]:
                self._keys[k], self._by_obstacle[k] = key, self._build(k, o, key)
            R, p = o.rotation, o.position
            for piece in self._by_obstacle[k]:
                if piece.obj is not None:
                    piece.obj.setRotation(R)
                    piece.obj.setTranslation(p)
        if ids != self._judged_ids:
            self._judged_ids = ids
            self._skip = self._excluded_pairs(obstacles)
        return [piece for pieces in self._by_obstacle for piece in pieces]

    def _excluded_pairs(self, obstacles) -> np.ndarray:
        """(links, obstacles) bool of the pairs not judged, and ``excluded`` with why (see the class)."""
        skip = np.zeros((len(self.links), len(obstacles)), dtype=bool)
        names = [o.name for o in obstacles]
        excluded = {}
        for li, link in enumerate(self.links):
            for k, name in enumerate(names):
                if (link, name) in self.allowed:
                    skip[li, k], excluded[(link, name)] = True, "allowed"
        static = [k for k, o in enumerate(obstacles) if getattr(o, "trajectory", None) is None]
        if self.supports and self._fixed and static:
            pin, model, data = self._pin, self.robot.model, self._data
            pin.framesForwardKinematics(model, data, self.robot.q0)  # fixed links: any q
            for li in self._fixed:
                for k in static:
                    d = self._fixed_distance(li, obstacles[k], self._by_obstacle[k], data)
                    if abs(d) <= SUPPORT and not skip[li, k]:
                        skip[li, k] = True
                        excluded[(self.links[li], names[k])] = (
                            f"support: the fixed {self.links[li]} stands on it"
                        )
        self.excluded = excluded
        return skip

    def _fixed_distance(self, li: int, o, pieces, data) -> float:
        """The signed distance [m] of fixed link ``li``'s mesh to obstacle ``o`` (its ``pieces``), exact."""
        best = math.inf
        for part in (p for p in self._parts if p.link == li):
            T = np.array(data.oMf[part.frame].homogeneous)
            R, p = T[:3, :3], T[:3, 3]
            part.obj.setRotation(R)
            part.obj.setTranslation(p)
            for piece in pieces:
                if piece.how == "plane":  # the hull's lowest vertex: exact for a convex piece
                    d = float(np.min((part.vertices @ R.T + p - o.position) @ o.rotation[:, 2]))
                else:
                    d = self._pair(part, R, p, piece, o, 0.0)[0]
                best = min(best, d)
        return best

    # -- the check -------------------------------------------------------------------------------------------

    def check(self, q) -> ContactReport:
        """The contact report at configuration q (dof,) (rad or m), against the world as it is now."""
        q = vector(q, "ContactChecker.check q", self.robot.dof)
        pieces = self._sync()
        obstacles = self.world.obstacles
        pin, model, data = self._pin, self.robot.model, self._data
        pin.framesForwardKinematics(model, data, q)
        T = np.array([data.oMf[f].homogeneous for f in self._frames])[self._part_frame]  # T_world_link
        R, p = T[:, :3, :3], T[:, :3, 3]
        P, K = len(self._parts), len(pieces)
        table = np.full((P, K), np.nan)
        best = math.inf
        hit = np.zeros((P, K), dtype=bool)
        skip_parts = self._skip[self._part_link]  # (parts, obstacles)
        planes = [j for j, piece in enumerate(pieces) if piece.how == "plane"]
        if planes:
            vp = self._vertex_part
            Vw = np.einsum("nij,nj->ni", R[vp], self._vertices) + p[vp]
            for j in planes:
                o = obstacles[pieces[j].obstacle]
                table[:, j] = np.minimum.reduceat((Vw - o.position) @ o.rotation[:, 2], self._vertex_starts)
                table[skip_parts[:, pieces[j].obstacle], j] = np.nan
            best = float(np.nanmin(table[:, planes])) if np.isfinite(table[:, planes]).any() else math.inf
        others = [j for j, piece in enumerate(pieces) if piece.how != "plane"]
        pairs = 0
        if others:
            C = np.einsum("pij,pj->pi", R, self._centers) + p
            sd = self.world.signed_distance(C).distance  # (P, obstacles): exact, every kind at once
            cols = np.array([pieces[j].obstacle for j in others], dtype=np.intp)
            bound = sd[:, cols] - self._radii[:, None]
            bound[skip_parts[:, cols]] = np.inf  # not judged: never computed
            placed: set[int] = set()
            for flat in np.argsort(bound, axis=None, kind="stable"):
                i, jj = divmod(int(flat), len(others))
                if bound[i, jj] >= max(best, 0.0, self.margin) or not math.isfinite(bound[i, jj]):
                    break
                j = others[jj]
                if i not in placed:
                    self._parts[i].obj.setRotation(R[i])
                    self._parts[i].obj.setTranslation(p[i])
                    placed.add(i)
                o = obstacles[pieces[j].obstacle]
                d, touching = self._pair(self._parts[i], R[i], p[i], pieces[j], o, float(bound[i, jj]))
                table[i, j], hit[i, j] = d, touching
                best = min(best, d)
                pairs += 1
        return self._report(table, hit, pieces, pairs)

    def _report(self, table, hit, pieces, pairs) -> ContactReport:
        L, K = len(self.links), len(self._names)
        if table.size:  # min over each link's parts (rows in link order), each obstacle's pieces (columns)
            starts = np.searchsorted([piece.obstacle for piece in pieces], np.arange(K))
            distances = np.fmin.reduceat(np.fmin.reduceat(table, self._link_starts, axis=0), starts, axis=1)
        else:
            distances = np.full((L, K), np.nan)
        if not np.isfinite(distances).any():
            return ContactReport(math.inf, False, None, None, 0.0, distances, self.links, self._names, pairs)
        flat = int(np.nanargmin(distances))
        li, k = divmod(flat, K)
        clearance = float(distances[li, k])
        in_contact = clearance <= 0.0 or bool(hit.any())
        depth = max(0.0, -clearance) if in_contact else 0.0
        return ContactReport(
            clearance,
            in_contact,
            self.links[li],
            self._names[k],
            depth,
            distances,
            self.links,
            self._names,
            pairs,
        )

    def _pair(self, part: _Part, R, p, piece: _Piece, o, bound: float) -> tuple[float, bool]:
        """(signed distance [m], in contact) of one (part, obstacle piece) pair; R, p the part's pose, ``bound``
        the broad phase's lower bound on the distance."""
        if piece.how == "sphere":
            c = (o.position - p) @ R  # the centre in the link frame
            return _point_distance(part, c) - piece.radius, False  # exact; ≤ 0 is a contact
        fcl = self._fcl
        if piece.how == "bvh":
            return self._mesh_pair(part, R, p, piece, o)
        d = float(fcl.distance(part.obj, piece.obj, self._request, fcl.DistanceResult()))
        trusted = math.isfinite(d) and d >= -2.0 * (part.radius + o.bounding_radius)  # else not a depth
        if trusted and d >= _COLLIDE_BELOW:
            return d, False
        result = fcl.CollisionResult()
        if fcl.collide(part.obj, piece.obj, self._collide_request, result):
            if not trusted or d > 0.0:  # collide saw a contact the distance missed: take its depth
                d = -max((c.penetration_depth for c in result.contacts), default=0.0)
            return d, True
        if not trusted:  # separated, by an unknown distance: the broad phase's bound, a lower bound
            return max(bound, 0.0), False
        return d, d <= 0.0

    def _mesh_pair(self, part: _Part, R, p, piece: _Piece, o) -> tuple[float, bool]:
        """A convex part against a non-convex mesh piece (a hollow BVH in fcl): collide for the overlap, its
        triangle contacts for the depth, the vertices for one solid wholly inside the other."""
        fcl = self._fcl
        result = fcl.CollisionResult()
        if fcl.collide(part.obj, piece.obj, self._collide_request, result):
            return -max((c.penetration_depth for c in result.contacts), default=0.0), True
        d = float(fcl.distance(part.obj, piece.obj, self._request, fcl.DistanceResult()))
        Ro, po = o.rotation, o.position
        V_mesh = ((part.vertices @ R.T + p) - po) @ Ro  # the part's vertices in the mesh frame
        # Without a crossing, the part is wholly inside the mesh or wholly outside: one vertex tells.
        if piece.mesh.contains(V_mesh[:1])[0]:  # inside: its deepest vertex bounds the depth
            depth = float(self._trimesh.proximity.closest_point(piece.mesh, V_mesh)[1].max())
            return -depth, True
        W = (np.asarray(piece.mesh.vertices) @ Ro.T + po - p) @ R  # the mesh's vertices in the link frame
        if (part.normals @ W[0] - part.offsets).max() <= 0.0:  # the mesh piece lies wholly inside the part
            return float((W @ part.normals.T - part.offsets).max(axis=1).min()), True
        return d, False

    def __repr__(self) -> str:
        return (
            f"ContactChecker({self.robot.name}, {len(self.links)} links / {len(self._parts)} convex pieces, "
            f"{len(self.world)} obstacles)"
        )


def _point_distance(part: _Part, c: np.ndarray) -> float:
    """The exact signed distance [m] of a point c (link frame) to a convex part: inside, the nearest face
    plane; outside, the nearest boundary point, which is the foot of c on a face it projects into, or the
    nearest point of an edge."""
    s = part.normals @ c - part.offsets
    top = float(s.max())
    if top <= 0.0:
        return top
    F = len(s)
    into = (part.rims @ c - part.rim_offsets).reshape(F, 3).max(axis=1) <= 0.0
    faces = s[into & (s > 0.0)]
    w = c - part.edge_start
    t = np.clip(np.einsum("ei,ei->e", w, part.edge_dir), 0.0, part.edge_length)
    r = w - t[:, None] * part.edge_dir
    edge = math.sqrt(float(np.einsum("ei,ei->e", r, r).min()))
    return min(edge, float(faces.min())) if faces.size else edge
