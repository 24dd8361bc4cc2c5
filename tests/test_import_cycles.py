"""No import cycles between the modules of python/uavtrack.

Every import statement counts, at module level or inside a function (a deferred import only
hides a cycle until the function runs); imports under ``if TYPE_CHECKING:`` do not, since
they never run. The graph is read from the source with ``ast``, nothing is imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "uavtrack"
ROOT = Path(__file__).resolve().parents[1] / "python" / PACKAGE
EXTENSIONS = ("uavtrack._core",)
"""Compiled modules (cpp/bindings): leaves of the graph, they import no package module."""


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> source file, for every .py file of the package (subpackages too)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = [PACKAGE, *path.relative_to(root).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def known_modules(files: dict[str, Path]) -> set[str]:
    return set(files) | set(EXTENSIONS)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import node, skipping the bodies of ``if TYPE_CHECKING:`` (not their ``else``)."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def _resolve_base(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The absolute module an ``ImportFrom`` names (relative imports resolved)."""
    if node.level == 0:
        return node.module or ""
    parts = module.split(".")
    if not is_package:
        parts = parts[:-1]
    if node.level > 1:
        parts = parts[: len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def import_graph(files: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the package modules it imports (edges to outside modules are dropped).

    ``from uavtrack import x`` is an edge to ``uavtrack.x`` when that is a module of the
    package, else to ``uavtrack`` itself (``x`` is then a name its ``__init__`` defines)."""
    modules = known_modules(files)
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in files.items():
        is_package = path.name == "__init__.py"
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in _imports(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                base = _resolve_base(name, is_package, node)
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    targets.append(sub if sub in modules else base)
            for target in targets:
                # "import uavtrack.a.b" depends on uavtrack.a.b, the longest known prefix
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component of more than one module (Tarjan), each as
    a closed path ``[a, b, ..., a]``."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strongconnect(w)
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
            strongconnect(v)

    cycles = []
    for component in components:
        uncovered = set(component)
        while uncovered:
            cycle = _shortest_cycle(graph, set(component), min(uncovered))
            cycles.append(cycle)
            uncovered -= set(cycle)
    return cycles


def _shortest_cycle(graph: dict[str, set[str]], members: set[str], start: str) -> list[str]:
    """The shortest closed path start -> ... -> start inside ``members`` (breadth first)."""
    previous: dict[str, str] = {start: start}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & members):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return [*reversed(path), start]
                if w not in previous:
                    previous[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"{start} is on no cycle of its component")


def _graph_of(tmp_path: Path, sources: dict[str, str]) -> dict[str, set[str]]:
    root = tmp_path / PACKAGE
    for rel, text in sources.items():
        f = root / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text, encoding="utf-8")
    return import_graph(module_files(root))


def test_the_package_has_no_import_cycle():
    files = module_files()
    assert f"{PACKAGE}.cli" in files and f"{PACKAGE}.simulation" in files  # the walk found the package
    cycles = find_cycles(import_graph(files))
    if cycles:
        pytest.fail("import cycles:\n" + "\n".join("  " + " -> ".join(c) for c in cycles))


def test_the_checker_sees_deferred_imports_and_ignores_type_checking(tmp_path):
    graph = _graph_of(
        tmp_path,
        {
            "__init__.py": "from uavtrack.a import f\n",
            "a.py": "def f():\n    from uavtrack import b\n    return b\n",
            "b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from uavtrack.c import X\n",
            "c.py": "from . import a\nimport uavtrack.b\n",
            "d.py": "import typing\nif typing.TYPE_CHECKING:\n    import uavtrack.a\nelse:\n    from .sub import e\n",
            "sub/__init__.py": "",
            "sub/e.py": "from .. import d\nfrom uavtrack import GRAVITY\n",
        },
    )
    assert graph["uavtrack.a"] == {"uavtrack.b"}  # deferred import counts
    assert graph["uavtrack.b"] == set()  # TYPE_CHECKING does not
    assert graph["uavtrack.c"] == {"uavtrack.a", "uavtrack.b"}  # relative and dotted imports
    assert graph["uavtrack.d"] == {"uavtrack.sub.e"}  # the else branch of TYPE_CHECKING runs
    assert graph["uavtrack.sub.e"] == {"uavtrack.d", "uavtrack"}  # a name from __init__: the package
    # b -> c would close a -> b -> c -> a, but it is under TYPE_CHECKING
    assert find_cycles(graph) == [["uavtrack.d", "uavtrack.sub.e", "uavtrack.d"]]


def test_the_checker_prints_a_cycle_through_a_deferred_import(tmp_path):
    graph = _graph_of(
        tmp_path,
        {
            "__init__.py": "",
            "x.py": "import numpy\nfrom uavtrack import y\n",
            "y.py": "def g():\n    import uavtrack.z\n",
            "z.py": "class K:\n    def m(self):\n        from uavtrack.x import h\n",
            "w.py": "from uavtrack import x, y, z\n",
        },
    )
    assert graph["uavtrack.x"] == {"uavtrack.y"}  # numpy is outside the package
    assert find_cycles(graph) == [["uavtrack.x", "uavtrack.y", "uavtrack.z", "uavtrack.x"]]
