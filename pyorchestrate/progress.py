"""What a command prints while it works, at the level its --quiet / --verbose chose (one place for all).

- `result(msg)`: the command's final line(s), printed at every level (stdout).
- `say(msg)`: normal progress and the lines of a summary, hidden by --quiet (stdout).
- `detail(msg)`: per-stage / per-evaluation details, shown only with --verbose (stdout).
- `note(msg)`: a remark about the input or the output folder, hidden by --quiet (stderr).
Errors and warnings are not routed here: they are always printed.
"""

from __future__ import annotations

import sys
import time

QUIET, NORMAL, VERBOSE = 0, 1, 2
_level = [NORMAL]


def set_level(level: int) -> None:
    """QUIET, NORMAL or VERBOSE (the CLI sets it from --quiet / --verbose)."""
    _level[0] = level


def level() -> int:
    return _level[0]


def quiet() -> bool:
    return _level[0] <= QUIET


def verbose() -> bool:
    return _level[0] >= VERBOSE


def result(msg: str) -> None:
    print(msg, flush=True)


def say(msg: str) -> None:
    if _level[0] >= NORMAL:
        print(msg, flush=True)


def detail(msg: str) -> None:
    if _level[0] >= VERBOSE:
        print(msg, flush=True)


def note(msg: str) -> None:
    if _level[0] >= NORMAL:
        print(f"note: {msg}", file=sys.stderr, flush=True)


def stamped(msg: str) -> str:
    """'[HH:MM:SS] msg': the form of a long command's stage lines."""
    return f"[{time.strftime('%H:%M:%S')}] {msg}"
