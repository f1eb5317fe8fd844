"""Recording a guided tree's plan (``presets.reach(..., plan=True)``): the path it follows, how far along it
is, and what the guidance did.

Entity layout, under ``path`` (``world/plan`` from :meth:`Recorder.world_logger`): ``<path>/trace`` the
end-effector frame's trace of the planned path (a line strip in the world, m; logged again at the step a
replan gives a new path, so scrubbing back shows the old one), ``<path>/ghosts`` the frame's position at
``GHOSTS`` configurations evenly spaced along the path (points), ``<path>/events`` the guidance's events (a
text log: the plan, each replan and why, a fall back to the reactive tree). Time series: ``plots/guidance/
progress`` and ``plots/guidance/remaining`` (rad of arc length along the path), ``plots/guidance/gate`` (the
pose target's gate g ∈ [0, 1]).
"""

from __future__ import annotations

import numpy as np

from .geometry import PALETTE

TRACE_STEP = 0.02  # rad: the path's configurations drawn are at most this far apart
GHOSTS = 5  # configurations shown along the path
_TRACE_COLOR = tuple(int(c) for c in PALETTE[1])  # orange


class GuidanceMixin:
    """The :class:`~rmptree.record.Recorder` method that draws a guided tree's plan (see the module
    docstring); it uses the recorder's stream, clock and buffers."""

    def log_guidance(self, tree, *, path: str = "world/plan", prefix: str = "plots/guidance") -> bool:
        """Draw ``tree``'s plan at the current step: the path's end-effector trace and ghosts when the tree has
        a path not drawn yet, the new events, and the progress, remaining arc length and gate as scalars.
        Returns False (and draws nothing) for a tree without guidance."""
        guidance = tree.guidance
        if guidance is None:
            return False
        self._check_open()
        key = path.strip("/")
        drawn, told = self._guidance.get(key, (0, 0))
        plans = sum(1 for result in guidance.plans if result.success)
        if plans != drawn and guidance.path is not None:
            self._draw_plan(tree, guidance.path, key, plans)
        events = guidance.events
        for _, text in events[told:]:
            self.rec.log(f"{key}/events", self._rr.TextLog(text))
        self._guidance[key] = (plans, len(events))
        self.scalars(
            {"progress": guidance.progress, "remaining": guidance.remaining, "gate": guidance.gate},
            prefix=prefix,
        )
        return True

    def _draw_plan(self, tree, configuration_path, key: str, number: int) -> None:
        robot, frame = tree.robot, tree.frame
        Q = configuration_path.resampled(TRACE_STEP)
        trace = np.array([robot.frame_pose(frame, q)[:3, 3] for q in Q])
        ghosts = np.array([robot.frame_pose(frame, q)[:3, 3] for q in configuration_path.samples(GHOSTS)])
        self.line_strips(f"{key}/trace", trace, radii=0.004, colors=[_TRACE_COLOR], labels=[f"plan {number}"])
        self.points(f"{key}/ghosts", ghosts, radii=0.012, colors=[_TRACE_COLOR])
