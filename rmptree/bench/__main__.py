"""``python -m rmptree.bench SUITE``: the same as ``rmptree bench SUITE``."""

from .command import main

raise SystemExit(main())
