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

from .motion import (  # the motion benchmark's names and parts (``from rmptree.benchmark import report``)
    DEFAULT_METHODS,
    METHODS,
    SUITES,
    BackendError,
    BenchmarkError,
    GradientStep,
    Method,
    NaturalGradient,
    ObstacleSpec,
    PseudoinverseStep,
    Run,
    Scenario,
    VelocityPolicy,
    get_method,
    get_suite,
    mbm,
    methods,
    register_method,
    report,
    run,
    run_one,
    runner,
    scenario,
    scenarios,
    suites,
    summary,
    table,
)

__all__ = [
    "mbm",
    "methods",
    "report",
    "runner",
    "suites",
    "BackendError",
    "BenchmarkError",
    "DEFAULT_METHODS",
    "METHODS",
    "SUITES",
    "GradientStep",
    "Method",
    "NaturalGradient",
    "ObstacleSpec",
    "PseudoinverseStep",
    "Run",
    "Scenario",
    "VelocityPolicy",
    "get_method",
    "get_suite",
    "register_method",
    "run",
    "run_one",
    "scenario",
    "scenarios",
    "summary",
    "table",
]
