"""How the co-simulation core turns the paths it is given into files. The core takes them as they are; an
application may register resolvers (pyorchestrate.resources does, for the project's shipped systems and
wherever its FMUs were built) without the core knowing about it.

    set_resolvers(find_system=..., locate_fmu=...)   # each: Path -> Path
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

_find_system: Callable[[Path], Path] | None = None
_locate_fmu: Callable[[Path], Path] | None = None


def set_resolvers(
    find_system: Callable[[Path], Path] | None = None, locate_fmu: Callable[[Path], Path] | None = None
) -> None:
    """Register how a system name and an FMU path resolve (None keeps the literal behaviour)."""
    global _find_system, _locate_fmu
    _find_system, _locate_fmu = find_system, locate_fmu


def find_system(path: str | os.PathLike) -> Path:
    """The system file a user-given path means (unchanged unless a resolver says otherwise)."""
    return _find_system(Path(path)) if _find_system else Path(path)


def locate_fmu(path: str | os.PathLike) -> Path:
    """The FMU file a path means, absolute."""
    path = Path(path).expanduser()
    return _locate_fmu(path) if _locate_fmu else path.resolve()


def resolve_fmu_source(ssd_dir: str | os.PathLike, source: str) -> Path:
    """The FMU an .ssd component's `source` (relative to the .ssd's folder) means."""
    return locate_fmu(Path(ssd_dir) / source)
