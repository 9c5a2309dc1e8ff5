"""The execution (libcosim's term): slaves + connections + an algorithm, run at a fixed macro step h with
master time an integer step count n (t = t0 + n·h, never accumulated). Per run:

    for each slave: setup(t0, parameters)           # reset + parameters + initialisation
    observers: start(context)
    n = 0
    loop:
        manipulators write their inputs for t_n
        exchange at t_n (the plan's exchange calls, in the algorithm's order)
        observers: observe(n, t_n, values) -> a stop reason ends the run cleanly here
        if n == N: stop
        every slave: do_step(t_n, h), then the reads the plan puts after the step
        n += 1
    observers: finish(...); slaves: terminate()

The algorithm (`pyorchestrate.cosim.algorithms`) and the connections give one `Plan`: a list of FMI calls
per communication point and per step. The same plan is executed by the Python loop here and, when every
slave is an FMU, no manipulator is used and every observer takes blocks, by the compiled loop
(`pyorchestrate.cosim.native`), with the same calls in the same order (bit-identical results).

Input interpolation (`input_derivatives=True`, Gauss-Seidel only): for every connection whose source
declares maxOutputDerivativeOrder >= 1 and whose destination declares canInterpolateInputs, the source's
first output derivative is read in the same dependency order (fmi2GetRealOutputDerivatives) and handed to
the destination (fmi2SetRealInputDerivatives), which then interpolates the input linearly inside the step
(FMI 2.0 CS). Measured on the shipped systems (tests/test_cosim_fmus.py): the worst segment-angle RMS error
against the monolithic FMU drops from 0.17° to 0.001° at 1 ms macro steps.

Input extrapolation (`extrapolate_inputs=True`, with input interpolation): where the destination
interpolates but the source exports no output derivatives (maxOutputDerivativeOrder 0, e.g. a foreign FMU),
the plan estimates the derivative from the source's last two exchanged values, d = (y_n - y_{n-1}) / h (0 at
the first communication point of a run), and hands it on like a real one (OP_EXTRAP, right before the first
fmi2SetRealInputDerivatives that needs it). Plans without such connections are unchanged.
"""

from __future__ import annotations

import math
import os
import sys
import time as _time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pyorchestrate.cosim.algorithms import Algorithm, ConnectionTuple, GaussSeidel, checked
from pyorchestrate.cosim.fmi import FMIError, Slave
from pyorchestrate.cosim.manipulators import Manipulator
from pyorchestrate.cosim.native import (
    OP_EXTRAP,
    OP_GET,
    OP_NAMES,
    OP_REC,
    OP_SET,
    OP_SETDER,
    OP_STEP,
)
from pyorchestrate.cosim.observer import Observer, ObserverContext
from pyorchestrate.cosim.plan import Call, Plan, make_plan
from pyorchestrate.errors import UserError


def step_count(start_time: float, stop_time: float, step: float) -> int:
    """Number of macro steps to reach stop_time (the last one may end up to one step past it)."""
    if not (isinstance(step, int | float) and math.isfinite(step) and step > 0):
        raise UserError(f"step size {step!r}: expected a finite number > 0 (seconds)")
    if not math.isfinite(stop_time) or stop_time <= start_time:
        raise UserError(f"stop time {stop_time!r}: expected a finite number > start time {start_time}")
    if step > stop_time - start_time + 1e-12:
        raise UserError(
            f"step size {step!r} s: larger than the run ({stop_time - start_time:g} s); expected a step <= the run"
        )
    return max(1, math.ceil((stop_time - start_time) / step - 1e-9))


@dataclass
class ExecutionReport:
    """How a run ended: steps done, end time, who stopped it and why, or the FMI error."""

    steps: int
    end_time: float
    stop_reason: str | None = None
    stopped_by: str | None = None
    error: FMIError | None = None
    wall_time_s: float = 0.0


class Execution:
    """Slaves + connections + algorithm (+ manipulators): runs the fixed-step co-simulation loop."""

    def __init__(
        self,
        slaves: Mapping[str, Slave],
        connections: Iterable[ConnectionTuple],
        *,
        algorithm: Algorithm | None = None,
        manipulators: Sequence[Manipulator] = (),
        input_derivatives: bool = False,
        extrapolate_inputs: bool = True,
        native: bool | None = None,
    ):
        """`algorithm`: an Algorithm object (default GaussSeidel()). `native`: run the plan in compiled code
        when possible; None = automatic (default, off when the environment variable PYORCHESTRATE_NATIVE=0),
        False = always the Python loop. `extrapolate_inputs` (with input_derivatives): estimate the
        derivatives of sources that export none."""
        self.algorithm = GaussSeidel() if algorithm is None else checked(algorithm)
        self.input_derivatives = input_derivatives and self.algorithm.supports_input_derivatives
        self.extrapolate_inputs = extrapolate_inputs
        self.slaves = dict(slaves)
        self.connections = [tuple(c) for c in connections]
        self.manipulators = list(manipulators)
        if native is None:
            native = os.environ.get("PYORCHESTRATE_NATIVE", "1") != "0"
        self.native = native
        self.used_native = False
        #: why the compiled loop could not run a plan it should have run (None: it ran, or was not asked)
        self.native_fallback: str | None = None
        self._check_connections()

    def _check_connections(self) -> None:
        problems, seen = [], {}
        for su, sv, du, dv in self.connections:
            for unit, var, want in ((su, sv, "output"), (du, dv, "input")):
                s = self.slaves.get(unit)
                if s is None:
                    problems.append(f"connection {su}.{sv} -> {du}.{dv}: unknown unit '{unit}'")
                    continue
                v = s.interface.variables.get(var)
                if v is None:
                    problems.append(
                        f"connection {su}.{sv} -> {du}.{dv}: unit '{unit}' has no variable '{var}'"
                    )
                elif v.causality != want:
                    problems.append(
                        f"connection {su}.{sv} -> {du}.{dv}: '{unit}.{var}' is {v.causality}, expected {want}"
                    )
            key = (du, dv)
            if key in seen:
                problems.append(f"input {du}.{dv} is connected twice (from {seen[key]} and {su}.{sv})")
            seen[key] = f"{su}.{sv}"
        for m in self.manipulators:
            for tgt in m.targets:
                unit, _, var = tgt.partition(".")
                s = self.slaves.get(unit)
                if s is None or var not in s.interface.variables:
                    problems.append(f"manipulator target '{tgt}': no such variable")
                elif s.interface.variables[var].causality not in ("input", "parameter"):
                    problems.append(
                        f"manipulator target '{tgt}' is {s.interface.variables[var].causality}, expected input"
                    )
        if problems:
            raise UserError("; ".join(problems))

    # ------------------------------------------------------------------------------ compiled loop
    def _native_loop(self, plan: Plan, values: np.ndarray, dvalues: np.ndarray, observers):
        """The plan as a compiled program, or None when the Python loop must run it: by request (native
        off), by design (manipulators, per-step observers, slaves that are not FMUs) or because the
        compiled loop failed to build or load, which is said on stderr (the Python loop is slower)."""
        if not self.native or self.manipulators or any(o.observe_block is None for o in observers):
            return None
        handles = [self.slaves[n].native_handle() for n in plan.units]
        if any(h is None for h in handles):
            return None  # mock or foreign slaves
        try:
            from pyorchestrate.cosim import native as nat
        except Exception as exc:
            return self._fall_back(f"the compiled loop cannot be imported ({_one_line(exc)})")
        index = {n: i for i, n in enumerate(plan.units)}

        def op(c: Call) -> nat.Op:
            if c.kind == OP_EXTRAP:
                return nat.Op(c.kind, index[c.unit], [], list(c.slots))
            vr = list(self.slaves[c.unit].value_references(c.names, for_set=c.kind in (OP_SET, OP_SETDER)))
            return nat.Op(c.kind, index[c.unit], vr[: len(c.names)], list(c.slots))

        ops = [op(c) for c in plan.exchange] + [nat.Op(OP_REC, -1, [], [])] + [op(c) for c in plan.advance]
        try:
            loop = nat.NativeLoop(
                handles, ops, plan.nslots, list(range(plan.nslots)), buf=values, dbuf=dvalues
            )
        except Exception as exc:
            return self._fall_back(f"the compiled loop could not be built or loaded ({_one_line(exc)})")
        return loop

    def _fall_back(self, why: str) -> None:
        """Record and say (once per reason and process) that the Python loop runs what the compiled loop
        should have run; returns None (no compiled loop)."""
        self.native_fallback = why
        if why not in _SAID:
            _SAID.add(why)
            print(
                f"warning: {why}: running the Python loop instead (slower; PYORCHESTRATE_NATIVE=0 "
                "chooses it without this warning)",
                file=sys.stderr,
            )
        return None

    def _bind(self, c: Call, values: np.ndarray, dvalues: np.ndarray, h: float) -> tuple:
        """A plan call as (gather source, indices, buffer, fn, args, slave, FMI function name)."""
        sl = self.slaves[c.unit]
        fname = OP_NAMES[c.kind]
        if c.kind == OP_EXTRAP:
            return (None, None, None, _extrapolator(c.slots, values, dvalues, h), (), sl, fname)
        if c.kind in (OP_SET, OP_SETDER):
            buf = np.zeros(len(c.names))
            acc = sl.writer(c.names, buf) if c.kind == OP_SET else sl.derivative_writer(c.names, buf)
            src = values if c.kind == OP_SET else dvalues
            return (src, np.asarray(c.slots, dtype=np.intp), buf, *_raw(acc), sl, fname)
        a, b = c.slots[0], c.slots[-1] + 1
        acc = (
            sl.reader(c.names, values[a:b])
            if c.kind == OP_GET
            else sl.derivative_reader(c.names, dvalues[a:b])
        )
        return (None, None, None, *_raw(acc), sl, fname)

    # ------------------------------------------------------------------------------------- run
    def run(
        self,
        stop_time: float,
        step: float,
        *,
        start_time: float = 0.0,
        parameters: Mapping[str, Mapping[str, float]] | None = None,
        observers: Sequence[Observer] = (),
        on_error: str = "raise",
    ) -> ExecutionReport:
        """Set up every slave, run to stop_time (or until an observer stops it) and terminate the slaves.

        `parameters[unit]` maps variable names to values applied before initialisation. With
        on_error="stop" an FMIError ends the run and is returned in the report instead of raised. The plan
        runs in the compiled loop when it can (see _native_loop), else in the Python loop.
        """
        n_steps = step_count(start_time, stop_time, step)
        h = float(step)
        parameters = parameters or {}
        unknown = [u for u in parameters if u not in self.slaves]
        if unknown:
            raise UserError(f"parameters for unknown unit(s): {', '.join(unknown)}")
        extra: list[str] = []
        for obs in observers:
            extra += [v for v in obs.variables(self._has) if v not in extra]
        plan = make_plan(
            self.slaves,
            self.connections,
            self.algorithm,
            self.manipulators,
            self.input_derivatives,
            extra,
            extrapolate=self.extrapolate_inputs,
        )
        values = np.zeros(max(plan.nslots + plan.nhist, 1))
        values[plan.nslots : plan.nslots + plan.nhist] = np.nan  # no previous value yet: derivative 0
        dvalues = np.zeros_like(values)
        t0 = float(start_time)
        wall0 = _time.perf_counter()
        report = ExecutionReport(steps=0, end_time=t0)
        started: list[Observer] = []
        try:
            for name in plan.units:
                self.slaves[name].setup(t0, dict(parameters.get(name, {})))
            ctx = ObserverContext(self.slaves, self.connections, plan.slots, t0, h, n_steps)
            for obs in observers:
                obs.start(ctx)
                started.append(obs)
            loop = _PythonLoop(self, plan, values, dvalues, h)
            loop.start(t0)
            native = self._native_loop(plan, values, dvalues, observers)
            self.used_native = native is not None
            if native is None or not _run_native(
                native, self.slaves, plan, observers, report, values, n_steps, t0, h
            ):
                loop.run(observers, report, n_steps, t0)
        except FMIError as exc:
            report.error = _name_the_source(exc, plan, values)
        finally:
            n = report.steps
            report.end_time = t0 + n * h
            report.wall_time_s = _time.perf_counter() - wall0
            for obs in started:
                try:
                    obs.finish(n, t0 + n * h, values)
                except Exception:
                    if report.error is None:
                        raise
            for s in self.slaves.values():
                try:
                    s.terminate()
                except FMIError:
                    pass
        if report.error is not None and on_error == "raise":
            raise report.error
        return report

    def _has(self, name: str) -> bool:
        unit, _, var = name.partition(".")
        s = self.slaves.get(unit)
        return s is not None and var in s.interface.variables


def _run_native(
    native, slaves, plan: Plan, observers, report: ExecutionReport, values, n_steps, t0, h
) -> bool:
    """The compiled loop, in chunks of about 0.25 simulated s handed to the observers as blocks; it moves
    `report.steps` on. True when an observer stopped the run (else the run reached its last step)."""
    n = report.steps
    chunk = max(1, min(n_steps, int(round(0.25 / h))))
    while n < n_steps:
        m = min(chunk, n_steps - n)
        rows, failure = native.run(n, m, h, rec_every=1, t0=t0)
        tt, vals = rows[:, 0], rows[:, 1:]
        stop = None
        for obs in observers:
            i = obs.stop_index(n, tt, vals)
            if i is not None and (stop is None or i < stop):
                stop = i
        if stop is not None:
            tt, vals = tt[: stop + 1], vals[: stop + 1]
        reason = None
        for obs in observers:
            r = obs.observe_block(n, tt, vals)
            if r and reason is None:
                reason, report.stopped_by = r, obs.name
        if stop is not None:
            report.steps = n + stop
            values[: vals.shape[1]] = vals[-1]
            report.stop_reason = reason
            return True
        if failure is not None:
            report.steps = n = failure.step
            slave = slaves[plan.units[failure.op.unit]]
            slave.time = t0 + n * h
            slave.check_status(failure.status, failure.function)  # raises FMIError
        n += m
        report.steps = n
    return False


class _PythonLoop:
    """The plan run call by call from Python (with manipulators and per-step observers): the same FMI
    calls in the same order as the compiled loop."""

    def __init__(self, ex: Execution, plan: Plan, values: np.ndarray, dvalues: np.ndarray, h: float) -> None:
        self.h, self.values = h, values
        self.manips = [(m, values[s]) for m, s in zip(ex.manipulators, plan.manip_slices, strict=True)]
        self.exchange = [ex._bind(c, values, dvalues, h) for c in plan.exchange]
        self.stepping: list[tuple] = []  # (slave, raw doStep or None, reads after the step)
        for c in plan.advance:
            if c.kind == OP_STEP:
                sl = ex.slaves[c.unit]
                self.stepping.append((sl, sl.raw_step, []))
            else:
                self.stepping[-1][2].append(ex._bind(c, values, dvalues, h)[3:])

    def start(self, t0: float) -> None:
        """Start the manipulators, then the reads that follow each doStep once at t0 (values at t0, as
        after a step)."""
        for m, _ in self.manips:
            m.start(t0, self.h)
        for _, _, reads in self.stepping:
            for fn, args, slave, fname in reads:
                st = fn(*args)
                if st:
                    slave.check_status(st, fname)

    def run(self, observers: Sequence[Observer], report: ExecutionReport, n_steps: int, t0: float) -> None:
        """From step report.steps to n_steps or an observer's stop; moves report.steps on."""
        h, values, take = self.h, self.values, np.take
        n = report.steps
        while True:
            t = t0 + n * h
            for m, out in self.manips:
                m.apply(n, t, out)
            for src, idx, buf, fn, args, slave, fname in self.exchange:
                if src is not None:
                    take(src, idx, out=buf)
                st = fn(*args)
                if st:
                    slave.check_status(st, fname)
            reason = None
            for obs in observers:
                r = obs.observe(n, t, values)
                if r and reason is None:
                    reason, report.stopped_by = r, obs.name
            if reason is not None or n >= n_steps:
                report.stop_reason = reason
                return
            for slave, raw, reads in self.stepping:
                if raw is None:
                    slave.do_step(t, h)
                else:
                    st = raw[0](raw[1], t, h, 1)
                    if st:
                        slave.time = t
                        slave.check_status(st, "fmi2DoStep")
                for fn, args, rslave, fname in reads:
                    st = fn(*args)
                    if st:
                        rslave.check_status(st, fname)
            n += 1
            report.steps = n


#: the fallback reasons already said in this process (a GA's thousand runs say it once)
_SAID: set[str] = set()


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _name_the_source(exc: FMIError, plan: Plan, values: np.ndarray) -> FMIError:
    """An input a unit refused (non-finite) came from another unit's output: say which."""
    if exc.function != "fmi2SetReal":
        return exc
    names: dict[int, str] = {}
    for name, slot in plan.slots.items():
        names.setdefault(slot, name)  # a source's output registers its slot before the inputs it feeds
    bad = [
        f"{names[s]} = {float(values[s])!r}"
        for c in plan.exchange
        if c.kind == OP_SET and c.unit == exc.unit
        for s in c.slots
        if not np.isfinite(values[s])
    ]
    if not bad:
        return exc
    return FMIError(exc.unit, exc.function, exc.time, f"{exc.message} (from {', '.join(bad)})", exc.status)


def _extrapolator(slots: Sequence[int], values: np.ndarray, dvalues: np.ndarray, h: float):
    """OP_EXTRAP in Python, as stepper.c does it: slots = n current-value slots, then their n history slots;
    d = (y - y_prev) / h (0 while y_prev is NaN), then y_prev = y. Returns status 0."""
    n = len(slots) // 2
    pairs = list(zip(slots[:n], slots[n:], strict=True))

    def extrapolate() -> int:
        for s, p in pairs:
            y, prev = float(values[s]), float(values[p])
            dvalues[s] = 0.0 if math.isnan(prev) else (y - prev) / h
            values[p] = y
        return 0

    return extrapolate


def _raw(accessor) -> tuple:
    """(function, args) of an accessor: the raw ctypes call for FMU slaves, the closure itself otherwise."""
    raw = getattr(accessor, "raw", None)
    return raw if raw is not None else (accessor, ())
