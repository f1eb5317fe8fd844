"""The bench's clock and its one measurement: the median time per call of a function, in µs.

The clock is the process's CPU time (``time.process_time``), so that the time the scheduler gives other jobs
on a shared machine is not counted (on a quiet machine it equals wall time); ``rmptree bench --wall`` switches
it to ``time.perf_counter`` (:func:`use_wall_clock`).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

# Which clock every timing reads; set once, by the command line, before any suite runs.
_clock: Callable[[], float] = time.process_time


def use_wall_clock(wall: bool) -> None:
    """Time wall-clock (``time.perf_counter``) when ``wall``, else the process's CPU time."""
    global _clock
    _clock = time.perf_counter if wall else time.process_time


def clock() -> Callable[[], float]:
    """The clock every timing reads: a function returning seconds (bind it once, then call it: a lookup per
    reading would be timed too)."""
    return _clock


def clock_name() -> str:
    """How the tables name the clock: ``CPU time`` or ``wall time``."""
    return "wall time" if _clock is time.perf_counter else "CPU time"


def median_us(
    fn: Callable[[], object], *, repeat: int = 7, min_time: float = 0.2, record: list | None = None
) -> float:
    """Median over ``repeat`` batches of the time per call, in µs (each batch runs ≥ ``min_time`` / 4 s of the
    bench's clock: the process's CPU time, or wall time with ``--wall``); ``record`` gets every batch's.

    The batch size is found by quadrupling from one call until a batch lasts ``min_time`` / 4 s, after one
    call to warm caches up."""
    clock = _clock
    fn()
    number = 1
    while True:
        start = clock()
        for _ in range(number):
            fn()
        if clock() - start >= min_time / 4:
            break
        number *= 4
    samples = []
    for _ in range(repeat):
        start = clock()
        for _ in range(number):
            fn()
        samples.append((clock() - start) / number * 1e6)
    if record is not None:
        record.extend(samples)
    return statistics.median(samples)


def spread_us(fn: Callable[[], object]) -> dict:
    """{median, low, high} in µs: the median batch of :func:`median_us` and the fastest and slowest of its
    7 batches."""
    samples: list[float] = []
    median_us(fn, record=samples)
    return dict(median=statistics.median(samples), low=min(samples), high=max(samples))
