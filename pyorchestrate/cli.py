"""Command-line entry point. Each subcommand lives next to the code it drives and registers itself here.

A command module exposes `register(subparsers)`, which adds its parser and sets `func(args) -> int`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pyorchestrate import resources  # noqa: F401  shipped system names and the FMU folder, for the core
from pyorchestrate.errors import UserError

# subcommand modules, in the order `--help` lists them
COMMAND_MODULES = [
    "pyorchestrate.build.cli",
    "pyorchestrate.data.cli",
    "pyorchestrate.running.cli",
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


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pyorchestrate",
        description="Build running-model FMUs from Modelica, co-simulate them, and run GA studies.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
