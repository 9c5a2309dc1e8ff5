"""Test objective over an FMU that segfaults for some parameter values (tests/test_optimize_crash_fmu.py).

Imported by the GA's worker processes through the scenario's `[objective] module = "crash_objective"`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pyorchestrate.cosim.fmi import FmuSlave
from pyorchestrate.optimize.objectives import ScenarioTask, register_objective


class CrashyFmuTask(ScenarioTask):
    """F = the FMU's output y = (a - 0.3)^2 + (b - 0.6)^2 after one doStep; the FMU crashes when a > 0.8."""

    transient = ("slave",)

    def setup(self) -> None:
        self.slave = FmuSlave(Path(self.scenario.options["fmu"]), "probe")

    def run(self, overrides: dict[str, float]) -> tuple[float, dict[str, Any]]:
        params = {k.split(".", 1)[1]: v for k, v in overrides.items()}
        self.slave.setup(0.0, params)
        self.slave.do_step(0.0, 1e-3)
        y = float(self.slave.get(["y"])[0])
        self.slave.terminate()
        return y, {"y": y}


register_objective("crashy_fmu", CrashyFmuTask, "FMU that segfaults when a > 0.8 (tests only)", replace=True)
