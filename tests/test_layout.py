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
# (a module's layer is that of the longest name here that it starts with: gtc.hardware.spec
# and gtc.hardware.command are descriptions a scenario carries, the robot's limits and its
# command filter, without the robot's client; the rest of gtc.hardware runs scenarios)
LAYERS = (
    ("gtc._core", "gtc._checks", "gtc._results_dir", "gtc._version"),
    ("gtc.models", "gtc.control", "gtc.hardware.spec", "gtc.hardware.command"),
    ("gtc.simulation",),
    ("gtc.analysis", "gtc.identification", "gtc.hardware", "gtc.viz", "gtc.paper"),
    ("gtc.cli", "gtc.__main__", "gtc"),
)
# the modules whose imports are held to the layer order (a package: all its modules)
CHECKED = ("gtc.simulation", "gtc.hardware.spec", "gtc.hardware.command")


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


# names that moved in the split of gtc.simulation.scenario (issue 25): (old module, name, new module)
MOVED = [("gtc.simulation.scenario", n, "gtc.simulation.result") for n in ("Result", "load_replay_info", "save_replay_info")] + \
    [("gtc.simulation.scenario", n, "gtc.simulation.rollout") for n in ("_python_rollout", "_sample", "_SAMPLE_CHUNK")] + \
    [("gtc.simulation.scenario", n, "gtc.simulation.precheck") for n in
     ("SampledDataWarning", "check_memory", "memory_estimate", "physical_memory", "default_memory_limit", "MEMORY_FRACTION",
      "check_sampled_data", "SAMPLED_DATA_SAMPLES")] + \
    [("gtc.analysis.tuning", n, "gtc.simulation.sampled_data") for n in
     ("sampled_data_margin", "elastic_sampled_data_margin", "elastic_joint_loop", "SampledDataCheck",
      "ElasticSampledDataCheck", "ElasticJointLoop", "SAMPLED_DATA_WORK_LIMIT", "_H_matrix", "_zoh_radius")] + \
    [("gtc.paper.report", n, "gtc.paper._html") for n in ("_plt", "_save", "_rng", "_table_html")]


@pytest.mark.parametrize("old, name, new", MOVED, ids=[f"{o}.{n}" for o, n, _ in MOVED])
def test_a_moved_name_is_still_importable_from_its_old_module(old, name, new):
    import importlib

    assert getattr(importlib.import_module(old), name) is getattr(importlib.import_module(new), name)


def test_the_top_level_names_are_the_moved_ones():
    import gtc
    from gtc.simulation import precheck, result

    assert gtc.Result is result.Result and gtc.SampledDataWarning is precheck.SampledDataWarning
    assert gtc.tuning.sampled_data_margin.__module__ == "gtc.simulation.sampled_data"


def test_result_draws_through_the_writers_viz_registered(tmp_path, monkeypatch):
    """Result.plot / Result.replay / Result.save(plot=, replay=) reach gtc.viz through
    gtc.simulation.result.WRITERS, which importing gtc (and so gtc.viz) fills."""
    import numpy as np

    import gtc
    from gtc.simulation import result
    from gtc.viz import plots, replay

    assert result.WRITERS == {"plot": plots.plot_result, "replay": replay.write_replay}
    robot = gtc.Robot.example("ur5")
    res = gtc.simulate(gtc.Scenario(robot=robot, controller=gtc.PDPlus(robot, K=50.0, D=10.0),
                                    trajectory=gtc.Hold(np.zeros(6)), duration=0.01))
    calls = []
    monkeypatch.setitem(result.WRITERS, "plot", lambda r, path=None: calls.append(("plot", r, path)))
    monkeypatch.setitem(result.WRITERS, "replay", lambda r, path, **o: calls.append(("replay", r, path, o)))
    res.save(tmp_path / "out", plot=True, replay={"fps": 5})
    assert [c[0] for c in calls] == ["plot", "replay"] and all(c[1] is res for c in calls) and calls[1][3] == {"fps": 5}
    assert calls[0][2].name == "result.png" and calls[1][2].name == "replay.html"
    monkeypatch.delitem(result.WRITERS, "plot")
    with pytest.raises(RuntimeError, match=r"Result: no plot writer registered \(gtc.viz registers it"):
        res.plot()


def test_the_cpp_tests_copy_of_the_lwr_urdf_is_the_generated_one():
    """cpp/tests/lwr4plus_urdf.hpp holds gtc.models.lwr4plus.urdf("cad") for the C++ tests (which
    run no Python): the copy may not drift from what the package generates."""
    from pathlib import Path

    from gtc.models import lwr4plus

    text = (Path(__file__).resolve().parents[1] / "cpp" / "tests" / "lwr4plus_urdf.hpp").read_text()
    copy = text.split('R"URDF(', 1)[1].split(')URDF"', 1)[0]
    assert copy == lwr4plus.urdf("cad").rstrip("\n")  # the copy without the final newline
