"""The checkout's ``examples/`` folder and its demos, for the command line (``rmptree demo``), the speed
table's JSON (``examples/benchmarks/``) and the README's screenshots (``examples/screenshots/``).

Demos are the numbered scripts of ``examples/``, each named from its file: ``01_point_obstacles.py`` is
``point-obstacles``. A demo is a module with ``main(steps=None, out=None) -> Path`` that records a run and
returns the ``.rrd`` path.
"""

from __future__ import annotations

import ast
import importlib.util
import re
import sys
from pathlib import Path

DEMO_FILE = re.compile(r"^(\d+)_(\w+)\.py$")  # NN_some_name.py: (number, name with underscores)
DEFAULT_DEMO = "panda-obstacles"  # what ``rmptree demo`` (and ``make demo``) runs without a name


def examples_dir() -> Path:
    """The checkout's ``examples/`` folder (it exists only when rmptree runs from a source tree)."""
    return Path(__file__).resolve().parent.parent / "examples"


def demo_name(path: Path) -> str:
    """A demo script's name: ``01_point_obstacles.py`` → ``point-obstacles``."""
    return DEMO_FILE.match(path.name).group(2).replace("_", "-")


def demos() -> dict[str, Path]:
    """Demo name → script, in file order: ``NN_some_name.py`` is ``some-name``."""
    folder = examples_dir()
    found = {}
    for path in sorted(folder.glob("[0-9]*_*.py")) if folder.is_dir() else []:
        if DEMO_FILE.match(path.name):
            found[demo_name(path)] = path
    return found


def demo_title(path: Path) -> str:
    """The first line of the script's docstring, without its number, read without running the script
    (which may import heavy libraries); empty when it has none."""
    try:
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    except (OSError, SyntaxError):
        return ""
    first = doc.strip().splitlines()[0] if doc.strip() else ""
    return re.sub(r"^\d+\s*[·.:-]\s*", "", first)  # the number is already in the list's order


def find_demo(name: str | None, found: dict[str, Path]) -> Path | None:
    """A demo by name, by file stem (``01_point_obstacles``) or by number (``1``); ``name=None`` gives
    DEFAULT_DEMO (or the first demo, when there is no such demo). None when nothing matches."""
    if not found:
        return None
    if name is None:
        return found.get(DEFAULT_DEMO, next(iter(found.values())))
    key = name.strip().lower().replace("_", "-").removesuffix(".py")
    if key in found:
        return found[key]
    for path in found.values():
        number = DEMO_FILE.match(path.name).group(1)
        if key in (path.stem.lower().replace("_", "-"), number) or (
            key.isdigit() and int(key) == int(number)
        ):
            return path
    return None


def load_demo(path: Path):
    """Import a demo script as a module (without running its ``__main__`` block)."""
    spec = importlib.util.spec_from_file_location(f"rmptree_demo_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    # Registered before running, as an import would be: dataclasses and pickling look modules up by name.
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module
