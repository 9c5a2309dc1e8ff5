"""Command-line entry point. Each subcommand lives next to the code it drives and registers itself here.

A command module exposes `register(subparsers)`, which adds its parser and sets `func(args) -> int`.
The options the commands share are defined once in pyorchestrate.options (which every command imports;
no command imports this dispatcher); make_parser adds --quiet / --verbose to each command (routed through
pyorchestrate.progress). A misspelt command or option is refused with the command's own usage and the
closest name ("did you mean ...?").
"""

from __future__ import annotations

import argparse
import importlib
import sys
import traceback

from pyorchestrate import (
    limits,
    outdir,
    progress,
    resources,  # noqa: F401  shipped system names and the FMU folder, for the core
)
from pyorchestrate.errors import UserError
from pyorchestrate.options import Parser, add_verbosity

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


def make_parser() -> Parser:
    parser = Parser(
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
    parser.commands = sub.choices
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    try:
        args, extras = parser.parse_known_args(argv)
    except UserError as exc:  # an option refused while parsing (e.g. a renamed one): one line
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if extras:  # the command's own usage, not the top-level one
        parser.commands.get(args.command, parser).unrecognized(extras)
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
        with progress.working(args.command):  # a line at least every 10 s, whatever the command does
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
