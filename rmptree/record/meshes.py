"""Robot geometry from the URDF: each link's meshes, loaded with yourdfpy and trimesh (imported when used),
``package://`` URIs resolved."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class LinkMesh:
    """One link's drawable geometry in the link frame (m): ``vertices`` (V, 3), ``triangles`` (F, 3),
    ``normals`` (V, 3), ``colors`` (V, 4) uint8, and ``source`` ("visual" or "collision")."""

    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    colors: np.ndarray
    source: str


_DEFAULT_COLOR = (200, 200, 205, 255)
_MESH_CACHE: dict[tuple, dict[str, LinkMesh]] = {}


def rgba(values) -> np.ndarray:
    """A colour as RGBA bytes (4,) uint8, from 3 or 4 components in [0, 1] or in [0, 255] (a missing alpha is
    opaque)."""
    c = np.asarray(values, dtype=float).ravel()
    if c.size == 3:
        c = np.append(c, 1.0 if c.max() <= 1.0 else 255.0)
    return np.clip(np.round(c * 255.0 if c.max() <= 1.0 else c), 0, 255).astype(np.uint8)


def _mesh_file(filename: str, urdf_dir: Path, package_dirs) -> Path:
    from ..robot import resolve_package_uri

    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    if filename.startswith("package://"):
        return resolve_package_uri(filename, package_dirs)
    path = Path(filename)
    return path if path.is_absolute() else urdf_dir / path


def _trimesh_parts(geometry, urdf_dir: Path, package_dirs) -> list[tuple[object, np.ndarray | None]]:
    """A URDF geometry as trimesh meshes in the geometry's frame, each with its file colour (or None)."""
    import trimesh

    if geometry.box is not None:
        return [(trimesh.creation.box(extents=np.asarray(geometry.box.size, dtype=float)), None)]
    if geometry.cylinder is not None:
        c = geometry.cylinder
        return [
            (trimesh.creation.cylinder(radius=float(c.radius), height=float(c.length), sections=32), None)
        ]
    if geometry.sphere is not None:
        return [(trimesh.creation.icosphere(subdivisions=2, radius=float(geometry.sphere.radius)), None)]
    if geometry.mesh is None:
        return []
    path = _mesh_file(geometry.mesh.filename, urdf_dir, package_dirs)
    loaded = trimesh.load(str(path), force="scene")
    parts = []
    for node in loaded.graph.nodes_geometry:
        transform, name = loaded.graph[node]
        mesh = loaded.geometry[name]
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            continue
        mesh = mesh.copy()
        mesh.apply_transform(transform)
        color = None
        visual = mesh.visual
        if getattr(visual, "kind", None) == "vertex":
            color = np.asarray(visual.vertex_colors, dtype=np.uint8)
        elif hasattr(visual, "material"):
            color = rgba(visual.material.main_color)
        elif getattr(visual, "kind", None) == "face":
            color = rgba(visual.main_color)
        parts.append((mesh, color))
    scale = geometry.mesh.scale
    if scale is not None:
        S = np.diag(np.append(np.broadcast_to(np.asarray(scale, dtype=float), (3,)), 1.0))
        for mesh, _ in parts:
            mesh.apply_transform(S)
    return parts


def _material_color(visual, materials: dict) -> np.ndarray | None:
    material = getattr(visual, "material", None)
    if material is None:
        return None
    if material.color is not None:
        return rgba(material.color.rgba)
    named = materials.get(material.name)
    return rgba(named.color.rgba) if named is not None and named.color is not None else None


def link_meshes(robot, *, collision: bool = False) -> dict[str, LinkMesh]:
    """Each link's geometry from the robot's URDF (yourdfpy parses it, trimesh loads the mesh files): the
    link's visual elements, or its collision elements when it has no visual one (or ``collision=True``).
    ``package://`` URIs resolve through ``robot.package_dirs`` and example-robot-data's share folder.

    Colours: the URDF material's, else the mesh file's (a .dae's materials), else light grey. Vertices that
    coincide are merged (a .dae repeats each vertex per face). The result is cached per URDF file.
    Returns {} for a robot built without a URDF file.
    """
    import yourdfpy

    if robot.urdf_path is None:
        return {}
    urdf = Path(robot.urdf_path)
    key = (str(urdf.resolve()), urdf.stat().st_mtime_ns, tuple(map(str, robot.package_dirs)), collision)
    if key in _MESH_CACHE:
        return _MESH_CACHE[key]
    parsed = yourdfpy.URDF.load(
        str(urdf), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
    ).robot
    materials = {m.name: m for m in parsed.materials if m.name}
    out: dict[str, LinkMesh] = {}
    for link in parsed.links:
        elements, source = (link.collisions, "collision") if collision else (link.visuals, "visual")
        if not elements and not collision:
            elements, source = link.collisions, "collision"
        V, F, N, C = [], [], [], []
        count = 0
        for element in elements:
            origin = np.eye(4) if element.origin is None else np.asarray(element.origin, dtype=float)
            urdf_color = _material_color(element, materials) if source == "visual" else None
            for mesh, file_color in _trimesh_parts(element.geometry, urdf.parent, robot.package_dirs):
                colored = file_color is not None and file_color.ndim == 2
                if not colored:
                    # Merge the copies a .dae keeps per face, then split along sharp edges (> 20°) so flat
                    # faces shade flat and round ones smooth.
                    mesh.merge_vertices(merge_tex=True, merge_norm=True)
                    mesh = mesh.smooth_shaded
                mesh.apply_transform(origin)
                n = len(mesh.vertices)
                if urdf_color is not None:
                    color = np.tile(urdf_color, (n, 1))
                elif colored:
                    color = file_color[:n]
                else:
                    color = np.tile(file_color if file_color is not None else _DEFAULT_COLOR, (n, 1))
                V.append(np.asarray(mesh.vertices, dtype=np.float32))
                F.append(np.asarray(mesh.faces, dtype=np.uint32) + count)
                N.append(np.asarray(mesh.vertex_normals, dtype=np.float32))
                C.append(np.asarray(color, dtype=np.uint8))
                count += n
        if V:
            out[link.name] = LinkMesh(
                np.concatenate(V), np.concatenate(F), np.concatenate(N), np.concatenate(C), source
            )
    _MESH_CACHE[key] = out
    return out
