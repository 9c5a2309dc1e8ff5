"""The plan of one run (libcosim's execution plan): the value-slot layout and the FMI calls at each
communication point (`exchange`, in the algorithm's order) and per step (`advance`: each doStep and the
reads the algorithm puts after it). `make_plan` follows what the Algorithm object says (order, read
placement, input derivatives) and branches on no algorithm; `pyorchestrate.cosim.execution` runs a plan
in its Python loop or in the compiled loop, with the same calls in the same order.

Input interpolation and extrapolation (`input_derivative`) are described in the execution module.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from pyorchestrate.cosim.algorithms import Algorithm, ConnectionTuple, Reads
from pyorchestrate.cosim.fmi import Interface, Slave
from pyorchestrate.cosim.manipulators import Manipulator
from pyorchestrate.cosim.native import OP_EXTRAP, OP_GET, OP_GETDER, OP_SET, OP_SETDER, OP_STEP
from pyorchestrate.errors import UserError


def input_derivative(src: Interface, dst: Interface, extrapolate: bool) -> str | None:
    """The derivative an interpolating destination gets for a connection src -> dst: "output" (the source's
    fmi2GetRealOutputDerivatives), "extrapolated" (estimated from the source's last two values) or None
    (the input is held over each step)."""
    if not dst.can_interpolate_inputs:
        return None
    if src.max_output_derivative_order >= 1:
        return "output"
    return "extrapolated" if extrapolate else None


@dataclass
class Call:
    """One FMI call of a plan: `kind` (native OP_*) on `unit` for variables `names`; `slots` are the
    value-vector positions read from (set) or written to (get)."""

    kind: int
    unit: str
    names: list[str] = field(default_factory=list)
    slots: list[int] = field(default_factory=list)


@dataclass
class Plan:
    """What one run executes: the slot layout and the FMI calls at each communication point (`exchange`)
    and per step (`advance`: each unit's doStep followed by its reads). The value vector holds `nslots`
    exchanged values, then `nhist` previous values of extrapolated outputs (NaN at the start of a run)."""

    units: list[str]
    slots: dict[str, int]
    nslots: int
    manip_slices: list[slice]
    exchange: list[Call]
    advance: list[Call]
    nhist: int = 0


@dataclass
class _Unit:
    inputs: list[str] = field(default_factory=list)  # driven inputs (connected or manipulated)
    input_src: list[int] = field(default_factory=list)  # their source slots
    states: list[str] = field(default_factory=list)  # outputs that depend on no driven input
    rest: list[str] = field(default_factory=list)  # feedthrough outputs + extra variables
    d_inputs: list[str] = field(default_factory=list)  # inputs interpolated with their source's derivative
    d_src: list[int] = field(default_factory=list)
    d_out: bool = False  # some consumer interpolates this unit's outputs: read their derivatives too
    slot: dict[str, int] = field(default_factory=dict)  # its read variables -> their value slots


def _manipulated_inputs(manipulators: Sequence[Manipulator]) -> dict[tuple[str, str], tuple[int, int]]:
    """(unit, input) -> (manipulator, column) for every manipulated input; one manipulator per input."""
    cols: dict[tuple[str, str], tuple[int, int]] = {}
    for mi, m in enumerate(manipulators):
        for ci, tgt in enumerate(m.targets):
            unit, _, var = tgt.partition(".")
            if (unit, var) in cols:
                raise UserError(f"input '{tgt}' is driven by two manipulators")
            cols[(unit, var)] = (mi, ci)
    return cols


def _read_variables(
    slaves: Mapping[str, Slave],
    conns: Sequence[ConnectionTuple],
    manip_cols: Mapping[tuple[str, str], tuple[int, int]],
    extra: Sequence[str],
) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """(unit -> the outputs read from it: connected, then observed; unit -> the other observed variables:
    parameters, undriven inputs), each in the order asked."""
    needed: dict[str, list[str]] = {n: [] for n in slaves}
    others: dict[str, list[str]] = {n: [] for n in slaves}
    for su, sv, _, _ in conns:
        if sv not in needed[su]:
            needed[su].append(sv)
    for name in extra:
        unit, _, var = name.partition(".")
        s = slaves.get(unit)
        if s is None or var not in s.interface.variables:
            raise UserError(f"observed variable '{name}': no such unit or variable")
        if s.interface.variables[var].causality == "output":
            if var not in needed[unit]:
                needed[unit].append(var)
        elif (
            var not in others[unit]
            and (unit, var) not in manip_cols
            and not any(c[2] == unit and c[3] == var for c in conns)
        ):
            others[unit].append(var)
    return needed, others


def _interpolated_inputs(
    slaves: Mapping[str, Slave],
    conns: Sequence[ConnectionTuple],
    units: Mapping[str, _Unit],
    slots: Mapping[str, int],
    first_free: int,
    extrapolate: bool,
) -> dict[int, int]:
    """Wire the input derivatives (see input_derivative); returns slot of an extrapolated output -> slot of
    its previous value (from `first_free` on)."""
    hist: dict[int, int] = {}
    for su, sv, du, dv in conns:
        kind = input_derivative(slaves[su].interface, slaves[du].interface, extrapolate)
        if kind is None:
            continue
        src_slot = slots[f"{su}.{sv}"]
        units[du].d_inputs.append(dv)
        units[du].d_src.append(src_slot)
        if kind == "output":
            units[su].d_out = True
        elif src_slot not in hist:
            hist[src_slot] = first_free + len(hist)
    return hist


def make_plan(
    slaves: Mapping[str, Slave],
    connections: Sequence[ConnectionTuple],
    alg: Algorithm,
    manipulators: Sequence[Manipulator],
    input_derivatives: bool,
    extra: Sequence[str],
    *,
    extrapolate: bool = True,
) -> Plan:
    """Slots, per-unit read/write groups and the calls in the algorithm's order, its reads where the
    algorithm places them; `extrapolate`: estimate the derivatives that sources without output derivatives
    cannot give (see input_derivative)."""
    manip_cols = _manipulated_inputs(manipulators)
    conns = [c for c in connections if (c[2], c[3]) not in manip_cols]
    units = {name: _Unit() for name in slaves}
    driven: dict[str, set[str]] = {n: set() for n in units}
    for _, _, du, dv in conns:
        driven[du].add(dv)
    for du, dv in manip_cols:
        driven[du].add(dv)

    def is_ft(unit: str, var: str) -> bool:
        return any(d in driven[unit] for d in slaves[unit].interface.depends_on_inputs(var))

    outputs, others = _read_variables(slaves, conns, manip_cols, extra)
    slots: dict[str, int] = {}
    k = 0
    for name, u in units.items():  # per unit: states, then feedthrough outputs and extra variables
        u.states = [v for v in outputs[name] if not is_ft(name, v)]
        u.rest = [v for v in outputs[name] if is_ft(name, v)] + others[name]
        for v in u.states + u.rest:
            u.slot[v] = slots[f"{name}.{v}"] = k
            k += 1
    manip_slices = []
    for m in manipulators:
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
    hist: dict[int, int] = {}  # slot of an extrapolated output -> slot of its previous value
    if input_derivatives and alg.supports_input_derivatives:
        hist = _interpolated_inputs(slaves, conns, units, slots, k, extrapolate)
    order = alg.order(list(units), conns, is_ft)
    placed = alg.place_reads(order, conns, is_ft, {n: (u.states, u.rest) for n, u in units.items()})
    exchange, advance = _calls(units, order, placed, hist, {s: n for n, s in reversed(slots.items())})
    return Plan(list(units), slots, k, manip_slices, exchange, advance, len(hist))


def _calls(
    units: Mapping[str, _Unit],
    order: Sequence[str],
    placed: Mapping[str, Reads],
    hist: Mapping[int, int],
    slot_name: Mapping[int, str],
) -> tuple[list[Call], list[Call]]:
    """The exchange calls (in the algorithm's order) and the advance calls (each doStep and its reads)."""

    def reads(name: str, groups: list[list[str]]) -> list[Call]:
        u, out = units[name], []
        for names in filter(None, groups):
            sl = [u.slot[v] for v in names]
            if sl != list(range(sl[0], sl[0] + len(sl))):  # one FMI call reads one run of slots
                raise ValueError(f"{name}: a read of {names} is not one of the algorithm's read groups")
            out.append(Call(OP_GET, name, list(names), sl))
            if u.d_out:
                out.append(Call(OP_GETDER, name, list(names), sl))
        return out

    exchange: list[Call] = []
    estimated: set[int] = set()
    for name in order:
        u = units[name]
        if u.inputs:
            exchange.append(Call(OP_SET, name, list(u.inputs), list(u.input_src)))
        new = [s for s in dict.fromkeys(u.d_src) if s in hist and s not in estimated]
        if new:  # each extrapolated output once per communication point, before its first consumer
            estimated.update(new)
            exchange.append(Call(OP_EXTRAP, name, [slot_name[s] for s in new], new + [hist[s] for s in new]))
        if u.d_inputs:
            exchange.append(Call(OP_SETDER, name, list(u.d_inputs), list(u.d_src)))
        exchange += reads(name, placed[name].in_exchange)
    advance: list[Call] = []
    for name in units:
        advance.append(Call(OP_STEP, name))
        advance += reads(name, placed[name].after_step)
    return exchange, advance
