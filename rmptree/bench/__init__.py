"""``python -m rmptree.bench SUITE`` and ``from rmptree.bench import ...``: the speed benchmark's command and
names, which live in :mod:`rmptree.benchmark.speed`."""

from ..benchmark.speed import (
    formation,
    main,
    median_us,
    panda_reach_tree,
    panda_world_tree,
    point_example,
    random_world,
)

__all__ = [
    "main",
    "median_us",
    "point_example",
    "formation",
    "panda_reach_tree",
    "panda_world_tree",
    "random_world",
]
