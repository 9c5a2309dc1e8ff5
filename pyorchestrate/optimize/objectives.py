"""Objective registry and the task-spec protocol: the seam between the optimiser and a simulation.

A *task spec* is a small picklable object sent once to every worker process:

    setup()          load/instantiate FMUs (once per worker; never in the parent before pickling)
    __call__(x)      -> (objective value, info dict)   one evaluation of the parameter vector x
    fingerprint()    -> str   hash of everything the result depends on (FMU files, scenario) for the cache
    close()          optional: release FMUs when the worker is recycled

`ScenarioTask` implements the plumbing (x -> `unit.parameter` overrides, fingerprint from input files,
transient attributes dropped when pickled); a simulation objective subclasses it and writes `setup()` and
`run(overrides)`. Objectives are looked up by the scenario's `[objective] name` through
`register_objective(name, factory)`, where `factory(scenario) -> task spec`.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from pyorchestrate.errors import UserError
from pyorchestrate.optimize.scenario import Scenario
from pyorchestrate.plain import sha256_file


@runtime_checkable
class TaskSpec(Protocol):
    """What a runner needs: picklable, `setup()` once per worker, then `task(x) -> (f, info)`."""

    def setup(self) -> None: ...

    def __call__(self, x: np.ndarray) -> tuple[float, dict[str, Any]]: ...

    def fingerprint(self) -> str: ...


class ScenarioTask:
    """Base class of scenario-driven task specs: maps x to named parameter overrides.

    Subclasses implement `run(overrides) -> (f, info)` and, for FMUs, `setup()`; attributes named in
    `transient` (FMU handles, simulations) are never pickled, so a task can be sent to workers and
    stored in checkpoints even after `setup()` ran.
    """

    transient: tuple[str, ...] = ()

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        for name in self.transient:
            setattr(self, name, None)

    def setup(self) -> None:
        """Load what evaluations reuse (FMUs); runs once in each worker process."""

    def close(self) -> None:
        """Release what `setup()` loaded; called when a worker is recycled or shut down."""

    def run(self, overrides: dict[str, float]) -> tuple[float, dict[str, Any]]:
        """One evaluation with these `unit.parameter` values: (objective value, summary dict)."""
        raise NotImplementedError(f"{type(self).__name__}.run")

    def __call__(self, x: np.ndarray) -> tuple[float, dict[str, Any]]:
        return self.run(self.scenario.overrides(x))

    def input_files(self) -> Iterable[Path]:
        """Files the result depends on (system file, FMUs, subject); their contents enter the cache key."""
        return ()

    def fingerprint(self) -> str:
        """sha256 over the scenario's evaluation hash, the task class, and each input file's sha256."""
        h = hashlib.sha256()
        h.update(self.scenario.evaluation_hash().encode())
        h.update(f"{type(self).__module__}.{type(self).__qualname__}".encode())
        for path in sorted(Path(p) for p in self.input_files()):
            h.update(str(path.name).encode())
            h.update(file_sha256(path).encode())
        return h.hexdigest()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for name in self.transient:
            state[name] = None
        return state


def file_sha256(path: Path) -> str:
    """sha256 of a file's bytes; a missing file is a user error naming it."""
    try:
        return sha256_file(path)
    except FileNotFoundError:
        raise UserError(f"{path}: file not found (needed by the objective)") from None


# ==================================================================================================
# registry
# ==================================================================================================

TaskFactory = Callable[[Scenario], TaskSpec]


@dataclass(frozen=True)
class ObjectiveEntry:
    """A registered objective: its name, factory and a one-line description for `--help`/errors."""

    name: str
    factory: TaskFactory
    description: str = ""


_REGISTRY: dict[str, ObjectiveEntry] = {}

# Modules imported on first lookup; each calls register_objective() at import. Study objectives (Eq. 4
# tracking, Eq. 7 ankle as SimulationTask subclasses) add their module here.
OBJECTIVE_MODULES: list[str] = ["pyorchestrate.optimize.builtin", "pyorchestrate.optimize.simulation"]
_loaded_modules: set[str] = set()


def register_objective(name: str, factory: TaskFactory, description: str = "", replace: bool = False) -> None:
    """Make `[objective] name = "<name>"` build its task spec with `factory(scenario)`."""
    if name in _REGISTRY and not replace and _REGISTRY[name].factory is not factory:
        raise ValueError(f"objective {name!r} is already registered ({_REGISTRY[name].factory!r})")
    _REGISTRY[name] = ObjectiveEntry(name, factory, description)


def _load_modules(extra: str | None = None) -> None:
    for mod in [*OBJECTIVE_MODULES, *([extra] if extra else [])]:
        if mod in _loaded_modules:
            continue
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod or mod in OBJECTIVE_MODULES:
                raise
            raise UserError(f"objective.module: cannot import {mod!r}") from None
        _loaded_modules.add(mod)


def objective_module(module: str, scenario_path: str | Path | None) -> str:
    """The importable name of a scenario's `[objective] module`, which is either a module of this package
    (`pyorchestrate.…`) or a `.py` file the scenario names (relative to its folder, or absolute): never just
    any installed module. The file's folder goes first on sys.path, so spawned workers import it too."""
    where = scenario_path or "<scenario>"
    if module.startswith("pyorchestrate."):
        return module
    if not module.endswith(".py"):
        raise UserError(
            f"{where}: objective.module: {module!r}: expected a .py file (beside the scenario or an absolute "
            "path) or a module of pyorchestrate (pyorchestrate.…)"
        )
    base = Path(scenario_path).resolve().parent if scenario_path else Path.cwd()
    file = (base / module).resolve()
    if not file.is_file():
        raise UserError(f"{where}: objective.module: {module!r}: no such file ({file})")
    name = file.stem
    if not name.isidentifier():
        raise UserError(
            f"{where}: objective.module: {file.name}: expected a Python module name (letters, digits, _)"
        )
    if str(file.parent) not in sys.path:
        sys.path.insert(0, str(file.parent))
    spec = importlib.util.find_spec(name)
    if spec is None or spec.origin is None or Path(spec.origin).resolve() != file:
        found = spec.origin if spec is not None else None
        raise UserError(f"{where}: objective.module: {file}: the name {name!r} is another module ({found})")
    return name


def available_objectives() -> dict[str, ObjectiveEntry]:
    """All registered objectives by name (imports the plugin modules first)."""
    _load_modules()
    return dict(sorted(_REGISTRY.items()))


def make_task(scenario: Scenario) -> TaskSpec:
    """The task spec for a scenario, from its `[objective] name` (and optional `module` to import)."""
    extra = scenario.objective_module
    _load_modules(objective_module(extra, scenario.path) if extra else None)
    entry = _REGISTRY.get(scenario.objective)
    if entry is None:
        where = scenario.path or "<scenario>"
        names = ", ".join(sorted(_REGISTRY)) or "none"
        raise UserError(
            f"{where}: objective.name: {scenario.objective!r} is not a registered objective "
            f"(available: {names})"
        )
    return entry.factory(scenario)
