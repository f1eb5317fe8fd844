"""Buffers of per-step data that the recorder sends as columns (``send_columns``): scalar series and blocks
of rows."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np


def time_indexes(rr, steps, times) -> list:
    """The time columns of buffered rows: ``step`` always, ``sim_time`` when every row has a time (s)."""
    times = np.asarray(times, dtype=float)
    indexes = [rr.TimeColumn("step", sequence=np.asarray(steps, dtype=np.int64))]
    if not np.isnan(times).any():
        indexes.append(rr.TimeColumn("sim_time", duration=times))
    return indexes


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
        indexes = time_indexes(rr, self.steps, self.times)
        for i, key in enumerate(self.keys):
            self.send(key, indexes, [row[i] for row in self.rows])
        self.steps, self.times, self.rows = [], [], []


class _Series:
    __slots__ = ("steps", "times", "values", "width")

    def __init__(self, width: int):
        self.steps: list[int] = []
        self.times: list[float] = []
        self.values: list[np.ndarray] = []
        self.width = width
