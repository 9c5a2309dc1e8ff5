"""Checkpoints: the whole optimiser state pickled with the standard library, signed, written atomically.

A checkpoint is never unpickled unless it is authentic: the file starts with a header and an HMAC-SHA256
of the pickle bytes under a per-user secret key (created on first use, readable by its owner only), and
load() checks the HMAC before it reads a single pickle opcode. A file written by anyone without the key
(a crafted checkpoint.pkl, one copied from another machine or account) is refused with a one-line error.
Even an authentic file goes through a restricted unpickler that builds plain data and only the names of an
explicit allow-list (numpy arrays and generators, pymoo's algorithm parts, the optimiser's own classes), so
resuming never runs code named by the file, touches the file system or loads a library. The key file is
checked (check_key) before an optimisation starts, not at its first checkpoint.

pymoo 0.6.2 objects pickle except for module-level functions wrapped by `@default_random_state` (their
wrappers are local closures, e.g. the GA's tournament comparison). The pickler below stores those by
module and name instead, so a GA with its population, RNG and counters pickles without dill.
The problem's runner/cache are excluded by the problem itself (see problem.py).
"""

from __future__ import annotations

import builtins
import hashlib
import hmac
import importlib
import io
import os
import pickle
import stat
import sys
import time
import types
from pathlib import Path
from typing import Any

from pyorchestrate.errors import UserError

FORMAT_VERSION = 1
MAGIC = b"PYORCHESTRATE-CHECKPOINT 2 hmac-sha256\n"
KEY_ENV = "PYORCHESTRATE_KEY_DIR"  # folder of the signing key (default: the user's config folder)


class CheckpointError(UserError):
    """A checkpoint that is not authentic, not of this version, or not readable (or no key for it)."""


def key_path() -> Path:
    """Where the per-user signing key lives."""
    base = os.environ.get(KEY_ENV)
    if base:
        return Path(base) / "checkpoint.key"
    config = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    return config / "pyorchestrate" / "checkpoint.key"


def signing_key() -> bytes:
    """The per-user secret (32 random bytes), created 0600 in a 0700 folder on first use; a key file that
    others could read or write, or that belongs to someone else, is refused."""
    path = key_path()
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:
            pass
        else:
            with os.fdopen(fd, "wb") as fh:
                fh.write(os.urandom(32))
        st = os.stat(path, follow_symlinks=False)
    except OSError as exc:
        raise CheckpointError(
            f"{path}: cannot create the checkpoint key ({exc.strerror or exc}); set {KEY_ENV} to a private folder"
        ) from None
    if not stat.S_ISREG(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o077:
        raise CheckpointError(f"{path}: the checkpoint key must be a file of yours with mode 0600")
    key = path.read_bytes()
    for _ in range(50):  # another process may have created it a moment ago and be writing it now
        if len(key) >= 32:
            break
        time.sleep(0.01)
        key = path.read_bytes()
    if len(key) < 32:
        raise CheckpointError(f"{path}: the checkpoint key is truncated")
    return key


def check_key() -> None:
    """Before any work: the signing key exists (or can be made) as a private regular file of this user."""
    signing_key()


def _mac(blob: bytes) -> bytes:
    return hmac.new(signing_key(), blob, hashlib.sha256).hexdigest().encode()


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
    """Unpickling side of the reducer: the module attribute by name (pymoo's only)."""
    if not _pymoo_part(module):
        raise pickle.UnpicklingError(f"checkpoint refers to {module}.{name}, not a pymoo function")
    obj = getattr(importlib.import_module(module), name)
    if not isinstance(obj, types.FunctionType) or "<locals>" not in obj.__qualname__:
        raise pickle.UnpicklingError(f"checkpoint refers to {module}.{name}, not a function")
    return obj


_SAFE_BUILTINS = {
    "set",
    "frozenset",
    "slice",
    "range",
    "complex",
    "bytearray",
    "object",
    "tuple",
    "list",
    "dict",
}
_SAFE_GLOBALS = {
    ("copyreg", "_reconstructor"),
    ("copyreg", "__newobj__"),
    ("collections", "OrderedDict"),
    ("collections", "defaultdict"),
    ("pyorchestrate.optimize.checkpoint", "_load_attr"),
    ("numpy", "dtype"),
    ("numpy", "ndarray"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pickle", "__generator_ctor"),
    ("numpy.random._pickle", "__randomstate_ctor"),
    ("numpy.random._pickle", "_generator_ctor"),
    ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
    ("numpy.random._pcg64", "PCG64"),
    ("numpy.random._pcg64", "PCG64DXSM"),
    ("numpy.random._mt19937", "MT19937"),
    ("numpy.random._philox", "Philox"),
    ("numpy.random._sfc64", "SFC64"),
    ("numpy.random.bit_generator", "SeedSequence"),
    ("numpy.random._generator", "Generator"),
    ("numpy.random.mtrand", "RandomState"),
    ("pathlib", "Path"),
    ("pathlib", "PosixPath"),
    ("pathlib", "PurePosixPath"),
    # the optimiser's own state: scenario, problem, sampling/termination and the evaluation records
    *(
        ("pyorchestrate.optimize.scenario", c)
        for c in ("Scenario", "Variable", "AlgorithmSettings", "SweepSettings", "KaConstraint")
    ),
    ("pyorchestrate.optimize.problem", "OptimizationProblem"),
    *(
        ("pyorchestrate.optimize.algorithms", c)
        for c in ("StartSampling", "SeededPatternSearch", "StepSizeTermination")
    ),
    ("pyorchestrate.optimize.runners", "EvalResult"),
    # reductions that pymoo objects keep as attributes
    *(("numpy", f) for f in ("sum", "min", "max", "mean", "median", "std", "var", "prod", "any", "all")),
    *(("numpy", f) for f in ("amin", "amax", "argmin", "argmax", "abs", "nanmin", "nanmax", "nanmean")),
}
#: pymoo's subpackages whose classes (and decorated functions) a GA, NSGA-II or pattern search keeps:
#: algorithms, their parts and operators, terminations, the progress display and NSGA-II's non-dominated
#: sorting; no file, network or library access
_PYMOO_PARTS = (
    "pymoo.algorithms.",
    "pymoo.core.",
    "pymoo.operators.",
    "pymoo.termination.",
    "pymoo.util.display.",
    "pymoo.util.nds.",
)


def _pymoo_part(module: str) -> bool:
    return module.startswith(_PYMOO_PARTS)


class _Unpickler(pickle.Unpickler):
    """Builds only plain data and what is on the allow-list: exact numpy and pyorchestrate names, and the
    classes and functions of pymoo's algorithm parts. Anything else (numpy.memmap, ctypes, os, a co-simulation
    class that loads a library ...) is refused before it is imported, so a checkpoint can restore data only."""

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _SAFE_GLOBALS:
            return super().find_class(module, name)
        if module == "builtins" and name in _SAFE_BUILTINS:
            return getattr(builtins, name)
        if _pymoo_part(module):
            obj = super().find_class(module, name)
            if isinstance(obj, type) or isinstance(obj, types.FunctionType):
                return obj
        raise pickle.UnpicklingError(f"checkpoint refers to {module}.{name}, which a checkpoint never holds")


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
    """Write state signed and atomically (unique temporary file, fsync, rename): a kill leaves the old
    or the new file."""
    path = Path(path)
    blob = dumps({"format": FORMAT_VERSION, **state})
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{os.urandom(4).hex()}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(MAGIC + _mac(blob) + b"\n" + blob)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def load(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint written by save(): the signature is checked before anything is unpickled."""
    path = Path(path)
    data = path.read_bytes()
    if not data.startswith(MAGIC):
        raise CheckpointError(f"{path}: not a signed pyorchestrate checkpoint (refusing to unpickle it)")
    mac, sep, blob = data[len(MAGIC) :].partition(b"\n")
    if not sep or not hmac.compare_digest(mac, _mac(blob)):
        raise CheckpointError(
            f"{path}: signature mismatch: not written by pyorchestrate under this account (refusing to "
            "unpickle it)"
        )
    try:
        state = _Unpickler(io.BytesIO(blob)).load()
    except Exception as exc:
        raise CheckpointError(f"{path}: unreadable checkpoint ({exc})") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: not a checkpoint of this version")
    return state
