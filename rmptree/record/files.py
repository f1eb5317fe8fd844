"""Where recordings go, and the command that opens one."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path


def default_log_dir() -> Path:
    """Where recordings go: the checkout's ``logs/`` when rmptree runs from a source tree (the package's
    parent folder holds ``pyproject.toml``), else ``./logs``. Created on demand."""
    checkout = Path(__file__).resolve().parents[2]  # rmptree/record/files.py → the checkout
    folder = checkout / "logs" if (checkout / "pyproject.toml").is_file() else Path.cwd() / "logs"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def viewer_command(path: str | Path) -> str:
    """The shell command that opens a recording: the ``rerun`` next to this Python (the venv's), with both
    paths relative to the current folder when they lie below it (``.venv/bin/rerun logs/run.rrd``)."""

    rerun = Path(sys.executable).parent / "rerun"
    return f"{shlex.quote(_shown(rerun)) if rerun.exists() else 'rerun'} {shlex.quote(_shown(Path(path).absolute()))}"


def _shown(p: Path) -> str:
    """``p`` relative to the current folder when it lies below it."""
    try:
        return str(p.relative_to(Path.cwd()))
    except ValueError:
        return str(p)


def announce(path: str | Path) -> None:
    """Print where a recording is and the command that opens it (what every demo ends with)."""
    command = viewer_command(path)
    script = Path(sys.executable).parent / "rmptree"  # the venv's: works without activating it
    replay = (
        f"{shlex.quote(_shown(script)) if script.exists() else 'rmptree'} replay {command.split(' ', 1)[1]}"
    )
    print(f"recorded to {Path(path)}\nopen it with: {replay}  (or: {command})")
