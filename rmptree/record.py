"""Recording runs to Rerun ``.rrd`` files: the tree, each leaf's weight, force and metric, and the scene.

Rerun is imported only when a :class:`Recorder` is made, so ``import rmptree`` stays fast (rerun takes ~0.7 s
to import). A recording is saved to a file (no viewer, no network); open it with ``rmptree replay FILE.rrd``
(or ``rerun FILE.rrd``).

>>> with Recorder("logs/run.rrd", every=4) as recorder:
...     recorder.log_tree(tree)
...     rollout(tree, q0, on_step=recorder.log_step)

A robot's run, with its meshes, spheres and the leaves drawn where they act:

>>> with Recorder("logs/reach.rrd", every=display_every(dt)) as rec:
...     rollout(tree, robot.q0, dt=dt, steps=n, on_step=rec.robot_logger(robot, tree))

Entity layout: ``tree`` holds the declared tree as text, ``tree/<leaf path>/weight`` each leaf's largest
metric eigenvalue, ``tree/<leaf path>/force`` and ``.../metric`` its root-space force arrow and metric
ellipse (:meth:`Recorder.log_leaf_geometry`), ``state/q``, ``state/qd`` the root state. Timelines: ``step``
(the rollout's step index) and ``sim_time`` (simulated seconds).

Robots (:meth:`Recorder.log_robot`, :meth:`Recorder.log_robot_state`): ``world/robot/<link>/visual`` each link's
mesh from the URDF (static, in the link frame), ``world/robot/<link>`` the link's world transform at every
recorded step, ``world/robot/spheres`` the collision spheres, ``robot/limits/margin`` and ``.../active`` the
distance of each joint to its nearer limit and how many joints are within a threshold of one. A robot's tree
draws in task space (:meth:`Recorder.log_task_geometry`): each leaf under a frame's position, axis or pose
gets ``tree/<leaf path>/force`` (an arrow at the frame) and ``tree/<leaf path>/metric`` (an ellipsoid).

What changes every recorded step is buffered and sent as columns (``send_columns``), not logged call by call:
a ``log`` call costs 25-50 µs, a buffered row ~1 µs; eigendecompositions, quaternions and poses are computed
when the rows are sent, batched over the frames. Record at a display rate (:func:`display_every`: ~30 frames
per simulated second): on the Panda reach (240 Hz) the recording adds ~7 % to the control loop, plus ~5 % at
close, when the columns are sent and the file written.
"""

from __future__ import annotations

import atexit
import math
import shlex
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ParameterError, RmpTreeError, ShapeError
from .results import NaturalGradient

# One colour per leaf, cycled (Tableau 10): a leaf keeps its colour across steps and entities.
PALETTE = np.array(
    [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ],
    dtype=np.uint8,
)

# Buffered scalar rows are sent as columns once this many are pending (or on flush/close): one
# ``send_columns`` of 1000 rows costs about as much as two or three single ``log`` calls (25-100 µs each).
_SCALAR_BATCH = 2048
# Frames of buffered robot and task-space rows (transforms, spheres, arrows, ...) sent at once.
_BLOCK_BATCH = 1024

DISPLAY_FPS = 30.0  # frames per simulated second that recordings aim for (the viewer plays ~60)


class RecorderError(RmpTreeError):
    """A recorder was used after it was closed, or asked to draw what it cannot."""


def default_log_dir() -> Path:
    """Where recordings go: the checkout's ``logs/`` when rmptree runs from a source tree (the package's
    parent folder holds ``pyproject.toml``), else ``./logs``. Created on demand."""
    checkout = Path(__file__).resolve().parent.parent
    folder = checkout / "logs" if (checkout / "pyproject.toml").is_file() else Path.cwd() / "logs"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def viewer_command(path: str | Path) -> str:
    """The shell command that opens a recording: the ``rerun`` next to this Python (the venv's), with both
    paths relative to the current folder when they lie below it (``.venv/bin/rerun logs/run.rrd``)."""

    def shown(p: Path) -> str:
        try:
            return str(p.relative_to(Path.cwd()))
        except ValueError:
            return str(p)

    rerun = Path(sys.executable).parent / "rerun"
    return f"{shlex.quote(shown(rerun)) if rerun.exists() else 'rerun'} {shlex.quote(shown(Path(path).absolute()))}"


def display_every(dt: float, fps: float = DISPLAY_FPS) -> int:
    """The ``every`` that records a run of time step ``dt`` (s) at about ``fps`` frames per simulated
    second: round(1 / (fps·dt)), at least 1 (dt = 0.01 s: every 3rd step; dt = 1/300 s: every 10th)."""
    if not (dt > 0 and math.isfinite(dt)) or not (fps > 0 and math.isfinite(fps)):
        raise ParameterError(f"display_every needs dt > 0 and fps > 0, got dt={dt!r}, fps={fps!r}")
    return max(1, round(1.0 / (fps * dt)))


def announce(path: str | Path) -> None:
    """Print where a recording is and the command that opens it (what every demo ends with)."""
    command = viewer_command(path)
    print(
        f"recorded to {Path(path)}\nopen it with: rmptree replay {command.split(' ', 1)[1]}  (or: {command})"
    )


def lift3(points) -> np.ndarray:
    """Points of shape (N, 2) or (N, 3) (or one point) as (N, 3): planar points go to the z = 0 plane."""
    P = np.atleast_2d(np.asarray(points, dtype=float))
    if P.shape[-1] == 2:
        P = np.concatenate([P, np.zeros((P.shape[0], 1))], axis=1)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ShapeError(f"expected points of shape (N, 2) or (N, 3), got {np.shape(points)}")
    return P


def compress(values) -> np.ndarray:
    """log(1 + v) for v ≥ 0: the length scale used to draw metrics and forces, which span many decades
    (CollisionAvoidance's metric reaches 1e5 next to an obstacle while a damper's is 0.1)."""
    return np.log1p(np.maximum(np.asarray(values, dtype=float), 0.0))


def ellipse_points(center, metric, scale: float = 0.1, segments: int = 48) -> np.ndarray:
    """The outline (segments + 1, 2) of the ellipse drawing a 2×2 PSD ``metric`` at ``center``.

    With M = V diag(λ) Vᵀ, the semi-axis along eigenvector vᵢ has length scale·log(1 + λᵢ): the longer the
    axis, the more the metric weighs motion in that direction. A rank-1 metric draws as a segment.
    """
    M = np.asarray(metric, dtype=float)
    if M.shape != (2, 2):
        raise ShapeError(f"ellipse_points needs a 2x2 metric, got shape {M.shape}")
    lam, V = np.linalg.eigh(0.5 * (M + M.T))
    a = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    unit = np.stack([np.cos(a), np.sin(a)], axis=1)
    return np.asarray(center, dtype=float) + (unit * (scale * compress(lam))) @ V.T


def _quaternion_xyzw(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method, stable for every R)."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i], q[j], q[k] = 0.25 * s, (R[j, i] + R[i, j]) / s, (R[k, i] + R[i, k]) / s
    return np.asarray(q) / np.linalg.norm(q)


def _entity(path: str | Sequence[str]) -> str | list[str]:
    # A list of parts lets rerun escape characters such as '#' (the tree's suffix for repeated names).
    return path if isinstance(path, str) else [str(p) for p in path]


def _quaternions_xyzw(R) -> np.ndarray:
    """Unit quaternions (n, 4) (x, y, z, w) of rotation matrices (n, 3, 3): Shepperd's method, batched (each
    row takes the branch of its largest of trace and diagonal, as :func:`_quaternion_xyzw` does)."""
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    branch = np.argmax(np.stack([m00 + m11 + m22, m00, m11, m22], axis=1), axis=1)
    big = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], 1)
    s = 2.0 * np.sqrt(np.maximum(big[np.arange(len(R)), branch], 1e-300))
    d21, d02, d10 = R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]
    s01, s02, s12 = R[:, 0, 1] + R[:, 1, 0], R[:, 0, 2] + R[:, 2, 0], R[:, 1, 2] + R[:, 2, 1]
    candidates = np.stack(
        [
            np.stack([d21 / s, d02 / s, d10 / s, s / 4], axis=1),  # w largest
            np.stack([s / 4, s01 / s, s02 / s, d21 / s], axis=1),  # x largest
            np.stack([s01 / s, s / 4, s12 / s, d02 / s], axis=1),  # y largest
            np.stack([s02 / s, s12 / s, s / 4, d10 / s], axis=1),  # z largest
        ]
    )
    q = candidates[branch, np.arange(len(R))]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _ellipsoid_fields(metrics, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Half sizes (n, 3) and quaternions (n, 4) of the ellipsoids drawing PSD metrics (n, 3, 3): semi-axes
    scale·log(1 + λᵢ) along the eigenvectors (at least 0.1 mm, so a flat ellipsoid still shows)."""
    M = np.asarray(metrics, dtype=float).reshape(-1, 3, 3)
    lam, V = np.linalg.eigh(0.5 * (M + np.swapaxes(M, 1, 2)))
    V[np.linalg.det(V) < 0, :, 0] *= -1.0  # a rotation, not a reflection
    return np.maximum(scale * compress(lam), 1e-4), _quaternions_xyzw(V)


class _Block:
    """Rows of one kind of per-step data, one row per recorded frame, buffered and sent as columns.

    ``keys``: what the row's items are for (entities, leaves); ``send(key, indexes, items)`` turns one key's
    items over the buffered frames into ``send_columns`` calls. Items are whatever the caller appends (small
    arrays): the heavy conversion (eigendecompositions, quaternions) runs batched over all frames at send time.
    """

    __slots__ = ("keys", "send", "steps", "times", "rows")

    def __init__(self, keys: Sequence, send: Callable):
        self.keys = list(keys)
        self.send = send
        self.steps: list[int] = []
        self.times: list[float] = []
        self.rows: list[Sequence] = []

    def append(self, step: int, time: float | None, items: Sequence) -> None:
        self.steps.append(step)
        self.times.append(np.nan if time is None else time)
        self.rows.append(items)

    def flush(self, rr) -> None:
        if not self.rows:
            return
        times = np.asarray(self.times)
        indexes = [rr.TimeColumn("step", sequence=np.asarray(self.steps, dtype=np.int64))]
        if not np.isnan(times).any():
            indexes.append(rr.TimeColumn("sim_time", duration=times))
        for i, key in enumerate(self.keys):
            self.send(key, indexes, [row[i] for row in self.rows])
        self.steps, self.times, self.rows = [], [], []


# --- robot geometry from the URDF ----------------------------------------------------------------------------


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


def _rgba(values) -> np.ndarray:
    c = np.asarray(values, dtype=float).ravel()
    if c.size == 3:
        c = np.append(c, 1.0 if c.max() <= 1.0 else 255.0)
    return np.clip(np.round(c * 255.0 if c.max() <= 1.0 else c), 0, 255).astype(np.uint8)


def _mesh_file(filename: str, urdf_dir: Path, package_dirs) -> Path:
    from .robot import resolve_package_uri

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
            color = _rgba(visual.material.main_color)
        elif getattr(visual, "kind", None) == "face":
            color = _rgba(visual.main_color)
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
        return _rgba(material.color.rgba)
    named = materials.get(material.name)
    return _rgba(named.color.rgba) if named is not None and named.color is not None else None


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


@dataclass
class _RobotView:
    """What a recorder keeps about one robot it draws: where, which links, and how to place them fast."""

    robot: object
    path: str
    links: list[str]
    joints: np.ndarray  # (L,) the joint each link is fixed to
    R_joint_link: np.ndarray  # (L, 3, 3)
    t_joint_link: np.ndarray  # (L, 3)
    spheres: tuple | None  # (joints (N,), offsets in the joint frames (N, 3), radii (N,)), or None
    limit_threshold: float
    limits_entity: str  # robot/limits for the robot at world/robot, robot/<name>/limits for one at .../<name>


class _Series:
    __slots__ = ("steps", "times", "values", "width")

    def __init__(self, width: int):
        self.steps: list[int] = []
        self.times: list[float] = []
        self.values: list[np.ndarray] = []
        self.width = width


@dataclass
class _Anchor:
    """Where one leaf of a robot's tree is drawn: its term's ``index``, the anchor node's path and ``kind``
    ("position", "point", "axis", "pose"), the nodes between the anchor and the leaf whose Jacobians pull
    the leaf back (empty when they are offsets), and for axes and poses the frame's ``robot``, its ``joint``
    and its origin's ``offset`` in that joint's frame."""

    index: int
    kind: str
    anchor: str
    chain: list
    robot: object = None
    joint: int = 0
    offset: np.ndarray | None = None
    entity: str = ""


def _anchor_kind(node) -> str | None:
    from .maps.generic import Select
    from .maps.kinematics import FrameAxis, FramePose, FramePosition, LinkSpheres

    m = node.map
    if isinstance(m, FramePosition):
        return "position"
    if isinstance(m, FrameAxis):
        return "axis"
    if isinstance(m, FramePose):
        return "pose"
    if (
        isinstance(m, Select)
        and node.parent is not None
        and isinstance(node.parent.map, (LinkSpheres, FramePosition))
        and m.indices.size == 3
        and m.indices[0] % 3 == 0
        and np.array_equal(m.indices, m.indices[0] + np.arange(3))
    ):
        return "point"
    return None


def _node_states(result, tree) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every node's (x, ẋ) by path: a second-order result keeps them (``states()``); for a first-order one
    (which keeps none) the maps are evaluated again at q with q̇ = 0."""
    if hasattr(result, "states"):
        return result.states()
    out = {}
    for node in tree.nodes():
        if node.parent is None:
            out[node.path] = (result.q, np.zeros_like(result.q))
        else:
            x, xd = out[node.parent.path]
            y, J, _ = node.map.evaluate(x, xd)
            out[node.path] = (y, J @ xd)
    return out


def _task_anchors(terms, tree) -> list[_Anchor]:
    """For each leaf term, the nearest node above it (or its own) that is a place in the world."""
    nodes = {node.path: node for node in tree.nodes()}
    anchors = []
    for i, term in enumerate(terms):
        node = nodes.get(term.path.rsplit("/", 1)[0])
        chain = []
        while node is not None and node.map is not None:
            kind = _anchor_kind(node)
            if kind is not None:
                if all(n.map.identity_jacobian for n in chain):
                    chain = []
                dim = 6 if kind == "pose" else 3
                if not chain and np.shape(term.metric) != (dim, dim):
                    break  # an offset chain that changes the dimension: nothing sensible to draw
                anchor = _Anchor(i, kind, node.path, chain)
                if kind in ("axis", "pose"):
                    anchor.robot = node.map.robot
                    anchor.joint, _, anchor.offset = anchor.robot.frame_on_joint(node.map.frame)
                anchors.append(anchor)
                break
            chain.insert(0, node)
            node = node.parent
    return anchors


class Recorder:
    """Record a run to a Rerun ``.rrd`` file.

    ``path``: the file (default ``default_log_dir() / f"{app_id}.rrd"``); its folder is created.
    ``every``: :meth:`log_step` records steps k with k % every == 0 (and the last step seen, at close), so
    logging stays small next to the run. ``deterministic``: a fixed recording id (``recording_id`` or
    ``app_id``), no recording properties and no wall-clock log time, so two identical runs give recordings
    that ``rerun rrd compare`` finds equal (for tests).

    ``rec`` is the underlying ``rerun.RecordingStream`` for anything the helpers do not cover. Use the
    recorder as a context manager, or call :meth:`close`: it sends buffered scalars, flushes and closes the
    file, also when the run raised, so every step logged before an error is kept.
    """

    def __init__(
        self,
        path: str | Path | None = None,
        *,
        app_id: str = "rmptree",
        recording_id: str | None = None,
        every: int = 1,
        deterministic: bool = False,
    ):
        import rerun as rr

        if not isinstance(every, (int, np.integer)) or every < 1:
            raise ParameterError(f"Recorder(every=...) must be a positive integer, got {every!r}")
        self.every = int(every)
        self.path = Path(path) if path is not None else default_log_dir() / f"{app_id}.rrd"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if deterministic and recording_id is None:
            recording_id = app_id
        self._rr = rr
        self._stream = rr.RecordingStream(
            app_id, recording_id=recording_id, send_properties=not deterministic
        )
        if deterministic:
            rr.set_log_time_enabled(False, recording=self._stream)
        self._stream.save(self.path)
        self._unsynced: set[str] = set()  # timelines set here but not yet on the stream
        self.step: int | None = None
        self.time: float | None = None
        self._series: dict[str, _Series] = {}
        self._buffered = 0
        self._named: set[str] = set()
        self._trails: dict[str, list[np.ndarray]] = {}
        self._terms_of: tuple[object, list] | None = None
        self._paths: tuple[str, ...] = ()
        self._pending: tuple[tuple, Callable | None] | None = None
        self._blocks: dict[tuple, _Block] = {}
        self._styled: set[str] = set()
        self._robots: dict[str, _RobotView] = {}
        self._joint_names: list[str] | None = None
        self._tree = None
        self._weights_plan: tuple | None = None
        self._task_plan: tuple | None = None
        self._closed = False
        self.steps_logged = 0
        # Buffered scalars live in Python until sent: make sure a script that never closes keeps them.
        atexit.register(self.close)

    # --- lifecycle ----------------------------------------------------------------------------------------
    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def flush(self) -> None:
        """Send buffered scalars and rows and flush the stream to the file (blocks until written)."""
        self._check_open()
        self._send_buffered()
        self.rec.flush()

    def close(self) -> None:
        """Log the last step skipped by ``every``, send buffered scalars, flush and close the file.
        Safe to call twice; the recorder refuses to log afterwards."""
        if self._closed:
            return
        try:
            if self._pending is not None:
                args, extra = self._pending
                self._log_step(*args, extra=extra)
        finally:
            try:
                self._send_buffered()
            finally:
                self._closed = True
                atexit.unregister(self.close)
                self.rec.flush()
                self.rec.disconnect()  # writes the file's footer (its index of chunks)

    @property
    def closed(self) -> bool:
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise RecorderError(f"the recorder for {self.path} is closed")

    def __repr__(self) -> str:
        state = "closed" if self._closed else f"{self.steps_logged} steps logged"
        return f"Recorder('{self.path}', every={self.every}, {state})"

    # --- time ---------------------------------------------------------------------------------------------
    def due(self, k: int) -> bool:
        """Whether step k is one that :meth:`log_step` records (k % every == 0)."""
        return int(k) % self.every == 0

    def set_time(self, step: int | None = None, sim_time: float | None = None) -> None:
        """Set the ``step`` sequence and the ``sim_time`` timeline (seconds) for what is logged next.

        Buffered rows carry their own times; the stream's clock is set only when something is logged to it
        directly (through :attr:`rec`), which saves two rerun calls per recorded step."""
        self._check_open()
        if step is not None:
            self.step = int(step)
            self._unsynced.add("step")
        if sim_time is not None:
            self.time = float(sim_time)
            self._unsynced.add("sim_time")

    @property
    def rec(self):
        """The underlying ``rerun.RecordingStream``, its clock set to the recorder's current step and time."""
        if self._unsynced:
            if "step" in self._unsynced:
                self._stream.set_time("step", sequence=self.step)
            if "sim_time" in self._unsynced:
                self._stream.set_time("sim_time", duration=self.time)
            self._unsynced.clear()
        return self._stream

    # --- the tree -----------------------------------------------------------------------------------------
    def log_tree(self, tree, entity: str = "tree") -> None:
        """The declared tree (``str(tree)``: maps, leaves and their parameters) as static text. The recorder
        keeps the tree for :meth:`log_task_geometry`."""
        self._tree = tree
        # A markdown code block: the viewer's monospace font has the box-drawing characters of str(tree); its
        # proportional font, used for plain text, does not, and the viewer 0.41 panics on them.
        self.text(entity, f"```\n{tree}\n```", static=True)

    def log_step(self, k: int, t: float | None, q, qd, result, *, force: bool = False) -> bool:
        """Record step k at time t (s): the root state ``state/q``, ``state/qd`` and each leaf's metric weight
        (largest eigenvalue, :attr:`LeafTerm.weight`) under ``tree/<leaf path>/weight``.

        The signature is rollout's ``on_step``. Steps that are not :meth:`due` are skipped (unless ``force``)
        but the last one is kept, and logged at close if no later step was. Returns whether it logged.
        """
        return self._maybe_log(k, t, q, qd, result, force=force, extra=None)

    def step_logger(self, extra: Callable | None = None) -> Callable:
        """An ``on_step(k, t, q, qd, result)`` for rollout that runs :meth:`log_step` and then, on the steps
        it records, ``extra(k, t, q, qd, result)`` (a demo's own drawing: the scene, leaf arrows, ...)."""

        every = self.every

        def on_step(k, t, q, qd, result):
            # The fast path of a skipped rollout step: its arrays are the result's own, nothing to copy.
            if k % every and result is not None and q is result.q and qd is getattr(result, "qd", 0):
                if not self._closed:
                    self._pending = ((k, t, q, qd, result), extra)
                    return
            self._maybe_log(k, t, q, qd, result, force=False, extra=extra)

        return on_step

    def _maybe_log(self, k, t, q, qd, result, *, force: bool, extra: Callable | None) -> bool:
        if self._closed:
            self._check_open()
        if not force and k % self.every:
            # The state logged at close if the run ends here. Copies, as the caller may reuse its arrays, unless
            # they are the result's own (rollout's: fresh every step), which the result keeps anyway.
            if q is not getattr(result, "q", None):
                q = np.array(q, dtype=float)
            if qd is not None and qd is not getattr(result, "qd", None):
                qd = np.array(qd, dtype=float)
            self._pending = ((k, t, q, qd, result), extra)
            return False
        self._log_step(k, t, q, qd, result, extra=extra)
        return True

    def _log_step(self, k, t, q, qd, result, *, extra: Callable | None) -> None:
        self._pending = None
        self.set_time(k, t)
        if "state/q" not in self._named:  # the series' names, once: the robot's joint names if it has one
            n = np.size(q)
            joints = self._joint_names if self._joint_names and len(self._joint_names) == n else None
            self.scalar("state/q", q, names=joints or [f"q{i}" for i in range(n)])
            if qd is not None:
                self.scalar(
                    "state/qd", qd, names=[f"{j} velocity" for j in joints or [f"q{i}" for i in range(n)]]
                )
        else:
            self.scalar("state/q", q)
            if qd is not None:
                self.scalar("state/qd", qd)
        if result is not None:
            terms = self._terms(result)
            # The leaves' metrics, copied into one row; their largest eigenvalues are taken, batched, when sent.
            block = self._weights_block(terms)
            self._append(block, [np.concatenate([term.metric.ravel() for term in terms])])
        self.steps_logged += 1
        if extra is not None:
            extra(k, t, q, qd, result)

    def _weights_block(self, terms) -> _Block:
        """The block of the leaves' weights for this tree's leaves (one per leaf-path list). At send time the
        leaves are grouped by metric size, so one batched eigvalsh per group gives every frame's weights."""
        paths = self._paths
        if self._weights_plan is not None and self._weights_plan[0] == paths:
            return self._weights_plan[1]
        groups: dict[int, list[int]] = {}  # metric size m → leaves
        starts, start = [], 0
        for i, term in enumerate(terms):
            m = int(np.shape(term.metric)[0])
            groups.setdefault(m, []).append(i)
            starts.append(start)
            start += m * m
        entities = {i: "/".join(["tree", *term.path.split("/"), "weight"]) for i, term in enumerate(terms)}
        rr = self._rr
        for i, term in enumerate(terms):
            # Named by the leaf's path and coloured as its arrow and ellipse: one plot can hold them all.
            self._style(entities[i], rr.SeriesLines(names=[term.path], colors=[PALETTE[i % len(PALETTE)]]))

        def send(_, indexes, items):
            A = np.stack(items)  # (frames, Σ m²): every leaf's metric, row by row
            for m, idx in groups.items():
                stacked = np.stack(
                    [A[:, starts[i] : starts[i] + m * m].reshape(-1, m, m) for i in idx], axis=1
                )
                lam = (
                    stacked[..., 0, 0] if m == 1 else np.linalg.eigvalsh(stacked)[..., -1]
                )  # (frames, leaves)
                for j, i in enumerate(idx):
                    columns = rr.Scalars.columns(scalars=np.ascontiguousarray(lam[:, j]))
                    self.rec.send_columns(entities[i], indexes=indexes, columns=columns)

        block = self._blocks[("weights", paths)] = _Block([0], send)
        self._weights_plan = (paths, block)
        return block

    def _append(self, block: _Block, items) -> None:
        block.append(self.step, self.time, items)
        if len(block.rows) >= _BLOCK_BATCH:
            block.flush(self._rr)

    def _style(self, entity: str, archetype) -> None:
        """Static styling of an entity whose data comes in columns (names, colours, radii), once."""
        if entity not in self._styled:
            self._styled.add(entity)
            self.rec.log(entity, archetype, static=True)

    def _send_buffered(self) -> None:
        self._send_scalars()
        for block in self._blocks.values():
            block.flush(self._rr)

    def _terms(self, result, root: bool = False) -> list:
        # leaf_terms() is shared between the step's loggers; the pull-back to the root (a pass per leaf, the
        # largest recording cost) only when a logger draws root-space terms.
        cached = self._terms_of
        if (
            cached is None
            or cached[0] is not result
            or (root and cached[1] and cached[1][0].root_metric is None)
        ):
            terms = result.leaf_terms(root=root)
            self._paths = tuple(t.path for t in terms)  # the leaves' paths: the key of the blocks' plans
            self._terms_of = (result, terms)
        return self._terms_of[1]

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
                        quaternions=[rr.Quaternion(xyzw=_quaternion_xyzw(V))],
                        colors=[color],
                    ),
                )

    # --- robots ---------------------------------------------------------------------------------------------
    def log_robot(
        self,
        robot,
        path: str = "world/robot",
        *,
        collision: bool = False,
        color=None,
        spheres: bool = True,
        sphere_color=(255, 140, 40, 255),
        axis_length: float = 0.08,
        limit_threshold: float = 0.05,
    ) -> dict[str, LinkMesh]:
        """Draw a robot once, statically: each link's mesh from the URDF (:func:`link_meshes`: visual, or
        collision when ``collision`` or when the link has no visual) at ``<path>/<link>/visual`` in the link's
        frame, the end-effector frame's axes (``axis_length`` m), and the style of its collision spheres.
        ``color`` (RGB or RGBA) overrides the URDF's colours.

        Then call :meth:`log_robot_state` at every recorded step to move the links. Joint series
        (``state/q``) take the robot's joint names. ``limit_threshold`` (rad or m): a joint closer than this
        to a limit counts as an active limit in ``robot/limits/active``. Returns the meshes drawn.
        """
        self._check_open()
        rr = self._rr
        path = path.strip("/")
        meshes = link_meshes(robot, collision=collision)
        body = robot.link_names()
        links = [name for name in body if name in meshes] if meshes else list(body)
        if robot.ee_frame not in links:
            links.append(robot.ee_frame)
        for link in links:
            mesh = meshes.get(link)
            if mesh is None:
                continue
            colors = mesh.colors if color is None else np.tile(_rgba(color), (len(mesh.vertices), 1))
            self.rec.log(
                f"{path}/{link}/{mesh.source}",
                rr.Mesh3D(
                    vertex_positions=mesh.vertices,
                    triangle_indices=mesh.triangles,
                    vertex_normals=mesh.normals,
                    vertex_colors=colors,
                ),
                static=True,
            )
        self.rec.log(f"{path}/{robot.ee_frame}", rr.TransformAxes3D(axis_length), static=True)
        placements = [robot.frame_on_joint(link) for link in links]
        sphere_set = None
        if spheres and getattr(robot, "spheres", None) is not None and len(robot.spheres) > 0:
            # Each centre as an offset in its link's joint frame (public Robot API only).
            fixed = [robot.frame_on_joint(link) for link in robot.spheres.links]
            offsets = np.array([t + R @ c for (_, R, t), c in zip(fixed, np.asarray(robot.spheres.centers))])
            radii = np.asarray(robot.spheres.radii, dtype=float)
            sphere_set = (np.array([j for j, _, _ in fixed], dtype=np.intp), offsets, radii)
            # Wireframe balls: the meshes stay visible through them (solid spheres would hide the arm).
            self._style(
                f"{path}/spheres",
                rr.Ellipsoids3D.from_fields(
                    half_sizes=np.repeat(radii[:, None], 3, axis=1),
                    colors=[_rgba(sphere_color)],
                    fill_mode="majorwireframe",
                    line_radii=0.0008,
                ),
            )
        view = _RobotView(
            robot,
            path,
            links,
            np.array([j for j, _, _ in placements], dtype=np.intp),
            np.array([R for _, R, _ in placements]),
            np.array([t for _, _, t in placements]),
            sphere_set,
            float(limit_threshold),
            "robot/limits" if path == "world/robot" else f"robot/{path.split('/')[-1]}/limits",
        )
        self._robots[path] = view
        self._joint_names = list(robot.joint_names)
        self._robot_blocks(view)
        # Write the meshes (MBs) now: encoding them in rerun's background threads would compete with the run.
        self.rec.flush()
        return {link: meshes[link] for link in links if link in meshes}

    def robot_logger(
        self, robot, tree=None, *, extra: Callable | None = None, path: str = "world/robot", **geometry
    ) -> Callable:
        """A robot rollout's whole recording as one ``on_step``: logs the tree (if given) and draws the robot
        now, then on every recorded step (:meth:`step_logger`) runs :meth:`log_step`,
        :meth:`log_robot_state`, :meth:`log_task_geometry` (keyword arguments ``geometry`` go to it; skipped
        without a tree) and ``extra(k, t, q, qd, result)``.

        >>> rt.rollout(tree, robot.q0, dt=1 / 240, steps=960, on_step=rec.robot_logger(robot, tree))
        """
        if tree is not None:
            self.log_tree(tree)
        path = path.strip("/")
        if path not in self._robots or self._robots[path].robot is not robot:
            self.log_robot(robot, path)

        def draw(k, t, q, qd, result):
            self.log_robot_state(robot, q, qd, path=path)
            if self._tree is not None:
                self.log_task_geometry(result, **geometry)
            if extra is not None:
                extra(k, t, q, qd, result)

        return self.step_logger(draw)

    def _robot_blocks(self, view: _RobotView) -> None:
        rr, rec, path, robot = self._rr, self.rec, view.path, view.robot
        names = robot.joint_names
        limits = view.limits_entity
        self._style(f"{limits}/margin", rr.SeriesLines(names=[f"{n} margin" for n in names]))
        self._style(f"{limits}/active", rr.SeriesLines(names=["active limits"], colors=[[214, 39, 40]]))
        lower, upper = robot.lower, robot.upper
        unbounded = (np.abs(lower) > 1e10) & (np.abs(upper) > 1e10)

        def send(_, indexes, items):
            # Per frame: (q, joint rotations (nj, 3, 3), joint origins (nj, 3)); all the arithmetic is batched
            # over the frames here, so log_robot_state only keeps references.
            Q = np.stack([it[0] for it in items])
            R = np.stack([it[1] for it in items])
            P = np.stack([it[2] for it in items])
            frames = len(items)
            Rj = R[:, view.joints]
            R_link = Rj @ view.R_joint_link
            p_link = P[:, view.joints] + np.einsum("flij,lj->fli", Rj, view.t_joint_link)
            # Quaternions: rerun converts a mat3x3 column one Python object per matrix (4x slower).
            quats = _quaternions_xyzw(R_link).reshape(frames, -1, 4)
            for i, link in enumerate(view.links):
                columns = rr.Transform3D.columns(translation=p_link[:, i], quaternion=quats[:, i])
                rec.send_columns(f"{path}/{link}", indexes=indexes, columns=columns)
            if view.spheres is not None:
                j, offsets, _ = view.spheres
                centers = P[:, j] + np.einsum("fnij,nj->fni", R[:, j], offsets)
                n = centers.shape[1]
                columns = rr.Ellipsoids3D.columns(centers=centers.reshape(-1, 3)).partition(
                    lengths=[n] * frames
                )
                rec.send_columns(f"{path}/spheres", indexes=indexes, columns=columns)
            margin = np.minimum(Q - lower, upper - Q)
            margin[:, unbounded] = np.nan
            columns = rr.Scalars.columns(scalars=margin.ravel()).partition(lengths=[len(names)] * frames)
            rec.send_columns(f"{limits}/margin", indexes=indexes, columns=columns)
            active = np.count_nonzero(margin < view.limit_threshold, axis=1).astype(float)
            rec.send_columns(f"{limits}/active", indexes=indexes, columns=rr.Scalars.columns(scalars=active))

        self._blocks[("robot", path)] = _Block([0], send)

    def _view(self, robot, path: str | None) -> _RobotView:
        if path is not None:
            view = self._robots.get(path.strip("/"))
        else:
            view = next((v for v in self._robots.values() if v.robot is robot), None)
        if view is None or view.robot is not robot:
            raise RecorderError(
                f"log_robot_state: call log_robot({robot!r}) first (drawn robots: {list(self._robots) or 'none'})"
            )
        return view

    def log_robot_state(self, robot, q, qd=None, *, path: str | None = None) -> None:
        """The robot at q (at the current step, step 0 if no time was set): each link's world transform at
        ``<path>/<link>``, the collision-sphere centres at ``<path>/spheres``, and per joint the distance to its
        nearer limit (``robot/limits/margin``, rad or m) and the number of joints within ``limit_threshold``
        of a limit (``robot/limits/active``). Buffered (~2 µs a call); the poses are computed when sent.

        Poses come from the robot's shared kinematic state (:meth:`Robot.state`), which a rollout's last
        ``resolve`` at (q, q̇) has already computed: pass ``qd`` to reuse it. Equal to pinocchio's
        ``framesForwardKinematics`` placements ``data.oMf`` (base pose included).
        """
        self._check_open()
        view = self._view(robot, path)
        if self.step is None:
            self.set_time(0, 0.0)
        q = np.array(q, dtype=float)  # a copy: the caller may reuse its array
        state = robot.state(q, np.zeros_like(q) if qd is None else np.asarray(qd, dtype=float))
        # The state's arrays are made afresh for every (q, q̇) and never changed: keeping them is safe.
        self._append(self._blocks[("robot", view.path)], [(q, state.R, state.p)])

    def log_target(
        self,
        position,
        orientation=None,
        *,
        entity: str = "world/target",
        radius: float = 0.02,
        color=(40, 180, 60),
        axis_length: float = 0.1,
        label: str | None = None,
        static: bool = False,
    ) -> None:
        """A target at the current time: a point at ``position`` (3,) (m) and, with ``orientation`` (a 3x3
        rotation or a 4x4 pose), its axes as red/green/blue arrows of ``axis_length`` m at ``entity/axes``.
        Log it again when the target moves (the viewer shows the latest)."""
        self._check_open()
        rr = self._rr
        p = lift3(position)
        labels = None if label is None else [label]
        self.rec.log(entity, rr.Points3D(p, radii=radius, colors=[color], labels=labels), static=static)
        axes = f"{entity.rstrip('/')}/axes"
        if orientation is None:
            if axes in self._styled:
                self.rec.log(axes, rr.Clear(recursive=False), static=static)
            return
        R = np.asarray(orientation, dtype=float)
        R = R[:3, :3] if R.shape == (4, 4) else R
        if R.shape != (3, 3):
            raise ShapeError(f"log_target: orientation must be a 3x3 rotation or a 4x4 pose, got {R.shape}")
        self._styled.add(axes)
        self.rec.log(
            axes,
            rr.Arrows3D(
                origins=np.repeat(p, 3, axis=0),
                vectors=axis_length * R.T,
                colors=[[230, 40, 40], [40, 200, 40], [40, 90, 230]],
                radii=0.004,
            ),
            static=static,
        )

    # --- a robot's tree in task space -------------------------------------------------------------------------
    def log_task_geometry(
        self,
        result,
        tree=None,
        *,
        force_scale: float = 0.05,
        metric_scale: float = 0.015,
        axis_length: float = 0.1,
        entity: str = "tree",
    ) -> int:
        """Each leaf of a robot's tree drawn where it acts: for a leaf below a frame's position
        (:class:`~rmptree.maps.FramePosition`, or 3 coordinates Selected from a points map such as
        LinkSpheres), at that point; below a :class:`~rmptree.maps.FrameAxis`, at the axis tip
        (frame origin + ``axis_length``·axis); below a :class:`~rmptree.maps.FramePose`, its position part at
        the frame. ``tree/<leaf path>/force``: an arrow along the leaf's force seen in that space, of length
        force_scale·log(1 + ‖f‖) (m); ``tree/<leaf path>/metric``: an ellipsoid of semi-axes
        metric_scale·log(1 + λᵢ) (m) along the metric's eigenvectors.

        Maps between the frame's node and the leaf (an Affine offset, a distance) are pulled back through
        their Jacobians: Jᵀf and JᵀMJ (the curvature term J̇ẋ is left out of the picture). Leaves on the root
        or on joint-space maps have no place in the world and are not drawn here (their weights are plotted).
        ``tree`` defaults to the one given to :meth:`log_tree`. Buffered; returns the number of leaves drawn.
        """
        self._check_open()
        tree = tree if tree is not None else self._tree
        if tree is None:
            raise RecorderError("log_task_geometry needs the tree: pass it, or call log_tree(tree) first")
        terms = self._terms(result)
        block, anchors = self._task_block(terms, tree, force_scale, metric_scale, axis_length, entity)
        if not anchors:
            return 0
        states = _node_states(result, tree)
        # A first-order result's leaves hold gradients: draw the descent direction −∇ψ.
        sign = -1.0 if isinstance(result, NaturalGradient) else 1.0
        q = result.q
        qd = result.qd if hasattr(result, "qd") else np.zeros_like(q)
        parts = []
        for a in anchors:
            term = terms[a.index]
            M, f = term.metric, term.force
            if a.chain:
                J = None
                for node in a.chain:
                    x, xd = states[node.parent.path]
                    Jc = node.map.evaluate(x, xd)[1]
                    J = Jc if J is None else Jc @ J
                M, f = J.T @ M @ J, J.T @ f
            if a.kind == "pose":
                M, f = M[:3, :3], f[:3]
            parts += (states[a.anchor][0][:3], f if sign > 0 else -f, M.ravel())
        # One row (a copy) of every anchor's value, force and metric; and the kinematic state of each robot
        # with a frame axis or pose anchor (made afresh per (q, q̇)), from which frame origins are computed
        # when sent.
        robots = self._task_plan[3]
        self._append(block, [(np.concatenate(parts), [robot.state(q, qd) for robot in robots])])
        return len(anchors)

    def _task_block(self, terms, tree, force_scale, metric_scale, axis_length, entity):
        paths = self._paths
        key = (paths, id(tree), force_scale, metric_scale, axis_length, entity)
        if self._task_plan is not None and self._task_plan[0] == key:
            return self._task_plan[1], self._task_plan[2]
        anchors = _task_anchors(terms, tree)
        robots = list({id(a.robot): a.robot for a in anchors if a.robot is not None}.values())
        rr, rec = self._rr, self.rec
        for a in anchors:
            base = "/".join([entity, *terms[a.index].path.split("/")])
            color = PALETTE[a.index % len(PALETTE)]
            self._style(f"{base}/force", rr.Arrows3D.from_fields(colors=[color], radii=0.006))
            self._style(f"{base}/metric", rr.Ellipsoids3D.from_fields(colors=[color], line_radii=0.0015))
            a.entity = base

        def send(_, indexes, items):
            frames = len(items)
            A = np.stack([row for row, _ in items]).reshape(frames, len(anchors), 15)  # value, force, metric
            origins, f = A[:, :, :3].copy(), A[:, :, 3:6]
            for i, a in enumerate(anchors):
                if a.robot is not None:  # the frame's origin from the kept states (+ the axis, for an axis)
                    r = robots.index(a.robot)
                    R = np.stack([states[r].R[a.joint] for _, states in items])
                    p = np.stack([states[r].p[a.joint] for _, states in items])
                    frame = p + R @ a.offset
                    origins[:, i] = frame + axis_length * origins[:, i] if a.kind == "axis" else frame
            norm = np.linalg.norm(f, axis=2, keepdims=True)
            vectors = np.where(
                norm > 0, f * (force_scale * compress(norm) / np.where(norm > 0, norm, 1.0)), 0.0
            )
            half, quats = _ellipsoid_fields(A[:, :, 6:], metric_scale)  # all anchors and frames at once
            half, quats = half.reshape(frames, -1, 3), quats.reshape(frames, -1, 4)
            for i, a in enumerate(anchors):
                columns = rr.Arrows3D.columns(origins=origins[:, i], vectors=vectors[:, i])
                rec.send_columns(f"{a.entity}/force", indexes=indexes, columns=columns)
                columns = rr.Ellipsoids3D.columns(
                    centers=origins[:, i], half_sizes=half[:, i], quaternions=quats[:, i]
                )
                rec.send_columns(f"{a.entity}/metric", indexes=indexes, columns=columns)

        block = self._blocks[("task", *key)] = _Block([0], send)
        self._task_plan = (key, block, anchors, robots)
        return block, anchors

    def send_layout(self, plots: Sequence[str] = (), *, eye=None, timeline: str = "sim_time") -> None:
        """A viewer layout for a run: the scene in 3-D on the left (everything spatial: ``world/...`` and the
        leaves' arrows and ellipses); on the right one plot of every leaf's weight (which leaf dominates,
        when), one plot per entity in ``plots``, and tabs with the root state and the declared tree.

        ``eye``: (camera position, look-at point) in scene units, z up; e.g. ((0, -4, 9), (0, 0, 0)) looks
        down on a plane. Without a layout the viewer makes one plot per scalar entity.
        """
        self._check_open()
        import rerun.blueprint as rrb

        controls = None
        if eye is not None:
            position, target = eye
            controls = rrb.EyeControls3D(
                kind=rrb.Eye3DKind.Orbital,
                position=lift3(position)[0],
                look_target=lift3(target)[0],
                eye_up=[0.0, 0.0, 1.0],
            )
        scene = rrb.Spatial3DView(origin="/", name="scene", eye_controls=controls)
        weights = rrb.TimeSeriesView(origin="/tree", name="leaf weights (largest metric eigenvalue)")
        views = [weights] + [
            rrb.TimeSeriesView(origin=f"/{p.strip('/')}", name=p.split("/")[-1]) for p in plots
        ]
        state = rrb.Tabs(
            rrb.TimeSeriesView(origin="/state/q", name="q"),
            rrb.TimeSeriesView(origin="/state/qd", name="qd"),
            rrb.TextDocumentView(origin="/tree", name="tree"),
        )
        right = rrb.Vertical(*views, state)
        self.rec.send_blueprint(
            rrb.Blueprint(
                rrb.Horizontal(scene, right, column_shares=[3, 2]),
                rrb.TimePanel(timeline=timeline),
                collapse_panels=True,
            )
        )

    # --- generic helpers ----------------------------------------------------------------------------------
    def log(self, entity: str | Sequence[str], archetype, *, static: bool = False) -> None:
        """Log any rerun archetype at the current time (or as static)."""
        self._check_open()
        self.rec.log(_entity(entity), archetype, static=static)

    def text(self, entity: str | Sequence[str], text: str, *, static: bool = True) -> None:
        """A markdown document. Put box-drawing or other symbol characters in a code block: outside one, the
        viewer (0.41) lacks their glyphs and panics."""
        self.log(entity, self._rr.TextDocument(text, media_type="text/markdown"), static=static)

    def scalar(
        self, entity: str | Sequence[str], value, *, names: Sequence[str] | None = None, colors=None
    ) -> None:
        """One scalar, or a vector of them (one series each), at the current step and sim_time.

        Values are buffered and sent as columns (cheap: ~1 µs a value instead of ~50 µs a log call); ``names``
        and ``colors`` style the series, once. Without a current step (no :meth:`set_time` yet) the value is
        logged at once.
        """
        self._check_open()
        v = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
        key = entity if isinstance(entity, str) else "/".join(entity)
        if (names is not None or colors is not None) and key not in self._named:
            self._named.add(key)
            style = self._rr.SeriesLines(names=None if names is None else list(names), colors=colors)
            self.rec.log(_entity(entity), style, static=True)
        if self.step is None:
            self.rec.log(_entity(entity), self._rr.Scalars(v))
            return
        series = self._series.get(key)
        if series is None or series.width != v.size:
            if series is not None:
                self._send_scalars()
            series = self._series[key] = _Series(v.size)
        series.steps.append(self.step)
        series.times.append(self.time if self.time is not None else np.nan)
        series.values.append(v)
        self._buffered += 1
        if self._buffered >= _SCALAR_BATCH:
            self._send_scalars()

    def scalars(self, values: Mapping[str, float], prefix: str = "") -> None:
        """Several named scalars at once: ``{"distance_to_goal": 0.3, ...}`` under ``prefix``."""
        for name, value in values.items():
            self.scalar(f"{prefix}/{name}" if prefix else name, value)

    def _send_scalars(self) -> None:
        rr = self._rr
        for key, s in self._series.items():
            if not s.steps:
                continue
            times = np.asarray(s.times)
            indexes = [rr.TimeColumn("step", sequence=np.asarray(s.steps, dtype=np.int64))]
            if not np.isnan(times).any():
                indexes.append(rr.TimeColumn("sim_time", duration=times))
            values = np.concatenate(s.values)
            columns = rr.Scalars.columns(scalars=values)
            if s.width > 1:
                columns = columns.partition(lengths=[s.width] * len(s.steps))
            self.rec.send_columns(key, indexes=indexes, columns=columns)
            s.steps, s.times, s.values = [], [], []
        self._buffered = 0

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
