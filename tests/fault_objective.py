"""Test objectives for the fault-injection tests (tests/test_faults_*.py), imported by worker processes
through a scenario's `[objective] module = "fault_objective"`.

- `killed_once`: `quadratic`, but the first evaluation with x[0] > `above` SIGKILLs its own worker (as the
  OOM killer would) unless the `marker` file exists; the marker is created first, so it happens once.
- `temp_holder`: `quadratic` whose setup() extracts ~1 MB into an owned temporary folder (like an FMU);
  with `fault = "kill"` an evaluation with x[0] > `above` SIGKILLs its worker, with `"hang"` it hangs, with
  `"slow"` every evaluation takes 0.4 s.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

from pyorchestrate.optimize.builtin import QuadraticTask
from pyorchestrate.optimize.objectives import register_objective
from pyorchestrate.optimize.scenario import Scenario
from pyorchestrate.outdir import owned_tempdir, remove_tempdir


class KilledOnceTask(QuadraticTask):
    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario, frozenset({"optimum", "marker", "above"}))
        self.marker = Path(scenario.options["marker"])
        self.above = float(scenario.options.get("above", 0.5))

    def run(self, overrides: dict[str, float]) -> tuple[float, dict[str, Any]]:
        if next(iter(overrides.values())) > self.above:
            try:
                os.close(os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                pass
            else:
                os.kill(os.getpid(), signal.SIGKILL)
        return super().run(overrides)


class TempHolderTask(QuadraticTask):
    transient = ("tmp",)

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario, frozenset({"optimum", "fault", "above"}))
        self.fault = scenario.options.get("fault", "kill")
        self.above = float(scenario.options.get("above", 0.5))
        self.tmp: Path | None = None

    def setup(self) -> None:
        self.tmp = owned_tempdir("holder")
        (self.tmp / "payload.bin").write_bytes(os.urandom(1 << 20))

    def close(self) -> None:
        if self.tmp is not None:
            remove_tempdir(self.tmp)
            self.tmp = None

    def run(self, overrides: dict[str, float]) -> tuple[float, dict[str, Any]]:
        if self.fault == "slow":  # every evaluation takes 0.4 s (a worker can be killed while it works)
            time.sleep(0.4)
        elif next(iter(overrides.values())) > self.above:
            if self.fault == "kill":
                os.kill(os.getpid(), signal.SIGKILL)
            while True:
                time.sleep(1.0)
        return super().run(overrides)


register_objective(
    "killed_once", KilledOnceTask, "quadratic whose worker is killed once (tests)", replace=True
)
register_objective("temp_holder", TempHolderTask, "quadratic holding a temp folder (tests)", replace=True)
