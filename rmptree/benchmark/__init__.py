"""rmptree's benchmarks, in two parts:

- :mod:`.motion`: what the trees do: reaching among obstacles (seeded suites, MotionBenchMaker's problems),
  the methods compared, success, contacts, clearance and time (``rmptree bench reach``, ``rmptree bench
  mbm``). Its names are this package's too: ``benchmark.run``, ``benchmark.register_method``, ...
- :mod:`.speed`: what they cost: the resolve's time on fixed trees and worlds, against the peers
  (``rmptree bench core|robot|world|record|speed``).

    >>> from rmptree import benchmark
    >>> records = benchmark.run("reach-3", 20, ["rmpflow", "pinv-no-avoidance"], workers=2)
    >>> print(benchmark.table(records))
"""

from . import motion
from .motion import *  # noqa: F403  (the motion benchmark's names and parts: ``from rmptree.benchmark import run``)

__all__ = list(motion.__all__)
