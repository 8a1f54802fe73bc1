"""The package's architecture as docs/design.md draws it, checked on the source: no import cycle
(lazy imports inside functions included), arrows pointing down between the rooms, and short
modules."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "lwa4_posture_control"
MAX_MODULE_LINES = 600
#: room -> rooms it must not import (the arrows point down: app > nodes > analysis, sweep > core)
FORBIDDEN = {
    "core": ("app", "nodes", "analysis", "sweep", "validation"),
    "interface": ("app", "nodes", "analysis", "sweep", "core"),
    "analysis": ("app", "nodes"),
    "sweep": ("app", "nodes"),
    "validation": ("app", "nodes"),
    "nodes": ("app",),
}


def _modules():
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        if "__pycache__" in path.parts:
            continue
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        modules[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    return modules


def _import_graph(modules):
    """module -> the package's modules it imports anywhere in its source."""
    graph = {name: set() for name in modules}
    for name, (path, is_package) in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_package else name.split(".")[:-1]
                    base = base[:len(base) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                for alias in node.names:   # `from pkg import module` imports the module
                    sub = f"{target}.{alias.name}"
                    imported = sub if sub in modules else target
                    if imported in modules and imported != name:
                        graph[name].add(imported)
            elif isinstance(node, ast.Import):
                graph[name] |= {a.name for a in node.names if a.name in modules and a.name != name}
    return graph


def _cycles(graph):
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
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
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def _room(module: str) -> str:
    return module.split(".")[1] if "." in module else ""


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle_in_the_package():
    assert _cycles(_import_graph(_modules())) == []


def test_the_arrows_point_down():
    graph = _import_graph(_modules())
    upward = sorted(f"{m} -> {t}" for m, targets in graph.items() for t in targets
                    if _room(t) in FORBIDDEN.get(_room(m), ()))
    assert upward == []


@pytest.mark.parametrize("name", sorted(_modules()))
def test_no_module_is_longer_than_the_limit(name):
    path, _ = _modules()[name]
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, f"{path.relative_to(PACKAGE.parent)}: {lines} lines"
