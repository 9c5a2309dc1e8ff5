"""Limits on what an input may make the program hold: an archive's unpacked size and member count, an input
CSV's file size and cell size, the length of an error line. Each refusal is a one-line UserError naming the
file and the limit (docs/orchestrator.md lists them and why).

- `check_archive(zf, path)`: before an .ssp or .fmu is unpacked (the sizes of a zip's members are those its
  reader enforces, so a lying header cannot unpack more).
- `read_csv(path, what)`: the rows of an input CSV; a file over MAX_CSV_BYTES or a cell over MAX_CELL_CHARS
  is refused with its line.
- `clip(text)`: an error line of at most MAX_ERROR_CHARS (a huge name or value quoted in it is shortened).
"""

from __future__ import annotations

import csv
import io
import os
import zipfile
from pathlib import Path

from pyorchestrate.errors import UserError

#: an .ssp or .fmu unpacks to at most this many bytes (all members together) ...
MAX_UNPACKED_BYTES = 1 << 30
#: ... and at most this many members
MAX_MEMBERS = 10_000
#: an input CSV (parameter sets, gait data, time series) is at most this large
MAX_CSV_BYTES = 32 << 20
#: and none of its cells longer than this
MAX_CELL_CHARS = 4096
#: an error line is shortened to this many characters
MAX_ERROR_CHARS = 1000


def _size(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"  # pragma: no cover


def check_archive(zf: zipfile.ZipFile, path: str | os.PathLike) -> None:
    """UserError unless the archive has at most MAX_MEMBERS members unpacking to at most MAX_UNPACKED_BYTES."""
    infos = zf.infolist()
    if len(infos) > MAX_MEMBERS:
        raise UserError(f"{path}: {len(infos)} archive members, over the limit of {MAX_MEMBERS}")
    total = sum(i.file_size for i in infos)
    if total > MAX_UNPACKED_BYTES:
        raise UserError(
            f"{path}: unpacks to {_size(total)}, over the limit of {_size(MAX_UNPACKED_BYTES)} for an archive"
        )


def check_archive_file(path: str | os.PathLike) -> None:
    """check_archive for a zip file on disk (an FMU before it is extracted); not a zip: left to the reader."""
    try:
        with zipfile.ZipFile(path) as zf:
            check_archive(zf, path)
    except (zipfile.BadZipFile, OSError):
        return


def check_csv_size(path: Path, what: str) -> None:
    """UserError when an input CSV is larger than MAX_CSV_BYTES (checked before it is read)."""
    try:
        size = path.stat().st_size
    except OSError:
        return  # missing or unreadable: the reader says so
    if size > MAX_CSV_BYTES:
        raise UserError(f"{path}: {_size(size)}, over the limit of {_size(MAX_CSV_BYTES)} for {what}")


def long_cell(path: str | os.PathLike, line: int) -> UserError:
    """The one wording of a cell over MAX_CELL_CHARS."""
    return UserError(f"{path}: line {line}: a cell over the limit of {MAX_CELL_CHARS} characters")


def read_csv(path: str | os.PathLike, what: str, *, encoding: str = "utf-8-sig") -> list[list[str]]:
    """The rows of an input CSV, within the size limits; a file that is not found or not text raises
    the OSError / UnicodeDecodeError for the caller to word."""
    path = Path(path)
    check_csv_size(path, what)
    with open(path, newline="", encoding=encoding) as fh:
        text = fh.read()
    reader = csv.reader(io.StringIO(text, newline=""))
    old = csv.field_size_limit(MAX_CELL_CHARS)
    rows: list[list[str]] = []
    try:
        while True:
            try:
                row = next(reader)
            except StopIteration:
                break
            except csv.Error as exc:
                if "field larger than field limit" in str(exc):
                    raise long_cell(path, reader.line_num) from None
                raise UserError(f"{path}: line {reader.line_num}: not valid CSV ({exc})") from None
            rows.append(row)
    finally:
        csv.field_size_limit(old)
    return rows


def clip(text: str, limit: int = MAX_ERROR_CHARS) -> str:
    """`text` itself, or its start and end around '…(N characters)…' when longer than `limit`."""
    if len(text) <= limit:
        return text
    keep = max(limit - 40, 20) // 2
    return f"{text[:keep]}…({len(text) - 2 * keep} characters)…{text[-keep:]}"
