"""Modelica -> FMI 2.0 FMU builder: pymoca front end, causalisation, C emitter, generic FMI wrapper, gcc."""

from pyorchestrate.build.fmu import build_fmu
from pyorchestrate.build.manifest import build_all

__all__ = ["build_fmu", "build_all"]
