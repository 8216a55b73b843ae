"""The package layout: gtc's modules import one another one way only.

The import graph is read from the source with `ast` (nothing is imported):
every `import gtc...` and `from .x import y` anywhere in a module, also inside
functions (a lazy import is still a dependency, it only runs later).
"""

import ast
import importlib.machinery
from collections import deque
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "gtc"

# the layers, lowest first: a module may import from its own layer and the ones
# below it (the same order is written in gtc's package docstring, "Layout")
LAYERS = (
    ("gtc._core", "gtc._checks", "gtc._results_dir", "gtc._version"),
    ("gtc.models", "gtc.control"),
    ("gtc.simulation",),
    ("gtc.analysis", "gtc.identification", "gtc.hardware", "gtc.viz", "gtc.paper"),
    ("gtc.cli", "gtc.__main__", "gtc"),
)
# the packages whose imports are held to the layer order
CHECKED = ("gtc.simulation",)


def _modules(root: Path) -> dict:
    """Module name -> (source file or None for a compiled extension, is a package)."""
    mods = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        package = parts[-1] == "__init__"
        mods[".".join(parts[:-1] if package else parts)] = (path, package)
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        for path in root.rglob("*" + suffix):
            parts = list(path.relative_to(root.parent).parts)
            parts[-1] = parts[-1][: -len(suffix)]
            mods.setdefault(".".join(parts), (None, False))
    # gtc._core is the compiled extension: a dependency even when it is not built here
    mods.setdefault("gtc._core", (None, False))
    return mods


def import_graph(root: Path = SRC) -> dict:
    """Module name -> {imported module of gtc: line of the first such import}."""
    mods = _modules(root)
    graph = {}
    for name, (path, package) in mods.items():
        deps = {}
        graph[name] = deps
        if path is None:
            continue
        here = name if package else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here.split(".")[: len(here.split(".")) - (node.level - 1)]
                    module = ".".join(base + ([node.module] if node.module else []))
                else:
                    module = node.module or ""
                # `from P import n`: the submodule P.n if there is one, else P itself
                targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in mods else module for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            for target in targets:
                if target in mods and target != name:
                    deps.setdefault(target, node.lineno)
    return graph


def _cycles(graph: dict) -> list:
    """Per knot of mutually dependent modules (a strongly connected component): one
    shortest cycle through its first module (a list, first = last) and all its modules."""
    index, low, stack, on, comps = {}, {}, [], set(), []

    def visit(v):  # Tarjan, iteratively
        work = [(v, iter(sorted(graph[v])))]
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = set()
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.add(w)
                    if w == node:
                        break
                if len(comp) > 1:
                    comps.append(comp)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    cycles = []
    for comp in comps:
        start = min(comp)
        # the shortest way back to start, inside the component
        previous, queue = {start: None}, deque([start])
        while queue:
            v = queue.popleft()
            if start in graph[v]:
                path = [v]
                while previous[path[-1]] is not None:
                    path.append(previous[path[-1]])
                cycles.append((path[::-1] + [start], sorted(comp)))
                break
            for w in sorted(graph[v]):
                if w in comp and w not in previous:
                    previous[w] = v
                    queue.append(w)
    return cycles


def _show(cycle: list, graph: dict) -> str:
    return " -> ".join(f"{a} (line {graph[a][b]})" for a, b in zip(cycle, cycle[1:])) + f" -> {cycle[-1]}"


def _knot(cycle: list, modules: list, graph: dict) -> str:
    rest = f"\n    ({len(modules)} modules depend on each other: {', '.join(modules)})" if len(modules) > 2 else ""
    return _show(cycle, graph) + rest


def _layer(module: str) -> int:
    best, rank = -1, None
    for i, names in enumerate(LAYERS):
        for prefix in names:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), i
    return rank


def test_the_graph_sees_lazy_and_relative_imports(tmp_path):
    pkg = tmp_path / "gtc"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .sub import a\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "a.py").write_text("def f():\n    from ..b import g\n    from . import c\n")
    (pkg / "sub" / "c.py").write_text("import gtc.b\n")
    (pkg / "b.py").write_text("def g():\n    from .sub.a import f\n")
    graph = import_graph(pkg)
    assert graph["gtc"] == {"gtc.sub.a": 1}
    assert graph["gtc.sub.a"] == {"gtc.b": 2, "gtc.sub.c": 3}
    assert graph["gtc.sub.c"] == {"gtc.b": 1}
    assert _cycles(graph) == [(["gtc.b", "gtc.sub.a", "gtc.b"], ["gtc.b", "gtc.sub.a", "gtc.sub.c"])]
    assert _show(_cycles(graph)[0][0], graph) == "gtc.b (line 2) -> gtc.sub.a (line 2) -> gtc.b"


def test_every_module_has_a_layer():
    unplaced = sorted(m for m in import_graph() if _layer(m) is None)
    assert not unplaced, f"modules in no layer of LAYERS: {unplaced}"


def test_no_import_cycles():
    graph = import_graph()
    assert "gtc.simulation.scenario" in graph and graph["gtc.simulation.scenario"], "the graph is empty"
    cycles = _cycles(graph)
    assert not cycles, "import cycles between modules of gtc:\n" + "\n".join(_knot(c, m, graph) for c, m in cycles)


@pytest.mark.parametrize("package", CHECKED)
def test_no_import_climbs_a_layer(package):
    graph = import_graph()
    climbs = [f"{m} (line {line}) imports {d}" for m, deps in sorted(graph.items())
              if m == package or m.startswith(package + ".")
              for d, line in sorted(deps.items()) if _layer(d) > _layer(m)]
    assert not climbs, f"{package} imports from a higher layer:\n" + "\n".join(climbs)
