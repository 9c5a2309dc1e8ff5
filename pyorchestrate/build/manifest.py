"""The build manifest (fmus/manifest.toml) and incremental builds of every FMU it lists.

An FMU is rebuilt only when its stamp changes: a hash of the .mo files the model may depend on, the
converter's own Python files, the C wrapper, the manifest entry and the pinned tool versions.
"""

from __future__ import annotations

import hashlib
import json
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

from pyorchestrate.build import fmu as fmu_mod
from pyorchestrate.build import frontend
from pyorchestrate.errors import BuildError
from pyorchestrate.plain import sha256_file


@dataclass
class Entry:
    """One FMU to build: fmus/<name>.fmu from the Modelica class `model`."""

    name: str
    model: str
    step: float = 1e-4
    stop_time: float = 1.0


def read_manifest(path: Path) -> list[Entry]:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BuildError(f"{path}: build manifest not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise BuildError(f"{path}: invalid TOML: {exc}") from None
    entries = []
    for i, raw in enumerate(data.get("fmu", [])):
        where = f"{path}: [[fmu]] #{i + 1}"
        unknown = set(raw) - {"name", "model", "step", "stop_time"}
        if unknown:
            raise BuildError(
                f"{where}: unknown key(s) {sorted(unknown)}; expected name, model, step, stop_time"
            )
        if "name" not in raw or "model" not in raw:
            raise BuildError(f"{where}: 'name' and 'model' are required")
        step = raw.get("step", 1e-4)
        if not isinstance(step, int | float) or not step > 0:
            raise BuildError(f"{where} ({raw['name']}): 'step' must be a number > 0, got {step!r}")
        entries.append(Entry(raw["name"], raw["model"], float(step), float(raw.get("stop_time", 1.0))))
    names = [e.name for e in entries]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise BuildError(f"{path}: duplicate FMU name(s) {sorted(dup)}")
    if not entries:
        raise BuildError(f"{path}: no [[fmu]] entries")
    return entries


#: sha256 of the converter (kept here for callers of the manifest module)
converter_hash = fmu_mod.converter_hash


def stamp(entry: Entry, deps: list[frontend.SourceFile], converter: str) -> str:
    h = hashlib.sha256(converter.encode())
    h.update(json.dumps(entry.__dict__, sort_keys=True).encode())
    for d in deps:
        h.update(str(d.path.name).encode())
        h.update(d.text.encode())
    return h.hexdigest()


def build_all(
    manifest: Path,
    modelica_dir: Path,
    out_dir: Path,
    names: list[str] | None = None,
    force: bool = False,
    verbose: bool = True,
    dense_jacobian: bool = False,
) -> dict[str, str]:
    """Build the manifest's FMUs into out_dir; returns {name: 'built' | 'up to date'}.

    Stops at the first failing model with a BuildError; FMUs built before stay as they are. dense_jacobian:
    every FMU with the dense Jacobian (the Body as it was before its mass-matrix path, for comparisons)."""
    entries = read_manifest(manifest)
    if names:
        unknown = set(names) - {e.name for e in entries}
        if unknown:
            raise BuildError(
                f"{manifest}: no FMU named {sorted(unknown)}; known: {[e.name for e in entries]}"
            )
        entries = [e for e in entries if e.name in names]
    sources = frontend.find_sources(modelica_dir)
    converter = converter_hash() + (" dense Jacobian" if dense_jacobian else "")
    stamp_file = out_dir / ".stamps.json"
    stamps = json.loads(stamp_file.read_text()) if stamp_file.exists() else {}
    status = {}
    for e in entries:
        deps = frontend.dependencies(sources, e.model)
        s = stamp(e, deps, converter)
        target = out_dir / f"{e.name}.fmu"
        # the stamp also records the FMU's own hash: an FMU overwritten by hand is rebuilt
        if not force and target.exists() and stamps.get(e.name) == [s, sha256_file(target)]:
            status[e.name] = "up to date"
            if verbose:
                print(f"{e.name}: up to date")
            continue
        t0 = time.perf_counter()
        fmu_mod.build_fmu(
            deps,
            e.model,
            target,
            ident=e.name,
            step=e.step,
            stop_time=e.stop_time,
            verbose=verbose,
            dense_jacobian=dense_jacobian,
        )
        stamps[e.name] = [s, sha256_file(target)]
        stamp_file.write_text(json.dumps(stamps, indent=1, sort_keys=True))
        status[e.name] = "built"
        if verbose:
            print(f"{e.name}: built {target} in {time.perf_counter() - t0:.1f} s")
    return status
