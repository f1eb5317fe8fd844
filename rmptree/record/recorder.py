"""The recorder: its stream and timelines, the steps it records (root state, leaf weights) and the buffers it
sends as columns. Drawing, robots and task-space geometry come from its mixins."""

from __future__ import annotations

import atexit
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from . import columns as buffers  # their batch sizes, read when used (the tests set them)
from .columns import Block, Series, time_indexes
from .drawing import DrawingMixin, entity_path
from .errors import RecorderError
from .files import default_log_dir
from .geometry import PALETTE
from .guidance import GuidanceMixin
from .layout import LayoutMixin
from .robot import RobotMixin, RobotView
from .task import TaskGeometryMixin
from .world import WorldMixin

DISPLAY_FPS = 30.0  # frames per simulated second that recordings aim for (the viewer plays ~60)


class _Term:
    """A leaf's part of a recorded step, as the leaf returned it: ``raw`` is its metric as given (a diagonal
    stays 1-D), ``metric`` the square matrix, made when first asked for (most loggers only need ``raw``)."""

    __slots__ = ("path", "leaf", "x", "xd", "raw", "force", "_full")

    def __init__(self, path, leaf, x, xd, raw, force):
        self.path, self.leaf, self.x, self.xd, self.raw, self.force = path, leaf, x, xd, raw, force
        self._full = None

    @property
    def metric(self) -> np.ndarray:
        if self._full is None:
            self._full = np.diag(self.raw) if self.raw.ndim == 1 else self.raw
        return self._full


class _LeafOutputs:
    """A recorded step's leaf outputs (an :class:`~rmptree.evaluation.Evaluation`'s) as a sequence of
    :class:`_Term`, each made when first indexed: a step reads every leaf's raw metric (``raws``) but the
    terms of few (the drawn anchors)."""

    __slots__ = ("_evaluation", "_outputs", "_made", "raws", "paths")

    def __init__(self, evaluation):
        self._evaluation = evaluation
        self._outputs = evaluation.outputs
        self.raws = [M for M, _ in self._outputs]
        self._made: list[_Term | None] = [None] * len(self.raws)
        self.paths = evaluation.plan.leaf_paths

    def __len__(self) -> int:
        return len(self._made)

    def __getitem__(self, i: int) -> _Term:
        term = self._made[i]
        if term is None:
            evaluation = self._evaluation
            k, leaf = evaluation.plan.leaves[i]
            push = evaluation.push
            term = self._made[i] = _Term(self.paths[i], leaf, push.xs[k], push.xds[k], *self._outputs[i])
        return term

    def __iter__(self):
        return (self[i] for i in range(len(self._made)))


def _raw(term) -> np.ndarray:
    """A term's metric as the leaf gave it (a LeafTerm's is always square)."""
    return term.raw if type(term) is _Term else term.metric


def _raws(terms) -> list[np.ndarray]:
    """Every term's metric as its leaf gave it."""
    return terms.raws if type(terms) is _LeafOutputs else [_raw(t) for t in terms]


def _varying_weight(M: np.ndarray) -> float:
    """The weight (largest eigenvalue) of a metric whose size varies: the largest diagonal entry of a diagonal
    metric (an elementwise leaf's, e.g. CollisionAvoidance over the active pairs), 0 with no coordinate."""
    if M.size == 0:
        return 0.0
    if M.ndim == 1:
        return float(M.max())
    d = M.diagonal()
    if np.count_nonzero(M) > np.count_nonzero(d):
        return float(np.linalg.eigvalsh(M)[-1])
    return float(d.max())


def _leaf_outputs(result) -> list:
    """Each leaf's output at this step as :class:`_Term` (what ``leaf_terms(root=False)`` gives, without
    squaring the diagonal metrics nor building the public dataclasses), from the result's evaluation."""
    evaluation = getattr(result, "evaluation", None)
    if evaluation is None:
        return result.leaf_terms(root=False) if hasattr(result, "leaf_terms") else []
    return _LeafOutputs(evaluation)


def display_every(dt: float, fps: float = DISPLAY_FPS) -> int:
    """The ``every`` that records a run of time step ``dt`` (s) at about ``fps`` frames per simulated
    second: round(1 / (fps·dt)), at least 1 (dt = 0.01 s: every 3rd step; dt = 1/300 s: every 10th)."""
    if not (dt > 0 and math.isfinite(dt)) or not (fps > 0 and math.isfinite(fps)):
        raise ParameterError(f"display_every needs dt > 0 and fps > 0, got dt={dt!r}, fps={fps!r}")
    return max(1, round(1.0 / (fps * dt)))


class Recorder(DrawingMixin, LayoutMixin, RobotMixin, TaskGeometryMixin, WorldMixin, GuidanceMixin):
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
        self._series: dict[str, Series] = {}
        self._buffered = 0
        self._named: set[str] = set()
        self._trails: dict[str, list[np.ndarray]] = {}
        self._terms_of: tuple[object, list] | None = None
        self._paths: tuple[str, ...] = ()
        self._paths_source: list | None = None  # the list _paths was made from (a tree plan's leaf paths)
        self._pending: tuple[tuple, Callable | None] | None = None
        self._blocks: dict[tuple, Block] = {}
        self._styled: set[str] = set()
        self._robots: dict[str, RobotView] = {}
        self._joint_names: list[str] | None = None
        self._tree = None
        self._weights_plan: tuple | None = None
        self._varying_leaves: set[str] = set()  # leaves whose metric size varies: weights taken per step
        self._worlds: dict = {}  # path → the world drawn there (WorldMixin)
        self._obstacle_plan: tuple | None = None  # the tree's ObstacleDistances nodes (WorldMixin)
        self._covering: dict = {}  # which of them give a robot's clearance (WorldMixin)
        self._task_plan: tuple | None = None
        self._guidance: dict[str, tuple[int, int]] = {}  # path → (plans drawn, events logged) (GuidanceMixin)
        self._layout: tuple | None = None  # (plots, eye, timeline) of send_layout (LayoutMixin)
        self._extents: dict[str, list[float]] = {}  # entity → [lo, hi] of its plotted values (LayoutMixin)
        self._span: tuple | None = None  # the first and last recorded (step, time) (LayoutMixin)
        self._timed = False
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
                self._final_layout()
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
        # The tree's acceleration M⁺f against the one commanded (the limit-aware resolve's, or the command
        # stage's when the rollout executes), per joint.
        rmp = getattr(result, "unconstrained_qdd", None)
        command = None if rmp is None else getattr(result, "executed_qdd", None)
        command = result.qdd if rmp is not None and command is None else command
        if "state/q" not in self._named:  # the series' names, once: the robot's joint names if it has one
            n = np.size(q)
            joints = self._joint_names if self._joint_names and len(self._joint_names) == n else None
            joints = joints or [f"q{i}" for i in range(n)]
            self.scalar("state/q", q, names=joints)
            if qd is not None:
                self.scalar("state/qd", qd, names=[f"{j} velocity" for j in joints])
            if rmp is not None:
                self.scalar("state/qdd", rmp, names=[f"{j} RMP acceleration" for j in joints])
                self.scalar(
                    "state/qdd_command", command, names=[f"{j} commanded acceleration" for j in joints]
                )
        else:
            self.scalar("state/q", q)
            if qd is not None:
                self.scalar("state/qd", qd)
            if rmp is not None:
                self.scalar("state/qdd", rmp)
                self.scalar("state/qdd_command", command)
        if result is not None:
            terms = self._terms(result)
            # The leaves' metrics, copied into one row; their largest eigenvalues are taken, batched, when sent.
            # A leaf whose metric changes size (on a node of varying dimension) has its weight taken now.
            raws = _raws(terms)
            block, fixed, varying, width = self._weights_block(terms, raws)
            row = [raws[i].ravel() for i in fixed]
            if varying:
                row.append(np.array([_varying_weight(raws[i]) for i in varying]))
            row = np.concatenate(row)
            if row.shape[0] != width:  # a metric changed shape: a new plan, with that leaf's weight per step
                block, fixed, varying, width = self._weights_block(terms, raws, changed=True)
                row = [raws[i].ravel() for i in fixed]
                row.append(np.array([_varying_weight(raws[i]) for i in varying]))
                row = np.concatenate(row)
            self._append(block, [row])
        self.steps_logged += 1
        if extra is not None:
            extra(k, t, q, qd, result)

    def _weights_block(self, terms, raws, changed: bool = False) -> tuple[Block, list[int], list[int], int]:
        """The block of the leaves' weights for this tree's leaves (one per leaf-path list), with the leaves whose
        metrics go into the row (``fixed``) and those whose weight does (``varying``: on a node of varying
        dimension, such as ObstacleDistances, or seen to change size). At send time the fixed leaves are grouped
        by metric shape, so one batched eigvalsh per group of square metrics (a max per diagonal one) gives
        every frame's weights. Returns (block, fixed, varying, the row's width): the caller checks the width,
        which changes with any fixed leaf's metric shape (a diagonal and a square of one size differ in width
        unless both are 1 x 1, whose weight is the same), and asks again with ``changed``."""
        paths = self._paths
        plan = self._weights_plan
        if plan is not None and plan[0] is paths:
            block, fixed, varying, shapes, width = plan[1:]
            if not changed:
                return block, fixed, varying, width
            # A metric changed shape: send the rows buffered so far, and take that leaf's weight at each step.
            block.flush(self._rr)
            self._varying_leaves.update(terms[i].path for i, m in zip(fixed, shapes) if raws[i].shape != m)
        varies = set(self._varying_leaves)
        if self._tree is not None:
            varies |= {node.path for node in self._tree.nodes() if node.dim is None}
        fixed, varying = [], []
        for i, term in enumerate(terms):
            node = term.path.rpartition("/")[0]
            (varying if term.path in varies or node in varies or raws[i].size == 0 else fixed).append(i)
        shapes = {i: raws[i].shape for i in fixed}
        groups: dict[tuple, list[int]] = {}  # metric shape (m,) or (m, m) → leaves
        starts, start = {}, 0
        for i in fixed:
            shape = shapes[i]
            groups.setdefault(shape, []).append(i)
            starts[i] = start
            start += int(np.prod(shape))
        entities = {i: "/".join(["tree", *term.path.split("/"), "weight"]) for i, term in enumerate(terms)}
        rr = self._rr
        for i, term in enumerate(terms):
            # Named by the leaf's path and coloured as its arrow and ellipse: one plot can hold them all.
            self._style(entities[i], rr.SeriesLines(names=[term.path], colors=[PALETTE[i % len(PALETTE)]]))

        def send(_, indexes, items):
            # (frames, Σ m² + varying): every fixed leaf's metric, row by row, then the varying leaves' weights
            A = np.stack(items)
            for shape, idx in groups.items():
                size = int(np.prod(shape))
                stacked = np.stack(
                    [A[:, starts[i] : starts[i] + size].reshape(-1, *shape) for i in idx], axis=1
                )
                if len(shape) == 1:  # diagonal metrics: the largest entry
                    lam = stacked.max(axis=-1)
                elif shape[0] == 1:
                    lam = stacked[..., 0, 0]
                else:
                    lam = np.linalg.eigvalsh(stacked)[..., -1]  # (frames, leaves)
                for j, i in enumerate(idx):
                    self._note_extent(entities[i], lam[:, j])
                    columns = rr.Scalars.columns(scalars=np.ascontiguousarray(lam[:, j]))
                    self.rec.send_columns(entities[i], indexes=indexes, columns=columns)
            for j, i in enumerate(varying):
                self._note_extent(entities[i], A[:, start + j])
                columns = rr.Scalars.columns(scalars=np.ascontiguousarray(A[:, start + j]))
                self.rec.send_columns(entities[i], indexes=indexes, columns=columns)

        block = self._blocks[("weights", paths, tuple(varying))] = Block([0], send)
        width = start + len(varying)
        self._weights_plan = (paths, block, fixed, varying, [shapes[i] for i in fixed], width)
        return block, fixed, varying, width

    def _append(self, block: Block, items) -> None:
        block.append(self.step, self.time, items)
        if len(block.rows) >= buffers.BLOCK_BATCH:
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
            or (root and cached[1] and getattr(cached[1][0], "root_metric", None) is None)
        ):
            terms = result.leaf_terms(root=True) if root else _leaf_outputs(result)
            # The leaves' paths, the key of the blocks' plans: one tuple per tree plan, so keys compare fast.
            paths = terms.paths if type(terms) is _LeafOutputs else [t.path for t in terms]
            if paths is not self._paths_source and list(self._paths) != paths:
                self._paths = tuple(paths)
            self._paths_source = paths
            self._terms_of = (result, terms)
        return self._terms_of[1]

    # --- scalars ------------------------------------------------------------------------------------------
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
            self.rec.log(entity_path(entity), style, static=True)
        if self.step is None:
            self.rec.log(entity_path(entity), self._rr.Scalars(v))
            return
        series = self._series.get(key)
        if series is None or series.width != v.size:
            if series is not None:
                self._send_scalars()
            series = self._series[key] = Series(v.size)
        series.steps.append(self.step)
        series.times.append(self.time if self.time is not None else np.nan)
        series.values.append(v)
        self._buffered += 1
        if self._buffered >= buffers.SCALAR_BATCH:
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
            indexes = time_indexes(rr, s.steps, s.times)
            values = np.concatenate(s.values)
            self._note_extent(key, values)
            self._note_span(s.steps, s.times)
            columns = rr.Scalars.columns(scalars=values)
            if s.width > 1:
                columns = columns.partition(lengths=[s.width] * len(s.steps))
            self.rec.send_columns(key, indexes=indexes, columns=columns)
            s.steps, s.times, s.values = [], [], []
        self._buffered = 0
