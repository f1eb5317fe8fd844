"""``python -m rmptree.bench SUITE``: the same as ``rmptree bench SUITE``."""

from ..benchmark.speed.command import main

raise SystemExit(main())
