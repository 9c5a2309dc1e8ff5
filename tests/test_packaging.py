"""Packaging conventions a user meets: every third-party module the package imports is a declared
dependency, and importing or drawing the figures leaves the caller's matplotlib backend alone."""

from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

from conftest import ROOT

#: imported but deliberately not a dependency: the dask extra's, pandas (optional, RunResult.to_dataframe
#: says "pip install pandas"), Pillow (matplotlib's own dependency)
OPTIONAL = {"dask", "distributed", "pandas", "PIL"}


def _requirement_names(reqs: list[str]) -> set[str]:
    return {
        r.split(";")[0].split("[")[0].split("<")[0].split(">")[0].split("=")[0].strip().lower() for r in reqs
    }


def test_every_third_party_import_is_declared() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    declared = _requirement_names(project["dependencies"])
    dists = packages_distributions()
    missing = set()
    for path in (ROOT / "pyorchestrate").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                top = name.split(".")[0]
                if top in sys.stdlib_module_names or top == "pyorchestrate" or top in OPTIONAL:
                    continue
                if not {d.lower() for d in dists.get(top, [top])} & declared:
                    missing.add(f"{top} ({path.relative_to(ROOT)})")
    assert not missing, f"imported but not in [project] dependencies: {sorted(missing)}"


def test_constraints_pin_every_dependency() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pinned = {
        line.split("==")[0].strip().lower()
        for line in (ROOT / "constraints.txt").read_text().splitlines()
        if "==" in line
    }
    assert _requirement_names(project["dependencies"]) <= pinned


def test_figures_leave_the_callers_backend_alone(tmp_path: Path) -> None:
    code = (
        "import matplotlib; matplotlib.use('svg')\n"
        "import pyorchestrate.report.figures, pyorchestrate.report.opt_plots, pyorchestrate.data.plots\n"
        "import pyorchestrate.gait.figures, pyorchestrate.report.comparison\n"
        "from pyorchestrate.report import canvas\n"
        "fig, ax = canvas.subplots(figsize=(2, 2), layout='constrained'); ax.plot([0, 1])\n"
        f"fig.savefig({str(tmp_path / 'x.png')!r})\n"
        "import matplotlib.pyplot as plt\n"
        "print(matplotlib.get_backend(), len(plt.get_fignums()))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.split() == ["svg", "0"]
    assert (tmp_path / "x.png").read_bytes()[:4] == b"\x89PNG"


def test_workers_and_dask_are_one_option_on_every_command() -> None:
    from pyorchestrate.cli import make_parser

    parser = make_parser()
    seen = {"--workers": [], "--dask": []}
    for name, command in parser.commands.items():
        for action in command._actions:
            for opt in seen.keys() & set(action.option_strings):
                seen[opt].append(
                    (name, action.metavar, action.default, getattr(action.type, "__qualname__", ""))
                )
    assert {c for c, *_ in seen["--workers"]} >= {"batch", "optimize", "sweep", "reproduce", "gait"}
    assert {m for _, m, _, _ in seen["--workers"]} == {"N"} and {d for *_, d, _ in seen["--workers"]} == {
        None
    }
    assert {t for *_, t in seen["--workers"]} == {"int_at_least.<locals>.parse"}
    assert {c for c, *_ in seen["--dask"]} >= {"batch", "optimize", "sweep"}
    assert {m for _, m, _, _ in seen["--dask"]} == {"local|ADDRESS"}
