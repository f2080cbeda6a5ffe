"""The package's shape: layers along the data flow, each importing only the layers below it.

Parsed from the source (function-local imports included), so the import graph cannot hide a
dependency: no module imports from a layer above its own, no import cycle, no module reaches
for another's private (``_name``) members, no function longer than about 60 lines outside the
case schema.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from support import ROOT

PACKAGE = ROOT / "planner"

# lowest first; a module may import its own layer and those below
LAYERS = [
    ("planner.errors", "planner.version", "planner.jsonio", "planner.interrupts",
     "planner.integrate", "planner.codegen", "planner.case"),
    ("planner.dynamics", "planner.model"),
    ("planner.theory",),
    ("planner.trajectory",),
    ("planner.replay",),
    ("planner.ocp",),
    ("planner.io",),
    ("planner.compare", "planner.simulation"),
    ("planner.sweep", "planner.bench", "planner.cli"),
]
FACADES = {"planner", "planner.__main__"}  # the public API and the entry point: on top
LONG_FUNCTIONS_ALLOWED = {"planner.case"}  # the schema's validators
MAX_LINES = 60


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


MODULES = _modules()


def _layer(module: str) -> int:
    if module in FACADES:
        return len(LAYERS)
    for index, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return index
    raise AssertionError(f"{module} is in no layer: add it to LAYERS")


def _imports(module: str) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) of every planner import in a module."""
    tree = ast.parse(MODULES[module].read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, None, node.lineno) for alias in node.names
                    if alias.name.split(".")[0] == "planner"]
        elif isinstance(node, ast.ImportFrom) and node.module and \
                node.module.split(".")[0] == "planner":
            assert node.level == 0, f"{module}: relative import"
            for alias in node.names:
                child = f"{node.module}.{alias.name}"
                if child in MODULES:  # a submodule
                    out.append((child, None, node.lineno))
                else:
                    out.append((node.module, alias.name, node.lineno))
    return out


def test_every_module_has_a_layer():
    for module in MODULES:
        _layer(module)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_go_down_never_up(module):
    for imported, _, line in _imports(module):
        assert imported in MODULES, f"{module}:{line} imports unknown {imported}"
        assert _layer(imported) <= _layer(module), \
            f"{module}:{line} imports {imported}, a higher layer"


def test_no_private_names_cross_modules():
    for module in MODULES:
        for imported, name, line in _imports(module):
            if imported != module and name and name.startswith("_") and \
                    not name.startswith("__"):
                raise AssertionError(f"{module}:{line} imports {imported}.{name}")


def test_no_import_cycle():
    graph = {m: {i for i, _, _ in _imports(m) if i != m and i in MODULES} for m in MODULES}
    # a package's __init__ importing its own modules is a facade, not a dependency of them
    for module in MODULES:
        graph[module] = {i for i in graph[module] if not (MODULES[i].name == "__init__.py"
                                                          and module.startswith(i + "."))}
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*path, node, nxt]))
            if nxt not in state:
                visit(nxt, [*path, node])
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [])


def test_functions_are_short():
    long = []
    for module, path in MODULES.items():
        if module in LONG_FUNCTIONS_ALLOWED:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_LINES:
                    long.append(f"{module}.{node.name}: {lines} lines")
    assert not long, long


def test_the_checks_can_fail(tmp_path, monkeypatch):
    """A model-layer module with a function-local import of the CLI and of a private name."""
    fake = tmp_path / "fake.py"
    fake.write_text("def f():\n    from planner.cli import main\n"
                    "    from planner.ocp.nlp import _x\n")
    monkeypatch.setitem(MODULES, "planner.model.fake", fake)
    with pytest.raises(AssertionError, match="a higher layer"):
        test_imports_go_down_never_up("planner.model.fake")
    with pytest.raises(AssertionError, match=r"planner\.ocp\.nlp\._x"):
        test_no_private_names_cross_modules()
