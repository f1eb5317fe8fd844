"""Buffers of per-step data that the recorder sends as columns (``send_columns``): scalar series and blocks
of rows, and how many rows each holds before it is sent.

The batch sizes are read when used (``columns.BLOCK_BATCH``, not imported by value): setting them (as the
tests do, to send rows in several batches) takes effect.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

# Buffered scalar rows are sent as columns once this many are pending (or on flush/close): one
# ``send_columns`` of 1000 rows costs about as much as two or three single ``log`` calls (25-100 µs each).
SCALAR_BATCH = 2048
# Frames of buffered robot and task-space rows (transforms, spheres, arrows, ...) sent at once.
BLOCK_BATCH = 1024


def time_indexes(rr, steps, times) -> list:
    """The time columns of buffered rows: ``step`` always, ``sim_time`` when every row has a time (s)."""
    times = np.asarray(times, dtype=float)
    indexes = [rr.TimeColumn("step", sequence=np.asarray(steps, dtype=np.int64))]
    if not np.isnan(times).any():
        indexes.append(rr.TimeColumn("sim_time", duration=times))
    return indexes


class Block:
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
        indexes = time_indexes(rr, self.steps, self.times)
        for i, key in enumerate(self.keys):
            self.send(key, indexes, [row[i] for row in self.rows])
        self.steps, self.times, self.rows = [], [], []


class Series:
    """One scalar series of ``width`` values per step (a vector logged with :meth:`Recorder.scalar`),
    buffered until sent as columns."""

    __slots__ = ("steps", "times", "values", "width")

    def __init__(self, width: int):
        self.steps: list[int] = []
        self.times: list[float] = []
        self.values: list[np.ndarray] = []
        self.width = width
