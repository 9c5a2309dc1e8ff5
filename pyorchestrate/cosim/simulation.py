"""`Simulation`: a system loaded once and run many times, with the observers a caller injects.

The core knows nothing of what is simulated: a domain layer (e.g. `pyorchestrate.running`) passes
`observers` (a function system → observers, made anew for every run) and adds its own summary keys.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pyorchestrate.cosim.algorithms import Algorithm, GaussSeidel, checked
from pyorchestrate.cosim.execution import Execution
from pyorchestrate.cosim.fmi import Slave
from pyorchestrate.cosim.manipulators import Manipulator
from pyorchestrate.cosim.observer import Observer, Recorder, write_csv
from pyorchestrate.errors import UserError

ObserverFactory = Callable[[object], Sequence[Observer]]


@dataclass
class RunResult:
    """One run: `summary` (JSON-ready dict) and the recorded arrays (`time`, `columns`, `data`)."""

    summary: dict
    time: np.ndarray
    columns: list[str]
    data: np.ndarray
    #: column name -> the FMU's declared unit ("rad", "N", "" when it declares none); filled by `Simulation.run`
    units: dict[str, str] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(name) from None

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write time + recorded columns (full precision) to CSV."""
        write_csv(path, self.time, self.columns, self.data)

    def to_dataframe(self):  # noqa: ANN201 - pandas is optional, not imported at module level
        """The recorded columns as a pandas DataFrame indexed by time (s, index name "time"); the FMUs'
        declared units per column are in `df.attrs["units"]` (angles are rad, as in every FMU).

        pandas is not a dependency of pyorchestrate: without it this raises UserError ("pip install pandas")."""
        try:
            import pandas as pd
        except ImportError:
            raise MissingOptionalDependency(
                "RunResult.to_dataframe needs pandas, which pyorchestrate does not install: pip install pandas"
            ) from None
        index = pd.Index(np.asarray(self.time, dtype=float), name="time")
        df = pd.DataFrame(np.asarray(self.data, dtype=float), index=index, columns=list(self.columns))
        df.attrs["units"] = {"time": "s", **{c: self.units.get(c, "") for c in self.columns}}
        return df


class MissingOptionalDependency(UserError, ImportError):
    """An optional package (e.g. pandas) is needed for this call; the message says what to install."""


def column_units(system, names: Sequence[str]) -> dict[str, str]:
    """ "unit.variable" -> the unit its FMU declares (modelDescription), "" when it declares none."""
    units: dict[str, str] = {}
    for name in names:
        unit, _, var = name.partition(".")
        try:
            v = system.interface(unit).variables.get(var)
        except (KeyError, UserError, AttributeError):
            v = None
        units[name] = (v.unit or "") if v is not None else ""
    return units


def every_output(system) -> list[str]:
    """Every Real output of every unit (what result.csv holds by default)."""
    names = []
    for unit in system.components:
        for v in system.interface(unit).of_causality("output"):
            if v.type == "Real":
                names.append(f"{unit}.{v.name}")
    return names


class Simulation:
    """A system loaded once and run many times: FMUs are extracted and instantiated on the first run and
    reset between runs. Picklable before and after use (FMU handles are dropped and rebuilt in the
    receiving process), so a GA can ship it to worker processes.

        sim = Simulation("systems/x.ssd", {"unit.k": 300.0})  # algorithm=Jacobi() to change the default
        res = sim.run(stop=5.0, step=1e-3)               # RunResult
        res2 = sim.run(5.0, 1e-3, overrides={"unit.k": 350.0})
    """

    def __init__(
        self,
        system,
        overrides: Mapping[str, float] | None = None,
        *,
        replace: Mapping[str, str | os.PathLike] | None = None,
        algorithm: Algorithm | None = None,
        record: Sequence[str] | None = None,
        record_interval: float | None = None,
        input_derivatives: bool = True,
        extrapolate_inputs: bool = True,
        observers: ObserverFactory | None = None,
    ):
        from pyorchestrate.cosim.system import System

        self.system = system if isinstance(system, System) else System.load(system)
        for unit, path in (replace or {}).items():
            self.system.replace(unit, path)
            dropped = self.system.dropped_parameters.get(unit)
            if dropped:  # what `pyorchestrate run --replace` prints as a note
                warnings.warn(
                    f"{unit}: the system's values for {', '.join(dropped)} belong to the replaced FMU and are "
                    f"not used by {Path(path).name}",
                    stacklevel=2,
                )
        for name, value in (overrides or {}).items():
            self.system.set(name, value)
        self.algorithm = GaussSeidel() if algorithm is None else checked(algorithm)
        self.record = list(record) if record is not None else None
        self.record_interval = record_interval
        self.input_derivatives = input_derivatives
        self.extrapolate_inputs = extrapolate_inputs
        self.observer_factory = observers
        self._slaves: dict[str, Slave] | None = None

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_slaves"] = None
        return state

    def slaves(self) -> dict[str, Slave]:
        """The instantiated slaves (created on first use)."""
        if self._slaves is None:
            self._slaves = self.system.instantiate()
            if self.input_derivatives and self.algorithm.supports_input_derivatives:
                self.system.warn_outputs_without_derivatives(self.extrapolate_inputs)
        return self._slaves

    def observers(self) -> list[Observer]:
        """The injected observers for one run (new objects each time)."""
        return list(self.observer_factory(self.system)) if self.observer_factory else []

    def summarize(self, summary: dict, observers: Sequence[Observer]) -> None:
        """Hook for a domain layer: add keys to `summary` after the observers' own (default: nothing)."""

    def run(
        self,
        stop: float = 5.0,
        step: float = 1e-3,
        overrides: Mapping[str, float] | None = None,
        *,
        manipulators: Sequence[Manipulator] = (),
        extra_observers: Sequence[Observer] = (),
        on_error: str = "stop",
    ) -> RunResult:
        """Run once with the system's parameters plus `overrides` ("unit.var" -> value, this run only).

        An FMI error ends the run with summary["status"] == "failed" and the message in summary["error"]
        (on_error="raise" raises FMIError instead); an observer's stop ends it with status "stopped" (or
        the domain layer's word for it, e.g. "fell").
        """
        params = self.system.parameters_by_unit(overrides)
        slaves = self.slaves()
        ex = Execution(
            slaves,
            self.system.connection_tuples(),
            algorithm=self.algorithm,
            manipulators=manipulators,
            input_derivatives=self.input_derivatives,
            extrapolate_inputs=self.extrapolate_inputs,
        )
        record = self.record if self.record is not None else every_output(self.system)
        interval = self.record_interval if self.record_interval is not None else step
        recorder = Recorder(record, interval=interval)
        observers = [*self.observers(), *extra_observers]
        if recorder.requested:
            observers.insert(0, recorder)
        report = ex.run(stop, step, parameters=params, observers=observers, on_error=on_error)
        summary: dict = {
            "system": str(self.system.path) if self.system.path else self.system.name,
            "algorithm": self.algorithm.name,
            "input_derivatives": ex.input_derivatives,
            "extrapolate_inputs": ex.input_derivatives and ex.extrapolate_inputs,
            "step": step,
            "stop_time": stop,
            "end_time": report.end_time,
            "steps": report.steps,
            "stopped_by": report.stopped_by,
            "stop_reason": report.stop_reason,
        }
        for obs in observers:
            summary.update(obs.summary())
        summary["status"] = "failed" if report.error else ("stopped" if report.stop_reason else "completed")
        summary["error"] = str(report.error) if report.error else None
        summary["wall_time_s"] = report.wall_time_s
        summary["realtime_factor"] = report.end_time / report.wall_time_s if report.wall_time_s > 0 else None
        summary["fmus"] = {
            name: {"source": str(c.path), "sha256": slaves[name].sha256}
            for name, c in self.system.components.items()
        }
        summary["parameters"] = {f"{u}.{k}": v for u, p in params.items() for k, v in p.items()}
        dropped = {u: v for u, v in getattr(self.system, "dropped_parameters", {}).items() if v}
        if dropped:
            summary["dropped_parameters"] = dropped  # parameter-set values of replaced units, not applied
        summary["fmi_warnings"] = {n: list(s.warnings[-5:]) for n, s in slaves.items() if s.warnings}
        self.summarize(summary, observers)
        units = column_units(self.system, recorder.columns)
        return RunResult(summary, recorder.time, recorder.columns, recorder.data, units)

    def close(self) -> None:
        """Free every FMU instance (the object stays usable: the next run instantiates again)."""
        for s in (self._slaves or {}).values():
            s.close()
        self._slaves = None

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
