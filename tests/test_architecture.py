"""The architecture as the code has it: no import cycle between modules, a co-simulation core that knows
nothing of running, and a running layer below the commands, the gait work, the optimiser and the report."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "pyorchestrate"


def _module(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports() -> dict[str, set[str]]:
    """Every pyorchestrate module → the pyorchestrate modules it imports (anywhere in the file)."""
    mods = {_module(p): p for p in PKG.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        deps: set[str] = set()
        pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                targets = [f"{base}.{a.name}" for a in node.names] + [base]
            else:
                continue
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t and t != name:
                    deps.add(t)
        graph[name] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def _package_deps(graph: dict[str, set[str]], prefix: str) -> set[str]:
    return {d for m, deps in graph.items() if m == prefix or m.startswith(prefix + ".") for d in deps}


def test_no_import_cycle_between_modules():
    graph = _imports()
    # a package's __init__ re-exporting its own modules is not a cycle of the design
    for m in graph:
        graph[m] = {
            d for d in graph[m] if not (m.startswith(d + ".") and (PKG.parent / d.replace(".", "/")).is_dir())
        }
    assert _cycles(graph) == []


#: the base every layer may use: the error type, input limits, owned temporary folders / output directories, plain data
BASE = {
    "pyorchestrate.errors",
    "pyorchestrate.limits",
    "pyorchestrate.outdir",
    "pyorchestrate.plain",
    "pyorchestrate.progress",
}


def test_cosim_core_knows_nothing_of_running():
    graph = _imports()
    deps = _package_deps(graph, "pyorchestrate.cosim")
    outside = {d for d in deps if not d.startswith("pyorchestrate.cosim") and d not in BASE}
    assert outside == set(), f"the co-simulation core imports {sorted(outside)}"
    for base in BASE:  # and the base imports nothing but itself
        assert graph[base] <= BASE, f"{base} imports {sorted(graph[base] - BASE)}"


def test_running_layer_sits_below_gait_optimiser_report_and_study():
    graph = _imports()
    deps = _package_deps(graph, "pyorchestrate.running")
    above = ("pyorchestrate.gait", "pyorchestrate.optimize", "pyorchestrate.study", "pyorchestrate.report")
    # the `run` command (running/cli.py) writes its run directory through the report's writer
    deps_lib = {
        d
        for m, ds in graph.items()
        if m.startswith("pyorchestrate.running") and m != "pyorchestrate.running.cli"
        for d in ds
    }
    bad = sorted(d for d in deps_lib if d.startswith(above))
    assert bad == [], f"the running layer imports {bad}"
    assert deps  # it does build on something (the core)


def test_the_walker_sees_a_cycle(tmp_path):
    """The cycle finder is not blind: a two-module loop is reported."""
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
