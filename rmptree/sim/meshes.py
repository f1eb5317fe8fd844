"""Collision mesh files MuJoCo can read: binary STL as it is, every other format (OBJ, DAE, PLY, ASCII STL,
...) converted once with trimesh into a cache folder, never into the source tree.

MuJoCo reads binary STL (and OBJ, MSH); a URDF may name any format trimesh reads. A converted file is named by
a hash of the source's resolved path, size and modification time, so a changed source is converted again and
an unchanged one is read from the cache. The cache is ``<system temp>/rmptree-mujoco-meshes`` unless a folder
is given (``build_model(..., mesh_dir=...)``).
"""

from __future__ import annotations

import hashlib
import struct
import tempfile
from pathlib import Path

from .errors import SimError

CACHE_NAME = "rmptree-mujoco-meshes"  # the cache folder's name under the system's temporary folder


def cache_dir(mesh_dir=None) -> Path:
    """The folder converted meshes go to (made if needed): ``mesh_dir``, else the system temp's cache."""
    folder = Path(mesh_dir) if mesh_dir is not None else Path(tempfile.gettempdir()) / CACHE_NAME
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def is_binary_stl(path: Path) -> bool:
    """Whether ``path`` is a binary STL: 80 header bytes, a triangle count n (uint32), then 50·n bytes."""
    if path.suffix.lower() != ".stl":
        return False
    try:
        size = path.stat().st_size
        with path.open("rb") as handle:
            head = handle.read(84)
    except OSError:
        return False
    if len(head) < 84:
        return False
    (count,) = struct.unpack("<I", head[80:84])
    return size == 84 + 50 * count


def stl_file(path, mesh_dir=None, *, where: str = "") -> Path:
    """A binary STL file for the mesh at ``path``: the file itself when it is one, else a trimesh conversion
    in :func:`cache_dir` (a scene's meshes concatenated in the file's own frame). Raises SimError naming
    ``where`` (e.g. the link) when the file is missing or trimesh cannot read it."""
    path = Path(path)
    if not path.is_file():
        raise SimError(f"{where}: mesh file not found: {path}")
    if is_binary_stl(path):
        return path
    stat = path.stat()
    key = f"{path.resolve()}|{stat.st_size}|{stat.st_mtime_ns}".encode()
    out = cache_dir(mesh_dir) / f"{path.stem}-{hashlib.sha1(key).hexdigest()[:16]}.stl"
    if out.is_file():
        return out
    import trimesh

    try:
        loaded = trimesh.load(str(path), force="scene")
        mesh = loaded.to_mesh() if hasattr(loaded, "to_mesh") else loaded.dump(concatenate=True)
    except Exception as exc:  # trimesh raises many kinds for unreadable files
        raise SimError(f"{where}: cannot read mesh {path} with trimesh: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise SimError(f"{where}: mesh {path} has no triangles")
    partial = out.with_suffix(".stl.partial")
    mesh.export(str(partial), file_type="stl")  # binary STL
    partial.replace(out)  # atomic: a concurrent build never reads half a file
    return out
