"""Parameter tables with the unit and description each FMU's modelDescription.xml gives its variables, so
a report's parameter reads "body.lThigh[1] = 0.45 m: thigh length" and not a bare number."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from pyorchestrate.cosim.fmi import Interface, read_interface
from pyorchestrate.errors import UserError

if TYPE_CHECKING:
    from pyorchestrate.cosim.system import System


def _interfaces(source: System | str | os.PathLike | Mapping[str, str | os.PathLike]) -> dict[str, Interface]:
    """Each unit's FMU interface from a System, an .ssd/.ssp path or {unit: FMU path}; a unit whose FMU
    cannot be read is left out (its parameters then show no unit or description)."""
    from pyorchestrate.cosim.system import System

    if isinstance(source, Mapping):
        out = {}
        for unit, fmu in source.items():
            try:
                out[str(unit)] = read_interface(fmu)
            except UserError:
                continue
        return out
    system = source if isinstance(source, System) else System.load(Path(source))
    out = {}
    for unit in system.components:
        try:
            out[unit] = system.interface(unit)
        except UserError:
            continue
    return out


def fmu_sources(summary: Mapping) -> dict[str, str]:
    """{unit: FMU path} of a run summary's `fmus` entry (the files the run used), where they still exist."""
    out = {}
    for unit, info in (summary.get("fmus") or {}).items():
        src = info.get("source") if isinstance(info, Mapping) else None
        if src and Path(str(src)).is_file():
            out[str(unit)] = str(src)
    return out


def parameter_rows(
    source: System | str | os.PathLike | Mapping[str, str | os.PathLike], values: Mapping[str, object]
) -> list[dict[str, object]]:
    """One row per parameter {"parameter", "value", "unit", "description"} for `values` keyed unit.variable,
    unit and description from the unit's FMU (`source`: a System, an .ssd/.ssp path or {unit: FMU path})."""
    interfaces = _interfaces(source)
    rows = []
    for name, value in values.items():
        unit, _, var = str(name).partition(".")
        v = interfaces[unit].variables.get(var) if unit in interfaces else None
        rows.append(
            {
                "parameter": str(name),
                "value": value,
                "unit": (v.unit if v is not None else None) or "",
                "description": (v.description if v is not None else None) or "",
            }
        )
    return rows
