"""``python -m rmptree.benchmark.speed SUITE``: the same as ``rmptree bench SUITE``."""

from .command import main

raise SystemExit(main())
