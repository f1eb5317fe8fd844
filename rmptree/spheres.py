"""Collision spheres: a set of spheres per link that covers the link's collision geometry, and the tool that
fits them to a URDF's collision meshes (``rmptree spheres URDF``).

A :class:`SphereSet` holds N spheres, each on a link: its centre in that link's URDF frame (m) and its radius
(m). It is stored as JSON (see :meth:`SphereSet.save`), one entry per link, with how it was made.

The fitter (:func:`fit_link`, :func:`fit_urdf`) covers the surface of each link's collision mesh with few
spheres that bulge little out of it:

1. The solid: the mesh's closed bodies, united (manifold3d booleans), after merging the vertices that
   loaders split by normal or texture coordinate (a COLLADA mesh is otherwise cut into open pieces along its
   seams); a body that is still not closed is replaced by its convex hull (and the report says so when such
   bodies hold 1 % of the surface or more), a flat one is left out.
2. Surface samples P (seeded, area-uniform) of the link's collision mesh, the set that must be covered.
3. Candidate centres c inside the solid: points half-way (and at random fractions) along the inward ray from
   surface samples to the opposite wall, an approximation of the medial axis, plus random interior points.
   Each candidate's inscribed radius d(c) is its distance to the solid's surface.
4. For an allowed bulge δ, candidate c has radius d(c) + δ: such a sphere lies within δ of its inscribed ball,
   which is inside the solid, so it sticks out of the solid by at most δ. Greedy set cover picks the
   candidate covering the most uncovered samples until the coverage target is met.
   Picks made redundant by later ones are then dropped.
5. δ is searched: the fewest spheres over a grid of δ up to ``max_bulge``, then the smallest δ that still
   needs no more (bisection); if ``max_bulge`` needs more than ``max_spheres``, δ grows until they suffice
   (and the report says the bulge exceeds ``max_bulge`` because of the cap).
6. Touch-up: each sample is assigned to the sphere it lies deepest in, and each sphere shrinks to the farthest
   of its samples plus half a sample spacing (so the gaps between samples stay covered), if that is smaller.
7. Coverage is measured on independent samples; if it falls short of the target (greedy cover overfits its
   own samples by a few tenths of a percent), the fit is redone aiming higher.

The report gives the coverage of an independent set of surface samples (another seed), and the bulge on
points of the sphere surfaces outside the solid: their distance to the solid (max and mean), which is the
distance to the mesh for a closed mesh, and at most δ. Where convex hulls stand for open parts the notes say
so: the bulge is then measured to those hulls. Everything is seeded, so a fit is reproducible.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shlex
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ParameterError, RobotError, ShapeError, SphereFileError
from .packages import package_uri, resolve_uri, share_dirs  # noqa: F401  (share_dirs: re-exported)

FORMAT = "rmptree-spheres/1"


# --- the sphere set -------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SphereSet:
    """N collision spheres, each fixed to a link.

    ``links`` (N,): the link of each sphere; ``centers`` (N, 3): each centre in its link's URDF frame (m);
    ``radii`` (N,): radii (m, > 0); ``robot``: the robot's name; ``meta``: how the set was made (``urdf``,
    ``tool``, ``settings``) and per link (``meta["links"][name]``) its ``coverage`` and ``bulge``.
    """

    links: tuple[str, ...]
    centers: np.ndarray
    radii: np.ndarray
    robot: str | None = None
    meta: dict = field(default_factory=dict)
    source: str | None = field(default=None, repr=False)  # the file it was loaded from, for error messages

    def __post_init__(self):
        links = tuple(str(name) for name in self.links)
        centers = np.array(self.centers, dtype=float)
        if centers.size == 0:
            centers = centers.reshape(0, 3)
        radii = np.array(self.radii, dtype=float).reshape(-1)
        if centers.shape != (len(links), 3):
            raise ShapeError(
                f"SphereSet: centers must be ({len(links)}, 3) for {len(links)} links, got {centers.shape}"
            )
        if radii.shape != (len(links),):
            raise ShapeError(
                f"SphereSet: radii must be ({len(links)},) for {len(links)} links, got {radii.shape}"
            )
        if not (np.isfinite(centers).all() and np.isfinite(radii).all()):
            raise ParameterError("SphereSet: centers and radii must be finite")
        if (radii <= 0).any():
            bad = int(np.flatnonzero(radii <= 0)[0])
            raise ParameterError(
                f"SphereSet: radius {radii[bad]} of sphere {bad} (link {links[bad]}) is not > 0"
            )
        centers.setflags(write=False)
        radii.setflags(write=False)
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "centers", centers)
        object.__setattr__(self, "radii", radii)

    def __len__(self) -> int:
        return len(self.links)

    def link_names(self) -> list[str]:
        """The links that carry spheres, in file order."""
        return list(dict.fromkeys(self.links))

    def for_link(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(centers (k, 3) in the link frame, radii (k,)) of the link's spheres; k = 0 for a link without."""
        mask = np.array([link == name for link in self.links], dtype=bool)
        return self.centers[mask], self.radii[mask]

    def check_links(self, link_names) -> None:
        """Raise SphereFileError listing the spheres whose link is not among ``link_names`` (the robot's)."""
        known = set(link_names)
        missing = [name for name in self.link_names() if name not in known]
        if missing:
            counts = ", ".join(f"{name} ({self.links.count(name)} spheres)" for name in missing)
            where = f"{self.source}: " if self.source else ""
            raise SphereFileError(
                f"{where}spheres on links the robot does not have: {counts}; its links are "
                f"{', '.join(sorted(known)) or 'none'}"
            )

    def __repr__(self) -> str:
        robot = f"'{self.robot}'" if self.robot is not None else "None"
        return f"SphereSet(robot={robot}, {len(self)} spheres on {len(self.link_names())} links)"

    # --- the file format ------------------------------------------------------------------------------
    def save(self, path) -> Path:
        """Write the set as JSON (one sphere per line; lengths in m, rounded to 0.1 mm outward so the saved
        spheres contain the fitted ones). Format::

            {"format": "rmptree-spheres/1", "robot": "panda", "units": "m", "frame": "link",
             "urdf": "package://...", "tool": "rmptree spheres ...", "settings": {...}, "count": 52,
             "links": {"panda_link0": {"centers": [[x, y, z], ...], "radii": [r, ...],
                                       "coverage": 0.99, "bulge": {"max": 0.012, "mean": 0.004}}, ...}}

        A ``urdf`` that is a file path is written relative to the file's folder."""
        path = Path(path)
        meta = dict(self.meta)
        per_link = meta.pop("links", {}) or {}
        doc = {"format": FORMAT, "robot": self.robot, "units": "m", "frame": "link"}
        urdf = meta.pop("urdf", None)
        if urdf is not None and not str(urdf).startswith("package://") and os.path.isabs(str(urdf)):
            urdf = os.path.relpath(str(urdf), path.resolve().parent)
        doc["urdf"] = None if urdf is None else str(urdf).replace(os.sep, "/")
        for key in ("tool", "settings"):
            doc[key] = meta.pop(key, None)
        for key in ("format", "units", "frame", "count"):
            meta.pop(key, None)
        doc.update(meta)  # anything else the maker recorded
        doc["count"] = len(self)
        links = {}
        for name in self.link_names():
            centers, radii = self.for_link(name)
            rounded = np.round(centers, 4)
            # Round the radius up by the centre's rounding shift too, so the saved sphere contains the fitted one.
            shift = np.linalg.norm(rounded - centers, axis=1)
            radii = np.ceil((radii + shift) * 1e4 - 1e-6) / 1e4
            entry = {
                "centers": [[float(x) + 0.0 for x in c] for c in rounded],
                "radii": [float(r) for r in radii],
            }
            entry.update({k: v for k, v in per_link.get(name, {}).items() if k not in ("centers", "radii")})
            links[name] = entry
        doc["links"] = links
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(_dumps(doc) + "\n", encoding="utf-8")
        return path

    @classmethod
    def load(cls, path) -> SphereSet:
        """Read a sphere file written by :meth:`save` (or by hand, same keys; only ``links`` with each link's
        ``centers`` and ``radii`` is required). A bad file raises SphereFileError naming the file and the
        problem."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, ValueError) as exc:  # ValueError: bad UTF-8, or a NUL in the path
            raise SphereFileError(f"{path!r}: cannot read the sphere file: {exc}") from exc
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SphereFileError(
                f"{path}: not JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}"
            ) from None
        except (RecursionError, ValueError) as exc:  # nested too deep; an integer of > 4300 digits
            raise SphereFileError(f"{path}: not JSON rmptree can read: {exc}") from None
        if not isinstance(doc, dict):
            raise SphereFileError(f"{path}: expected a JSON object at the top, got {type(doc).__name__}")
        fmt = doc.get("format", FORMAT)
        if fmt != FORMAT:
            raise SphereFileError(f"{path}: unknown format {fmt!r} (this rmptree reads {FORMAT!r})")
        robot = doc.get("robot")
        if robot is not None and not isinstance(robot, str):
            raise SphereFileError(f"{path}: 'robot' must be a string or null, got {robot!r}")
        if "links" not in doc:
            raise SphereFileError(f"{path}: missing key 'links' (an object: link name -> centers, radii)")
        entries = doc["links"]
        if not isinstance(entries, dict) or not entries:
            raise SphereFileError(
                f"{path}: 'links' must be a non-empty object of link name -> centers, radii"
            )
        links, centers, radii, per_link = [], [], [], {}
        for name, entry in entries.items():
            c, r = _read_entry(path, name, entry)
            links += [name] * len(r)
            centers.append(c)
            radii.append(r)
            per_link[name] = {k: v for k, v in entry.items() if k not in ("centers", "radii")}
        if "count" in doc and doc["count"] != len(links):
            raise SphereFileError(f"{path}: 'count' says {doc['count']} spheres, the links hold {len(links)}")
        meta = {
            k: v for k, v in doc.items() if k not in ("links", "robot", "format", "count", "units", "frame")
        }
        meta["links"] = per_link
        return cls(tuple(links), np.vstack(centers), np.concatenate(radii), robot, meta, source=str(path))


def _read_entry(path: Path, name: str, entry) -> tuple[np.ndarray, np.ndarray]:
    where = f"{path}: link {name!r}"
    if not name.strip():
        raise SphereFileError(f"{where}: a link name must not be empty")
    if not isinstance(entry, dict):
        raise SphereFileError(
            f"{where}: expected an object with 'centers' and 'radii', got {type(entry).__name__}"
        )
    for key in ("centers", "radii"):
        if key not in entry:
            raise SphereFileError(f"{where}: missing key {key!r}")
    try:
        c = np.array(entry["centers"], dtype=float)
        r = np.array(entry["radii"], dtype=float)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an integer beyond a float's range
        raise SphereFileError(
            f"{where}: 'centers' and 'radii' must be lists of (float-sized) numbers"
        ) from None
    if c.ndim != 2 or c.shape[1] != 3 or c.shape[0] == 0:
        raise SphereFileError(
            f"{where}: 'centers' must be a non-empty list of [x, y, z], got shape {c.shape}"
        )
    if r.shape != (c.shape[0],):
        raise SphereFileError(f"{where}: {c.shape[0]} centers but 'radii' has shape {r.shape}")
    if not np.isfinite(c).all():
        raise SphereFileError(f"{where}: a centre is not finite")
    bad = np.flatnonzero(~np.isfinite(r) | (r <= 0))
    if bad.size:
        raise SphereFileError(f"{where}: radius {r[bad[0]]} of sphere {bad[0]} is not a finite number > 0")
    return c, r


def _dumps(doc: dict) -> str:
    """JSON with two-space indents, but each list of numbers on one line (a centre, a radii list)."""
    text = json.dumps(doc, indent=2, ensure_ascii=False)
    number = r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
    flat = re.compile(r"\[\s*(" + number + r"(?:\s*,\s*" + number + r")*)\s*\]")
    return flat.sub(lambda m: "[" + ", ".join(x.strip() for x in m.group(1).split(",")) + "]", text)


# --- package:// and the URDF's collision geometry -------------------------------------------------------


def _collision_mesh(collision, resolve, link: str):
    """One URDF <collision> element as a trimesh in the link frame (its origin applied)."""
    import trimesh

    geometry = collision.geometry
    if geometry.box is not None:
        mesh = trimesh.creation.box(extents=np.asarray(geometry.box.size, dtype=float))
    elif geometry.cylinder is not None:
        # 64 sections: the polygon's flats lie within 0.12 % of the radius inside the true cylinder.
        mesh = trimesh.creation.cylinder(
            radius=geometry.cylinder.radius, height=geometry.cylinder.length, sections=64
        )
    elif geometry.sphere is not None:
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=geometry.sphere.radius)
    elif geometry.mesh is not None:
        try:
            path = resolve(geometry.mesh.filename)
        except RobotError as exc:
            raise RobotError(f"link {link}: collision mesh {exc}") from None
        if not path.is_file():
            raise RobotError(f"link {link}: collision mesh {geometry.mesh.filename} not found at {path}")
        try:
            mesh = trimesh.load(str(path), force="mesh")
        except Exception as exc:  # trimesh raises many types for a file it cannot read
            raise RobotError(f"link {link}: cannot load collision mesh {path}: {exc}") from exc
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise RobotError(f"link {link}: collision mesh {path} has no triangles")
        if geometry.mesh.scale is not None:
            scale = np.broadcast_to(np.asarray(geometry.mesh.scale, dtype=float), (3,))
            mesh.apply_transform(np.diag([*scale, 1.0]))
    else:
        raise RobotError(f"link {link}: a <collision> element without box, cylinder, sphere or mesh geometry")
    if collision.origin is not None:
        mesh.apply_transform(np.asarray(collision.origin, dtype=float))
    return mesh


def load_urdf(urdf_path, package_dirs=()):
    """The URDF parsed by yourdfpy (kinematics and geometry descriptions; no meshes loaded, no scene built)
    and a resolver of its mesh references (package://, file://, relative to the URDF's folder)."""
    import yourdfpy

    urdf_path = Path(urdf_path)
    if not urdf_path.is_file():
        raise RobotError(f"URDF file not found: {urdf_path}")

    def resolve(fname: str) -> Path:
        return resolve_uri(fname, package_dirs, urdf_path.parent)

    def handler(fname: str) -> str:  # yourdfpy's filename_handler (called as handler(fname=...))
        try:
            return str(resolve(fname))
        except RobotError:
            return fname

    try:
        urdf = yourdfpy.URDF.load(
            str(urdf_path),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
            filename_handler=handler,
        )
    except Exception as exc:  # lxml and yourdfpy raise several types on a bad file
        raise RobotError(f"cannot parse URDF {urdf_path}: {exc}") from exc
    return urdf, resolve


def link_collision_meshes(urdf_path, package_dirs=(), links=None, *, _loaded=None) -> tuple[dict, dict]:
    """Each link's collision geometry as one trimesh in its link frame (the link's elements merged), and the
    links skipped with why: ``({link: mesh}, {link: reason})``. ``links`` restricts to those names."""
    import trimesh

    urdf, resolve = _loaded if _loaded is not None else load_urdf(urdf_path, package_dirs)
    names = [link.name for link in urdf.robot.links]
    if links is not None:
        unknown = [name for name in links if name not in names]
        if unknown:
            raise RobotError(
                f"{Path(urdf_path).name} has no link {', '.join(unknown)}; its links: {', '.join(names)}"
            )
    meshes, skipped = {}, {}
    for link in urdf.robot.links:
        if links is not None and link.name not in links:
            continue
        if not link.collisions:
            skipped[link.name] = "no collision geometry"
            continue
        parts = [_collision_mesh(c, resolve, link.name) for c in link.collisions]
        meshes[link.name] = parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)
    return meshes, skipped


# --- the fitter ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinkReport:
    """How one link's spheres were fitted and how well they do. Lengths in m.

    ``coverage``: fraction of independent surface samples inside a sphere; ``bulge_max``/``bulge_mean``:
    distance to the solid (for a closed mesh, to the mesh) of the points of the sphere surfaces outside it;
    ``delta``: the bulge allowance δ the search settled on; ``capped``: the cap on spheres made δ exceed
    ``max_bulge``; ``notes``: anything that needs attention (a mesh that is not closed, a bulge over
    ``max_bulge`` and why)."""

    spheres: int
    coverage: float
    bulge_max: float
    bulge_mean: float
    delta: float
    outside: float  # fraction of the spheres' surface (union boundary) outside the solid
    watertight: bool
    seconds: float
    notes: tuple[str, ...] = ()
    capped: bool = False  # the cap on spheres bound: more spheres would have allowed less bulge

    def as_dict(self) -> dict:
        return {
            "spheres": self.spheres,
            "coverage": round(self.coverage, 4),
            "bulge": {"max": round(self.bulge_max, 4), "mean": round(self.bulge_mean, 4)},
            "watertight": self.watertight,
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class FitReport:
    """A URDF's fit: per link report, links skipped (with why), settings, total time (s)."""

    links: dict
    skipped: dict
    settings: dict
    seconds: float

    @property
    def total(self) -> int:
        return sum(r.spheres for r in self.links.values())

    def ok(self) -> bool:
        """Every link reaches the coverage target."""
        return all(r.coverage >= self.settings["coverage"] for r in self.links.values())

    def over_bulge(self) -> list[str]:
        """The links whose bulge exceeds ``max_bulge`` (their notes say why)."""
        limit = self.settings["max_bulge"] + _BULGE_TOL
        return [name for name, r in self.links.items() if r.bulge_max > limit]

    def summary(self) -> list[str]:
        """At most one line each on what needs the user's attention: links over the bulge limit (with the
        option to raise), links whose solid a convex hull stands for (in part)."""
        lines, cap = [], self.settings["max_spheres_per_link"]
        over = {name: self.links[name] for name in self.over_bulge()}
        if over:
            each = ", ".join(
                f"{name} {1e3 * r.bulge_max:.1f} mm"
                + (
                    f" ({r.spheres} spheres: none of up to {cap} covered it within the limit)"
                    if r.capped
                    else ""
                )
                for name, r in over.items()
            )
            capped = any(r.capped for r in over.values())
            fix = "raise --max-spheres-per-link (or --max-bulge)" if capped else "raise --max-bulge"
            lines.append(
                f"bulge over the {1e3 * self.settings['max_bulge']:g} mm --max-bulge on {each}: {fix}"
            )
        hulled = [name for name, r in self.links.items() if any(n.startswith("not closed") for n in r.notes)]
        if hulled:
            lines.append(f"meshes not closed (convex hulls stand for their open parts): {', '.join(hulled)}")
        return lines

    def table(self) -> str:
        """The per-link table the CLI prints."""
        width = max([len("link"), *map(len, self.links), *map(len, self.skipped)])
        head = f"{'link':<{width}}  spheres  coverage %  bulge max mm  bulge mean mm  notes"
        rows = [head, "-" * len(head)]
        for name, r in self.links.items():
            rows.append(
                f"{name:<{width}}  {r.spheres:7d}  {100 * r.coverage:10.2f}  {1e3 * r.bulge_max:12.1f}  "
                f"{1e3 * r.bulge_mean:13.1f}  {'; '.join(r.notes)}"
            )
        for name, why in self.skipped.items():
            rows.append(f"{name:<{width}}  {'-':>7}  {'-':>10}  {'-':>12}  {'-':>13}  skipped: {why}")
        rows.append("-" * len(head))
        rows.append(f"{'total':<{width}}  {self.total:7d}   ({self.seconds:.1f} s)")
        return "\n".join(rows)


def _weld(mesh):
    """The mesh's geometry alone (vertices and faces, in order) with coincident vertices merged. Loaders keep one
    vertex per normal and texture coordinate (COLLADA, OBJ), which cuts a closed surface along its seams into
    open pieces."""
    import trimesh

    return trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces, process=True, validate=False)


@contextlib.contextmanager
def _trimesh_quiet():
    """Silence trimesh's RuntimeWarnings (its centre of mass divides by a flat body's zero volume, e.g. in
    convex_hull), which _solid judges by that volume itself; warnings from elsewhere still show."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"trimesh(\.|$)")
        yield


# Open parts with less than this fraction of a link's surface (stray triangles, slivers) change its solid too
# little to mention.
_OPEN_NOTE_FRACTION = 0.01


def _hull(mesh):
    """The convex hull of a body, or None where it is flat (no volume) or qhull fails."""
    try:
        hull = mesh.convex_hull
    except Exception:  # qhull raises on collinear or too few points
        return None
    return hull if hull.is_volume and hull.volume > 1e-9 * float(mesh.extents.max()) ** 3 else None


def _whole_hull(mesh):
    """The mesh's convex hull, flat or not (a flat solid is fitted with spheres on its surface samples)."""
    hull = _hull(mesh)
    return mesh.convex_hull if hull is None else hull


def _solid(mesh):
    """The closed solid bounded by ``mesh`` and notes: the union of its closed bodies (a body that is not
    closed replaced by its convex hull, a flat one left out); the hull of everything if the union fails."""
    with _trimesh_quiet():
        return _solid_of(_weld(mesh))


def _solid_of(mesh):
    import trimesh

    notes = []
    # One closed body is its own solid; several are united even when each is closed, because where closed
    # bodies overlap, ray parity calls the overlap outside and their inner faces pass for the surface.
    if mesh.is_watertight and mesh.is_volume and mesh.body_count == 1:
        return mesh, notes
    split = mesh.split(only_watertight=False)  # trimesh fills holes of one triangle or quad on the way
    bodies, open_area = [], 0.0
    for body in split:
        if body.is_watertight:
            if body.volume < 0:  # inward-wound: fine for ray parity, but the union wants outward normals
                body.invert()
            if body.volume > 1e-12:
                bodies.append(body)
            continue
        open_area += body.area
        hull = _hull(body) if len(body.vertices) >= 4 else None
        if hull is not None:  # a flat open piece has no inside to add
            bodies.append(hull)
    hull_note = "not closed: its convex hull stands for the mesh (the bulge is measured to it)"
    if not bodies:
        return _whole_hull(mesh), [hull_note]
    if open_area >= _OPEN_NOTE_FRACTION * mesh.area:
        share = open_area / mesh.area
        notes.append(
            "not closed: convex hulls stand for it (the bulge is measured to them)"
            if share > 0.995
            else f"not closed: convex hulls stand for its open parts ({100 * share:.0f} % of the surface; the "
            "bulge is measured to them)"
        )
    if len(bodies) == 1:
        return bodies[0], notes
    try:
        solid = trimesh.boolean.union(bodies, engine="manifold")
    except Exception:  # manifold3d raises on degenerate input
        solid = None
    if solid is None or not solid.is_watertight:
        return _whole_hull(mesh), [hull_note]
    return solid, notes


# A bulge within this of max_bulge is within it (the distances are float32).
_BULGE_TOL = 1e-6


# Three fixed, generic ray directions for inside tests (trimesh's own test retries unclear rays in a random
# direction, which made fits differ from run to run).
_RAY_DIRECTIONS = np.array([[0.4395, 0.6176, 0.6522], [-0.7071, 0.1301, 0.6951], [0.2113, -0.8824, 0.4203]])
_RAY_DIRECTIONS /= np.linalg.norm(_RAY_DIRECTIONS, axis=1, keepdims=True)


def _contains(solid, X: np.ndarray) -> np.ndarray:
    """Which points (n, 3) lie inside the closed solid: the majority of six ray-parity tests (three fixed
    directions, both ways), deterministic."""
    X = np.asarray(X, dtype=float).reshape(-1, 3)
    out = np.zeros(len(X), dtype=bool)
    lo, hi = solid.bounds
    near = np.flatnonzero(((X >= lo) & (X <= hi)).all(axis=1))
    if near.size == 0:
        return out
    Y, n = X[near], len(near)
    votes = np.zeros(n, dtype=int)
    for d in _RAY_DIRECTIONS:
        directions = np.vstack([np.tile(d, (n, 1)), np.tile(-d, (n, 1))])
        _, ray, _ = solid.ray.intersects_location(np.vstack([Y, Y]), directions, multiple_hits=True)
        votes += (np.bincount(ray, minlength=2 * n).reshape(2, n) % 2).sum(axis=0)
    out[near] = votes > 3
    return out


def _fibonacci_sphere(n: int) -> np.ndarray:
    """n nearly uniform unit vectors (n, 3)."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = i * math.pi * (3 - math.sqrt(5))
    s = np.sqrt(1 - z * z)
    return np.column_stack([s * np.cos(phi), s * np.sin(phi), z])


def evaluate_spheres(mesh, centers, radii, *, samples: int = 4000, seed: int = 1, solid=None) -> dict:
    """Coverage and bulge of spheres (link frame, m) on a link's collision mesh.

    ``coverage``: the fraction of ``samples`` area-uniform surface samples (seeded) inside at least one
    sphere. ``bulge_max``/``bulge_mean`` (m): over points on the sphere surfaces (256 per sphere) that are on
    the boundary of the spheres' union and outside the solid, their distance to it (for a closed mesh, to the
    mesh); ``outside``: the fraction of those boundary points outside the solid. ``solid``: the one
    :func:`fit_link` fitted to (by default the same, made from ``mesh``)."""
    import trimesh

    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if solid is None:
        solid = _solid(mesh)[0]
    P = trimesh.sample.sample_surface(mesh, samples, seed=seed)[0]
    covered = _inside_any(P, centers, radii, 1e-12)
    out = {"coverage": float(covered.mean()), "bulge_max": 0.0, "bulge_mean": 0.0, "outside": 0.0}
    if len(radii) == 0:
        return out
    Q = (centers[:, None, :] + radii[:, None, None] * _fibonacci_sphere(256)[None]).reshape(-1, 3)
    owner = np.repeat(np.arange(len(radii)), 256)
    d = np.linalg.norm(Q[:, None, :] - centers[None], axis=2) - radii[None]
    d[np.arange(len(Q)), owner] = np.inf
    Q = Q[(d >= -1e-9).all(axis=1)]  # on the union's boundary, not inside another sphere
    if len(Q) == 0:
        return out
    outside = ~_contains(solid, Q)
    out["outside"] = float(outside.mean())
    if outside.any():
        # To the solid, not the mesh: the same for a closed mesh (the solid's surface is the outer part of the
        # mesh), but over a filled hole or an open part's hull the mesh lies farther than the surface the
        # spheres were fitted to, and that distance is a matter of the hole, not of the spheres.
        dist = trimesh.proximity.closest_point(solid, Q[outside])[1]
        out["bulge_max"] = float(dist.max())
        out["bulge_mean"] = float(dist.mean())
    return out


def _inside_any(P: np.ndarray, centers: np.ndarray, radii: np.ndarray, tol: float = 0.0) -> np.ndarray:
    inside = np.zeros(len(P), dtype=bool)
    for c, r in zip(centers, radii):  # a loop over spheres keeps memory at O(len(P))
        inside |= ((P - c) ** 2).sum(axis=1) <= (r + tol) ** 2
    return inside


def _greedy(slack_T: np.ndarray, delta: float, target: int, cap: int):
    """Greedy set cover at bulge allowance δ: candidate k covers sample j when slack_T[j, k] (its distance
    beyond the candidate's inscribed radius) is <= δ. Picks the candidate covering the most uncovered samples
    until ``target`` samples are covered or ``cap`` are chosen, then drops picks that became redundant.
    Returns (chosen candidates, samples covered)."""
    A = slack_T <= delta  # (samples, candidates)
    gain = np.count_nonzero(A, axis=0)
    uncovered = np.ones(A.shape[0], dtype=bool)
    chosen, covered = [], 0
    while covered < target and len(chosen) < cap:
        k = int(np.argmax(gain))
        if gain[k] <= 0:
            break
        new = np.flatnonzero(A[:, k] & uncovered)
        uncovered[new] = False
        # Update the gains by the newly covered rows only: O(samples · candidates) over the whole run.
        gain -= np.count_nonzero(A[new], axis=0)
        chosen.append(k)
        covered += len(new)
    # Early picks can end up covered by later ones: drop those, least useful first, while the target holds.
    while len(chosen) > 1:
        mine = A[:, chosen]
        unique = np.count_nonzero(mine & (np.count_nonzero(mine, axis=1) == 1)[:, None], axis=0)
        i = int(np.argmin(unique))
        if covered - int(unique[i]) < target:
            break
        covered -= int(unique[i])
        chosen.pop(i)
    return chosen, covered


def fit_link(
    mesh,
    *,
    coverage: float = 0.985,
    max_spheres: int = 16,
    max_bulge: float = 0.025,
    samples: int = 4000,
    candidates: int = 2500,
    seed: int = 0,
):
    """Fit spheres to one link's collision mesh (link frame, m); the method is the module's docstring.

    ``coverage``: the fraction of independent surface samples the spheres must cover; ``max_spheres``: a cap
    per link; ``max_bulge`` (m): the bulge allowance δ the fewest spheres are sought at (exceeded only when
    the cap binds, and then the notes say so); ``samples``: surface
    samples to cover (and as many again to check); ``candidates``: about how many candidate centres. Returns
    ``(centers (k, 3), radii (k,), LinkReport)``."""
    import trimesh
    from scipy.spatial.distance import cdist

    if not 0 < coverage <= 1:
        raise ParameterError(f"coverage must be in (0, 1], got {coverage}")
    if max_spheres < 1:
        raise ParameterError(f"max_spheres must be >= 1, got {max_spheres}")
    if not (max_bulge >= 0 and math.isfinite(max_bulge)):
        raise ParameterError(f"max_bulge must be a finite length >= 0 (m), got {max_bulge}")
    if samples < 100:
        raise ParameterError(f"samples must be >= 100, got {samples}")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0 or mesh.area <= 0:
        raise ParameterError(f"fit_link needs a trimesh.Trimesh with triangles, got {mesh!r}")
    start = time.perf_counter()
    mesh = _weld(mesh)  # closed along its seams: the report's watertight then tells a truly open mesh
    solid, notes = _solid(mesh)
    rng = np.random.default_rng(seed + 2)
    P, faces = trimesh.sample.sample_surface(mesh, samples, seed=seed)
    scale = float(np.linalg.norm(solid.extents))
    spacing = math.sqrt(mesh.area / samples)  # mean distance between neighbouring samples

    C = _candidates(solid, P, mesh.face_normals[faces], candidates, scale, rng)
    closest = trimesh.proximity.closest_point(solid, C)[1]
    keep = closest > 1e-6 * scale
    C, inscribed = C[keep], closest[keep]
    if len(C) == 0:  # a degenerate (flat) solid: spheres centred on surface samples
        C = P[:: max(1, samples // candidates)]
        inscribed = np.zeros(len(C))
    D = cdist(C, P).astype(np.float32)  # (candidates, samples), m
    slack_T = np.ascontiguousarray((D - inscribed[:, None].astype(np.float32)).T)

    def fit(target_fraction: float):
        target = math.ceil(target_fraction * samples)
        # Greedy cover is not monotone in δ: scan a grid of allowances, largest first, for the fewest spheres
        # (each run capped at the best count so far), then bisect below the smallest δ that reached it.
        best = None
        for delta in max_bulge * np.arange(8, 0, -1) / 8:
            chosen, got = _greedy(slack_T, delta, target, best[0] if best else max_spheres)
            if got >= target and (best is None or len(chosen) <= best[0]):
                best = (len(chosen), delta, chosen)
        if best is None:  # the cap binds: grow δ beyond max_bulge until max_spheres suffice
            best = (max_spheres, scale, _greedy(slack_T, scale, target, max_spheres)[0])
            lo = max_bulge
        else:
            lo = best[1] - max_bulge / 8
        count, hi, chosen = best
        delta = hi
        for _ in range(8):
            mid = 0.5 * (lo + hi)
            trial, got = _greedy(slack_T, mid, target, count)
            if got >= target:
                delta, chosen, hi = mid, trial, mid
            else:
                lo = mid
        return delta, chosen

    # Aim above the target on the fitting samples, and higher again if independent samples fall short.
    for target_fraction in (min(1.0, coverage + 0.004), min(1.0, coverage + 0.008), 1.0):
        delta, chosen = fit(target_fraction)
        centers, radii = _touch_up(
            D[chosen], C[chosen], inscribed[chosen] + delta, inscribed[chosen], 0.5 * spacing
        )
        check = evaluate_spheres(mesh, centers, radii, samples=samples, seed=seed + 1, solid=solid)
        if check["coverage"] >= coverage:
            break
    # The bulge is at most δ, so it exceeds max_bulge only where the cap made δ grow.
    bulge, capped = check["bulge_max"], bool(delta > max_bulge + _BULGE_TOL)
    fit_notes = []
    if bulge > max_bulge + _BULGE_TOL:
        why = (
            f"no set of up to {max_spheres} spheres (the cap) covered it within the limit, bulge allowance "
            f"raised to {1e3 * delta:.1f} mm; "
            "raise --max-spheres-per-link"
            if capped
            else f"at a {1e3 * delta:.1f} mm allowance"
        )
        fit_notes.append(f"bulge {1e3 * bulge:.1f} mm over the {1e3 * max_bulge:g} mm limit: {why}")
    report = LinkReport(
        spheres=len(radii),
        coverage=check["coverage"],
        bulge_max=bulge,
        bulge_mean=check["bulge_mean"],
        delta=float(delta),
        outside=check["outside"],
        watertight=bool(mesh.is_watertight),
        seconds=time.perf_counter() - start,
        notes=tuple(dict.fromkeys([*notes, *fit_notes])),
        capped=capped,
    )
    return centers, radii, report


def _candidates(solid, P, normals, n: int, scale: float, rng) -> np.ndarray:
    """About n candidate centres inside the solid: 2n/3 along the inward ray from surface samples to the
    opposite wall (half-way: near the medial axis; and at a random fraction), n/3 random interior points."""
    eps = 1e-5 * scale
    idx = rng.choice(len(P), size=min(len(P), n // 3), replace=False)
    p, normal = P[idx], normals[idx]
    # The sampled face's normal points out of its body; flip where the solid is on the other side.
    inward = np.where(_contains(solid, p - eps * normal)[:, None], -normal, normal)
    hits, rays, _ = solid.ray.intersects_location(p + eps * inward, inward, multiple_hits=False)
    found = []
    if len(rays):
        order = np.argsort(rays, kind="stable")  # embree returns hits in thread order: fix it for determinism
        hits, rays = hits[order], rays[order]
        depth = np.linalg.norm(hits - p[rays], axis=1)
        frac = np.concatenate([np.full(len(rays), 0.5), rng.uniform(0.15, 0.85, len(rays))])
        rays2 = np.concatenate([rays, rays])
        found.append(p[rays2] + inward[rays2] * (frac * np.concatenate([depth, depth]))[:, None])
    lo, hi = solid.bounds
    box = rng.uniform(lo, hi, size=(n, 3))
    found.append(box[_contains(solid, box)][: n // 3])
    C = np.vstack(found)
    return C[_contains(solid, C)]


def _touch_up(D, centers, reach, inscribed, margin: float):
    """Assign each covered sample to the sphere it lies deepest in; shrink each sphere to its farthest
    assigned sample plus ``margin`` (never below its inscribed radius, never above its reach); drop spheres
    left without samples."""
    inside = D <= reach[:, None]
    slack = np.where(inside, reach[:, None] - D, -np.inf)
    owner = np.argmax(slack, axis=0)
    covered = inside.any(axis=0)
    keep, radii = [], []
    for k in range(len(centers)):
        mine = covered & (owner == k)
        if not mine.any():
            continue
        r = float(D[k, mine].max()) + margin
        keep.append(k)
        radii.append(min(float(reach[k]), max(float(inscribed[k]), r)))
    return centers[keep].astype(float), np.array(radii, dtype=float)


def fit_urdf(
    urdf_path,
    *,
    package_dirs=(),
    links=None,
    coverage: float = 0.985,
    max_spheres: int = 16,
    max_bulge: float = 0.025,
    samples: int = 4000,
    seed: int = 0,
    robot: str | None = None,
):
    """Fit spheres to every link of a URDF that has collision geometry (or to ``links``), each in its link
    frame; see :func:`fit_link` for the settings. Returns ``(SphereSet, FitReport)``; the set's ``meta``
    records the URDF (as ``package://`` when it lies in a package folder), the equivalent command line, the
    settings, the links skipped, and each link's coverage and bulge."""
    start = time.perf_counter()
    loaded = load_urdf(urdf_path, package_dirs)
    meshes, skipped = link_collision_meshes(urdf_path, package_dirs, links, _loaded=loaded)
    if not meshes:
        raise RobotError(f"{urdf_path}: no link has collision geometry ({', '.join(skipped) or 'no links'})")
    names, centers, radii, reports = [], [], [], {}
    for name, mesh in meshes.items():
        c, r, report = fit_link(
            mesh, coverage=coverage, max_spheres=max_spheres, max_bulge=max_bulge, samples=samples, seed=seed
        )
        names += [name] * len(r)
        centers.append(c)
        radii.append(r)
        reports[name] = report
    settings = {
        "coverage": coverage,
        "max_spheres_per_link": max_spheres,
        "max_bulge": max_bulge,
        "samples": samples,
        "seed": seed,
    }
    uri = package_uri(urdf_path, package_dirs)
    command = [
        "rmptree",
        "spheres",
        uri or str(urdf_path),
        "--coverage",
        str(coverage),
        "--max-spheres-per-link",
        str(max_spheres),
        "--max-bulge",
        str(max_bulge),
        "--samples",
        str(samples),
        "--seed",
        str(seed),
    ]
    if links is not None:
        command += ["--links", *links]
    meta = {
        # A file path is made relative to the sphere file's folder by save().
        "urdf": uri or str(Path(urdf_path).resolve()),
        "tool": shlex.join(command),
        "settings": {**settings, "skipped": skipped},
        "links": {name: report.as_dict() for name, report in reports.items()},
    }
    robot = robot if robot is not None else loaded[0].robot.name
    spheres = SphereSet(tuple(names), np.vstack(centers), np.concatenate(radii), robot, meta)
    return spheres, FitReport(reports, skipped, settings, time.perf_counter() - start)
