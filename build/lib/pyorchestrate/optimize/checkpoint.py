"""Checkpoints: the whole optimiser state pickled with the standard library, written atomically.

pymoo 0.6.2 objects pickle except for module-level functions wrapped by `@default_random_state` (their
wrappers are local closures, e.g. the GA's tournament comparison). The pickler below stores those by
module and name instead, so a GA with its population, RNG and counters pickles without dill.
The problem's runner/cache are excluded by the problem itself (see problem.py).
"""

from __future__ import annotations

import importlib
import io
import os
import pickle
import sys
import types
from pathlib import Path
from typing import Any

FORMAT_VERSION = 1


def _local_function_index() -> dict[int, tuple[str, str]]:
    """id -> (module, name) for module attributes of pymoo that are local closures (decorated functions)."""
    index: dict[int, tuple[str, str]] = {}
    for modname, mod in list(sys.modules.items()):
        if not (modname == "pymoo" or modname.startswith("pymoo.")) or mod is None:
            continue
        for attr, val in list(vars(mod).items()):
            if isinstance(val, types.FunctionType) and "<locals>" in val.__qualname__:
                index.setdefault(id(val), (modname, attr))
    return index


def _load_attr(module: str, name: str) -> Any:
    """Unpickling side of the reducer: the module attribute by name."""
    return getattr(importlib.import_module(module), name)


class _Pickler(pickle.Pickler):
    def __init__(self, file: io.BytesIO) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self._index = _local_function_index()

    def reducer_override(self, obj: Any) -> Any:
        if isinstance(obj, types.FunctionType):
            ref = self._index.get(id(obj))
            if ref is not None:
                return _load_attr, ref
        return NotImplemented


def dumps(obj: Any) -> bytes:
    """Pickle bytes of obj (pymoo's decorated functions stored by reference)."""
    buf = io.BytesIO()
    _Pickler(buf).dump(obj)
    return buf.getvalue()


def save(path: str | Path, state: dict[str, Any]) -> None:
    """Write state atomically (temporary file, fsync, rename): a kill leaves the old or the new file."""
    path = Path(path)
    blob = dumps({"format": FORMAT_VERSION, **state})
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(blob)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def load(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint written by save()."""
    with open(path, "rb") as fh:
        state = pickle.load(fh)
    if not isinstance(state, dict) or state.get("format") != FORMAT_VERSION:
        raise ValueError(f"{path}: not a checkpoint of this version")
    return state
