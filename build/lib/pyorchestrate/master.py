"""Co-simulation master: the algorithm and the execution loop (libcosim's terms), and `Simulation`.

`Execution` couples slaves (`pyorchestrate.fmi`) through connections, at a fixed macro step h, with master
time an integer step count n (t = t0 + n·h, never accumulated). Per run the call order is:

    for each slave: setup(t0, parameters)           # reset + parameters + initialisation
    observers: start(context)
    n = 0
    loop:
        manipulators write their inputs for t_n
        exchange at t_n (algorithm below)
        observers: observe(n, t_n, values) -> a stop reason ends the run cleanly here
        if n == N: stop
        every slave: do_step(t_n, h)
        n += 1
    observers: finish(...); slaves: terminate()

Algorithms:
- "gauss-seidel" (default): at each communication point the outputs are made consistent in dependency
  order. Outputs that depend on no driven input (states: the body's q, θ) are read right after doStep;
  then the units are visited in a topological order of the direct-feedthrough graph (edge A→B when B reads
  an output of A that depends directly on A's inputs, from each FMU's ModelStructure): set inputs, read the
  feedthrough outputs. So the controller's torque at t_n is computed from the body's angles at t_n, the
  SACH torque reaches the body through the channel summer in the same step, and the body's q0 latch equals
  q(t_n). For units without feedthrough state this equals classic sequential Gauss-Seidel in that order.
  A cycle of feedthrough outputs (an algebraic loop) is refused with the loop named.
- "jacobi": every unit steps with the inputs read after the previous step (what FMPy's SSP simulator
  does): a feedthrough output arrives one macro step late per unit on the path.

Input interpolation (`input_derivatives=True`, Gauss-Seidel only; the Simulation default): for every
connection whose source declares maxOutputDerivativeOrder >= 1 and whose destination declares
canInterpolateInputs, the source's first output derivative is read in the same dependency order
(fmi2GetRealOutputDerivatives) and handed to the destination (fmi2SetRealInputDerivatives), which then
interpolates the input linearly inside the step (FMI 2.0 CS, DESIGN §2). Measured on the shipped systems
(tests/test_master_fmu.py): the worst segment-angle RMS error against the monolithic FMU drops from 0.17° to
0.001° at 1 ms macro steps, and is 0.02° at 5 ms.
"""

from __future__ import annotations

import math
import os
import time as _time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pyorchestrate.errors import UserError
from pyorchestrate.fmi import FMIError, Slave
from pyorchestrate.manipulators import Manipulator

ALGORITHMS = ("gauss-seidel", "jacobi")
GAIT_LOST_DEG = 10.0  # tracking RMS (Eq. 4, all segments) above which summary["gait_lost"] is set
ConnectionTuple = tuple[str, str, str, str]  # (start unit, start variable, end unit, end variable)


def step_count(start_time: float, stop_time: float, step: float) -> int:
    """Number of macro steps to reach stop_time (the last one may end up to one step past it)."""
    if not (isinstance(step, int | float) and math.isfinite(step) and step > 0):
        raise UserError(f"step size {step!r}: expected a finite number > 0 (seconds)")
    if not math.isfinite(stop_time) or stop_time <= start_time:
        raise UserError(f"stop time {stop_time!r}: expected a finite number > start time {start_time}")
    return max(1, math.ceil((stop_time - start_time) / step - 1e-9))


class ObserverContext:
    """What an observer may ask the execution at start: slot indices of variables, slow reads, setup."""

    def __init__(self, execution: Execution, slots: dict[str, int], t0: float, h: float, n_steps: int):
        self._execution = execution
        self._slots = slots
        self.start_time, self.step, self.n_steps = t0, h, n_steps

    def index(self, names: Sequence[str]) -> np.ndarray:
        """Indices into the `values` vector passed to observe() for "unit.variable" names."""
        missing = [n for n in names if n not in self._slots]
        if missing:
            raise UserError(
                f"variables not available to observers: {', '.join(missing)} (declare them in variables())"
            )
        return np.array([self._slots[n] for n in names], dtype=np.intp)

    def has(self, name: str) -> bool:
        """True if "unit.variable" exists in the system (whether or not it was declared)."""
        unit, _, var = name.partition(".")
        s = self._execution.slaves.get(unit)
        return s is not None and var in s.interface.variables

    def get(self, name: str) -> float:
        """Current value of any "unit.variable" (slow path: parameters at start)."""
        unit, _, var = name.partition(".")
        try:
            slave = self._execution.slaves[unit]
        except KeyError:
            raise UserError(f"unknown unit '{unit}' in '{name}'") from None
        return float(slave.get([var])[0])

    @property
    def connections(self) -> list[ConnectionTuple]:
        return list(self._execution.connections)


class Observer:
    """Base class (libcosim's observer). Call order per run: variables(), start(ctx), observe(n, t, values)
    at every communication point, finish(n, t, values) once (also after a stop or an FMI error)."""

    name = "observer"

    def variables(self, ctx_has) -> Sequence[str]:
        """ "unit.variable" names this observer reads every step (`ctx_has(name)` tells what exists)."""
        return ()

    def start(self, ctx: ObserverContext) -> None:
        """Look up slot indices and parameters; reset accumulators."""

    def observe(self, n: int, t: float, values: np.ndarray) -> str | None:
        """Inspect the consistent values at t_n; return a reason string to stop the run cleanly."""
        return None

    def finish(self, n: int, t: float, values: np.ndarray) -> None:
        """Called once when the run ends (normally, stopped, or by an FMI error)."""

    # Block interface, used by the compiled loop (pyorchestrate.native): an observer that defines
    # observe_block(n0, t, rows) gets consecutive communication points at once (rows[i] is the value
    # vector at t[i], step n0 + i); stop_index(n0, t, rows) must be free of side effects and return the
    # first row at which the observer would stop the run, or None. Observers without observe_block make
    # the execution use the Python loop.
    observe_block = None

    def stop_index(self, n0: int, t: np.ndarray, rows: np.ndarray) -> int | None:
        return None

    def summary(self) -> dict:
        """JSON-serialisable results of this observer."""
        return {}


@dataclass
class ExecutionReport:
    """How a run ended: steps done, end time, who stopped it and why, or the FMI error."""

    steps: int
    end_time: float
    stop_reason: str | None = None
    stopped_by: str | None = None
    error: FMIError | None = None
    wall_time_s: float = 0.0


@dataclass
class _Unit:
    name: str
    slave: Slave
    inputs: list[str] = field(default_factory=list)  # driven inputs (connected or manipulated)
    input_src: list[int] = field(default_factory=list)  # their source slots
    pre: list[str] = field(default_factory=list)  # outputs read after doStep (no feedthrough)
    post: list[str] = field(default_factory=list)  # feedthrough outputs + extra variables, read after set
    d_inputs: list[str] = field(default_factory=list)  # inputs interpolated with their source's derivative
    d_src: list[int] = field(default_factory=list)
    d_out: bool = False  # some consumer interpolates this unit's outputs: read their derivatives too
    pre_slice: slice = field(default_factory=lambda: slice(0, 0))
    post_slice: slice = field(default_factory=lambda: slice(0, 0))


class Execution:
    """Slaves + connections + algorithm (+ manipulators): runs the fixed-step co-simulation loop."""

    def __init__(
        self,
        slaves: Mapping[str, Slave],
        connections: Iterable[ConnectionTuple],
        *,
        algorithm: str = "gauss-seidel",
        manipulators: Sequence[Manipulator] = (),
        input_derivatives: bool = False,
        native: bool | None = None,
    ):
        """`native`: run the inner loop in compiled code (pyorchestrate.native) when every slave is an FMU,
        no manipulator is used and every observer has a block interface; None = automatic (default, off
        when the environment variable PYORCHESTRATE_NATIVE=0), False = always the Python loop."""
        if algorithm not in ALGORITHMS:
            raise UserError(f"algorithm '{algorithm}': expected one of {', '.join(ALGORITHMS)}")
        self.input_derivatives = input_derivatives and algorithm == "gauss-seidel"
        self.slaves = dict(slaves)
        self.connections = [tuple(c) for c in connections]
        self.algorithm = algorithm
        self.manipulators = list(manipulators)
        if native is None:
            native = os.environ.get("PYORCHESTRATE_NATIVE", "1") != "0"
        self.native = native
        self.used_native = False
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

    # ------------------------------------------------------------------------------------ plan
    def _plan(self, extra: Sequence[str]):
        """Slots, per-unit read/write groups and the Gauss-Seidel order for this run."""
        manip_cols: dict[tuple[str, str], tuple[int, int]] = {}
        for mi, m in enumerate(self.manipulators):
            for ci, tgt in enumerate(m.targets):
                unit, _, var = tgt.partition(".")
                if (unit, var) in manip_cols:
                    raise UserError(f"input '{tgt}' is driven by two manipulators")
                manip_cols[(unit, var)] = (mi, ci)
        conns = [c for c in self.connections if (c[2], c[3]) not in manip_cols]
        units = {name: _Unit(name, s) for name, s in self.slaves.items()}
        driven: dict[str, set[str]] = {n: set() for n in units}
        for _, _, du, dv in conns:
            driven[du].add(dv)
        for du, dv in manip_cols:
            driven[du].add(dv)

        needed: dict[str, list[str]] = {n: [] for n in units}
        extra_vars: dict[str, list[str]] = {n: [] for n in units}

        def need(unit: str, var: str) -> None:
            if var not in needed[unit]:
                needed[unit].append(var)

        for su, sv, _, _ in conns:
            need(su, sv)
        for name in extra:
            unit, _, var = name.partition(".")
            s = self.slaves.get(unit)
            if s is None or var not in s.interface.variables:
                raise UserError(f"observed variable '{name}': no such unit or variable")
            causality = s.interface.variables[var].causality
            if causality == "output":
                need(unit, var)
            elif (
                var not in extra_vars[unit]
                and (unit, var) not in manip_cols
                and not any(c[2] == unit and c[3] == var for c in conns)
            ):
                extra_vars[unit].append(var)

        def is_ft(unit: str, var: str) -> bool:
            deps = self.slaves[unit].interface.depends_on_inputs(var)
            return any(d in driven[unit] for d in deps)

        slots: dict[str, int] = {}
        k = 0
        for name, u in units.items():
            u.pre = [v for v in needed[name] if not is_ft(name, v)]
            u.post = [v for v in needed[name] if is_ft(name, v)] + extra_vars[name]
            u.pre_slice = slice(k, k + len(u.pre))
            k += len(u.pre)
            u.post_slice = slice(k, k + len(u.post))
            k += len(u.post)
            for i, v in enumerate(u.pre + u.post):
                slots[f"{name}.{v}"] = u.pre_slice.start + i
        manip_slices = []
        for m in self.manipulators:
            manip_slices.append(slice(k, k + len(m.targets)))
            for ci, tgt in enumerate(m.targets):
                slots[tgt] = k + ci
            k += len(m.targets)
        # driven inputs and their source slots; connected inputs are observable under their own name too
        for su, sv, du, dv in conns:
            units[du].inputs.append(dv)
            units[du].input_src.append(slots[f"{su}.{sv}"])
            slots.setdefault(f"{du}.{dv}", slots[f"{su}.{sv}"])
        for (du, dv), (mi, ci) in manip_cols.items():
            units[du].inputs.append(dv)
            units[du].input_src.append(manip_slices[mi].start + ci)
        if self.input_derivatives:
            for su, sv, du, dv in conns:
                src_itf, dst_itf = self.slaves[su].interface, self.slaves[du].interface
                if src_itf.max_output_derivative_order >= 1 and dst_itf.can_interpolate_inputs:
                    units[du].d_inputs.append(dv)
                    units[du].d_src.append(slots[f"{su}.{sv}"])
                    units[su].d_out = True
        order = self._order(units, conns, is_ft) if self.algorithm == "gauss-seidel" else list(units)
        if self.algorithm == "gauss-seidel":
            # a unit's state outputs need an extra read right after doStep only if a unit visited no later
            # than itself in the exchange (or itself, through a self-connection) consumes them; otherwise
            # they are read together with its feedthrough outputs (one FMI call less per step)
            pos = {name: i for i, name in enumerate(order)}
            early = {su for su, sv, du, _ in conns if pos[du] <= pos[su] and not is_ft(su, sv)}
            for name, u in units.items():
                if u.pre and name not in early:
                    u.post, u.pre = u.pre + u.post, []
                    u.post_slice = slice(u.pre_slice.start, u.post_slice.stop)
                    u.pre_slice = slice(u.pre_slice.start, u.pre_slice.start)
        return units, order, slots, k, manip_slices

    def _order(self, units, conns, is_ft) -> list[str]:
        """Topological order of the direct-feedthrough graph; an algebraic loop is a UserError."""
        edges: dict[str, set[str]] = {n: set() for n in units}
        via: dict[tuple[str, str], str] = {}
        for su, sv, du, dv in conns:
            if is_ft(su, sv):
                if su == du:
                    raise UserError(
                        f"algebraic loop: {su}.{sv} depends directly on {du}'s inputs and feeds {du}.{dv}"
                    )
                edges[su].add(du)
                via.setdefault((su, du), f"{su}.{sv} -> {du}.{dv}")
        indeg = {n: 0 for n in units}
        for a in edges:
            for b in edges[a]:
                indeg[b] += 1
        names = list(units)
        ready = [n for n in names if indeg[n] == 0]
        order: list[str] = []
        while ready:
            n = ready.pop(0)
            order.append(n)
            for b in sorted(edges[n], key=names.index):
                indeg[b] -= 1
                if indeg[b] == 0:
                    ready.append(b)
            ready.sort(key=names.index)
        if len(order) < len(names):
            left = [n for n in names if n not in order]
            loop = [via[(a, b)] for a in left for b in edges[a] if b in left]
            raise UserError(
                "algebraic loop between units "
                + ", ".join(left)
                + " through feedthrough outputs: "
                + "; ".join(loop)
            )
        return order

    # ------------------------------------------------------------------------------ native loop
    def _native_loop(self, units, order, nslots, values, dvalues, observers):
        """The compiled equivalent of one Gauss-Seidel/Jacobi iteration of run()'s Python loop (same FMI
        calls in the same order), or None when the Python loop must be used."""
        if not self.native or self.manipulators or any(o.observe_block is None for o in observers):
            return None
        if any(not hasattr(u.slave, "_fn") or not hasattr(u.slave, "_refs") for u in units.values()):
            return None  # mock or foreign slaves
        try:
            from pyorchestrate import native as nat
        except Exception:
            return None
        names = list(units)
        index = {n: i for i, n in enumerate(names)}
        gs = self.algorithm == "gauss-seidel"
        ops: list = []

        def refs(u, var_names, for_set):
            return list(u.slave._refs(var_names, for_set=for_set))[: len(var_names)]

        def slots(sli):
            return list(range(sli.start, sli.stop))

        for name in order:
            u, i = units[name], index[name]
            if u.inputs:
                ops.append(nat.Op(nat.OP_SET, i, refs(u, u.inputs, True), list(u.input_src)))
            if u.d_inputs:
                ops.append(nat.Op(nat.OP_SETDER, i, refs(u, u.d_inputs, True), list(u.d_src)))
            if u.post and gs:
                ops.append(nat.Op(nat.OP_GET, i, refs(u, u.post, False), slots(u.post_slice)))
                if u.d_out:
                    ops.append(nat.Op(nat.OP_GETDER, i, refs(u, u.post, False), slots(u.post_slice)))
        ops.append(nat.Op(nat.OP_REC, -1, [], []))
        for name, u in units.items():
            i = index[name]
            ops.append(nat.Op(nat.OP_STEP, i, [], []))
            for var_names, sli, after_step in ((u.pre, u.pre_slice, True), (u.post, u.post_slice, not gs)):
                if var_names and after_step:
                    ops.append(nat.Op(nat.OP_GET, i, refs(u, var_names, False), slots(sli)))
                    if u.d_out:
                        ops.append(nat.Op(nat.OP_GETDER, i, refs(u, var_names, False), slots(sli)))
        handles = [(units[n].slave._component.value, units[n].slave._fn) for n in names]
        try:
            loop = nat.NativeLoop(handles, ops, nslots, list(range(nslots)), buf=values, dbuf=dvalues)
        except Exception:
            return None
        return loop, names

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
        on_error="stop" an FMIError ends the run and is returned in the report instead of raised.
        """
        n_steps = step_count(start_time, stop_time, step)
        h = float(step)
        parameters = parameters or {}
        unknown = [u for u in parameters if u not in self.slaves]
        if unknown:
            raise UserError(f"parameters for unknown unit(s): {', '.join(unknown)}")
        extra: list[str] = []
        for obs in observers:
            for v in obs.variables(self._has):
                if v not in extra:
                    extra.append(v)
        units, order, slots, nslots, manip_slices = self._plan(extra)
        values = np.zeros(max(nslots, 1))
        t0 = float(start_time)
        wall0 = _time.perf_counter()
        n = 0
        report = ExecutionReport(steps=0, end_time=t0)
        try:
            for name, u in units.items():
                u.slave.setup(t0, dict(parameters.get(name, {})))
            # bound accessors into `values` (views: the FMU writes straight into the slot vector) and, for
            # interpolated inputs, into `dvalues` (first time derivatives, same layout)
            dvalues = np.zeros_like(values)
            ctx = ObserverContext(self, slots, t0, h, n_steps)
            for obs in observers:
                obs.start(ctx)
            manips = [(m, values[s]) for m, s in zip(self.manipulators, manip_slices, strict=True)]
            for m, _ in manips:
                m.start(t0, h)
            gs = self.algorithm == "gauss-seidel"
            exchange: list[tuple] = []  # (gather source, indices, buffer, fn, args, slave, FMI function)
            pre_reads: dict[str, list[tuple]] = {name: [] for name in units}
            for name in order:
                u, sl = units[name], units[name].slave
                if u.inputs:
                    buf = np.zeros(len(u.inputs))
                    idx = np.asarray(u.input_src, dtype=np.intp)
                    exchange.append((values, idx, buf, *_raw(sl.writer(u.inputs, buf)), sl, "fmi2SetReal"))
                if u.d_inputs:
                    dbuf = np.zeros(len(u.d_inputs))
                    didx = np.asarray(u.d_src, dtype=np.intp)
                    acc = sl.derivative_writer(u.d_inputs, dbuf)
                    exchange.append((dvalues, didx, dbuf, *_raw(acc), sl, "fmi2SetRealInputDerivatives"))
                groups = [(u.pre, u.pre_slice, True), (u.post, u.post_slice, not gs)]
                if u.post and gs:
                    exchange.append(
                        (None, None, None, *_raw(sl.reader(u.post, values[u.post_slice])), sl, "fmi2GetReal")
                    )
                    if u.d_out:
                        acc = sl.derivative_reader(u.post, dvalues[u.post_slice])
                        exchange.append((None, None, None, *_raw(acc), sl, "fmi2GetRealOutputDerivatives"))
                for names, sli, after_step in groups:
                    if names and after_step:
                        pre_reads[name].append((*_raw(sl.reader(names, values[sli])), "fmi2GetReal"))
                        if u.d_out:
                            acc = sl.derivative_reader(names, dvalues[sli])
                            pre_reads[name].append((*_raw(acc), "fmi2GetRealOutputDerivatives"))
            stepping = []
            for name, u in units.items():
                stepping.append((u.slave, u.slave.raw_step, tuple(pre_reads[name])))
                for fn, args, fname in pre_reads[name]:  # values at t0, as after a step
                    st = fn(*args)
                    if st:
                        u.slave._check(st, fname)
            take = np.take
            native = self._native_loop(units, order, nslots, values, dvalues, observers)
            self.used_native = native is not None
            stopped = False
            if native is not None:
                loop, unit_names = native
                chunk = max(1, min(n_steps, int(round(0.25 / h))))
                while n < n_steps:
                    m = min(chunk, n_steps - n)
                    rows, failure = loop.run(n, m, h, rec_every=1, t0=t0)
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
                        n += stop
                        values[: vals.shape[1]] = vals[-1]
                        report.stop_reason = reason
                        stopped = True
                        break
                    if failure is not None:
                        n = failure.step
                        slave = units[unit_names[failure.op.unit]].slave
                        slave.time = t0 + n * h
                        slave._check(failure.status, failure.function)  # raises FMIError
                    n += m
            while not stopped:
                t = t0 + n * h
                for m, out in manips:
                    m.apply(n, t, out)
                for src, idx, buf, fn, args, slave, fname in exchange:
                    if src is not None:
                        take(src, idx, out=buf)
                    st = fn(*args)
                    if st:
                        slave._check(st, fname)
                reason = None
                for obs in observers:
                    r = obs.observe(n, t, values)
                    if r and reason is None:
                        reason, report.stopped_by = r, obs.name
                if reason is not None or n >= n_steps:
                    report.stop_reason = reason
                    break
                for slave, raw, reads in stepping:
                    if raw is None:
                        slave.do_step(t, h)
                    else:
                        st = raw[0](raw[1], t, h, 1)
                        if st:
                            slave.time = t
                            slave._check(st, "fmi2DoStep")
                    for fn, args, fname in reads:
                        st = fn(*args)
                        if st:
                            slave._check(st, fname)
                n += 1
        except FMIError as exc:
            report.error = exc
        finally:
            report.steps = n
            report.end_time = t0 + n * h
            report.wall_time_s = _time.perf_counter() - wall0
            for obs in observers:
                try:
                    obs.finish(n, t0 + n * h, values)
                except Exception:
                    if report.error is None:
                        raise
            for u in units.values():
                try:
                    u.slave.terminate()
                except FMIError:
                    pass
        if report.error is not None and on_error == "raise":
            raise report.error
        return report

    def _has(self, name: str) -> bool:
        unit, _, var = name.partition(".")
        s = self.slaves.get(unit)
        return s is not None and var in s.interface.variables


def _raw(accessor) -> tuple:
    """(function, args) of an accessor: the raw ctypes call for FMU slaves, the closure itself otherwise."""
    raw = getattr(accessor, "raw", None)
    return raw if raw is not None else (accessor, ())


# ------------------------------------------------------------------------------------ Simulation
@dataclass
class RunResult:
    """One run: `summary` (JSON-ready dict) and the recorded arrays (`time`, `columns`, `data`)."""

    summary: dict
    time: np.ndarray
    columns: list[str]
    data: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(name) from None

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write time + recorded columns (full precision) to CSV."""
        from pyorchestrate.observers import write_csv

        write_csv(path, self.time, self.columns, self.data)


class Simulation:
    """A system loaded once and run many times: FMUs are extracted and instantiated on the first run and
    reset between runs. Picklable before and after use (FMU handles are dropped and rebuilt in the
    receiving process), so a GA can ship it to worker processes.

        sim = Simulation("systems/normal.ssd", {"controller.K[1]": 300.0})
        res = sim.run(stop=5.0, step=1e-3)               # RunResult
        res2 = sim.run(5.0, 1e-3, overrides={"controller.K[1]": 350.0})
        res.summary["tracking_rms_deg"]["overall"], res["body.q[2]"]
    """

    def __init__(
        self,
        system,
        overrides: Mapping[str, float] | None = None,
        *,
        replace: Mapping[str, str | os.PathLike] | None = None,
        algorithm: str = "gauss-seidel",
        record: Sequence[str] | None = None,
        record_interval: float | None = None,
        metrics: Mapping | None = None,
        input_derivatives: bool = True,
    ):
        from pyorchestrate.system import System

        self.system = system if isinstance(system, System) else System.load(system)
        for unit, path in (replace or {}).items():
            self.system.replace(unit, path)
        for name, value in (overrides or {}).items():
            self.system.set(name, value)
        if algorithm not in ALGORITHMS:
            raise UserError(f"algorithm '{algorithm}': expected one of {', '.join(ALGORITHMS)}")
        self.algorithm = algorithm
        self.record = list(record) if record is not None else None
        self.record_interval = record_interval
        self.metrics = dict(metrics or {})
        self.input_derivatives = input_derivatives
        self._slaves: dict[str, Slave] | None = None

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_slaves"] = None
        return state

    def slaves(self) -> dict[str, Slave]:
        """The instantiated slaves (created on first use)."""
        if self._slaves is None:
            self._slaves = self.system.instantiate()
            if self.input_derivatives and self.algorithm == "gauss-seidel":
                self.system.warn_held_outputs()
        return self._slaves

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

        An FMI error (e.g. the body blew up) ends the run with summary["status"] == "failed" and the
        message in summary["error"] (on_error="raise" raises FMIError instead); a fall ends it with
        status "fell".
        """
        from pyorchestrate.observers import Recorder, default_observers, default_record

        params = self.system.parameters_by_unit(overrides)
        slaves = self.slaves()
        ex = Execution(
            slaves,
            self.system.connection_tuples(),
            algorithm=self.algorithm,
            manipulators=manipulators,
            input_derivatives=self.input_derivatives,
        )
        record = self.record if self.record is not None else default_record(self.system)
        interval = self.record_interval if self.record_interval is not None else step
        recorder = Recorder(record, interval=interval)
        observers = [*default_observers(self.system, **self.metrics), *extra_observers]
        if recorder.requested:
            observers.insert(0, recorder)
        else:
            recorder.time, recorder.data = np.zeros(0), np.zeros((0, 0))
        report = ex.run(stop, step, parameters=params, observers=observers, on_error=on_error)
        summary: dict = {
            "system": str(self.system.path) if self.system.path else self.system.name,
            "algorithm": self.algorithm,
            "input_derivatives": ex.input_derivatives,
            "step": step,
            "stop_time": stop,
            "end_time": report.end_time,
            "steps": report.steps,
        }
        for obs in observers:
            summary.update(obs.summary())
        summary["status"] = "failed" if report.error else ("fell" if summary.get("fell") else "completed")
        # a run can keep its hip up (residuals) while the legs leave the gait: say so
        track = summary.get("tracking_rms_deg")
        overall = track.get("overall") if isinstance(track, dict) else None
        summary["gait_lost"] = bool(overall is not None and overall > GAIT_LOST_DEG)
        summary["error"] = str(report.error) if report.error else None
        simulated = report.end_time
        summary["wall_time_s"] = report.wall_time_s
        summary["realtime_factor"] = simulated / report.wall_time_s if report.wall_time_s > 0 else None
        summary["fmus"] = {
            name: {"source": str(c.path), "sha256": slaves[name].sha256}
            for name, c in self.system.components.items()
        }
        summary["parameters"] = {f"{u}.{k}": v for u, p in params.items() for k, v in p.items()}
        summary.update(_subject_facts(self.system, slaves, summary["parameters"]))
        dropped = {u: v for u, v in getattr(self.system, "dropped_parameters", {}).items() if v}
        if dropped:
            summary["dropped_parameters"] = dropped  # parameter-set values of replaced units, not applied
        summary["fmi_warnings"] = {n: list(s.warnings[-5:]) for n, s in slaves.items() if s.warnings}
        return RunResult(summary, recorder.time, recorder.columns, recorder.data)

    def close(self) -> None:
        """Free every FMU instance (the object stays usable: the next run instantiates again)."""
        for s in (self._slaves or {}).values():
            s.close()
        self._slaves = None

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _subject_facts(system, slaves: Mapping[str, Slave], parameters: Mapping[str, float]) -> dict:
    """`amputation` (which side's ankle is driven by a prosthesis unit) and `speed` (the residual unit's
    forward-velocity reference), so figures and reports need not guess."""
    from pyorchestrate.observers import prosthetic_joints

    joints = prosthetic_joints(system)
    out: dict = {"amputation": "right" if 3 in joints else ("left" if 6 in joints else None), "speed": None}
    if "residual.vRef" in parameters:
        out["speed"] = float(parameters["residual.vRef"])
    elif "residual" in slaves and "vRef" in slaves["residual"].interface.variables:
        try:
            out["speed"] = float(slaves["residual"].get(["vRef"])[0])
        except Exception:  # a foreign residual unit: leave it unknown
            pass
    return out


def default_system_path(name: str) -> Path:
    """The shipped systems/<name>.ssd (checkout or installed package)."""
    from pyorchestrate.resources import shipped

    return shipped("systems") / f"{name}.ssd"
