"""A system as bytes, for workers that do not share this machine's file system (a Dask cluster): one
self-contained .ssp archive (FMUs, replacements and parameter sets), written once per content into the
receiving process's private temporary folder."""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path
from typing import Any

_UNPACKED: dict[str, Path] = {}  # sha256 of an archive -> its file in this process's private folder


def archive_bytes(system: Any) -> bytes:
    """The system as it stands (`System`, its replacements and set values included) as .ssp bytes."""
    with tempfile.TemporaryDirectory(prefix="pyorch_ship_") as d:
        path = Path(d) / "system.ssp"
        system.export_ssp(path)
        return path.read_bytes()


def archive_file(data: bytes) -> Path:
    """Shipped .ssp bytes as a file of this process (written once per content, removed at exit)."""
    from pyorchestrate.outdir import owned_tempdir

    key = hashlib.sha256(data).hexdigest()
    path = _UNPACKED.get(key)
    if path is None or not path.is_file():
        path = owned_tempdir("shipped") / f"{key[:16]}.ssp"
        path.write_bytes(data)
        _UNPACKED[key] = path
    return path
