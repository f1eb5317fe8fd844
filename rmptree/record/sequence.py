"""Recording a reach tree stepped through a sequence of goals among obstacles, in one call."""

from __future__ import annotations

from pathlib import Path

from .recorder import Recorder, display_every


def record_sequence(
    seq, out: str | Path, *, dt: float, steps: int, contact=None, eye=None, app_id: str | None = None, q0=None
):
    """Run ``seq`` (a :class:`~rmptree.TargetSequence` on a reach tree) and record it to ``out`` (.rrd): the
    goals as green points, the world, the robot with its spheres coloured by clearance, the avoidance arrows
    (:meth:`Recorder.world_logger`) and the plots ``plots/position_error`` and, with a ``contact`` checker
    (also passed to the rollout), ``plots/clearance`` (m, on the meshes). ``eye`` places the camera
    (see :meth:`Recorder.send_layout`); ``app_id`` defaults to ``rmptree_<file stem>``. Returns the
    trajectory."""
    tree = seq.tree
    plots = ["plots/position_error"] + (["plots/clearance"] if contact is not None else [])
    app_id = app_id or f"rmptree_{Path(out).stem}"
    with Recorder(out, app_id=app_id, every=display_every(dt)) as rec:
        goals = [position for _, position, _ in seq.targets]
        rec.points("world/goals", goals, radii=0.012, colors=[[60, 200, 90]], static=True)
        rec.send_layout(plots, eye=eye)

        def extra(k, t, q, qd, result):
            values = {"position_error": seq.errors[0]}
            if contact is not None:
                values["clearance"] = contact.check(q).clearance
            rec.scalars(values, prefix="plots")

        on_step = rec.world_logger(tree.world, tree, extra=extra)
        return seq.run(q0, dt=dt, steps=steps, on_step=on_step, contact=contact)
