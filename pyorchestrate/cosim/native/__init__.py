"""A compiled stepping loop for the co-simulation master (stepper.c), loaded with ctypes.

The master compiles its algorithm (which unit's inputs are set from which buffer slots, in which order, and
when each unit steps) into a list of `Op`s; `NativeLoop.run` repeats them for many macro steps in C, calling
each FMU's own exported FMI functions, and returns to Python only between chunks (for observers). Python
per-call overhead (~1-3 µs per FMI call through FMPy) is what this removes; see `make bench`.
The shared library is compiled on first use into a per-user cache, keyed by the hash of the source and the
compiler command. The cache folder must be the user's own with mode 0700, and the library's sha256 is
recorded beside it at build time and checked before it is loaded: a library planted or altered by anyone
else is never loaded (it is rebuilt instead).
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import stat
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pyorchestrate.errors import UserError

OP_GET, OP_SET, OP_STEP, OP_GETDER, OP_SETDER, OP_REC, OP_EXTRAP = range(7)
OP_NAMES = {
    OP_GET: "fmi2GetReal",
    OP_SET: "fmi2SetReal",
    OP_STEP: "fmi2DoStep",
    OP_GETDER: "fmi2GetRealOutputDerivatives",
    OP_SETDER: "fmi2SetRealInputDerivatives",
    OP_REC: "record",
    OP_EXTRAP: "input extrapolation",
}
MAXV = 4096
_SRC = Path(__file__).with_name("stepper.c")


class _Unit(ctypes.Structure):
    _fields_ = [
        ("comp", ctypes.c_void_p),
        ("do_step", ctypes.c_void_p),
        ("get_real", ctypes.c_void_p),
        ("set_real", ctypes.c_void_p),
        ("get_der", ctypes.c_void_p),
        ("set_der", ctypes.c_void_p),
    ]


class _Op(ctypes.Structure):
    _fields_ = [
        ("kind", ctypes.c_int),
        ("unit", ctypes.c_int),
        ("n", ctypes.c_int),
        ("vr", ctypes.POINTER(ctypes.c_uint)),
        ("idx", ctypes.POINTER(ctypes.c_int)),
    ]


_CFLAGS = ["-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"]


def _cache_dir() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "pyorchestrate" / f"native-{os.getuid()}"


def _private_dir(path: Path) -> Path | None:
    """`path` created 0700 if missing; None when it is not a private folder of this user."""
    with contextlib.suppress(OSError):
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
    try:
        st = os.lstat(path)
    except OSError:
        return None
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid():
        return None
    if st.st_mode & 0o077:
        try:
            os.chmod(path, 0o700)
        except OSError:
            return None
    return path


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def library_path() -> Path:
    """Where the cached stepper for this source and these compiler flags lives."""
    tag = hashlib.sha256(_SRC.read_bytes() + "\0".join(["gcc", *_CFLAGS]).encode()).hexdigest()[:16]
    return _cache_dir() / f"stepper-{tag}.so"


def _verified(so: Path) -> bool:
    """The cached library is ours, not writable by others, and has the sha256 recorded at build time."""
    try:
        st = os.lstat(so)
        recorded = so.with_name(so.name + ".sha256").read_text().strip()
    except OSError:
        return False
    if not stat.S_ISREG(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
        return False
    return recorded == _sha256(so)


def _compile(so: Path) -> None:
    tmp = so.with_name(f".{so.name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")
    cmd = ["gcc", *_CFLAGS, str(_SRC), "-o", str(tmp)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode:
            raise UserError(f"{_SRC}: compiling the native stepper failed: {proc.stderr.strip()[:300]}")
        os.chmod(tmp, 0o700)
        sidecar = so.with_name(so.name + ".sha256")
        side_tmp = tmp.with_suffix(".sha")
        side_tmp.write_text(_sha256(tmp) + "\n")
        os.replace(side_tmp, sidecar)
        os.replace(tmp, so)
    finally:
        tmp.unlink(missing_ok=True)
        tmp.with_suffix(".sha").unlink(missing_ok=True)


_lib = None


def library() -> ctypes.CDLL:
    """Compile (once per source version) and load the stepper, verified before it is loaded."""
    global _lib
    if _lib is not None:
        return _lib
    so = library_path()
    if _private_dir(so.parent) is None:  # a cache folder that is not ours alone: build for this process
        from pyorchestrate.outdir import owned_tempdir

        so = owned_tempdir("stepper") / so.name
    if not _verified(so):
        _compile(so)
        if not _verified(so):
            raise UserError(f"{so}: the freshly built native stepper does not verify")
    lib = ctypes.CDLL(str(so))
    lib.run_program.restype = ctypes.c_int
    lib.run_program.argtypes = [
        ctypes.POINTER(_Unit), ctypes.POINTER(_Op), ctypes.c_int,
        ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double), ctypes.c_double,
        ctypes.c_long, ctypes.c_long, ctypes.c_double, ctypes.c_long,
        ctypes.POINTER(ctypes.c_int), ctypes.c_int, ctypes.POINTER(ctypes.c_double), ctypes.c_long,
        ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_int),
    ]  # fmt: skip
    _lib = lib
    return lib


def _fn(funcs, name: str) -> int:
    """Address of an FMI function from a CDLL or a {name: ctypes function} mapping (0 if absent)."""
    try:
        f = funcs[name] if isinstance(funcs, dict) else getattr(funcs, name)
        return ctypes.cast(f, ctypes.c_void_p).value or 0
    except (AttributeError, KeyError):
        return 0


@dataclass
class Op:
    """One FMI call of the program: `kind` on unit `unit` with value references `vr` and buffer slots `idx`
    (OP_EXTRAP: no `vr`; `idx` = n value slots, then n slots holding their previous values)."""

    kind: int
    unit: int
    vr: list[int]
    idx: list[int]


@dataclass
class LoopFailure:
    """An FMI call in the loop returned fmi2Error or worse."""

    op: Op
    function: str
    step: int
    status: int


class NativeLoop:
    """A compiled program over FMI 2.0 instances. `units` are (component handle, functions) pairs: FMPy's
    `slave.component` and `slave.dll`, or a {name: ctypes function} mapping; they must stay alive while the
    loop is used. `buf`/`dbuf` (float64, contiguous) may be given to share the value vector with Python."""

    def __init__(
        self,
        units: list[tuple[int, object]],
        ops: list[Op],
        n_buf: int,
        rec_idx: list[int],
        buf: np.ndarray | None = None,
        dbuf: np.ndarray | None = None,
    ):
        self._lib = library()
        self.ops = ops
        self._units = (_Unit * len(units))()
        for i, (comp, dll) in enumerate(units):
            self._units[i] = _Unit(
                comp,
                _fn(dll, "fmi2DoStep"),
                _fn(dll, "fmi2GetReal"),
                _fn(dll, "fmi2SetReal"),
                _fn(dll, "fmi2GetRealOutputDerivatives"),
                _fn(dll, "fmi2SetRealInputDerivatives"),
            )
        self._keep = []
        self._ops = (_Op * len(ops))()
        for i, op in enumerate(ops):
            n = len(op.idx) // 2 if op.kind == OP_EXTRAP else len(op.vr)
            want = 2 * n if op.kind == OP_EXTRAP else 0 if op.kind in (OP_STEP, OP_REC) else n
            if n > MAXV or len(op.idx) != want and op.kind not in (OP_STEP, OP_REC):
                raise ValueError(f"op {i}: {len(op.vr)} value references, {len(op.idx)} slots (max {MAXV})")
            vr = (ctypes.c_uint * max(1, len(op.vr)))(*op.vr)
            idx = (ctypes.c_int * max(1, len(op.idx)))(*op.idx)
            self._keep += [vr, idx]
            self._ops[i] = _Op(op.kind, op.unit, n, vr, idx)
        for a in (buf, dbuf):
            if a is not None and (a.dtype != np.float64 or not a.flags.c_contiguous or a.size < n_buf):
                raise ValueError("buf/dbuf must be contiguous float64 arrays of at least n_buf values")
        self.buf = buf if buf is not None else np.zeros(max(1, n_buf))
        self.dbuf = dbuf if dbuf is not None else np.zeros(max(1, n_buf))
        self.rec_idx = np.asarray(rec_idx, dtype=np.intc)

    def run(
        self, k0: int, n: int, h: float, rec_every: int = 0, t0: float = 0.0
    ) -> tuple[np.ndarray, LoopFailure | None]:
        """Steps k0 .. k0 + n - 1 (time t0 + k h). Returns the recorded rows (time first) and a failure."""
        n_rec = len(self.rec_idx)
        cap = n // rec_every + 2 if rec_every > 0 else 0
        rec = np.zeros((max(cap, 1), n_rec + 1))
        rows, fstep, fstat = ctypes.c_long(0), ctypes.c_long(-1), ctypes.c_int(0)
        dptr = ctypes.POINTER(ctypes.c_double)
        rc = self._lib.run_program(
            self._units, self._ops, len(self.ops), self.buf.ctypes.data_as(dptr), self.dbuf.ctypes.data_as(dptr),
            t0, k0, n, h, rec_every, self.rec_idx.ctypes.data_as(ctypes.POINTER(ctypes.c_int)), n_rec,
            rec.ctypes.data_as(dptr), cap, ctypes.byref(rows), ctypes.byref(fstep), ctypes.byref(fstat),
        )  # fmt: skip
        failure = None
        if rc:
            op = self.ops[rc - 1]
            failure = LoopFailure(op, OP_NAMES[op.kind], int(fstep.value), int(fstat.value))
        return rec[: rows.value], failure
