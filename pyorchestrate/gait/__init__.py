"""Running gaits: synthesis of a dynamically consistent runner for a subject, a speed and gait data
(`synthesize`, the command `pyorchestrate gait`), the runner's SSP systems (`system`), and the quick
evaluator of the monolithic FMUs (`evaluate`).

from pyorchestrate.gait import GaitSpec, synthesize, shipped_parameters, evaluate
res = synthesize(GaitSpec(speed=3.5, mass=80, height=1.80, sex="male"), "results/gait80")
res.passed, res.system                          # every gate, results/gait80/normal.ssd
evaluate(shipped_parameters(), 5.0)             # the shipped runner on its monolithic FMU
"""

from pyorchestrate.gait.evaluate import evaluate, simulate
from pyorchestrate.gait.synthesis import GaitResult, GaitSpec, synthesize
from pyorchestrate.gait.system import DEFAULT_PROSTHESIS, shipped_parameters

__all__ = [
    "DEFAULT_PROSTHESIS",
    "GaitResult",
    "GaitSpec",
    "evaluate",
    "shipped_parameters",
    "simulate",
    "synthesize",
]
