"""The layering rules of docs/architecture.md, checked on the package's source: no import circle
(between modules, and between packages), each package importing only the layers below it, the
numpy layers free of Taichi, command lines parsed in cli/ only, and every module over 450 lines
named in architecture.md with its reason.

The imports are read from the source (``ast``), every ``import`` statement wherever it stands
(a deferred import inside a function is an arrow too), except those under ``if TYPE_CHECKING:``,
which name a type for the reader and never run.
"""

import ast
import os
import re

import pytest

import taichigran

PACKAGE_DIR = os.path.dirname(taichigran.__file__)
ROOT = "taichigran"
#: what each top-level module or package of taichigran may import (besides itself); the package
#: root (``taichigran/__init__.py``: the version and a lazy ``Simulation``) is ROOT
BELOW = {
    "errors": set(),
    "ui": set(),
    "model": {"errors"},
    "config": {"errors", "model"},
    "io": {"errors", "model", "config", ROOT},
    "engine": {"errors", "model", "config"},
    "analysis": {"errors", "model", "config", "io"},
    "scripting": {"errors", "model", "config", "io", "engine"},
    "run": {"errors", "model", "config", "io", "engine", "scripting", "ui", ROOT},
    "render": {"errors", "model", "config", "io", "engine", "ui"},
    "benchmark": {"errors", "model", "config", "io", "engine", "ui"},
    "sweep": {"errors", "model", "config", "io", "run", "ui"},
    # the live sandbox: everything but the commands and the sweeps
    "sandbox": {"errors", "model", "config", "io", "engine", "scripting", "analysis", "run", "render", "ui"},
    "sandbox": {"errors", "model", "config", "io", "engine", "scripting", "analysis", "run", "render", "ui"},
    ROOT: {"config", "engine"},
}
#: the layers that run on numpy alone (the analysis of a run needs no Taichi)
WITHOUT_TAICHI = ("errors", "ui", "model", "config", "io", "analysis")
#: longer than this needs a stated reason (docs/architecture.md, "Modules over 400 lines, and why")
MAX_LINES = 450


def module_files() -> dict:
    """{dotted module name: path} of every module of the package."""
    out = {}
    for folder, _, files in os.walk(PACKAGE_DIR):
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                rel = os.path.relpath(path, os.path.dirname(PACKAGE_DIR))[:-3].replace(os.sep, ".")
                out[rel[: -len(".__init__")] if rel.endswith(".__init__") else rel] = path
    return out


MODULES = module_files()


def _runtime_imports(tree):
    """The import statements of a module, without those under ``if TYPE_CHECKING:``."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            yield from (n for stmt in node.orelse for n in _runtime_imports(ast.Module([stmt], [])))
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        yield from _runtime_imports(node)


def _owner(name: str) -> str | None:
    """The module of MODULES that ``name`` (a module or a name in one) lives in."""
    while name not in MODULES and "." in name:
        name = name.rsplit(".", 1)[0]
    return name if name in MODULES else None


def imports_of(module: str) -> set:
    """The taichigran modules ``module`` imports."""
    path = MODULES[module]
    package = module if path.endswith("__init__.py") else module.rsplit(".", 1)[0]
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), path)
    out = set()
    for node in _runtime_imports(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join(parts + ([base] if base else []))
            names = [f"{base}.{a.name}" for a in node.names] + [base]
        for name in names:
            owner = _owner(name) if name.split(".")[0] == ROOT else None
            if owner and owner != module:
                out.add(owner)
    return out


GRAPH = {m: imports_of(m) for m in MODULES}


def layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ROOT


def cycles(graph: dict) -> list:
    """The strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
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
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_walk_sees_the_imports_it_must():
    """The walker itself: a deferred import, a relative one and a TYPE_CHECKING one."""
    assert "taichigran.engine.simulation" in GRAPH[ROOT]  # deferred, inside __getattr__
    assert "taichigran.model.packing" in GRAPH["taichigran.run.observables"]
    assert "taichigran.config.document" not in GRAPH["taichigran.model.stability"]  # TYPE_CHECKING only
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle_between_modules():
    assert cycles(GRAPH) == []


def test_no_import_circle_between_packages():
    packages = {}
    for module, targets in GRAPH.items():
        packages.setdefault(layer(module), set()).update(layer(t) for t in targets if layer(t) != layer(module))
    assert cycles(packages) == []


@pytest.mark.parametrize("package", sorted(set(BELOW) - {"cli"}))
def test_each_layer_imports_only_the_layers_below_it(package):
    wrong = sorted(f"{m} -> {t}" for m, targets in GRAPH.items() if layer(m) == package
                   for t in targets if layer(t) != package and layer(t) not in BELOW[package])
    assert wrong == []


def test_every_layer_has_its_rule():
    """A new package or top-level module gets its line in BELOW (and in docs/architecture.md)."""
    assert {layer(m) for m in MODULES} - set(BELOW) <= {"cli", "__main__"}


def _imports_module(module: str, names) -> list:
    """The absolute imports of ``module`` of a top-level module in ``names`` (e.g. taichi)."""
    with open(MODULES[module], encoding="utf-8") as fh:
        tree = ast.parse(fh.read())
    found = []
    for node in _runtime_imports(tree):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] in names]
        elif not node.level and (node.module or "").split(".")[0] in names:
            found.append(node.module)
    return found


def test_the_numpy_layers_never_import_taichi():
    wrong = sorted(m for m in MODULES if layer(m) in WITHOUT_TAICHI and _imports_module(m, ("taichi",)))
    assert wrong == []


def test_only_cli_parses_command_lines():
    wrong = sorted(m for m in MODULES if layer(m) != "cli" and _imports_module(m, ("argparse",)))
    assert wrong == []


def test_long_modules_are_named_with_their_reason_in_the_architecture_notes():
    with open(os.path.join(os.path.dirname(PACKAGE_DIR), "docs", "architecture.md"), encoding="utf-8") as fh:
        notes = fh.read()
    section = notes[notes.index("## Modules over 400 lines"):]
    section = section[: section.find("\n## ", 3) if "\n## " in section[3:] else len(section)]
    named = set(re.findall(r"^- `([\w/]+\.py)`:", section, flags=re.M))
    long = set()
    for module, path in MODULES.items():
        with open(path, encoding="utf-8") as fh:
            if sum(1 for _ in fh) > MAX_LINES:
                long.add(os.path.relpath(path, PACKAGE_DIR).replace(os.sep, "/"))
    assert long - named == set()
