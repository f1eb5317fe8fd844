"""The motion benchmark: reaching among obstacles, seeded suites and MotionBenchMaker's problems, the methods
compared, the runner and the report.

    >>> from rmptree import benchmark
    >>> records = benchmark.run("reach-3", 20, ["rmpflow", "pinv-no-avoidance"], workers=2)
    >>> print(benchmark.table(records))

``rmptree bench reach --suite reach-3 --scenarios 200 --workers 2`` runs it from the command line and writes
``logs/bench/<suite>.json``, ``<suite>.md`` with its plots, and Rerun recordings of each method's worst and
typical scenario. Modules: :mod:`.suites` (the scenarios), :mod:`.methods` (the methods and
``register_method``), :mod:`.runner` (runs, workers, Ray), :mod:`.report` (the table, JSON, Markdown, plots,
recordings), :mod:`.mbm` and :mod:`.mbm_suite` (MotionBenchMaker's problems), :mod:`.picture` (a run's
state as a PNG), :mod:`.command` (the command line), :mod:`.errors`.
"""

from . import mbm, methods, report, runner, suites
from .errors import BackendError, BenchmarkError
from .methods import (
    DEFAULT_METHODS,
    METHODS,
    GradientStep,
    Method,
    NaturalGradient,
    PseudoinverseStep,
    VelocityPolicy,
    get_method,
    register_method,
)
from .report import summary, table
from .runner import Run, run, run_one
from .suites import SUITES, ObstacleSpec, Scenario, get_suite, scenario, scenarios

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
