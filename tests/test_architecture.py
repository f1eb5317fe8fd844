"""The package's shape, read from its source with ``ast`` (nothing is imported): its imports form a tree,
never a circle; no module imports another's private name; no module reads or writes another module's private
attribute.

The rules, precisely:

- **Edges.** Every ``import`` and ``from … import`` counts, at module level and inside functions, except
  those under ``if TYPE_CHECKING:``; so does ``importlib.import_module("rmptree.x")`` with a literal name. A
  package's ``__init__`` is a module named after the package. ``from . import x`` is an edge to the
  submodule ``x`` when there is one; a name that is not a submodule (``from .. import __version__``) is read
  from the module or package ``__init__`` it is imported from, so the edge goes there. Importing a submodule
  is not an edge to its parent packages: Python runs those first whoever imports.
- **Private names.** ``from .robot import _pin``: a name with one leading underscore (not a dunder)
  imported from another rmptree module. Private *modules* are fine (``from ._validate import vector``,
  ``from . import _tiny``); third-party modules are not our concern.
- **Controllers are read, not probed.** No ``getattr``/``hasattr`` of a member of
  :class:`rmptree.Controller` (``limits``, ``robot``, ``substeps_for``, …) on what a runner calls the
  controller it runs (``tree``, ``controller``, ``policy``, or ``self.tree``, …): every controller has them.
- **Private attributes.** ``expr._name`` (read or written), or ``getattr``/``setattr``/``hasattr``/
  ``delattr`` of a literal ``"_name"``, where ``expr`` is not ``self``/``cls``, not a third-party module,
  and ``_name`` is defined nowhere in the same module. Defined means: assigned as an attribute
  (``self._name = …``, and ``obj._name = …`` unless :data:`WRITES_DEFINE` is off), a ``def``/``class`` of
  that name, a class attribute, or a string in a ``__slots__``. The public methods of named tuples
  (``_replace``, ``_asdict``, …) are not private.

Each test fails with the list of offenders as ``path:line``.
"""

from __future__ import annotations

import ast
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "rmptree"

# Whether ``obj._name = …`` (obj not self/cls) defines ``_name`` for its module, as issue 13's brief has it.
# False is stricter: only the class's own ``self._name = …`` (and defs, class attributes, slots) define, so
# writing another module's object's private field (``obstacle._p = …``, ``robot._key = None``) is reported.
WRITES_DEFINE = False

# Public API that happens to start with an underscore (collections.namedtuple's methods and fields).
PUBLIC_UNDERSCORE = frozenset({"_replace", "_asdict", "_fields", "_make", "_field_defaults"})


def is_private(name: str) -> bool:
    """One leading underscore, not a dunder (``_pin`` yes, ``__init__`` no)."""
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


@dataclass(frozen=True)
class Module:
    name: str  # dotted: rmptree.world.obstacle; a package's __init__ is rmptree.world
    path: str  # as the reports print it: rmptree/world/obstacle.py
    is_package: bool
    tree: ast.Module

    def where(self, node: ast.AST) -> str:
        return f"{self.path}:{node.lineno}"


@dataclass(frozen=True)
class Import:
    """One imported name: ``source`` is the module it resolves to (None: not rmptree's), ``name`` the name
    read from it (None for a plain ``import a.b``), ``target`` the module the edge goes to."""

    module: Module
    node: ast.AST
    source: str | None
    name: str | None
    target: str | None


def load_package(root: Path) -> dict[str, Module]:
    """Every ``.py`` file under ``root`` (a package folder), parsed, by dotted module name."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = [root.name, *path.relative_to(root).with_suffix("").parts]
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        name = ".".join(parts)
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        modules[name] = Module(name, path.relative_to(root.parent).as_posix(), is_package, tree)
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(node: ast.AST):
    """Every Import/ImportFrom below ``node``, at any depth, skipping the bodies of ``if TYPE_CHECKING:``."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child
        elif isinstance(child, ast.If) and _is_type_checking(child.test):
            yield from _import_nodes(ast.Module(body=child.orelse, type_ignores=[]))  # ``else:`` runs
        else:
            yield from _import_nodes(child)


def _import_module_call(node: ast.AST) -> str | None:
    """The module named by ``importlib.import_module("a.b")`` (a literal, absolute name), else None."""
    if not (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)):
        return None
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else None
    value = node.args[0].value
    if name == "import_module" and isinstance(value, str) and not value.startswith("."):
        return value
    return None


def imports(module: Module, modules: dict[str, Module]) -> list[Import]:
    """The module's imports, each name resolved against the package's modules (``importlib.import_module``
    of a literal name counts as an ``import``)."""
    root = module.name.split(".")[0]
    found = []
    for node in ast.walk(module.tree):
        name = _import_module_call(node)
        if name is not None and (name == root or name.startswith(root + ".")):
            found.append(Import(module, node, name, None, name))
    for node in _import_nodes(module.tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                ours = alias.name == root or alias.name.startswith(root + ".")
                found.append(
                    Import(module, node, alias.name if ours else None, None, alias.name if ours else None)
                )
            continue
        if node.level:  # relative: from the module's own package, going up level - 1 packages
            package = module.name.split(".") if module.is_package else module.name.split(".")[:-1]
            base = package[: len(package) - (node.level - 1)]
            source = ".".join(base + ([node.module] if node.module else []))
        else:
            source = node.module or ""
        if source != root and not source.startswith(root + "."):
            found.extend(Import(module, node, None, alias.name, None) for alias in node.names)
            continue
        for alias in node.names:
            submodule = f"{source}.{alias.name}"
            target = submodule if submodule in modules else source
            found.append(Import(module, node, source, alias.name, target))
    return found


def import_graph(modules: dict[str, Module]) -> dict[str, dict[str, list[str]]]:
    """module → {imported module → [where]} over the package's own modules (self-edges left out)."""
    graph: dict[str, dict[str, list[str]]] = {name: {} for name in modules}
    for module in modules.values():
        for imp in imports(module, modules):
            if imp.target in modules and imp.target != module.name:
                where = graph[module.name].setdefault(imp.target, [])
                if module.where(imp.node) not in where:  # one ``from x import a, b`` is one edge
                    where.append(module.where(imp.node))
    return graph


def strongly_connected(graph: dict[str, dict[str, list[str]]]) -> list[list[str]]:
    """Tarjan's strongly connected components with more than one module: each is a set of import circles."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(v: str) -> None:  # recursive: the package has a few dozen modules
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(components)


def import_cycles(modules: dict[str, Module]) -> list[str]:
    """One line per circle of modules, then its edges (``a → b at path:line``)."""
    graph = import_graph(modules)
    lines = []
    for component in strongly_connected(graph):
        members = set(component)
        lines.append("circle: " + ", ".join(component))
        for a in component:
            for b, where in sorted(graph[a].items()):
                if b in members:
                    lines.append(f"    {a} → {b} at {', '.join(where)}")
    return lines


def private_imports(modules: dict[str, Module]) -> list[str]:
    """``path:line: from <module> import <_name>`` for every private name imported across rmptree modules."""
    lines = []
    for module in modules.values():
        for imp in imports(module, modules):
            if imp.source is None or imp.name is None or imp.target != imp.source:
                continue  # third-party, a plain ``import``, or a submodule (private modules are fine)
            if is_private(imp.name):
                lines.append(f"{module.where(imp.node)}: from {imp.source} import {imp.name}")
    return lines


def _defined_private(tree: ast.Module) -> set[str]:
    """The private names a module defines: attribute assignments, defs, classes, class attributes, slots."""
    defined = set()

    def targets(node: ast.expr):
        if isinstance(node, (ast.Tuple, ast.List)):
            for element in node.elts:
                yield from targets(element)
        elif isinstance(node, ast.Starred):
            yield from targets(node.value)
        else:
            yield node

    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defined.add(node.name)
        if isinstance(node, ast.ClassDef):
            for stmt in node.body:
                assigned = []
                if isinstance(stmt, ast.Assign):
                    assigned = [t for target in stmt.targets for t in targets(target)]
                    slots = any(isinstance(t, ast.Name) and t.id == "__slots__" for t in assigned)
                    if slots and isinstance(stmt.value, (ast.Tuple, ast.List, ast.Set)):
                        for element in stmt.value.elts:
                            if isinstance(element, ast.Constant) and isinstance(element.value, str):
                                defined.add(element.value)
                elif isinstance(stmt, (ast.AnnAssign, ast.AugAssign)):
                    assigned = [stmt.target]
                defined.update(t.id for t in assigned if isinstance(t, ast.Name))
        assigned = []
        if isinstance(node, ast.Assign):
            assigned = [t for target in node.targets for t in targets(target)]
        elif isinstance(node, (ast.AnnAssign, ast.AugAssign)):
            assigned = [node.target]
        elif isinstance(node, (ast.For, ast.AsyncFor, ast.comprehension)):
            assigned = list(targets(node.target))
        elif isinstance(node, ast.withitem) and node.optional_vars is not None:
            assigned = list(targets(node.optional_vars))
        for t in assigned:
            if isinstance(t, ast.Attribute) and (WRITES_DEFINE or _is_self(t.value)):
                defined.add(t.attr)
    return {name for name in defined if is_private(name)}


def _is_self(node: ast.expr) -> bool:
    return isinstance(node, ast.Name) and node.id in ("self", "cls")


def _third_party_names(module: Module, modules: dict[str, Module]) -> set[str]:
    """Names bound by imports of modules that are not rmptree's (``np``, ``pin``, ``sparse``): their private
    attributes are their business."""
    names = set()
    for imp in imports(module, modules):
        if imp.source is not None:
            continue
        for alias in imp.node.names:
            names.add(alias.asname or alias.name.split(".")[0])
    return names


ATTRIBUTE_FUNCTIONS = frozenset({"getattr", "setattr", "hasattr", "delattr"})


def _attribute_use(node: ast.AST) -> tuple[ast.expr, str] | None:
    """(the object, the attribute name) of ``obj.name`` or ``getattr(obj, "name", …)`` (and setattr,
    hasattr, delattr with a literal name: the same door), else None."""
    if isinstance(node, ast.Attribute):
        return node.value, node.attr
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in ATTRIBUTE_FUNCTIONS
        and len(node.args) >= 2
        and isinstance(node.args[1], ast.Constant)
        and isinstance(node.args[1].value, str)
    ):
        return node.args[0], node.args[1].value
    return None


def private_attributes(modules: dict[str, Module]) -> list[str]:
    """``path:line: expr._name`` for every private attribute used on another module's object."""
    found = []
    for module in modules.values():
        defined = _defined_private(module.tree)
        foreign = _third_party_names(module, modules)
        for node in ast.walk(module.tree):
            use = _attribute_use(node)
            if use is None:
                continue
            obj, name = use
            if not is_private(name) or name in defined or name in PUBLIC_UNDERSCORE:
                continue
            if _is_self(obj):
                continue
            root = obj
            while isinstance(root, ast.Attribute):
                root = root.value
            if isinstance(root, ast.Name) and root.id in foreign:
                continue
            found.append((module.path, node.lineno, ast.unparse(node)))
    return [f"{path}:{line}: {text}" for path, line, text in sorted(found)]


# What the runners call the controller they run (a variable, or an attribute: ``self.tree``).
CONTROLLER_NAMES = frozenset({"tree", "controller", "policy"})


def controller_members(modules: dict[str, Module], name: str) -> set[str]:
    """The members the class ``Controller`` of module ``name`` declares: its methods and class attributes."""
    cls = next(
        node
        for node in ast.walk(modules[name].tree)
        if isinstance(node, ast.ClassDef) and node.name == "Controller"
    )
    members = set()
    for stmt in cls.body:
        if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef)):
            members.add(stmt.name)
        elif isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
            members.add(stmt.target.id)
        elif isinstance(stmt, ast.Assign):
            members.update(t.id for t in stmt.targets if isinstance(t, ast.Name))
    return members


def controller_probes(modules: dict[str, Module], members: set[str]) -> list[str]:
    """``path:line: getattr(tree, 'limits', None)`` for every getattr/hasattr of one of ``members`` on a
    controller (an object named as in :data:`CONTROLLER_NAMES`)."""
    found = []
    for module in modules.values():
        for node in ast.walk(module.tree):
            if not (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in ("getattr", "hasattr")
            ):
                continue
            use = _attribute_use(node)
            if use is None or use[1] not in members:
                continue
            obj = use[0]
            named = (
                obj.id if isinstance(obj, ast.Name) else obj.attr if isinstance(obj, ast.Attribute) else None
            )
            if named in CONTROLLER_NAMES:
                found.append(f"{module.where(node)}: {ast.unparse(node)}")
    return sorted(found)


@pytest.fixture(scope="module")
def package() -> dict[str, Module]:
    return load_package(PACKAGE)


def _report(title: str, offenders: list[str]) -> str:
    return f"{title} ({len(offenders)}):\n" + "\n".join(offenders)


def test_imports_form_a_tree(package):
    cycles = import_cycles(package)
    assert not cycles, _report("import circles among rmptree's modules", cycles)


def test_no_private_name_is_imported_across_modules(package):
    offenders = private_imports(package)
    assert not offenders, _report("private names imported from another module", offenders)


def test_no_private_attribute_is_used_across_modules(package):
    offenders = private_attributes(package)
    assert not offenders, _report("private attributes used on another module's objects", offenders)


def test_runners_read_the_controller_interface_without_probing_it(package):
    members = controller_members(package, "rmptree.controller")
    assert {"dim", "resolve", "limits", "robot", "world", "max_step", "substeps_for", "target"} <= members
    offenders = controller_probes(package, members)
    assert not offenders, _report("probes of a controller's interface members", offenders)


# The scanner itself, on a small package written for the purpose.


def _write(root: Path, files: dict[str, str]) -> dict[str, Module]:
    for relative, text in files.items():
        path = root / "pkg" / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return load_package(root / "pkg")


def test_scanner_finds_circles_through_functions_and_package_inits(tmp_path):
    modules = _write(
        tmp_path,
        {
            "__init__.py": "from .a import A\n",
            "a.py": """\
                def f():
                    from .b import g
                A = 1
                """,
            "b.py": """\
                from typing import TYPE_CHECKING
                if TYPE_CHECKING:
                    from .a import A
                from . import sub
                def g():
                    pass
                """,
            "sub/__init__.py": "from .. import A\n",  # a name of pkg/__init__: an edge to it
            "c.py": "from . import a\n",  # a submodule: an edge to pkg.a, not to pkg
            "d.py": """\
                import importlib
                def f():
                    return importlib.import_module("pkg.c")
                """,
        },
    )
    graph = import_graph(modules)
    assert set(graph["pkg.b"]) == {"pkg.sub"}  # the TYPE_CHECKING import is not an edge
    assert set(graph["pkg.c"]) == {"pkg.a"}
    assert set(graph["pkg.d"]) == {"pkg.c"}  # importlib.import_module of a literal name
    assert strongly_connected(graph) == [["pkg", "pkg.a", "pkg.b", "pkg.sub"]]
    assert "    pkg.a → pkg.b at pkg/a.py:2" in import_cycles(modules)


def test_scanner_finds_private_imports_and_attributes(tmp_path):
    modules = _write(
        tmp_path,
        {
            "__init__.py": "",
            "_low.py": """\
                def vector():
                    pass
                def _hidden():
                    pass
                """,
            "a.py": """\
                class A:
                    __slots__ = ("_slot",)
                    _klass = 1
                    def __init__(self):
                        self._own = 1
                """,
            "b.py": """\
                import numpy as np
                from ._low import vector, _hidden
                from . import _low
                def f(a, p):
                    print(a._own, getattr(a, "_gone", None))
                    np._core
                    p._replace(x=1)
                    return a._slot, self._x
                """,
            "c.py": """\
                class C:
                    __slots__ = ("_slot",)
                def f(a):
                    return a._slot, a._klass
                """,
        },
    )
    assert private_imports(modules) == ["pkg/b.py:2: from pkg._low import _hidden"]
    assert private_attributes(modules) == [
        "pkg/b.py:5: a._own",
        "pkg/b.py:5: getattr(a, '_gone', None)",
        "pkg/b.py:8: a._slot",
        "pkg/c.py:4: a._klass",
    ]


def test_scanner_finds_probes_of_controller_members(tmp_path):
    modules = _write(
        tmp_path,
        {
            "__init__.py": "",
            "controller.py": """\
                class Controller:
                    dim: int
                    limits = None
                    def resolve(self, q, qd):
                        pass
                """,
            "runner.py": """\
                def run(tree, node, robot):
                    a = getattr(tree, "limits", None), hasattr(self.policy, "resolve")
                    b = getattr(node, "limits", None), getattr(tree, "name", None), tree.limits
                    return getattr(robot.tree, "dim", 1)
                """,
        },
    )
    members = controller_members(modules, "pkg.controller")
    assert members == {"dim", "limits", "resolve"}
    assert controller_probes(modules, members) == [
        "pkg/runner.py:2: getattr(tree, 'limits', None)",
        "pkg/runner.py:2: hasattr(self.policy, 'resolve')",
        "pkg/runner.py:4: getattr(robot.tree, 'dim', 1)",
    ]
