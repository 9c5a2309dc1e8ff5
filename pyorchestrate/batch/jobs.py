"""The worker side of a batch: a picklable job (system, swapped units, parameter set, stop, step) and the
task that runs jobs in a worker, keeping the last system's FMUs loaded for the next job."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from pyorchestrate import outdir

#: the record interval of a run folder's result.csv (as `pyorchestrate run` writes it) [s]
RECORD_INTERVAL = 2e-3
#: a job's `system` when the task carries the system itself (`RunTask(archive=...)`: a remote cluster)
SHIPPED = "<shipped with the task>"


@dataclass(frozen=True)
class RunJob:
    """One run: `system` (a resolved .ssd/.ssp path), `replace` ((unit, FMU path) pairs), the parameter set,
    stop and step; `record` asks for the recorded signals (result.csv's text) back with the summary."""

    system: str
    parameters: dict[str, float]
    stop: float
    step: float = 1e-3
    replace: tuple[tuple[str, str], ...] = ()
    record: bool = False
    metrics: dict[str, Any] = field(default_factory=dict)

    def key(self) -> tuple:
        """What a loaded Simulation depends on: jobs with the same key reuse its FMU instances."""
        return (self.system, self.replace, self.record, tuple(sorted(self.metrics.items())))


class RunTask:
    """Runner task spec for RunJobs (`takes_jobs`): job -> (0.0, {"summary": ..., "csv": text}).

    A run that ends with summary status "failed" (an FMI error, the body blew up) is returned like any
    other run; a parameter value the system refuses (NaN, beyond an FMU's min/max) raises, and the
    runner reports that evaluation as an error. A batch has no objective: the value is always 0.
    `archive`: the system as .ssp bytes (`cosim.shipping`), for jobs whose system is `SHIPPED`."""

    takes_jobs = True

    def __init__(self, archive: bytes | None = None) -> None:
        self.archive = archive
        self._sim: Any = None
        self._key: tuple | None = None
        self._scratch: Any = None

    def __getstate__(self) -> dict[str, Any]:
        return {"archive": self.archive}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state.get("archive"))

    def setup(self) -> None:
        """Nothing to load before the first job names its system."""

    def fingerprint(self) -> str:
        return "pyorchestrate.batch.RunTask"

    def _simulation(self, job: RunJob) -> Any:
        if self._key != job.key():
            self.close()
            from pyorchestrate.cosim.system import System
            from pyorchestrate.running import Simulation

            if job.system == SHIPPED:
                from pyorchestrate.cosim.shipping import archive_file

                if self.archive is None:
                    raise RuntimeError("a job of a shipped system reached a task without its archive")
                system = System.load(archive_file(self.archive))
            else:
                system = System.load(job.system)
            for unit, path in job.replace:
                system.replace(unit, path)
            record = None if job.record else []
            self._sim = Simulation(
                system, record=record, record_interval=RECORD_INTERVAL, metrics=job.metrics
            )
            self._key = job.key()
        return self._sim

    def __call__(self, job: RunJob) -> tuple[float, dict[str, Any]]:
        result = self._simulation(job).run(job.stop, job.step, overrides=job.parameters)
        info: dict[str, Any] = {"summary": result.summary}
        if job.record:
            if self._scratch is None:
                self._scratch = outdir.owned_tempdir("batch")
            path = self._scratch / "result.csv"
            result.to_csv(path)
            with open(path, newline="", encoding="utf-8") as fh:  # its CRLF rows as written (RFC 4180)
                info["csv"] = fh.read()
            os.unlink(path)
        return 0.0, info

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
        self._sim, self._key = None, None
