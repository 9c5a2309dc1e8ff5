"""A co-simulation system: components (FMUs by name), connections and parameter values, from SSP 1.0.

    system = System.load("systems/amputee_right.ssd")
    system.replace("sach", "fmus/LinearSpring.fmu")    # interface checked, every mismatch listed
    system.set("sach.k", 250.0)                         # unit.variable, checked against the FMU
    system.check()                                      # every connection and parameter, before any run
    slaves = system.instantiate()                       # {name: FmuSlave}, for cosim.Execution

Parameters are applied in SSP order: the component's ParameterBindings (.ssv files, later ones win),
then values given with `set`. FMU paths in the .ssd are relative to the .ssd file; a `../fmus/X.fmu` that
is not there is the project FMU wherever `pyorchestrate build` put it (pyorchestrate.resources, through
the core's pyorchestrate.cosim.paths hook).
`System.load` also reads `.ssp` archives (unpacked into a temporary folder the System owns; removed when
the last copy of it is garbage collected or at exit) and a bare shipped name (`systems/normal.ssd` from any
folder, or `normal`).
"""

from __future__ import annotations

import copy
import math
import os
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from pyorchestrate.cosim import paths
from pyorchestrate.cosim.fmi import FmuSlave, Interface, Variable, read_interface
from pyorchestrate.cosim.plan import input_derivative
from pyorchestrate.cosim.ssp import (
    Ssd,
    SsdBinding,
    SsdComponent,
    SsdConnection,
    SsdConnector,
    connector_kinds,
    parse_value,
    read_ssd,
    write_ssd,
)
from pyorchestrate.errors import UserError, did_you_mean

SETTABLE = ("parameter", "input")


def settable(v: Variable) -> bool:
    """May be given a value before initialisation: a parameter, an input, or a variable with an exact or
    approximate start value (a state output's initial value, e.g. the body's q[2])."""
    if v.variability == "constant" or v.causality == "independent":
        return False
    return v.causality in SETTABLE or v.initial in ("exact", "approx")


def warn(message: str) -> None:
    """A one-line warning on stderr (what the command line shows; tests read it with capsys)."""
    print(f"warning: {message}", file=sys.stderr)


class Connection(NamedTuple):
    """start_element.start_connector → end_element.end_connector (an output feeding an input)."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self) -> str:
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class Component:
    """One unit: its FMU (`source` as written in the .ssd, `path` resolved) and parameter values."""

    name: str
    source: str
    path: Path
    bindings: list[SsdBinding] = field(default_factory=list)
    overrides: dict[str, float] = field(default_factory=dict)
    connectors: list[SsdConnector] = field(default_factory=list)

    @property
    def parameters(self) -> dict[str, float]:
        """Effective values: bindings in order, then overrides."""
        out: dict[str, float] = {}
        for b in self.bindings:
            out.update(b.values)
        out.update(self.overrides)
        return out


def split_name(qualified: str, where: str = "") -> tuple[str, str]:
    """ "unit.variable" → (unit, variable); the variable may itself contain dots or brackets."""
    unit, dot, var = qualified.partition(".")
    if not dot or not unit or not var:
        raise UserError(f"{where}'{qualified}': expected unit.variable (e.g. controller.K[1])")
    return unit, var


class System:
    """Components by name, connections, parameter values; loaded from / saved to SSP 1.0."""

    def __init__(self, name: str, path: Path | None = None):
        self.name = name
        self.path = path
        self.components: dict[str, Component] = {}
        self.connections: list[Connection] = []
        self.start_time: float = 0.0
        self.stop_time: float | None = None
        self.description: str | None = None
        #: the .ssd's own annotations (type -> attributes), kept and written back; a domain layer reads its own
        self.annotations: dict[str, dict[str, str]] = {}
        self._interfaces: dict[str, Interface] = {}
        self.dropped_parameters: dict[str, list[str]] = {}  # per replaced unit: old parameter-set entries
        self.dropped_connections: dict[str, list[str]] = {}  # per replaced unit: optional inputs it lacks
        self.ssd_file: Path | None = path  # the .ssd read (inside the unpacked archive for an .ssp)
        self._archive = None  # the unpacked .ssp folder this system's FMUs live in (owned, cleaned up)

    # ------------------------------------------------------------------------------- load / save
    @classmethod
    def load(cls, path: str | os.PathLike) -> System:
        """Read an .ssd (or an .ssp archive) and its .ssv parameter sets; checks that every component and
        connection is sane. A name that is no local file but a shipped system resolves to that one."""
        path = paths.find_system(path)
        archive = None
        if path.suffix.lower() == ".ssp":
            from pyorchestrate.cosim.ssp import unpack_ssp

            archive = unpack_ssp(path)
            ssd_file = archive.path / "SystemStructure.ssd"
        elif path.suffix.lower() == ".ssd":
            ssd_file = path
        else:
            raise UserError(f"{path}: expected an SSP system structure file (.ssd) or an SSP archive (.ssp)")
        ssd = read_ssd(ssd_file)
        sysobj = cls(ssd.name, path.resolve())
        sysobj._archive = archive
        sysobj.ssd_file = ssd_file.resolve()
        sysobj.description = ssd.description
        sysobj.start_time = ssd.start_time or 0.0
        sysobj.stop_time = ssd.stop_time
        sysobj.annotations = {k: dict(v) for k, v in ssd.annotations.items()}
        for c in ssd.components:
            sysobj.components[c.name] = Component(
                name=c.name,
                source=c.source,
                path=paths.resolve_fmu_source(ssd_file.parent, c.source),
                bindings=c.bindings,
                connectors=c.connectors,
            )
        for c in ssd.connections:
            for el in (c.start_element, c.end_element):
                if el not in sysobj.components:
                    raise UserError(
                        f"{path}: connection {c.start_element}.{c.start_connector} -> "
                        f"{c.end_element}.{c.end_connector} names unknown component '{el}'"
                    )
            sysobj.connections.append(
                Connection(c.start_element, c.start_connector, c.end_element, c.end_connector)
            )
        return sysobj

    def to_ssd(self, ssv_prefix: str | None = None) -> Ssd:
        """The SSP structure of this system; parameters go to one .ssv per component (`<prefix>_<unit>.ssv`)."""
        prefix = ssv_prefix or self.name
        comps = []
        for c in self.components.values():
            values = c.parameters
            bindings = [SsdBinding(source=f"{prefix}_{c.name}.ssv", values=values)] if values else []
            connectors = list(c.connectors) or self._connectors_for(c.name)
            comps.append(SsdComponent(name=c.name, source=c.source, connectors=connectors, bindings=bindings))
        conns = [SsdConnection(*c) for c in self.connections]
        notes = {k: dict(v) for k, v in self.annotations.items()}
        return Ssd(self.name, comps, conns, self.start_time, self.stop_time, self.description, notes)

    def _connectors_for(self, unit: str) -> list[SsdConnector]:
        return [SsdConnector(n, k) for n, k in connector_kinds(self.connections, unit).items()]

    def save(self, path: str | os.PathLike, ssv_prefix: str | None = None) -> None:
        """Write the .ssd and its .ssv files; FMU sources are rewritten relative to the new location."""
        path = Path(path).resolve()
        clone = copy.deepcopy(self)
        for c in clone.components.values():
            c.source = os.path.relpath(c.path, path.parent)
        write_ssd(clone.to_ssd(ssv_prefix or path.stem), path)

    def export_ssp(self, path: str | os.PathLike) -> None:
        """Write a self-contained .ssp of the system as it stands (replacements and set values included):
        the FMUs and one parameter set (.ssv) per unit with its effective values, referenced from the
        .ssd's ParameterBindings."""
        from pyorchestrate.cosim.ssp import write_ssp

        write_ssp(self.to_ssd(), {n: c.path for n, c in self.components.items()}, path)

    def copy(self) -> System:
        """An independent copy (parameters, replacements); interfaces are shared read-only data."""
        return copy.deepcopy(self)

    # ---------------------------------------------------------------------------- interfaces
    def interface(self, unit: str) -> Interface:
        """The unit's FMU interface (modelDescription.xml), read once."""
        comp = self._component(unit)
        itf = self._interfaces.get(unit)
        if itf is None or Path(itf.source) != comp.path:
            if not comp.path.is_file():
                where = f"{self.path}: " if self.path else ""
                raise UserError(
                    f"{where}component '{unit}': FMU {comp.path} not found (build it: pyorchestrate build)"
                )
            itf = read_interface(comp.path)
            self._interfaces[unit] = itf
        return itf

    def _component(self, unit: str) -> Component:
        try:
            return self.components[unit]
        except KeyError:
            raise UserError(
                f"{self.path or self.name}: unknown unit '{unit}'{did_you_mean(unit, self.components)} "
                f"(units: {', '.join(self.components)})"
            ) from None

    def check(self) -> None:
        """Raise UserError listing every problem: missing FMUs, bad connections, unknown/non-finite parameters."""
        problems: list[str] = []
        for unit in self.components:
            try:
                self.interface(unit)
            except UserError as exc:  # the message below is prefixed with the system's path once
                text = str(exc)
                problems.append(text.removeprefix(f"{self.path}: ") if self.path else text)
        ok = {u for u in self.components if u in self._interfaces}
        for c in self.connections:
            for unit, var, want in (
                (c.start_element, c.start_connector, "output"),
                (c.end_element, c.end_connector, "input"),
            ):
                if unit not in ok:
                    continue
                v = self._interfaces[unit].variables.get(var)
                if v is None:
                    hint = did_you_mean(var, self._interfaces[unit].variables)
                    problems.append(f"connection {c}: unit '{unit}' has no variable '{var}'{hint}")
                elif v.causality != want:
                    problems.append(f"connection {c}: '{unit}.{var}' is {v.causality}, expected {want}")
        ends: dict[tuple[str, str], Connection] = {}
        for c in self.connections:
            key = (c.end_element, c.end_connector)
            if key in ends:
                problems.append(
                    f"input {c.end_element}.{c.end_connector} is connected twice ({ends[key]}; {c})"
                )
            ends[key] = c
        for unit in ok:
            for name, value in self.components[unit].parameters.items():
                p = self._param_problem(unit, name, value)
                if p:
                    problems.append(p)
        if problems:
            raise UserError(f"{self.path or self.name}: " + "; ".join(problems))

    def _param_problem(self, unit: str, var: str, value: float) -> str | None:
        itf = self.interface(unit)
        v = itf.variables.get(var)
        if v is None:
            hint = did_you_mean(var, itf.variables)
            return f"unit '{unit}' ({Path(itf.source).name}) has no variable '{var}'{hint}"
        if not settable(v):
            return f"'{unit}.{var}' is {v.causality} ({v.initial or 'no initial'}), expected a parameter, input or start value"
        if v.variability == "constant":
            return f"'{unit}.{var}' is a constant and cannot be set"
        if not isinstance(value, int | float) or not math.isfinite(value):
            return f"'{unit}.{var}' = {value!r}, expected a finite number"
        unit_txt = f" {v.unit}" if v.unit else ""
        if v.min is not None and value < v.min:
            return f"'{unit}.{var}' = {value:g}, below its minimum {v.min:g}{unit_txt} (FMU {Path(itf.source).name})"
        if v.max is not None and value > v.max:
            return f"'{unit}.{var}' = {value:g}, above its maximum {v.max:g}{unit_txt} (FMU {Path(itf.source).name})"
        return None

    # ------------------------------------------------------------------------------- editing
    def set(self, qualified: str, value: float | str) -> None:
        """Set "unit.variable" (a parameter or an input's start value) for every later run; checked now."""
        unit, var = split_name(qualified)
        self._component(unit)
        v = parse_value(value, f"'{qualified}'") if isinstance(value, str) else value
        p = self._param_problem(unit, var, v)
        if p:
            raise UserError(p)
        self.components[unit].overrides[var] = float(v)

    def parameters_by_unit(self, overrides: Mapping[str, float] | None = None) -> dict[str, dict[str, float]]:
        """{unit: {variable: value}} for a run: the system's values plus `overrides` ("unit.var")."""
        out = {name: c.parameters for name, c in self.components.items()}
        for qualified, value in (overrides or {}).items():
            unit, var = split_name(qualified)
            self._component(unit)
            v = float(value)
            p = self._param_problem(unit, var, v)
            if p:
                raise UserError(p)
            out[unit][var] = v
        return out

    def optional_inputs(self, unit: str) -> set[str]:
        """The unit's inputs a replacement FMU may lack, as the system file declares them (input connectors
        with the ssp.OPTIONAL_INPUT annotation)."""
        return {c.name for c in self._component(unit).connectors if c.kind == "input" and c.optional}

    def replace(self, unit: str, fmu_path: str | os.PathLike, *, optional_inputs: Iterable[str] = ()) -> None:
        """Swap the unit's FMU after checking the new interface against the old one and the system's use
        of it: every connected variable must exist with the same causality, variability and unit, every
        parameter the user set (overrides) must exist. All mismatches are listed in one UserError; nothing
        changes then. Values from the system's parameter sets (.ssv bindings) were written for the old FMU:
        those the new FMU has are kept, the others are dropped and listed in `dropped_parameters[unit]`.
        A connected input the system file declares optional (`optional_inputs(unit)`, e.g. a foot-load
        sensor signal only some ankle units use) or the caller names in `optional_inputs` that the new FMU
        lacks is not a mismatch: its connections are removed and listed in `dropped_connections[unit]`."""
        comp = self._component(unit)
        new_path = paths.locate_fmu(fmu_path)
        new = read_interface(new_path)
        old: Interface | None = None
        if comp.path.is_file():
            old = self.interface(unit)
        problems: list[str] = []
        undeclared: list[str] = []
        used = connector_kinds(self.connections, unit)
        optional_missing: list[str] = []
        optional = self.optional_inputs(unit) | set(optional_inputs)
        for var, want in used.items():
            nv = new.variables.get(var)
            if nv is None:
                if want == "input" and var in optional:
                    optional_missing.append(var)
                else:
                    problems.append(f"missing {want} '{var}'")
                continue
            ov = old.variables.get(var) if old else None
            want_causality = ov.causality if ov else want
            if nv.causality != want_causality:
                problems.append(f"'{var}' is {nv.causality}, expected {want_causality}")
            if ov is not None:
                if nv.variability != ov.variability:
                    problems.append(f"'{var}' has variability {nv.variability}, expected {ov.variability}")
                if nv.unit is None or ov.unit is None:
                    if nv.unit != ov.unit:  # one side declares no unit: accepted, with a warning
                        undeclared.append(f"'{var}' ({nv.unit or ov.unit})")
                elif nv.unit != ov.unit:
                    problems.append(f"'{var}' has unit '{nv.unit}', expected '{ov.unit}'")
                if nv.type != ov.type:
                    problems.append(f"'{var}' is {nv.type}, expected {ov.type}")
        for var in comp.overrides:
            nv = new.variables.get(var)
            if nv is None:
                problems.append(f"parameter '{var}' (set in the system) does not exist")
            elif not settable(nv):
                problems.append(
                    f"'{var}' (set in the system) is {nv.causality}, expected a parameter or start value"
                )
        if problems:
            raise UserError(
                f"cannot replace unit '{unit}' with {new_path.name}: {len(problems)} interface mismatch(es): "
                + "; ".join(problems)
            )
        if undeclared:
            warn(
                f"{unit}: {new_path.name} declares no unit for {', '.join(undeclared)} where "
                f"{'the other FMU' if old else 'the system'} does; taken as the same unit"
            )
        dropped: list[str] = []
        kept_bindings = []
        for b in comp.bindings:
            keep = {k: v for k, v in b.values.items() if k in new.variables and settable(new.variables[k])}
            dropped += [k for k in b.values if k not in keep]
            kept_bindings.append(SsdBinding(source=b.source, values=keep, prefix=b.prefix))
        comp.bindings = kept_bindings
        self.dropped_parameters[unit] = sorted(set(dropped))
        gone = [c for c in self.connections if c.end_element == unit and c.end_connector in optional_missing]
        self.connections = [c for c in self.connections if c not in gone]
        comp.connectors = [c for c in comp.connectors if c.name not in optional_missing]
        self.dropped_connections[unit] = [str(c) for c in gone]
        comp.path = new_path
        base = self.ssd_file.parent if self.ssd_file else None
        comp.source = os.path.relpath(new_path, base) if base else str(new_path)
        self._interfaces[unit] = new

    # ------------------------------------------------------------------------------- running
    def connection_tuples(self) -> list[tuple[str, str, str, str]]:
        return [tuple(c) for c in self.connections]

    def instantiate(self) -> dict[str, FmuSlave]:
        """Check the system, then extract and instantiate every FMU (one FmuSlave per component)."""
        self.check()
        slaves: dict[str, FmuSlave] = {}
        try:
            for name, comp in self.components.items():
                slaves[name] = FmuSlave(comp.path, name, interface=self.interface(name))
        except Exception:
            for s in slaves.values():
                s.close()
            raise
        return slaves

    def outputs_without_derivatives(self) -> list[str]:
        """Units that feed an input able to interpolate (canInterpolateInputs) but export no output
        derivatives (maxOutputDerivativeOrder 0): with input interpolation on, the master extrapolates
        their outputs (or holds them over each step when extrapolation is off)."""
        units: list[str] = []
        for c in self.connections:
            src, dst = self.interface(c.start_element), self.interface(c.end_element)
            if (
                input_derivative(src, dst, extrapolate=True) == "extrapolated"
                and c.start_element not in units
            ):
                units.append(c.start_element)
        return units

    def warn_outputs_without_derivatives(self, extrapolate: bool) -> None:
        """One warning line per unit of outputs_without_derivatives(), saying what the master does instead."""
        for unit in self.outputs_without_derivatives():
            how = (
                "extrapolated from their last two values over each step (first order: less accurate than "
                "the exact derivatives of the other units)"
                if extrapolate
                else "held constant over each step (extrapolation is off: less accurate than the other "
                "units' interpolated outputs)"
            )
            warn(
                f"{unit}: {self.components[unit].path.name} exports no output derivatives; its outputs are {how}"
            )

    def sha256(self) -> dict[str, str]:
        """SHA-256 of each component's FMU file."""
        from pyorchestrate.cosim.fmi import sha256_file

        return {name: sha256_file(c.path) for name, c in self.components.items()}

    def __repr__(self) -> str:
        return f"System({self.name!r}, units={list(self.components)}, connections={len(self.connections)})"
