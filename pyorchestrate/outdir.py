"""Output directories and temporary folders that belong to one process.

- `claim(out, ...)`: take `out` for this process alone, before anything in it is moved, read or written.
  The lock `.NAME.lock` beside it is held by flock (dropped by the kernel when its process ends, kill -9
  included: no stale lock, no reused pid that blocks) and names its pid and start time for the message; a
  second writer gets a one-line UserError. Existing contents are refused unless the caller allows them
  (`--force`, `--resume`).
- `--force` means one thing everywhere (FORCE_HELP): `Claim.make_way()` / `move_aside(out)` rename a non-empty
  `out` to `<out>.previous-<timestamp>` just before the first write; nothing is deleted.
- `check_out_folder(out, writes)`: --out names a folder; a file-like name (report.html) is refused.
- `check_writable(path)`: a one-line UserError before any work when the folder cannot be written.
- `owned_tempdir(tag)`: a temporary folder named `pyorch_PID_TAG_*`, removed when this process exits
  (normally, by an exception, or by SIGTERM/SIGINT once `install_signal_handlers()` ran).
- `sweep()`: remove `pyorch_PID_*` folders (and `.NAME.tmp-PID-*` publish folders and files) whose process
  is gone. Every temporary folder or file the project makes carries its owner's pid so that this can work.
- `interrupted()`: whether SIGINT/SIGTERM arrived; an interrupted result must not be published.
"""

from __future__ import annotations

import atexit
import contextlib
import datetime
import errno
import os
import re
import shutil
import signal
import sys
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from pyorchestrate.errors import UserError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]
from pyorchestrate.progress import note

#: the one meaning of --force, shown in every command's --help (docs/orchestrator.md)
FORCE_HELP = (
    "write into a non-empty --out; what was there is first moved aside to OUT.previous-<timestamp> "
    "(nothing is deleted)"
)
#: suffixes that make an --out look like a file name rather than a folder
FILE_SUFFIXES = frozenset(
    ".html .htm .png .svg .gif .pdf .jpg .jpeg .json .csv .txt .toml .ssp .ssd .ssv .fmu .mot .xml .zip "
    ".pkl .npz .mp4".split()
)

TEMP_PREFIX = "pyorch_"
_OWNED_RE = re.compile(r"^pyorch_(\d+)_")
_PUBLISH_RE = re.compile(r"^\..+\.(?:tmp|old)-(\d+)-")

_owned: set[Path] = set()
_locks: dict[Path, tuple[int, int]] = {}  # lock file -> (the descriptor holding its flock, our pid)
_signal: list[int] = []


def pid_alive(pid: int) -> bool:
    """True if a process with this id exists (a pid of ours or another user's counts as alive)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


# ---------------------------------------------------------------------------------------------- temp dirs
def owned_tempdir(tag: str = "tmp", dir: str | os.PathLike | None = None) -> Path:
    """A new private temporary folder named after this process, removed when the process exits."""
    safe = re.sub(r"[^A-Za-z0-9.-]", "-", tag)[:40] or "tmp"
    path = Path(tempfile.mkdtemp(prefix=f"{TEMP_PREFIX}{os.getpid()}_{safe}_", dir=dir))
    _owned.add(path)
    return path


def remove_tempdir(path: str | os.PathLike) -> None:
    """Delete a folder from owned_tempdir() now (and forget it)."""
    p = Path(path)
    _owned.discard(p)
    shutil.rmtree(p, ignore_errors=True)


def publish_tempdir(out: Path) -> Path:
    """A hidden folder beside `out` for writing it before the rename (`.NAME.tmp-PID-*`), owned."""
    parent = out.resolve().parent
    path = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-{os.getpid()}-", dir=parent))
    _owned.add(path)
    return path


def apply_umask(path: Path) -> None:
    """mkdtemp makes 0700 folders; give a published folder the mode a plain mkdir would have."""
    umask = os.umask(0)
    os.umask(umask)
    with contextlib.suppress(OSError):
        os.chmod(path, 0o777 & ~umask)


def sweep(dirs: Iterable[str | os.PathLike] | None = None) -> list[Path]:
    """Remove stale temporary folders whose owner process is gone; returns what was removed.

    `dirs` defaults to the system temp folder; folders named with the pid of a live process are kept."""
    removed: list[Path] = []
    for d in dirs if dirs is not None else [tempfile.gettempdir()]:
        try:
            entries = list(os.scandir(d))
        except OSError:
            continue
        for e in entries:
            m = _OWNED_RE.match(e.name) or _PUBLISH_RE.match(e.name)
            if m is None or int(m.group(1)) == os.getpid() or pid_alive(int(m.group(1))):
                continue
            try:
                if e.stat(follow_symlinks=False).st_uid != os.getuid():
                    continue
                if e.is_dir(follow_symlinks=False):
                    shutil.rmtree(e.path, ignore_errors=True)
                elif _PUBLISH_RE.match(e.name) and e.is_file(follow_symlinks=False):
                    os.unlink(e.path)  # a write-then-rename file (.NAME.tmp-PID-*) of a killed writer
                else:
                    continue
            except OSError:
                continue
            removed.append(Path(e.path))
    return removed


def sweep_pid(pid: int, dirs: Iterable[str | os.PathLike] | None = None) -> None:
    """Remove the temporary folders of a process known to be dead (e.g. a killed worker)."""
    for d in dirs if dirs is not None else [tempfile.gettempdir()]:
        with contextlib.suppress(OSError):
            for e in os.scandir(d):
                if e.name.startswith(f"{TEMP_PREFIX}{pid}_") and e.is_dir(follow_symlinks=False):
                    shutil.rmtree(e.path, ignore_errors=True)


def cleanup() -> None:
    """Remove every owned temporary folder and release every lock of this process (atexit)."""
    for p in list(_owned):
        remove_tempdir(p)
    for lock in list(_locks):
        _release(lock)


atexit.register(cleanup)


# ---------------------------------------------------------------------------------------------- signals
_deferring = [0]  # > 0 inside signals_deferred(): a signal is recorded, not raised


def _on_signal(signum: int, frame: object) -> None:
    _signal.append(signum)
    if _deferring[0]:
        return
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Within the block SIGINT/SIGTERM are only recorded (`interrupted()`): for foreign C code that calls
    back into Python (IPOPT's iteration hook through CasADi), where an exception raised by the handler at
    an arbitrary bytecode would be printed and exit the process from inside the library. The caller polls
    `interrupted()` and calls `raise_if_interrupted()` after the block."""
    _deferring[0] += 1
    try:
        yield
    finally:
        _deferring[0] -= 1


def install_signal_handlers() -> None:
    """SIGINT -> KeyboardInterrupt, SIGTERM -> SystemExit(143): finally blocks and atexit clean up."""
    with contextlib.suppress(ValueError):  # not the main thread
        signal.signal(signal.SIGTERM, _on_signal)
        if signal.getsignal(signal.SIGINT) in (signal.default_int_handler, _on_signal):
            signal.signal(signal.SIGINT, _on_signal)


def interrupted() -> bool:
    """True once SIGINT or SIGTERM has been received by this process."""
    return bool(_signal)


def raise_if_interrupted() -> None:
    """Called before publishing: an interrupted run is never made to look complete."""
    if _signal:
        if _signal[0] == signal.SIGINT:
            raise KeyboardInterrupt
        raise SystemExit(128 + _signal[0])


# ---------------------------------------------------------------------------------------------- claims
def check_writable(path: str | os.PathLike, what: str = "--out") -> None:
    """UserError naming `path` when a file cannot be created in it (or in its nearest existing parent)."""
    p = Path(path)
    probe = p if p.is_dir() else next((q for q in p.resolve().parents if q.exists()), Path("/"))
    if p.exists() and not p.is_dir():
        probe = p.resolve().parent
    try:
        fd, name = tempfile.mkstemp(prefix=".pyorch-write-test-", dir=probe)
    except OSError as exc:
        raise UserError(f"{what} {path}: cannot write in {probe} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(name)


def writable(path: str | os.PathLike) -> bool:
    """True when check_writable(path) would pass."""
    try:
        check_writable(path)
    except UserError:
        return False
    return True


def _lock_path(out: Path) -> Path:
    out = out.resolve()
    return out.parent / f".{out.name}.lock"


def start_time(pid: int) -> str:
    """The process's start time as the kernel counts it (clock ticks since boot, /proc/PID/stat field 22);
    "" where it cannot be read. A pid and its start time name one process: a reused pid has another."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return ""
    return stat[stat.rindex(")") + 2 :].split()[19]


def lock_owner(lock: Path) -> tuple[int, str]:
    """(pid, start time) written in a lock file; (0, "") for a file that names no process."""
    try:
        fields = lock.read_text(encoding="ascii", errors="replace").split()
        return int(fields[0]), fields[1] if len(fields) > 1 else ""
    except (OSError, ValueError, IndexError):
        return 0, ""


def owner_alive(pid: int, started: str) -> bool:
    """True when the process named by (pid, start time) still runs: a pid now used by a process that
    started at another time, or a lock without a start time, names no live owner."""
    if not pid_alive(pid):
        return False
    now = start_time(pid)
    return bool(started) and (not now or now == started)


def _release(lock: Path) -> None:
    held = _locks.pop(lock, None)
    if held is None:
        return
    fd, pid = held
    if pid != os.getpid():  # a forked child's copy: the lock is its parent's
        return
    with contextlib.suppress(OSError):
        if os.stat(lock).st_ino == os.fstat(fd).st_ino:  # still ours: removed while it is held
            lock.unlink()
    with contextlib.suppress(OSError):
        os.close(fd)


def _busy(what: str, out: Path, lock: Path) -> UserError:
    pid, _ = lock_owner(lock)
    who = f" (pid {pid})" if pid else ""
    return UserError(
        f"{what} {out}: another pyorchestrate process{who} is writing it; wait for it or choose another directory"
    )


def _take_lock(lock: Path, out: Path, what: str) -> int:
    """Hold `lock` for this process: an flock on the file (the kernel drops it when the process ends, even
    by kill -9, so a lock is never stale and a reused pid never blocks), the file naming pid and start
    time. Without flock (no fcntl) the file is made with O_EXCL and taken over when its owner is gone."""
    for _ in range(20):
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise UserError(f"{what} {out}: cannot write in {lock.parent} ({exc.strerror or exc})") from None
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise _busy(what, out, lock) from None
            try:
                same = os.stat(lock).st_ino == os.fstat(fd).st_ino
            except OSError:
                same = False
            if not same:  # the holder removed it between our open and flock: take the new one
                os.close(fd)
                continue
        else:  # pragma: no cover - platforms without fcntl
            os.close(fd)
            pid, started = lock_owner(lock)
            if lock.stat().st_size and owner_alive(pid, started):
                raise _busy(what, out, lock)
            with contextlib.suppress(OSError):
                lock.unlink()
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                continue
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {start_time(os.getpid())}\n".encode("ascii"))
        return fd
    raise UserError(f"{what} {out}: cannot take its lock file {lock}")


def check_out_folder(out: str | os.PathLike, writes: str, command: str = "", what: str = "--out") -> None:
    """--out names a folder: a name with a file suffix (report.html, fig.png) that is not an existing
    folder is a one-line UserError saying what the command writes in the folder."""
    p = Path(out)
    if p.suffix.lower() in FILE_SUFFIXES and not p.is_dir():
        who = f"{command} writes" if command else "it will hold"
        raise UserError(f"{what} {out}: expected a folder, not a file name ({who} {writes} in it)")


def plain_name(name: str, what: str) -> str:
    """A user string that becomes a file name inside --out must be one plain name: not empty, no folder
    separator, not '.'/'..', not hidden, no control character, at most 200 characters; else a UserError."""
    bad = (
        not name
        or name in (".", "..")
        or name.startswith(".")
        or any(c in name for c in "/\\")
        or any(ord(c) < 32 for c in name)
        or len(name) > 200
    )
    if bad:
        raise UserError(
            f"{what} {name!r}: expected a plain file name (no '/', '\\', leading '.', or control characters; "
            "at most 200 characters): it names a file inside --out"
        )
    return name


def is_nonempty(out: Path) -> bool:
    """True for an existing folder with at least one entry."""
    try:
        return out.is_dir() and any(out.iterdir())
    except OSError:
        return False


def refuse_nonempty(out: Path, force: bool, allow: Iterable[str] = (), what: str = "--out") -> None:
    """The one rule for an existing --out: a non-empty folder needs --force (or holds a name in `allow`)."""
    if out.exists() and not out.is_dir():
        raise UserError(f"{what} {out}: exists and is not a directory")
    if force or not is_nonempty(out):
        return
    allowed = set(allow)
    if allowed and allowed & {p.name for p in out.iterdir()}:
        return
    raise UserError(
        f"{what} {out}: already exists and is not empty; choose another directory or pass --force "
        f"(moves it aside to {out.name}.previous-<timestamp>)"
    )


def remove_if_empty(out: str | os.PathLike) -> None:
    """Remove `out` if it is an empty folder (one this process made for a command that then failed)."""
    with contextlib.suppress(OSError):
        Path(out).rmdir()


def move_aside(out: str | os.PathLike) -> Path | None:
    """--force: rename a non-empty `out` to `<out>.previous-<YYYYmmdd-HHMMSS>[-N]` (nothing is deleted);
    returns the new name, or None when there was nothing to move."""
    out = Path(out)
    if not is_nonempty(out):
        return None
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    aside = out.with_name(f"{out.name}.previous-{stamp}")
    n = 1
    while aside.exists():
        n += 1
        aside = out.with_name(f"{out.name}.previous-{stamp}-{n}")
    try:
        os.rename(out, aside)
    except OSError as exc:
        raise UserError(f"--force: cannot move {out} aside to {aside} ({exc.strerror or exc})") from None
    note(f"moved the previous {out} to {aside}")
    return aside


class Claim:
    """Exclusive hold on an output path until release() (or process exit)."""

    def __init__(self, out: Path, lock: Path, force: bool = False) -> None:
        self.out = out
        self.lock = lock
        self.force = force

    def make_way(self) -> Path | None:
        """Call just before the first write: with --force a non-empty `out` is moved aside (move_aside)."""
        return move_aside(self.out) if self.force else None

    def release(self) -> None:
        _release(self.lock)

    def __enter__(self) -> Claim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def claim(
    out: str | os.PathLike,
    *,
    force: bool = False,
    allow: Iterable[str] = (),
    what: str = "--out",
) -> Claim:
    """Lock `out` for this process. An existing non-empty `out` is refused unless `force`, or unless it
    holds one of the names in `allow` (e.g. a checkpoint to resume). Raises a one-line UserError.
    With `force` nothing is moved yet: the command calls `make_way()` once its input is checked."""
    out = Path(out)
    refuse_nonempty(out, True, what=what)  # only "exists and is not a directory" here
    check_writable(out, what)
    parent = out.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    lock = _lock_path(out)
    if lock in _locks:  # an earlier claim of this process that is still held
        raise _busy(what, out, lock)
    _locks[lock] = (_take_lock(lock, out, what), os.getpid())
    sweep([parent])
    held = Claim(out, lock, force)
    try:
        refuse_nonempty(out, force, allow, what)
    except BaseException:
        held.release()
        raise
    return held


@contextlib.contextmanager
def claimed(out: str | os.PathLike, **kwargs: object) -> Iterator[Claim]:
    """`with claimed(out, force=...)`: claim() released at the end of the block."""
    held = claim(out, **kwargs)  # type: ignore[arg-type]
    try:
        yield held
    finally:
        held.release()


def unique_tmp(path: Path) -> Path:
    """A temporary sibling name unique to this process and call, for write-then-rename."""
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{os.urandom(4).hex()}")


@contextlib.contextmanager
def replacing(path: str | os.PathLike) -> Iterator[Path]:
    """`with replacing(path) as tmp:` write tmp (`.NAME.tmp-PID-*`, swept if the process is killed); at the
    end it is renamed onto `path`. An exception or Ctrl-C removes it, and a full disk is a UserError naming
    `path`, so a file is never left half-written or beside its target."""
    path = Path(path)
    tmp = unique_tmp(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if disk_full(exc):
            raise UserError(f"{path}: no space left on the device ({exc.strerror or exc})") from None
        raise
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def disk_full(exc: BaseException) -> bool:
    """True for ENOSPC/EDQUOT OSErrors (a full disk or quota)."""
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)


def warn(msg: str) -> None:
    print(f"warning: {msg}", file=sys.stderr)
