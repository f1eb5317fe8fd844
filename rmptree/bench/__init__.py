"""``python -m rmptree.bench SUITE`` and ``from rmptree.bench import ...``: the speed benchmark's command and
names, which live in :mod:`rmptree.benchmark.speed`."""

from ..benchmark import speed
from ..benchmark.speed import *  # noqa: F403
from ..benchmark.speed import breakdown, cases, command, recording, suites, timing  # noqa: F401  (its parts)

__all__ = list(speed.__all__)
