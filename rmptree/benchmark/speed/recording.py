"""The ``record`` suite: what recording costs a robot rollout (time per rollout step, in µs).

The Panda reach tree runs 1440 steps at 1/240 s, with and without a Recorder at the default display rate
(30 frames per simulated second). Runs come in back-to-back pairs, their order alternating, and the overhead
is the median of the pairs' ratios: on a shared machine the speed drifts between runs more than recording
costs. A third row times the recorder's own work inside the loop (its ``on_step``), which that drift leaves
out; a fourth what closing the recording (sending the buffered columns, writing the file) adds per step.
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

from .cases import panda_target
from .suites import NAN, Row
from .timing import clock as bench_clock

DT, STEPS = 1 / 240, 1440  # s, and steps per rollout (6 s simulated)


def bench_record(runs: int = 9) -> list[Row]:
    """Rows: the unrecorded step, the recorded one (+ paired overhead), the recorder's own share, the close."""
    from ... import presets, robots
    from ...record import Recorder, display_every
    from ...rollout import rollout

    now = bench_clock()  # read once: CPU time, or wall time with --wall
    robot = robots.load("panda")
    target = panda_target(robot)
    plain, loop, close, inside = [], [], [], []
    with tempfile.TemporaryDirectory() as folder:

        def run_plain():
            tree = presets.reach(robot, target)
            start = now()
            rollout(tree, robot.q0, dt=DT, steps=STEPS)
            plain.append(now() - start)

        def run_recorded(k):
            tree = presets.reach(robot, target)
            rec = Recorder(Path(folder) / f"run{k}.rrd", every=display_every(DT))
            on_step = rec.robot_logger(robot, tree)  # the static meshes go out here, before the loop
            start = now()
            rollout(tree, robot.q0, dt=DT, steps=STEPS, on_step=on_step)
            mid = now()
            rec.close()
            loop.append(mid - start)
            close.append(now() - mid)

        def run_inside():  # the time spent inside the recorder's on_step, which drift between runs leaves out
            tree = presets.reach(robot, target)
            rec = Recorder(Path(folder) / "inside.rrd", every=display_every(DT))
            on_step, spent = rec.robot_logger(robot, tree), [0.0]

            def timed(*args):
                start = now()
                on_step(*args)
                spent[0] += now() - start

            rollout(tree, robot.q0, dt=DT, steps=STEPS, on_step=timed)
            rec.close()
            inside.append(spent[0])

        run_plain()  # warm-up: imports, caches
        plain.clear()
        for _ in range(3):
            run_inside()
        for k in range(runs):
            if k % 2:
                run_recorded(k)
                run_plain()
            else:
                run_plain()
                run_recorded(k)
    per_step = 1e6 / (STEPS + 1)
    base, rec_loop, rec_close = (statistics.median(v) * per_step for v in (plain, loop, close))
    overhead = statistics.median(b / a - 1 for a, b in zip(plain, loop)) * 100
    in_step = statistics.median(inside) * per_step
    return [
        ("Panda reach rollout step, not recorded", base, NAN, NAN),
        (f"  recorded at 30 fps (+{overhead:.1f} % paired)", rec_loop, NAN, 1.1 * base),
        (f"  of which inside the recorder (+{in_step / base * 100:.1f} %)", in_step, NAN, NAN),
        (f"  closing the recording, per step (+{rec_close / base * 100:.1f} %)", rec_close, NAN, NAN),
    ]
