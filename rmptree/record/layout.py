"""The viewer layout of a recording: the scene large on the left, a few plots on the right.

When the recording closes, the layout is sent again with each plot's vertical range set from the data it
shows (the viewer fits a plot only while it is open, so a file opened at its end, or a headless picture of it,
would show [-1, 1]); a clearance plot keeps 0 in range and gets a red ``contact`` line there. A recording
that sent no layout gets one at close from the scalars it holds, instead of the viewer's grid of every entity.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .geometry import lift3

MAX_PLOTS = 6  # plots in a layout made for a recording that sent none (beside the leaf weights and the state)
_TABBED = 3  # with more plots than this, the leaf weights join the state's tabs
_CONTACT_COLOR = (230, 60, 50)


def plot_range(lo: float, hi: float, *, zero: bool = False) -> tuple[float, float]:
    """A vertical range showing [lo, hi] with a 5 % margin on each side (and 0, if ``zero``); a flat series
    gets ±10 % of its value (at least ±1e-3)."""
    if zero:
        lo, hi = min(lo, 0.0), max(hi, 0.0)
    span = hi - lo
    pad = 0.05 * span if span > 0 else max(0.1 * abs(hi), 1e-3)
    return lo - pad, hi + pad


def _is_clearance(origin: str) -> bool:
    return "clearance" in origin.rstrip("/").rpartition("/")[2]


def _under(key: str, origin: str) -> bool:
    origin = origin.strip("/")
    return not origin or key == origin or key.startswith(origin + "/")


class LayoutMixin:
    """The :class:`~rmptree.record.Recorder` methods that lay out the viewer, and the extent of every plotted
    series (``_extents``: entity → [lo, hi], kept as the buffered rows are sent)."""

    # How the viewer's timeline starts: None (the viewer's default: at the start, paused), "playing", or
    # "following" (at the latest data: the end of a finished run; the screenshot tool uses it).
    play_state: str | None = None
    time_panel: str | None = None  # "collapsed" hides the time panel but its play controls (for pictures)

    def send_layout(self, plots: Sequence[str] = (), *, eye=None, timeline: str = "sim_time") -> None:
        """A viewer layout for a run: the scene in 3-D on the left (everything spatial: ``world/...`` and the
        leaves' arrows and ellipses); on the right one plot of every leaf's weight (which leaf dominates,
        when), one plot per entity in ``plots``, and tabs with the root state and the declared tree.

        ``eye``: (camera position, look-at point) in scene units, z up; e.g. ((0, -4, 9), (0, 0, 0)) looks
        down on a plane. At close the layout is sent again with every plot's range set from its data. Without
        a layout, close makes one from the recorded scalars (:data:`MAX_PLOTS` of them).
        """
        self._check_open()
        self._layout = (tuple(str(p).strip("/") for p in plots), eye, timeline, False)
        self._send_blueprint(final=False)

    def _note_extent(self, key: str, values) -> None:
        """Widen the recorded extent of entity ``key`` by ``values`` (non-finite ones ignored)."""
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            return
        lo, hi = float(v.min()), float(v.max())
        old = self._extents.get(key)
        self._extents[key] = [lo, hi] if old is None else [min(old[0], lo), max(old[1], hi)]

    def plot_ranges(self) -> dict[str, tuple[float, float]]:
        """The vertical range of each plot of the layout (by its origin), from the data recorded so far: what
        close sends (it sends what is buffered first). Plots without data are left out."""
        if not self._closed:
            self._send_buffered()
        plots = self._layout[0] if self._layout is not None else self._default_plots()
        out = {}
        for origin in ("tree", *plots, "state/q", "state/qd"):
            spans = [e for k, e in self._extents.items() if _under(k, origin)]
            if spans:
                lo, hi = min(s[0] for s in spans), max(s[1] for s in spans)
                out[origin] = plot_range(lo, hi, zero=_is_clearance(origin))
        return out

    def _default_plots(self) -> tuple[str, ...]:
        """The plots of a layout made at close: the recorded scalars outside the tree and the state, one plot
        each, or one per parent entity when there are more than :data:`MAX_PLOTS`."""
        keys = sorted(k for k in self._extents if not _under(k, "tree") and not _under(k, "state"))
        if len(keys) > MAX_PLOTS:
            parents = {k.rpartition("/")[0] or k for k in keys}
            # a parent above another group would plot that group again: its own series stay plots of their own
            keys = sorted(
                {
                    k if any(p != parent and _under(p, parent) for p in parents) else parent
                    for k, parent in ((k, k.rpartition("/")[0] or k) for k in keys)
                }
            )
        return tuple(keys[:MAX_PLOTS])

    def _final_layout(self) -> None:
        """At close: the contact line of each clearance plot, then the layout with the data's ranges."""
        if not self._extents:
            return
        if self._layout is None:
            plots = self._default_plots()
            self._layout = (plots, None, "sim_time" if self._timed else "step", len(plots) > _TABBED)
        rr = self._rr
        for origin in self._layout[0]:
            if _is_clearance(origin) and self._span is not None:
                (k0, t0), (k1, t1) = self._span
                indexes = [rr.TimeColumn("step", sequence=np.array([k0, k1], dtype=np.int64))]
                if self._timed:
                    indexes.append(rr.TimeColumn("sim_time", duration=np.array([t0, t1])))
                entity = f"{origin}/contact"
                self.rec.log(entity, rr.SeriesLines(names=["contact"], colors=[_CONTACT_COLOR]), static=True)
                self.rec.send_columns(
                    entity, indexes=indexes, columns=rr.Scalars.columns(scalars=np.zeros(2))
                )
        self._send_blueprint(final=True)

    def _note_span(self, steps, times) -> None:
        """Widen the recorded (step, time) span, for the contact lines, by buffered rows' steps and times."""
        i, j = int(np.argmin(steps)), int(np.argmax(steps))
        first, last = (int(steps[i]), float(times[i])), (int(steps[j]), float(times[j]))
        timed = not (math.isnan(first[1]) or math.isnan(last[1]))
        if self._span is not None:
            first, last = min(self._span[0], first), max(self._span[1], last)
            timed = timed and self._timed
        self._span, self._timed = (first, last), timed

    def _send_blueprint(self, *, final: bool) -> None:
        import rerun.blueprint as rrb

        plots, eye, timeline, tabbed = self._layout
        ranges = self.plot_ranges() if final else {}

        def series(origin: str, name: str):
            axis = rrb.ScalarAxis(range=ranges[origin]) if origin in ranges else None
            return rrb.TimeSeriesView(origin=f"/{origin}", name=name, axis_y=axis)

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
        weights = series("tree", "leaf weights (largest metric eigenvalue)")
        views = [series(p, p.split("/")[-1] + (" (m)" if _is_clearance(p) else "")) for p in plots]
        tabs = [
            series("state/q", "q"),
            series("state/qd", "qd"),
            rrb.TextDocumentView(origin="/tree", name="tree"),
        ]
        if tabbed:
            tabs.insert(0, weights)
        else:
            views.insert(0, weights)
        state = rrb.Tabs(*tabs)
        self.rec.send_blueprint(
            rrb.Blueprint(
                rrb.Horizontal(scene, rrb.Vertical(*views, state), column_shares=[3, 2]),
                rrb.TimePanel(timeline=timeline, play_state=self.play_state, state=self.time_panel),
                collapse_panels=True,
            )
        )
