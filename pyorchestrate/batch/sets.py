"""Parameter sets: the names checked against the system before any run, and the CSV file format (one
column per `unit.parameter`, one row per set) with one-line errors naming the file, row and column."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pyorchestrate import limits
from pyorchestrate.errors import UserError


def name_problem(system: Any, name: str) -> str | None:
    """Why `name` is not a settable `unit.variable` of the system (None when it is)."""
    from pyorchestrate.cosim.system import settable

    unit, dot, var = name.partition(".")
    if not dot or not unit or not var:
        return "expected unit.parameter (e.g. sach.stiffness)"
    if unit not in system.components:
        return f"the system has no unit '{unit}' (units: {', '.join(system.components)})"
    itf = system.interface(unit)
    v = itf.variables.get(var)
    if v is None:
        return f"unit '{unit}' ({Path(itf.source).name}) has no variable '{var}'"
    if not settable(v) or v.variability == "constant":
        return f"'{name}' is {v.causality} ({v.variability}), not a parameter or start value"
    return None


def check_names(system: Any, sets: Iterable[dict[str, float]]) -> None:
    """A one-line UserError for the first name in any set that the system does not have (a typo fails
    the batch before it starts; a value the system refuses fails only its own run)."""
    seen: set[str] = set()
    for i, s in enumerate(sets):
        for name in s:
            if name in seen:
                continue
            problem = name_problem(system, name)
            if problem:
                raise UserError(f"parameter set {i}: {name}: {problem}")
            seen.add(name)


def read_sets(path: str | Path, system: Any) -> list[dict[str, float]]:
    """The parameter sets of a CSV file: a header of `unit.parameter` names, then one row of finite
    numbers per set. Rows are counted as lines of the file (the header is row 1)."""
    path = Path(path)
    try:
        rows = limits.read_csv(path, "a parameter-set CSV")
    except FileNotFoundError:
        raise UserError(f"{path}: file not found (expected a CSV of parameter sets)") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise UserError(f"{path}: cannot be read as CSV ({exc})") from None
    numbered = [(n, row) for n, row in enumerate(rows, start=1) if any(c.strip() for c in row)]
    if not numbered:
        raise UserError(f"{path}: empty; expected a header row of unit.parameter names and one row per set")
    header_row, header = numbered[0]
    names = [c.strip() for c in header]
    where = f"{path}: row {header_row}"
    for col, name in enumerate(names, start=1):
        if not name:
            raise UserError(f"{where}, column {col}: empty name; expected unit.parameter")
        if names.index(name) != col - 1:
            raise UserError(f"{where}, column {col} '{name}': named twice")
        problem = name_problem(system, name)
        if problem:
            raise UserError(f"{where}, column {col} '{name}': {problem}")
    sets: list[dict[str, float]] = []
    for n, row in numbered[1:]:
        if len(row) != len(names):
            raise UserError(f"{path}: row {n}: {len(row)} cells, the header has {len(names)} columns")
        values: dict[str, float] = {}
        for col, (name, cell) in enumerate(zip(names, row, strict=True), start=1):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise UserError(
                    f"{path}: row {n}, column {col} '{name}': expected a finite number, got {cell.strip()!r}"
                )
            values[name] = value
        sets.append(values)
    if not sets:
        raise UserError(f"{path}: only a header row; expected one row per parameter set")
    return sets
