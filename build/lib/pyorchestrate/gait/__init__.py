"""Tuned running gaits for the monolithic models: parameters (`gait_parameters`) and a quick evaluator.

from pyorchestrate.gait import gait_parameters, evaluate
p = gait_parameters(3.0)                       # every `unit.parameter` to set (body, controller, residual)
evaluate(p, 15.0)                              # strides, fell, tracking RMS, residual and GRF sizes
evaluate(gait_parameters(amputation="right"), 10.0, amputation="right")
"""

from pyorchestrate.gait.evaluate import evaluate, simulate
from pyorchestrate.gait.params import gait_parameters, start_parameters

__all__ = ["evaluate", "gait_parameters", "simulate", "start_parameters"]
