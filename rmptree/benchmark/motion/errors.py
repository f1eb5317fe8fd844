"""The benchmark's errors: bad input (an unknown suite or method, a count of 0, too many workers, a Ray address
that does not answer) and a run that could not finish. Both derive from :class:`~rmptree.errors.RmpTreeError`."""

from __future__ import annotations

from ...errors import RmpTreeError


class BenchmarkError(RmpTreeError, ValueError):
    """A benchmark that cannot run as asked: the message says what was wrong and what is accepted.

    ``partial``: the path of the JSON holding the records computed before the error (None if none were)."""

    partial = None


class BackendError(BenchmarkError):
    """The workers could not run: a Ray cluster that does not answer, a worker process that died."""
