"""Task specs over the co-simulation master: the seam between the optimiser and the FMU systems.

`SimulationTask` loads the scenario's SSP system in each worker once (`setup()` extracts and instantiates
the FMUs through `pyorchestrate.running.Simulation`), runs it for every parameter vector (the master resets
the FMUs between runs) and turns the run's summary into an objective value with `score(summary)`.
A study objective is a subclass with a `score()`; `SummaryObjective` ("summary") is the generic one:

    [objective]
    name = "summary"
    weights = { eq4_integral_rad2s = 1.0, time_lost_s = 1.0, residual_rms_N = 1.0e-4 }
    options = { metrics = { max_hat_deg = 60.0 }, replace = { sach = "../fmus/LinearSpring.fmu" } }

F = sum of weight x summary value; dotted keys reach into nested values (`tracking_rms_deg.overall`);
a key "k>limit" weighs the excess max(0, value - limit) only (`"intact_grf_peak_bw>3.2" = 1.0`);
`time_lost_s` is the simulated time a fall cut off (0 for a full run). A run that fails (FMI error, the
body blew up) is an evaluation error and gets the scenario's penalty.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

from pyorchestrate.errors import UserError
from pyorchestrate.optimize.objectives import ScenarioTask, file_sha256, register_objective
from pyorchestrate.optimize.scenario import Scenario
from pyorchestrate.running.gates import time_lost_s
from pyorchestrate.running.schema import key_info, lookup

_DROP = ("parameters", "fmus", "fmi_warnings")  # large or redundant with x / the fingerprint


class SimulationFailed(RuntimeError):
    """The co-simulation stopped with an error (status 'failed'); the evaluation gets the penalty."""


_ABSENT = object()


class SimulationTask(ScenarioTask):
    """Runs the scenario's system (stop_time, step_size) with the parameter overrides of x.

    Options: `metrics` (the running layer's metric options, e.g. fall-rule thresholds) and
    `replace` ({unit = "path/to/other.fmu"}, swapped after an interface check). Subclasses implement
    `score(summary) -> float`; the info dict of each evaluation is the run's summary (minus bulky keys).
    """

    transient = ("sim",)
    OPTIONS = frozenset({"metrics", "replace"})
    #: the system as an .ssp archive's bytes (`shipped()`: for workers that do not share this file system)
    ssp_bytes: bytes | None = None
    _shipped_fingerprint: str | None = None
    run_dir_names: tuple[str, ...] = ()
    run_dirs: dict[tuple[float, ...], list[str]] | None = None  # set by write_run_dirs (sweeps)

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario)
        where = scenario.path or "<scenario>"
        if scenario.system is None:
            raise UserError(f"{where}: system: objective {scenario.objective!r} needs a system (.ssd file)")
        for k in scenario.options:
            if k not in self.OPTIONS:
                raise UserError(
                    f"{where}: objective.options.{k}: unknown option for objective "
                    f"{scenario.objective!r} (expected one of: {', '.join(sorted(self.OPTIONS))})"
                )
        metrics = scenario.options.get("metrics", {})
        replace = scenario.options.get("replace", {})
        if not isinstance(metrics, dict) or not isinstance(replace, dict):
            raise UserError(f"{where}: objective.options: 'metrics' and 'replace' must be tables")
        self.metrics = dict(metrics)
        self.replace = {unit: str(scenario.resolve(p)) for unit, p in replace.items()}
        self._check_names()

    def write_run_dirs(self, names: list[str], dirs: dict[tuple[float, ...], list[str]]) -> None:
        """Also write each run's folder (result.csv, summary.json; pyorchestrate.rundir): the run whose values of
        `names` are a key of `dirs` goes into each folder listed there (a sweep's OUT/<label>)."""
        self.run_dir_names, self.run_dirs = tuple(names), dirs

    def shipped(self) -> SimulationTask:
        """A copy of this task that carries its system (FMUs, replacements and parameter sets) as the bytes
        of one .ssp archive instead of paths: what a Dask worker on another machine is sent. Its fingerprint
        is this task's, computed here where the files are."""
        import copy

        from pyorchestrate.cosim.shipping import archive_bytes

        if self.run_dirs is not None:
            raise UserError(
                f"{self.scenario.path or '<scenario>'}: a sweep writes run folders from the workers, which "
                "needs them on this machine's file system: run it without --dask ADDRESS (or with --dask local)"
            )
        data = archive_bytes(self.load_system())
        out = copy.copy(self)
        out._shipped_fingerprint = self.fingerprint()
        out.ssp_bytes, out.replace, out.sim = data, {}, None
        return out

    def load_system(self) -> Any:
        """The SSP system with the `replace` swaps applied (parses files only; no FMU is instantiated); a
        shipped task's from the archive it carries, unpacked once per process."""
        from pyorchestrate.cosim.shipping import archive_file
        from pyorchestrate.cosim.system import System

        if self.ssp_bytes is not None:
            return System.load(archive_file(self.ssp_bytes))
        system = System.load(self.scenario.system)
        for unit, path in self.replace.items():
            system.replace(unit, path)
        return system

    def _check_names(self) -> None:
        """Every optimised, tied and fixed name must be a parameter of the system: fail now, not per run."""
        where = self.scenario.path or "<scenario>"
        system = self.load_system()
        x = [v.start if v.start is not None else v.lower for v in self.scenario.variables]
        for name, value in self.scenario.overrides(x).items():
            try:
                system.set(name, value)
            except UserError as exc:
                raise UserError(f"{where}: {name}: {exc}") from None

    def setup(self) -> None:
        from pyorchestrate.running import Simulation

        record = None if self.run_dirs else []  # a run folder records every output
        self.sim = Simulation(
            self.load_system(), self.scenario.parameters, record=record, metrics=self.metrics
        )
        self.sim.slaves()  # extract and instantiate the FMUs now, once per worker

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None

    def run(self, overrides: dict[str, float]) -> tuple[float, dict[str, Any]]:
        if self.sim is None:
            self.setup()
        stop = self.scenario.stop_time
        result = self.sim.run(stop, self.scenario.step_size, overrides=overrides)
        summary = result.summary
        if self.run_dirs is not None:
            from pyorchestrate.rundir import write_run_dir

            key = tuple(float(overrides[n]) for n in self.run_dir_names)
            for d in self.run_dirs.get(key, []):
                write_run_dir(result, Path(d), extra={"sweep_point": Path(d).name})
        if summary.get("status") == "failed":
            raise SimulationFailed(summary.get("error") or "simulation failed")
        info = {k: v for k, v in summary.items() if k not in _DROP}
        info["time_lost_s"] = time_lost_s(summary, stop)
        return float(self.score(info)), info

    def score(self, summary: dict[str, Any]) -> float:
        """The objective value of one run's summary (lower is better)."""
        raise NotImplementedError(f"{type(self).__name__}.score")

    def fingerprint(self) -> str:
        """Scenario hash + the system file + every unit's effective parameters + every FMU's sha256."""
        if self._shipped_fingerprint is not None:
            return self._shipped_fingerprint
        system = self.load_system()
        h = hashlib.sha256(super().fingerprint().encode())
        h.update(file_sha256(system.path).encode())
        for name, comp in sorted(system.components.items()):
            h.update(name.encode())
            h.update(json.dumps(comp.parameters, sort_keys=True).encode())
            h.update(file_sha256(comp.path).encode())
        return h.hexdigest()


def split_term(term: str) -> tuple[str, float | None]:
    """A weight's key: "key" (weight × value) or "key>limit" (weight × the excess over limit, 0 below it)."""
    key, sep, limit = term.partition(">")
    if not sep:
        return term, None
    try:
        return key.strip(), float(limit)
    except ValueError:
        raise UserError(
            f"objective.weights: {term!r}: expected 'summary_key>number' (a penalty on the excess over a limit)"
        ) from None


class SummaryObjective(SimulationTask):
    """F = sum(weight[k] * summary[k]) over the scenario's `[objective] weights` (dotted summary keys);
    a key written "k>limit" weighs only the excess of summary[k] over limit (a soft upper limit)."""

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario)
        for term in scenario.weights:
            split_term(term)
        if not scenario.weights:
            raise UserError(
                f"{scenario.path or '<scenario>'}: objective.weights: objective 'summary' needs "
                f"weights on summary values, e.g. {{ eq4_integral_rad2s = 1.0, time_lost_s = 1.0 }}"
            )

    def score(self, summary: dict[str, Any]) -> float:
        total = 0.0
        for term, weight in self.scenario.weights.items():
            key, limit = split_term(term)
            value = lookup(summary, key, _ABSENT)
            short = summary.get("fell") or (summary.get("strides") or 0) < 2
            known = value is not _ABSENT or key_info(key.split(".")[0]) is not None  # a summary key at all
            if (value is None or value is _ABSENT) and known and short:
                continue  # no whole stride to measure it on (a fall's time_lost_s carries the penalty)
            if value is _ABSENT:
                raise KeyError(f"the run summary has no {key!r} (available: {', '.join(sorted(summary))})")
            if isinstance(value, bool):
                value = float(value)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"summary value {key!r} is {value!r}, not a finite number")
            total += weight * (value if limit is None else max(0.0, value - limit))
        return total


register_objective(
    "summary", SummaryObjective, "co-simulation of the system; F = weighted sum of summary values"
)
