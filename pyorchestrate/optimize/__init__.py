"""GA / pattern-search optimisation of FMU parameters: scenarios, task specs, runners, cache, checkpoints.

Light at import (worker processes import it to unpickle their task); the driver loads pymoo lazily:
    from pyorchestrate.optimize import load_scenario, optimize, register_objective, ScenarioTask
"""

from __future__ import annotations

from typing import Any

from pyorchestrate.optimize.objectives import (
    ScenarioTask,
    TaskSpec,
    available_objectives,
    make_task,
    register_objective,
)
from pyorchestrate.optimize.scenario import Scenario, Variable, load_scenario, parse_scenario

_LAZY = {
    "optimize": "pyorchestrate.optimize.run",
    "sweep": "pyorchestrate.optimize.sweep",
    "evaluate_parameter_sets": "pyorchestrate.optimize.sweep",
    "OptimizeResult": "pyorchestrate.optimize.run",
    "OptimizationProblem": "pyorchestrate.optimize.problem",
    "scenario_problem": "pyorchestrate.optimize.problem",
    "SerialRunner": "pyorchestrate.optimize.runners",
    "PoolRunner": "pyorchestrate.optimize.runners",
    "DaskRunner": "pyorchestrate.optimize.dask_runner",
    "EvalResult": "pyorchestrate.optimize.runners",
    "make_runner": "pyorchestrate.optimize.runner_choice",
    "EvaluationCache": "pyorchestrate.optimize.cache",
}

__all__ = [
    "Scenario",
    "ScenarioTask",
    "TaskSpec",
    "Variable",
    "available_objectives",
    "load_scenario",
    "make_task",
    "parse_scenario",
    "register_objective",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'pyorchestrate.optimize' has no attribute {name!r}")
