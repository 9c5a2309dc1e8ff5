"""Tracking optimal control of one periodic running stride on the Body's own Modelica equations (docs/ocp.md).

from pyorchestrate.data.anthropometry import subject_parameters
from pyorchestrate.data.reference import interpolate_cycle
from pyorchestrate import ocp

body = dict(subject_parameters(70, 1.75, "male").parameters, **ocp.DEFAULT_CONTACT)
sol = ocp.solve_stride(body, interpolate_cycle(3.0), n=100)   # raises OcpSolveError if IPOPT fails
print(ocp.validate(sol).summary())
params = ocp.controller_export(sol).parameters                # controller.*, body.q[i], body.qd[i]
"""

from pyorchestrate.ocp.check import Validation, validate
from pyorchestrate.ocp.export import ControllerExport, controller_export, series_from_parameters
from pyorchestrate.ocp.model import (
    DEFAULT_CONTACT,
    BodyModel,
    body_mass,
    check_implicit,
    load_body,
    passive_ankle_law,
)
from pyorchestrate.ocp.policy import OcpSolveError, SolverPolicy, solve_stride
from pyorchestrate.ocp.problem import OcpSettings, StrideProblem, default_settings
from pyorchestrate.ocp.solution import StrideSolution
from pyorchestrate.ocp.targets import Targets, tracking_targets

__all__ = [
    "DEFAULT_CONTACT",
    "BodyModel",
    "ControllerExport",
    "OcpSettings",
    "OcpSolveError",
    "SolverPolicy",
    "StrideProblem",
    "StrideSolution",
    "Targets",
    "Validation",
    "body_mass",
    "check_implicit",
    "controller_export",
    "default_settings",
    "load_body",
    "passive_ankle_law",
    "series_from_parameters",
    "solve_stride",
    "tracking_targets",
    "validate",
]
