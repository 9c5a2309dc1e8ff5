"""FMI 2.0 Co-Simulation slaves: a thin layer over FMPy's FMU2Slave (a pure-Python mock for tests: cosim.mock).

A *slave* is one instantiated unit of a system (libcosim's term). Call order, the same for `FmuSlave` and
`MockSlave` (the FMI 2.0 CS state machine as the master drives it):

    slave = FmuSlave(fmu_path, "body")      # extract once, read modelDescription, load library, instantiate
    slave.setup(t0, {"mHAT": 50.0})         # [fmi2Reset if it ran before] setupExperiment, parameters,
                                            # enter + exit initialisation mode
    get = slave.reader(["q[1]"], out)       # bound, preallocated accessors (fast path, no allocation):
    put = slave.writer(["tau0[1]"], src)    #   get() fills `out`, put() sends `src`
    put(); slave.do_step(t, h); get() ...   # repeated, master's order
    slave.terminate()                       # end of one run; the next setup() resets and reuses the instance
    slave.close()                           # freeInstance, unload the library, delete the extracted folder

Every FMI status other than OK/Warning raises `FMIError`, which names the unit, the FMI function, the
communication time and the FMU's last log message. Warnings are kept in `slave.warnings`.
"""

from __future__ import annotations

import ctypes
import itertools
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pyorchestrate.errors import UserError
from pyorchestrate.limits import check_archive_file
from pyorchestrate.outdir import owned_tempdir, remove_tempdir
from pyorchestrate.plain import sha256_file

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


class FMIError(RuntimeError):
    """An FMI call returned Discard/Error/Fatal (or a slave failed): names the unit, function and time."""

    def __init__(self, unit: str, function: str, time: float, message: str, status: int | None = None):
        self.unit = unit
        self.function = function
        self.time = time
        self.message = message
        self.status = status
        label = f" returned {_STATUS[status] if status is not None and 0 <= status < 6 else status}"
        super().__init__(
            f"unit '{unit}': {function}{label if status is not None else ' failed'} at t={time:.6g} s"
            + (f": {message}" if message else "")
        )

    def __reduce__(self):  # picklable across worker processes
        return (FMIError, (self.unit, self.function, self.time, self.message, self.status))


# --------------------------------------------------------------------------------------------- interface
@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable as the orchestrator needs it (a Real unless `type` says otherwise)."""

    name: str
    value_reference: int
    causality: str
    variability: str
    type: str = "Real"
    initial: str | None = None
    unit: str | None = None
    description: str | None = None
    start: float | None = None
    min: float | None = None
    max: float | None = None


@dataclass
class Interface:
    """What a unit offers: variables by name and which inputs each output depends on directly.

    `output_dependencies[name]` is a tuple of input names, or None when the FMU does not say (FMI 2.0:
    then the output may depend on every input).
    """

    model_name: str
    guid: str
    model_identifier: str
    variables: dict[str, Variable]
    output_dependencies: dict[str, tuple[str, ...] | None] = field(default_factory=dict)
    default_step: float | None = None
    source: str = ""
    can_interpolate_inputs: bool = False
    max_output_derivative_order: int = 0

    def of_causality(self, causality: str) -> list[Variable]:
        """Variables with the given causality ('input', 'output', 'parameter', ...), in model order."""
        return [v for v in self.variables.values() if v.causality == causality]

    def depends_on_inputs(self, output: str) -> tuple[str, ...]:
        """Inputs an output depends on directly (all inputs when the FMU does not list dependencies)."""
        deps = self.output_dependencies.get(output)
        if deps is None:
            return tuple(v.name for v in self.of_causality("input"))
        return deps


def _bound(value: object) -> float | None:
    """A modelDescription min/max as a float (None when absent or not a finite number)."""
    if value is None:
        return None
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def read_interface(fmu_path: str | os.PathLike) -> Interface:
    """Read an FMU's modelDescription.xml (no extraction, no instantiation): names, causality, units, deps."""
    import fmpy

    path = Path(fmu_path)
    if not path.is_file():
        raise UserError(f"{path}: FMU file not found")
    check_archive_file(path)
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as exc:  # zip or XML problems: the file is not an FMU
        raise UserError(
            f"{path}: not a readable FMU ({str(exc).splitlines()[0] if str(exc) else exc})"
        ) from None
    if md.fmiVersion != "2.0":
        raise UserError(f"{path}: expected an FMI 2.0 Co-Simulation FMU, got FMI {md.fmiVersion}")
    if md.coSimulation is None:
        kind = "a Model Exchange-only FMU" if md.modelExchange is not None else "no Co-Simulation interface"
        raise UserError(f"{path}: expected an FMI 2.0 Co-Simulation FMU, got FMI 2.0 with {kind}")
    variables: dict[str, Variable] = {}
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or None
        start = None
        if v.start is not None and v.type in ("Real", "Integer", "Enumeration"):
            try:
                start = float(v.start)
            except ValueError:
                start = None
        elif v.start is not None and v.type == "Boolean":
            start = 1.0 if str(v.start).lower() in ("true", "1") else 0.0
        variables[v.name] = Variable(
            name=v.name,
            value_reference=v.valueReference,
            causality=v.causality or "local",
            variability=v.variability or ("continuous" if v.type == "Real" else "discrete"),
            type=v.type,
            initial=v.initial,
            unit=unit,
            description=v.description,
            start=start,
            min=_bound(getattr(v, "min", None)),
            max=_bound(getattr(v, "max", None)),
        )
    deps: dict[str, tuple[str, ...] | None] = {}
    for u in md.outputs:
        if u.dependencies is None:
            deps[u.variable.name] = None
        else:
            deps[u.variable.name] = tuple(d.name for d in u.dependencies if d.causality == "input")
    step = md.defaultExperiment.stepSize if md.defaultExperiment is not None else None
    return Interface(
        model_name=md.modelName,
        guid=md.guid,
        model_identifier=md.coSimulation.modelIdentifier,
        variables=variables,
        output_dependencies=deps,
        default_step=float(step) if step else None,
        source=str(path),
        can_interpolate_inputs=bool(md.coSimulation.canInterpolateInputs),
        max_output_derivative_order=int(md.coSimulation.maxOutputDerivativeOrder or 0),
    )


# ------------------------------------------------------------------------------------------------ slaves
Accessor = Callable[[], None]


class Slave:
    """Common interface of FMU-backed and mock slaves (see the module docstring for the call order)."""

    name: str
    interface: Interface
    time: float = 0.0
    warnings: list[str]

    def setup(self, start_time: float, parameters: Mapping[str, float]) -> None:
        """Reset if needed, set up the experiment at `start_time`, apply `parameters`, initialise."""
        raise NotImplementedError

    def reader(self, names: Sequence[str], out: np.ndarray) -> Accessor:
        """Return a no-argument callable that writes the current values of `names` into `out` (float64)."""
        raise NotImplementedError

    def writer(self, names: Sequence[str], src: np.ndarray) -> Accessor:
        """Return a no-argument callable that sends the values in `src` (float64) to `names`."""
        raise NotImplementedError

    def do_step(self, t: float, h: float) -> None:
        """Advance from communication point t by h."""
        raise NotImplementedError

    def terminate(self) -> None:
        """End the current run (the instance stays; the next setup() resets it)."""

    raw_step: tuple[Callable, object] | None = None  # FmuSlave: (fmi2DoStep, component)

    def native_handle(self) -> tuple[int, Mapping[str, Callable]] | None:
        """(component pointer, FMI functions by name) for a compiled loop, or None (not an FMU)."""
        return None

    def value_references(self, names: Sequence[str], *, for_set: bool) -> Sequence[int]:
        """FMI value references of `names` (checked as exchangeable Reals; settable if `for_set`)."""
        raise NotImplementedError

    def check_status(self, status: int, function: str) -> None:
        if status:
            raise FMIError(self.name, function, self.time, "", status)

    def close(self) -> None:
        """Release the instance and everything it holds."""

    # convenience, slow path (allocates)
    def get(self, names: Sequence[str]) -> np.ndarray:
        """Current values of `names` as a new array (slow path: for parameters and tests)."""
        out = np.zeros(len(names))
        self.reader(names, out)()
        return out

    def set(self, names: Sequence[str], values: Sequence[float]) -> None:
        """Set `names` to `values` (slow path)."""
        self.writer(names, np.asarray(values, dtype=float).copy())()

    def _var(self, name: str) -> Variable:
        try:
            return self.interface.variables[name]
        except KeyError:
            raise UserError(
                f"{self.interface.source or self.name}: unit '{self.name}' has no variable '{name}'"
            ) from None


def check_parameters(slave: Slave, parameters: Mapping[str, float]) -> None:
    """Raise UserError if a parameter is unknown, not settable before initialisation, or not finite."""
    for name, value in parameters.items():
        var = slave._var(name)
        if var.variability == "constant" or (
            var.causality not in ("parameter", "input") and var.initial not in ("exact", "approx")
        ):
            raise UserError(
                f"{slave.interface.source}: '{slave.name}.{name}' is a {var.causality} variable, "
                "expected a parameter (or input/start value) to set"
            )
        if not math.isfinite(float(value)):
            raise UserError(
                f"{slave.interface.source}: '{slave.name}.{name}' = {value}, expected a finite number"
            )


_LOGS: dict[int, list[str]] = {}
_log_keys = itertools.count(1)


def _log_message(env, instance_name, status, category, message) -> None:  # called by FMPy's C log proxy
    key = int(env or 0)
    log = _LOGS.get(key)
    if log is not None:
        text = message.decode("utf-8", "replace") if message else ""
        log.append(f"[{_STATUS[status] if 0 <= status < 6 else status}] {text}")
        del log[:-20]  # keep the last few


_LOGGER_FN = None


def _logger_callback(kind):
    """One logger thunk for the whole process, never freed: FMPy's C log proxy keeps a single global
    target, so a per-slave thunk freed with its slave would crash any later FMU that logs."""
    global _LOGGER_FN
    if _LOGGER_FN is None:
        _LOGGER_FN = kind(_log_message)
    return _LOGGER_FN


class _LibraryFunctions(dict):
    """name -> the FMU library's ctypes function (FMPy < 0.3.28 sets their argtypes on these objects); a
    dict, as FMPy's own _functions, for the native loop."""

    def __init__(self, dll):
        super().__init__()
        self._dll = dll

    def __missing__(self, name: str):
        f = self[name] = getattr(self._dll, name)
        return f


class FmuSlave(Slave):
    """An FMI 2.0 CS FMU: extracted once, instantiated once, reset between runs; raw ctypes fast path."""

    def __init__(self, fmu_path: str | os.PathLike, name: str, *, interface: Interface | None = None):
        from fmpy import calloc, extract, free
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self.name = name
        self.path = Path(fmu_path)
        self.interface = interface or read_interface(self.path)
        self.sha256 = sha256_file(self.path)
        self.warnings = []
        self.time = 0.0
        self._state = "new"
        self._log_key = next(_log_keys)
        _LOGS[self._log_key] = []
        check_archive_file(self.path)  # its unpacked size and member count, before anything is written
        unzipdir = owned_tempdir(name)
        try:
            self._unzipdir = extract(str(self.path), unzipdir=str(unzipdir))
        except Exception as exc:  # e.g. a zip member with an absolute or '..' path
            remove_tempdir(unzipdir)
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise UserError(f"{self.path}: cannot extract the FMU ({msg})") from None
        try:
            self._fmu = FMU2Slave(
                guid=self.interface.guid,
                unzipDirectory=self._unzipdir,
                modelIdentifier=self.interface.model_identifier,
                instanceName=name,
            )
        except Exception as exc:
            remove_tempdir(self._unzipdir)
            raise UserError(f"{self.path}: cannot load the FMU's binary for this platform ({exc})") from None
        cb = fmi2CallbackFunctions()
        cb.logger = _logger_callback(fmi2CallbackLoggerTYPE)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        cb.componentEnvironment = self._log_key
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(cb))
        except Exception:  # no native proxy: messages are not formatted but calls still work
            pass
        self._callbacks = cb
        # FMPy >= 0.3.28 keeps the raw ctypes functions in _functions; older ones have them as attributes of
        # the library (the same objects, argtypes set), which FMPy versions that accept numpy 1.x need
        self._fn = getattr(self._fmu, "_functions", None) or _LibraryFunctions(self._fmu.dll)
        self._do_step_fn = self._fn["fmi2DoStep"]
        self._get_fn = self._fn["fmi2GetReal"]
        self._set_fn = self._fn["fmi2SetReal"]
        try:
            self._fmu.instantiate(callbacks=cb)
        except Exception as exc:
            raise FMIError(name, "fmi2Instantiate", 0.0, self._last_log() or str(exc)) from None
        self._component = ctypes.c_void_p(self._fmu.component)
        self._state = "instantiated"

    # ------------------------------------------------------------------ status handling
    def _last_log(self) -> str:
        log = _LOGS.get(self._log_key) or []
        return log[-1] if log else ""

    def check_status(self, status: int, function: str) -> None:
        if status == 0:
            return
        if status == 1:
            self.warnings.append(f"t={self.time:.6g} {function}: {self._last_log()}")
            del self.warnings[:-50]
            return
        raise FMIError(self.name, function, self.time, self._last_log(), status)

    def _call(self, function: str, *args) -> None:
        try:
            status = self._fn[function](self._component, *args)
        except Exception as exc:  # ctypes argument errors, segfault-free failures
            raise FMIError(self.name, function, self.time, str(exc)) from None
        self.check_status(status, function)

    # ------------------------------------------------------------------ lifecycle
    def setup(self, start_time: float, parameters: Mapping[str, float]) -> None:
        """fmi2Reset (if used before), setupExperiment, set parameters, enter/exit initialisation."""
        check_parameters(self, parameters)
        if self._state in ("running", "terminated"):
            self._call("fmi2Reset")
        _LOGS[self._log_key] = []  # messages of earlier runs do not describe this one
        self.time = float(start_time)
        self._call("fmi2SetupExperiment", 0, 0.0, float(start_time), 0, 0.0)
        if parameters:
            names = list(parameters)
            self.set(names, [float(parameters[n]) for n in names])
        self._call("fmi2EnterInitializationMode")
        self._call("fmi2ExitInitializationMode")
        self._state = "running"

    def terminate(self) -> None:
        if self._state == "running":
            self._call("fmi2Terminate")
            self._state = "terminated"

    def close(self) -> None:
        if self._state == "closed":
            return
        try:
            if self._state != "new":
                self._fmu.fmi2FreeInstance(self._fmu.component)
            self._fmu.freeLibrary()
        finally:
            self._state = "closed"
            _LOGS.pop(self._log_key, None)
            remove_tempdir(self._unzipdir)

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def __reduce__(self):
        raise TypeError(f"FmuSlave '{self.name}' holds an FMU instance and cannot be pickled")

    def native_handle(self) -> tuple[int, Mapping[str, Callable]]:
        return self._component.value, self._fn

    # ------------------------------------------------------------------ data exchange (fast path)
    def value_references(self, names: Sequence[str], *, for_set: bool) -> ctypes.Array:
        refs = []
        for n in names:
            var = self._var(n)
            if var.type != "Real":
                raise UserError(
                    f"{self.path}: '{self.name}.{n}' is {var.type}; only Real variables are exchanged"
                )
            if for_set and (
                var.causality in ("calculatedParameter", "independent")
                or (var.causality == "output" and var.initial not in ("exact", "approx"))
            ):
                raise UserError(f"{self.path}: '{self.name}.{n}' is an {var.causality} and cannot be set")
            refs.append(var.value_reference)
        return (ctypes.c_uint * max(len(refs), 1))(*refs)

    def reader(self, names: Sequence[str], out: np.ndarray) -> Accessor:
        if out.dtype != np.float64 or not out.flags.c_contiguous or out.size != len(names):
            raise ValueError("reader needs a contiguous float64 array of len(names)")
        vrs = self.value_references(names, for_set=False)
        n = ctypes.c_size_t(len(names))
        ptr = out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        fn, comp, check = self._get_fn, self._component, self.check_status
        keep = out  # the pointer is only valid while the array lives

        def read() -> None:
            status = fn(comp, vrs, n, ptr)
            if status:
                check(status, "fmi2GetReal")

        read.keep = keep  # type: ignore[attr-defined]
        read.raw = (fn, (comp, vrs, n, ptr))  # type: ignore[attr-defined]  # for the master's inner loop
        return read

    def writer(self, names: Sequence[str], src: np.ndarray) -> Accessor:
        if src.dtype != np.float64 or not src.flags.c_contiguous or src.size != len(names):
            raise ValueError("writer needs a contiguous float64 array of len(names)")
        vrs = self.value_references(names, for_set=True)
        n = ctypes.c_size_t(len(names))
        ptr = src.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        fn, comp, check = self._set_fn, self._component, self.check_status

        def write() -> None:
            status = fn(comp, vrs, n, ptr)
            if status:
                check(status, "fmi2SetReal")

        write.keep = src  # type: ignore[attr-defined]
        write.raw = (fn, (comp, vrs, n, ptr))  # type: ignore[attr-defined]
        return write

    def derivative_reader(self, names: Sequence[str], out: np.ndarray) -> Accessor:
        """Like reader(), for the first time derivatives of outputs (fmi2GetRealOutputDerivatives)."""
        return self._derivative_accessor(names, out, "fmi2GetRealOutputDerivatives", for_set=False)

    def derivative_writer(self, names: Sequence[str], src: np.ndarray) -> Accessor:
        """Like writer(), for the first time derivatives of inputs (fmi2SetRealInputDerivatives)."""
        return self._derivative_accessor(names, src, "fmi2SetRealInputDerivatives", for_set=True)

    def _derivative_accessor(self, names, arr: np.ndarray, function: str, *, for_set: bool) -> Accessor:
        if arr.dtype != np.float64 or not arr.flags.c_contiguous or arr.size != len(names):
            raise ValueError("derivative accessors need a contiguous float64 array of len(names)")
        vrs = self.value_references(names, for_set=for_set)
        order = (ctypes.c_int * max(len(names), 1))(*([1] * len(names)))
        n = ctypes.c_size_t(len(names))
        ptr = arr.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        fn, comp, check = self._fn[function], self._component, self.check_status

        def call() -> None:
            status = fn(comp, vrs, n, order, ptr)
            if status:
                check(status, function)

        call.keep = arr  # type: ignore[attr-defined]
        call.raw = (fn, (comp, vrs, n, order, ptr))  # type: ignore[attr-defined]
        return call

    @property
    def raw_step(self) -> tuple[Callable, ctypes.c_void_p]:
        """(fmi2DoStep, component) for the master's inner loop: call fn(component, t, h, 1), then
        `check_status(status, "fmi2DoStep")` on a non-zero status after setting `time = t`."""
        return self._do_step_fn, self._component

    def do_step(self, t: float, h: float) -> None:
        self.time = t
        status = self._do_step_fn(self._component, t, h, 1)
        if status:
            self.check_status(status, "fmi2DoStep")
        self.time = t + h
