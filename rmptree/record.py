"""Recording runs to Rerun ``.rrd`` files: the tree, each leaf's weight, force and metric, and the scene.

Rerun is imported only when a :class:`Recorder` is made, so ``import rmptree`` stays fast (rerun takes ~0.7 s
to import). A recording is saved to a file (no viewer, no network); open it with ``rerun FILE.rrd``.

>>> with Recorder("logs/run.rrd", every=4) as recorder:
...     recorder.log_tree(tree)
...     rollout(tree, q0, on_step=recorder.log_step)

Entity layout: ``tree`` holds the declared tree as text, ``tree/<leaf path>/weight`` each leaf's largest
metric eigenvalue, ``tree/<leaf path>/force`` and ``.../metric`` its root-space force arrow and metric
ellipse (:meth:`Recorder.log_leaf_geometry`), ``state/q``, ``state/qd`` the root state. Timelines: ``step``
(the rollout's step index) and ``sim_time`` (simulated seconds).
"""

from __future__ import annotations

import atexit
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from .errors import ParameterError, RmpTreeError, ShapeError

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
    return f"{shown(rerun) if rerun.exists() else 'rerun'} {shown(Path(path).absolute())}"


def announce(path: str | Path) -> None:
    """Print where a recording is and the command that opens it (what every demo ends with)."""
    print(f"recorded to {Path(path)}\nopen it with: {viewer_command(path)}")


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


class _Series:
    __slots__ = ("steps", "times", "values", "width")

    def __init__(self, width: int):
        self.steps: list[int] = []
        self.times: list[float] = []
        self.values: list[np.ndarray] = []
        self.width = width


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
        self.rec = rr.RecordingStream(app_id, recording_id=recording_id, send_properties=not deterministic)
        if deterministic:
            rr.set_log_time_enabled(False, recording=self.rec)
        self.rec.save(self.path)
        self.step: int | None = None
        self.time: float | None = None
        self._series: dict[str, _Series] = {}
        self._buffered = 0
        self._named: set[str] = set()
        self._trails: dict[str, list[np.ndarray]] = {}
        self._terms_of: tuple[object, list] | None = None
        self._pending: tuple[tuple, Callable | None] | None = None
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
        """Send buffered scalars and flush the stream to the file (blocks until written)."""
        self._check_open()
        self._send_scalars()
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
                self._send_scalars()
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
        """Set the ``step`` sequence and the ``sim_time`` timeline (seconds) for what is logged next."""
        self._check_open()
        if step is not None:
            self.step = int(step)
            self.rec.set_time("step", sequence=self.step)
        if sim_time is not None:
            self.time = float(sim_time)
            self.rec.set_time("sim_time", duration=self.time)

    # --- the tree -----------------------------------------------------------------------------------------
    def log_tree(self, tree, entity: str = "tree") -> None:
        """The declared tree (``str(tree)``: maps, leaves and their parameters) as static text."""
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

        def on_step(k, t, q, qd, result):
            self._maybe_log(k, t, q, qd, result, force=False, extra=extra)

        return on_step

    def _maybe_log(self, k, t, q, qd, result, *, force: bool, extra: Callable | None) -> bool:
        self._check_open()
        if not force and not self.due(k):
            # Copies: the caller may reuse its arrays; this is the state logged at close if the run ends here.
            qd = None if qd is None else np.array(qd, dtype=float)
            self._pending = ((k, t, np.array(q, dtype=float), qd, result), extra)
            return False
        self._log_step(k, t, q, qd, result, extra=extra)
        return True

    def _log_step(self, k, t, q, qd, result, *, extra: Callable | None) -> None:
        self._pending = None
        self.set_time(k, t)
        self.scalar("state/q", q, names=[f"q{i}" for i in range(np.size(q))])
        if qd is not None:
            self.scalar("state/qd", qd, names=[f"qd{i}" for i in range(np.size(qd))])
        if result is not None:
            for i, term in enumerate(self._terms(result)):
                # Named by the leaf's path and coloured as its arrow and ellipse: one plot can hold them all.
                self.scalar(
                    ["tree", *term.path.split("/"), "weight"],
                    term.weight,
                    names=[term.path],
                    colors=[PALETTE[i % len(PALETTE)]],
                )
        self.steps_logged += 1
        if extra is not None:
            extra(k, t, q, qd, result)

    def _terms(self, result) -> list:
        # leaf_terms() costs a pass over the tree: share it between log_step and log_leaf_geometry.
        if self._terms_of is None or self._terms_of[0] is not result:
            self._terms_of = (result, result.leaf_terms())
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
        for i, term in enumerate(self._terms(result)):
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
