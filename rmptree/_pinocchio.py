"""pinocchio, imported on first use: loading it costs ~0.2 s, and the core (trees, maps, leaves without a
robot) does not need it. Every module that calls pinocchio gets it from :func:`pinocchio`."""

from __future__ import annotations


def pinocchio():
    """The ``pinocchio`` module (imported on the first call; later calls read ``sys.modules``)."""
    import pinocchio  # imported here: loading pinocchio costs 0.2 s, and the core does not need it

    return pinocchio
