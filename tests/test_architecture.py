"""The architecture as the code has it: no import cycle between modules, a co-simulation core that knows
nothing of running, a running layer below the commands, the gait work, the optimiser and the report, the
front door on top (the dispatcher imports the commands, the commands their shared options, and no library
module imports a command-line module), no private name used across packages, and a run-directory writer
that is handed its figures."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "pyorchestrate"


def _module(path: Path, root: Path = PKG) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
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


def _package(module: str) -> str:
    """pyorchestrate.running.cli -> pyorchestrate.running (a top-level module is its own package)."""
    return ".".join(module.split(".")[:2])


def _private_uses(root: Path = PKG) -> tuple[list[str], list[str]]:
    """Private names of one package used by another: `from pkg.mod import _name` (first list) and
    `mod._name` on a module imported from another package (second list), as 'user: module._name'."""
    mods = {_module(p, root) for p in root.rglob("*.py")}
    imported, attributes = [], []
    for path in root.rglob("*.py"):
        name = _module(path, root)
        tree = ast.parse(path.read_text(), str(path))
        alias: dict[str, str] = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and not node.level:
                for a in node.names:
                    if a.name.startswith("_") and not a.name.startswith("__"):
                        if node.module in mods and _package(node.module) != _package(name):
                            imported.append(f"{name}: {node.module}.{a.name}")
                    elif f"{node.module}.{a.name}" in mods:
                        alias[a.asname or a.name] = f"{node.module}.{a.name}"
            elif isinstance(node, ast.Import):
                alias.update({a.asname: a.name for a in node.names if a.asname and a.name in mods})
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in alias
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
                and _package(alias[node.value.id]) != _package(name)
            ):
                attributes.append(f"{name}: {alias[node.value.id]}.{node.attr}")
    return imported, sorted(set(attributes))


#: the dispatcher (imports every command by name) and the options every command shares
DISPATCHER = "pyorchestrate.cli"
OPTIONS = "pyorchestrate.options"
#: the run-directory writer, below the running layer
RUNDIR = "pyorchestrate.rundir"
#: the package itself (its __init__ imports nothing): `from pyorchestrate import outdir` names it too
ROOT = "pyorchestrate"


def _is_cli(module: str) -> bool:
    return module in (DISPATCHER, OPTIONS, "pyorchestrate.__main__") or module.endswith(".cli")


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
    # the `run` command (running/cli.py) sits on top with the other commands: it hands the report's figures
    # to the run-directory writer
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


def test_no_command_imports_the_dispatcher():
    """The dispatcher imports the commands (by name, COMMAND_MODULES); a command importing it back would
    be a loop the cycle test cannot see. Only `python -m pyorchestrate` (__main__) calls it."""
    from pyorchestrate.cli import COMMAND_MODULES

    graph = _imports()
    users = sorted(m for m, deps in graph.items() if DISPATCHER in deps and m != "pyorchestrate.__main__")
    assert users == [], f"{users} import the dispatcher; import the shared options from {OPTIONS}"
    assert all(m in graph and m.endswith(".cli") for m in COMMAND_MODULES)
    below = BASE | {ROOT}
    assert graph[OPTIONS] <= below, f"the shared options import {sorted(graph[OPTIONS] - below)}"


def test_no_library_module_imports_a_command_line_module():
    graph = _imports()
    bad = sorted(f"{m} -> {d}" for m, deps in graph.items() if not _is_cli(m) for d in deps if _is_cli(d))
    assert bad == [], f"library modules import command-line modules: {bad}"
    # and one command does not borrow from another: what two commands share lives in the options module
    cross = sorted(
        f"{m} -> {d}"
        for m, deps in graph.items()
        if m.endswith(".cli")
        for d in deps
        if d.endswith(".cli") or d == DISPATCHER
    )
    assert cross == [], f"commands import other commands: {cross}"


def test_no_private_name_is_imported_across_packages():
    imported, _ = _private_uses()
    assert imported == [], f"private names imported from another package: {imported}"


def test_no_private_attribute_of_another_package_is_used():
    _, attributes = _private_uses()
    assert attributes == [], f"private names of another package used: {attributes}"


def test_the_run_directory_writer_sits_below_running_and_draws_no_figure():
    """The writer is handed the figures (pyorchestrate.report.hooks); it imports only the base."""
    graph = _imports()
    below = BASE | {ROOT, "pyorchestrate.provenance"}
    assert graph[RUNDIR] <= below, f"the run-directory writer imports {sorted(graph[RUNDIR] - below)}"
    assert graph["pyorchestrate.provenance"] <= BASE | {ROOT}
    users = {m for m, deps in graph.items() if RUNDIR in deps}
    assert "pyorchestrate.running.cli" in users and not any(
        m.startswith("pyorchestrate.report.rundir") for m in graph
    )


def test_the_private_use_walker_is_not_blind(tmp_path):
    """Both forms of a private use across packages are seen; a package's own private use is not."""
    root = tmp_path / "pyorchestrate"
    for pkg in ("a", "b"):
        (root / pkg).mkdir(parents=True)
        (root / pkg / "__init__.py").write_text("")
    (root / "__init__.py").write_text("")
    (root / "a" / "m.py").write_text("def _h():\n    pass\n")
    (root / "a" / "own.py").write_text("from pyorchestrate.a.m import _h\n")
    (root / "b" / "x.py").write_text("from pyorchestrate.a.m import _h\n")
    (root / "b" / "y.py").write_text("from pyorchestrate.a import m\n\nm._h()\n")
    imported, attributes = _private_uses(root)
    assert imported == ["pyorchestrate.b.x: pyorchestrate.a.m._h"]
    assert attributes == ["pyorchestrate.b.y: pyorchestrate.a.m._h"]
    assert (
        _is_cli("pyorchestrate.running.cli")
        and _is_cli(OPTIONS)
        and not _is_cli("pyorchestrate.running.schema")
    )


#: the options every command shares, defined once in the options module
SHARED_OPTIONS = ("--out", "--force", "--quiet", "--verbose", "--stop", "--step", "--set", "--replace")


def test_the_shared_options_are_defined_once():
    """No module but pyorchestrate/options.py adds --stop, --step, --set, --replace, --out, --force, -q or
    -v itself: a command takes them from the helpers, so each has one meaning everywhere."""
    own = []
    for path in PKG.rglob("*.py"):
        if _module(path) == OPTIONS:
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr == "add_argument"
                and any(isinstance(a, ast.Constant) and a.value in SHARED_OPTIONS for a in node.args)
            ):
                own.append(f"{_module(path)}:{node.lineno}")
    assert own == [], f"shared options defined outside {OPTIONS}: {own}"
