"""Where the shipped files are: the one place that locates modelica/, systems/, scenarios/, the build
manifest, the reference results and the built FMUs, in a checkout or in an installed package.

* In a checkout (the package folder sits next to pyproject.toml and fmus/manifest.toml) everything is the
  checkout's own top-level folder, and FMUs are built into `<checkout>/fmus`.
* Installed (`pip install .` or a wheel), the same folders ship as package data under
  `site-packages/pyorchestrate/{modelica,systems,scenarios,fmus}` (pyproject.toml maps the top-level
  folders there). FMUs are built into the user cache `$XDG_CACHE_HOME/pyorchestrate/fmus` (`~/.cache/...`),
  never into site-packages (so `pip uninstall` leaves nothing of its own behind there, and
  `pyorchestrate build --clean` empties the cache); prebuilt FMUs shipped in the package's `fmus/` are found
  there when the cache has none of that name.
* `PYORCHESTRATE_FMU_DIR` (or `pyorchestrate build --out DIR`) names another folder for the FMUs.

An .ssd that points at `../fmus/X.fmu` (the shipped systems do) resolves to `fmu_dir()/X.fmu`, and a
system or scenario named as in the checkout (`systems/normal.ssd`, `normal`, `scenarios/sach.toml`) that
does not exist as a local file resolves to the shipped one.
"""

from __future__ import annotations

import os
from pathlib import Path

from pyorchestrate.cosim import paths

PACKAGE = Path(__file__).resolve().parent
KINDS = ("modelica", "systems", "scenarios", "fmus")
FMU_DIR_ENV = "PYORCHESTRATE_FMU_DIR"
SUFFIX = {"systems": ".ssd", "scenarios": ".toml"}


def checkout_root() -> Path | None:
    """The source checkout this package runs from, or None when it is installed."""
    root = PACKAGE.parent
    if (root / "pyproject.toml").is_file() and (root / "fmus" / "manifest.toml").is_file():
        return root
    return None


def shipped(kind: str) -> Path:
    """The folder of one kind of shipped file: 'modelica', 'systems', 'scenarios' or 'fmus'."""
    if kind not in KINDS:
        raise ValueError(f"unknown resource kind {kind!r}; expected one of {KINDS}")
    root = checkout_root()
    return (root if root is not None else PACKAGE) / kind


def manifest() -> Path:
    """The build manifest (fmus/manifest.toml)."""
    return shipped("fmus") / "manifest.toml"


def reference_dir() -> Path:
    """Reference results of each FMU (fmus/reference/*.csv)."""
    return shipped("fmus") / "reference"


def user_cache() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pyorchestrate" / "fmus"


def fmu_dir() -> Path:
    """Where FMUs are built and looked up: $PYORCHESTRATE_FMU_DIR, else the checkout's fmus/, else (an
    installed package) the user cache."""
    env = os.environ.get(FMU_DIR_ENV)
    if env:
        return Path(env).expanduser().resolve()
    if checkout_root() is not None:
        return shipped("fmus")
    return user_cache()


def fmu(name: str) -> Path:
    """A project FMU by manifest name (Body, SACHSpring, ...): the one in fmu_dir(), else one shipped
    prebuilt in the installed package's fmus/, else (not built yet) the path in fmu_dir()."""
    built = fmu_dir() / f"{name}.fmu"
    if checkout_root() is not None or built.is_file():
        return built
    prebuilt = PACKAGE / "fmus" / f"{name}.fmu"
    return prebuilt if prebuilt.is_file() else built


def locate_fmu(path: str | os.PathLike) -> Path:
    """An FMU path as given (absolute after resolving) when the file exists; a path `.../fmus/X.fmu` that
    does not exist is the project FMU `fmu_dir()/X.fmu` (wherever the FMUs were built)."""
    path = Path(path).expanduser().resolve()
    if path.is_file():
        return path
    if path.parent.name == "fmus" and path.suffix == ".fmu":
        return fmu(path.stem)
    return path


def resolve_fmu_source(ssd_dir: str | os.PathLike, source: str) -> Path:
    """The FMU an .ssd component's `source` (relative to the .ssd's folder) means; see locate_fmu."""
    return locate_fmu(Path(ssd_dir) / source)


def find(kind: str, name: str | os.PathLike) -> Path:
    """A user-given system/scenario path: the local file when it exists, else the shipped file of that name
    (`systems/normal.ssd`, `normal.ssd` and `normal` all name the shipped normal system); unchanged when
    neither exists, so the caller's 'not found' names what the user typed."""
    path = Path(name)
    if path.exists() or path.is_absolute():
        return path
    parts = path.parts
    if len(parts) == 2 and parts[0] == kind:
        parts = parts[1:]
    if len(parts) != 1:
        return path
    stem = parts[0]
    for cand in (stem, stem + SUFFIX.get(kind, "")):
        shipped_path = shipped(kind) / cand
        if shipped_path.is_file():
            return shipped_path
    return path


def find_system(name: str | os.PathLike) -> Path:
    return find("systems", name)


def find_scenario(name: str | os.PathLike) -> Path:
    return find("scenarios", name)


def system_fmus(*systems: str) -> list[str]:
    """Manifest names of the FMUs the shipped systems (by name, e.g. 'normal') use."""
    from pyorchestrate.cosim.ssp import read_ssd

    names: list[str] = []
    for s in systems:
        for comp in read_ssd(shipped("systems") / f"{s}.ssd").components:
            if Path(comp.source).stem not in names:
                names.append(Path(comp.source).stem)
    return names


def ensure_fmus(names: list[str] | None = None, verbose: bool = False) -> Path:
    """Build the manifest's FMUs into fmu_dir() if they are missing or stale (incremental; nothing to do
    when up to date). Returns the FMU folder."""
    from pyorchestrate.build.manifest import build_all, read_manifest

    out = fmu_dir()
    wanted = names or [e.name for e in read_manifest(manifest())]
    if not all((out / f"{n}.fmu").is_file() for n in wanted):
        print(f"building the FMUs into {out} (once; `pyorchestrate build` rebuilds after edits)", flush=True)
    status = build_all(manifest(), shipped("modelica"), out, names, verbose=verbose)
    built = [n for n, v in status.items() if v == "built"]
    if built:
        print(f"built {', '.join(built)} in {out}", flush=True)
    return out


# the co-simulation core resolves system names and FMU paths through these (imported by the running layer,
# the command line and the optimiser, so every entry point has them)
paths.set_resolvers(find_system=find_system, locate_fmu=locate_fmu)
