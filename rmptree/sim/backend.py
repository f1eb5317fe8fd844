"""MuJoCo, imported when first needed: ``import rmptree.sim`` works without it, a model build or a simulation
without it raises :class:`~rmptree.sim.errors.MissingSimulatorError` naming the extra that installs it."""

from __future__ import annotations

import importlib

from .errors import EXTRA, MissingSimulatorError

MIN_VERSION = (3, 2)  # MjSpec (building models in code) is MuJoCo ≥ 3.2's


def mujoco():
    """The ``mujoco`` module; MissingSimulatorError (an ImportError) if it is not installed or too old."""
    try:
        module = importlib.import_module("mujoco")
    except ImportError as exc:
        raise MissingSimulatorError(
            f"rmptree.sim needs MuJoCo, which is not installed: pip install 'rmptree[{EXTRA}]' "
            f"(or pip install 'mujoco>={MIN_VERSION[0]}.{MIN_VERSION[1]}')"
        ) from exc
    version = tuple(int(p) for p in str(getattr(module, "__version__", "0.0")).split(".")[:2] if p.isdigit())
    if version < MIN_VERSION or not hasattr(module, "MjSpec"):
        raise MissingSimulatorError(
            f"rmptree.sim needs MuJoCo >= {MIN_VERSION[0]}.{MIN_VERSION[1]} (MjSpec), found "
            f"{getattr(module, '__version__', 'an unknown version')}: pip install -U 'rmptree[{EXTRA}]'"
        )
    return module
