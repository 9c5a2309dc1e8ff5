"""What a command prints while it works, at the level its --quiet / --verbose chose (one place for all).

- `result(msg)`: the command's final line(s), printed at every level (stdout).
- `say(msg)`: normal progress and the lines of a summary, hidden by --quiet (stdout).
- `detail(msg)`: per-stage / per-evaluation details, shown only with --verbose (stdout).
- `note(msg)`: a remark about the input or the output folder, hidden by --quiet (stderr).
- `working(what)`: while a block runs, a line at least every HEARTBEAT_S seconds (the stage, done/total
  and an ETA where known) when nothing else was printed, so a long command is never silent.
Errors and warnings are not routed here: they are always printed.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

QUIET, NORMAL, VERBOSE = 0, 1, 2
_level = [NORMAL]
#: a long command prints a line at least this often (seconds)
HEARTBEAT_S = 10.0
_last_line = [time.monotonic()]  # when progress last printed a line


def set_level(level: int) -> None:
    """QUIET, NORMAL or VERBOSE (the CLI sets it from --quiet / --verbose)."""
    _level[0] = level


def level() -> int:
    return _level[0]


def quiet() -> bool:
    return _level[0] <= QUIET


def verbose() -> bool:
    return _level[0] >= VERBOSE


def _print(msg: str) -> None:
    _last_line[0] = time.monotonic()
    print(msg, flush=True)


def result(msg: str) -> None:
    _print(msg)


def say(msg: str) -> None:
    if _level[0] >= NORMAL:
        _print(msg)


def detail(msg: str) -> None:
    if _level[0] >= VERBOSE:
        _print(msg)


def note(msg: str) -> None:
    if _level[0] >= NORMAL:
        print(f"note: {msg}", file=sys.stderr, flush=True)


def stamped(msg: str) -> str:
    """'[HH:MM:SS] msg': the form of a long command's stage lines."""
    return f"[{time.strftime('%H:%M:%S')}] {msg}"


class Heartbeat:
    """What `working` says: its `stage` (set by `stage()`), and `done` of `total` for the ETA."""

    def __init__(self, stage: str) -> None:
        self.stage = stage
        self.done: int | None = None
        self.total: int | None = None
        self.started = time.monotonic()

    def count(self, done: int, total: int) -> None:
        self.done, self.total = done, total

    def line(self) -> str:
        elapsed = time.monotonic() - self.started
        text = f"{self.stage}: working, {elapsed:.0f} s"
        if self.done is not None and self.total:
            text += f", {self.done} of {self.total} done"
            if 0 < self.done < self.total:
                text += f", ETA ~{elapsed / self.done * (self.total - self.done):.0f} s"
        return stamped(text)


_beats: list[Heartbeat] = []  # the innermost `working` block last; only it speaks


def stage(text: str) -> None:
    """Name what the innermost `working` block does now (its next heartbeat line says it); prints nothing."""
    if _beats:
        _beats[-1].stage = text
        _beats[-1].started = time.monotonic()
        _beats[-1].done = _beats[-1].total = None


@contextmanager
def working(what: str, every: float | None = None) -> Iterator[Heartbeat]:
    """Within the block, the innermost Heartbeat's line whenever nothing was printed for `every` s
    (HEARTBEAT_S); nothing at --quiet. The thread stops with the block (an interrupt included)."""
    beat = Heartbeat(what)
    period = HEARTBEAT_S if every is None else every
    stop = threading.Event()

    def loop() -> None:
        while not stop.wait(min(1.0, period)):
            if _beats and _beats[-1] is beat and _level[0] >= NORMAL:
                if time.monotonic() - _last_line[0] >= period:
                    _print(beat.line())

    _beats.append(beat)
    thread = threading.Thread(target=loop, name="progress-heartbeat", daemon=True)
    thread.start()
    try:
        yield beat
    finally:
        stop.set()
        _beats.remove(beat)
        thread.join(timeout=2.0)
