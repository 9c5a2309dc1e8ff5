"""Command-line entry point. Each subcommand lives next to the code it drives and registers itself here.

A command module exposes `register(subparsers)`, which adds its parser and sets `func(args) -> int`.
The options every command shares are defined here once: --quiet / --verbose (added to each command by
make_parser, routed through pyorchestrate.progress), and the helpers `add_out` (--out is a folder) and
`add_force` (the one meaning of --force, pyorchestrate.outdir.FORCE_HELP).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import traceback
from pathlib import Path

from pyorchestrate import (
    limits,
    outdir,
    progress,
    resources,  # noqa: F401  shipped system names and the FMU folder, for the core
)
from pyorchestrate.errors import UserError

# subcommand modules, in the order `--help` lists them
COMMAND_MODULES = [
    "pyorchestrate.build.cli",
    "pyorchestrate.data.cli",
    "pyorchestrate.running.cli",
    "pyorchestrate.batch.cli",
    "pyorchestrate.gait.cli",
    "pyorchestrate.optimize.cli",
    "pyorchestrate.report.cli",
    "pyorchestrate.study.cli",
]


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pyorchestrate")
    except PackageNotFoundError:  # a checkout on PYTHONPATH without an install
        from pyorchestrate import __version__

        return __version__


def add_out(
    p: argparse.ArgumentParser,
    writes: str,
    *,
    required: bool = True,
    default: Path | None = None,
    help: str = "",
) -> None:
    """--out DIR: the folder the command writes `writes` into (a file-like name is refused in main())."""
    p.add_argument(
        "--out", type=Path, required=required, default=default, metavar="DIR",
        help=help or f"output folder: {writes} are written in it",
    )  # fmt: skip
    p.set_defaults(out_writes=writes)


def add_force(p: argparse.ArgumentParser) -> None:
    """--force with its one meaning (outdir.FORCE_HELP)."""
    p.add_argument("--force", action="store_true", help=outdir.FORCE_HELP)


def add_verbosity(p: argparse.ArgumentParser) -> None:
    """-q/--quiet and -v/--verbose, on every command."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "-q", "--quiet", action="store_true", help="print only errors and the final result line(s)"
    )
    g.add_argument(
        "-v", "--verbose", action="store_true", help="also print per-stage / per-evaluation details"
    )


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pyorchestrate",
        description="Build running-model FMUs from Modelica, co-simulate them, and run GA studies.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    parser.add_argument(
        "--debug", action="store_true", help="show the Python traceback of a failure (for bug reports)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    for command in sub.choices.values():
        add_verbosity(command)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    before = progress.level()
    progress.set_level(
        progress.QUIET if args.quiet else progress.VERBOSE if args.verbose else progress.NORMAL
    )
    try:
        return _call(args)
    finally:
        progress.set_level(before)  # main() called from Python leaves the level as it found it


def _call(args: argparse.Namespace) -> int:
    """Run the parsed command: its errors become one line and an exit status."""
    outdir.install_signal_handlers()
    outdir.sweep()  # temporary folders of processes that were killed
    try:
        if getattr(args, "out", None) is not None and getattr(args, "out_writes", None):
            outdir.check_out_folder(args.out, args.out_writes, args.command)
        return int(args.func(args) or 0)
    except UserError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"error: {limits.clip(str(exc))}", file=sys.stderr)  # a huge name or value quoted: shortened
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except SystemExit as exc:
        if outdir.interrupted():
            print("terminated", file=sys.stderr)
        raise exc
    except Exception as exc:  # every other failure: one line, the traceback only with --debug
        if args.debug:
            traceback.print_exc()
        if outdir.disk_full(exc):  # a write() names no file: say which output it was
            where = getattr(exc, "filename", None) or getattr(args, "out", None) or "writing the output"
            print(f"error: {where}: no space left on the device ({exc.strerror})", file=sys.stderr)
            return 1
        hint = "" if args.debug else " (pyorchestrate --debug ... shows the traceback)"
        print(f"error: {limits.clip(one_line(exc))}{hint}", file=sys.stderr)
        return 1


def one_line(exc: BaseException) -> str:
    """'Type: first line of the message' (no traceback), e.g. for an unexpected OSError."""
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or type(exc).__name__}"
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


if __name__ == "__main__":
    sys.exit(main())
