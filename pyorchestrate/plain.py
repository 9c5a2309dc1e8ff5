"""Plain data for files: one JSON conversion (numpy scalars and arrays, paths, tuples) and one file hash,
used by every writer of summaries, results and caches."""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path
from typing import Any


def plain(obj: Any, *, nan: bool = False) -> Any:
    """`obj` as JSON types: dict keys as strings, tuples and arrays as lists, numpy scalars as Python
    numbers, paths and other objects as strings; a non-finite float becomes None unless `nan` keeps it."""
    if isinstance(obj, dict):
        return {str(k): plain(v, nan=nan) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v, nan=nan) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, str):  # numpy arrays and scalars
        return plain(obj.tolist(), nan=nan)
    if isinstance(obj, bool) or obj is None or isinstance(obj, str | int):
        return obj
    if isinstance(obj, float):
        return obj if nan or math.isfinite(obj) else None
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def sha256_file(path: str | os.PathLike) -> str:
    """SHA-256 hex digest of a file's bytes (FMU and source identity for caches and result metadata)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
