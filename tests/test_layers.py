"""The house plan holds: imports point down the layers, and no module imports itself round a
cycle. Every import counts, those inside functions too (an AST walk of the package)."""

from __future__ import annotations

import ast
from pathlib import Path

import robi

PACKAGE = Path(robi.__file__).parent

#: lowest first; a module may import its own layer and those before it, never one after it
LAYERS = (
    ("robi._jit", "robi._cache", "robi._version", "robi._files", "robi._parallel"),
    ("robi.bicycle",),
    ("robi.course",),
    ("robi.inputs",),
    ("robi.integrate",),
    ("robi.protocol",),
    ("robi.control",),
    ("robi.simulation",),
    ("robi.arm",),
    ("robi.whipple",),
    ("robi.models",),
    ("robi.viz",),
    ("robi.study",),
    ("robi.optimal",),
    ("robi.interfaces", "robi.__main__"),
    ("robi._codegen",),
)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _resolve(name: str) -> str:
    """The module (file) an imported dotted name lives in."""
    while name not in MODULES:
        name = name.rpartition(".")[0]
    return name


def _imports(module: str) -> set[str]:
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {_resolve(a.name) for a in node.names if a.name.split(".")[0] == "robi"}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and (
                node.module.split(".")[0] == "robi"):
            for a in node.names:
                full = f"{node.module}.{a.name}"
                found.add(_resolve(full) if full in MODULES else _resolve(node.module))
    found.discard(module)
    return found


GRAPH = {m: _imports(m) for m in MODULES}


def _layer(module: str) -> int:
    for i, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return i
    raise AssertionError(f"{module} is in no layer: add it to LAYERS")


def test_every_module_has_a_layer():
    for module in MODULES:
        if module != "robi":
            _layer(module)


def test_imports_point_down_the_layers():
    upward = [f"{m} imports {i}" for m, deps in GRAPH.items() if m != "robi"
              for i in deps if i == "robi" or _layer(i) > _layer(m)]
    assert upward == []


def test_the_public_face_imports_no_interface():
    assert not {i for i in GRAPH["robi"] if _layer(i) >= _layer("robi.interfaces")}


def test_no_import_cycles():
    cycles, state = [], {}

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for d in sorted(GRAPH[m]):
            if state.get(d) == 1:
                cycles.append(" -> ".join([*stack[stack.index(d):], d]))
            elif d not in state:
                visit(d, [*stack, d])
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m, [m])
    assert cycles == []


def test_the_walk_sees_function_local_imports():
    # a check that cannot pass vacuously: a known local import is in the graph
    assert "robi.interfaces.web.app" in GRAPH["robi.interfaces.cli.serve"]
