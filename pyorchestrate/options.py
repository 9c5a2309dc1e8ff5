"""The options the commands share, each defined once, and the parser that suggests what a user meant.

Every `*/cli.py` builds its parser from these helpers (--out, --force, -q/-v, --stop, --step, --set,
--replace) and parses their UNIT=VALUE pairs with `pairs`; the dispatcher (`pyorchestrate.cli`) imports
the commands and this module, no command imports the dispatcher.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Iterable
from pathlib import Path

from pyorchestrate import outdir
from pyorchestrate.errors import UserError, did_you_mean

#: worker processes of a command whose own default is not otherwise given (batch, reproduce)
DEFAULT_WORKERS = 2
SET_EXAMPLE = "unit.variable=value, e.g. controller.K[1]=300"
REPLACE_EXAMPLE = "UNIT=path/to/unit.fmu"


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose 'invalid choice' errors add the closest choice ("did you mean 'run'?");
    the command parsers made by add_subparsers are of this class too."""

    #: command name -> its parser (set on the top-level parser by pyorchestrate.cli.make_parser)
    commands: dict[str, Parser] = {}

    def error(self, message: str):  # noqa: ANN201 - argparse's signature (it exits)
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            choices = re.findall(r"'([^']*)'", m.group(2))
            message += did_you_mean(m.group(1), choices)
        super().error(message)

    def unrecognized(self, extras: list[str]) -> None:
        """Refuse arguments this (command) parser does not know, with its own usage and a suggestion."""
        known = [s for a in self._actions for s in a.option_strings]
        hints = [did_you_mean(x.partition("=")[0], known) for x in extras if x.startswith("-")]
        self.error(f"unrecognized arguments: {' '.join(extras)}" + "".join(h for h in hints if h))


def add_out(
    p: argparse.ArgumentParser,
    writes: str,
    *,
    required: bool = True,
    default: Path | None = None,
    help: str = "",
) -> None:
    """--out DIR: the folder the command writes `writes` into (a file-like name is refused before it runs)."""
    p.add_argument(
        "--out", type=Path, required=required, default=default, metavar="DIR",
        help=help or f"output folder: {writes} are written in it",
    )  # fmt: skip
    p.set_defaults(out_writes=writes)


def add_force(p: argparse.ArgumentParser) -> None:
    """--force with its one meaning (outdir.FORCE_HELP)."""
    p.add_argument("--force", action="store_true", help=outdir.FORCE_HELP)


class _Renamed(argparse.Action):
    """An option given its old name: refused with the command's usage and the name to use now."""

    def __init__(self, option_strings: list[str], dest: str, new: str, **kwargs) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)
        self.new = new

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # noqa: ANN001
        raise UserError(f"{parser.prog} {option_string}: renamed; use {self.new}")


def add_renamed(p: argparse.ArgumentParser, old: str, new: str) -> None:
    """An option that was renamed (hidden from --help): using it is refused in one line naming `new`
    (a UserError while parsing: exit 2), never silently taken for something else."""
    p.add_argument(old, action=_Renamed, new=new, help=argparse.SUPPRESS)


def add_verbosity(p: argparse.ArgumentParser) -> None:
    """-q/--quiet and -v/--verbose, on every command."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "-q", "--quiet", action="store_true", help="print only errors and the final result line(s)"
    )
    g.add_argument(
        "-v", "--verbose", action="store_true", help="also print per-stage / per-evaluation details"
    )


def add_stop(p: argparse.ArgumentParser, default: float | None = None, what: str = "") -> None:
    """--stop SECONDS: the simulated time of a run (None: the system's own stop time, else 5 s)."""
    said = f"default {default:g}" if default is not None else "default: the .ssd's, else 5"
    p.add_argument("--stop", type=float, default=default, help=f"stop time [s]{what} ({said})")


def add_step(p: argparse.ArgumentParser) -> None:
    """--step SECONDS: the macro (communication) step."""
    p.add_argument("--step", type=float, default=1e-3, help="macro (communication) step [s] (default 1e-3)")


def add_set(p: argparse.ArgumentParser) -> None:
    """--set UNIT.VAR=VALUE (repeatable): a parameter or start value of the system."""
    p.add_argument(
        "--set", action="append", default=[], metavar="UNIT.VAR=VALUE",
        help="set a parameter or start value, e.g. controller.K[1]=300 (repeatable)",
    )  # fmt: skip


def add_replace(p: argparse.ArgumentParser) -> None:
    """--replace UNIT=FMU (repeatable): swap a unit's FMU (its interface is checked)."""
    p.add_argument(
        "--replace", action="append", default=[], metavar="UNIT=FMU",
        help="swap a unit's FMU, e.g. sach=fmus/LinearSpring.fmu (interface checked; repeatable)",
    )  # fmt: skip


def pairs(items: Iterable[str], what: str, example: str) -> list[tuple[str, str]]:
    """'KEY=VALUE' option values as (key, value); a malformed one is a UserError naming the option."""
    out = []
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key.strip() or not value.strip():
            raise UserError(f"{what} '{item}': expected {example}")
        out.append((key.strip(), value.strip()))
    return out


def set_pairs(items: Iterable[str]) -> list[tuple[str, str]]:
    """The --set values as (unit.variable, value)."""
    return pairs(items, "--set", SET_EXAMPLE)


def replace_pairs(items: Iterable[str]) -> list[tuple[str, str]]:
    """The --replace values as (unit, FMU path)."""
    return pairs(items, "--replace", REPLACE_EXAMPLE)


def int_at_least(minimum: int, option: str):  # noqa: ANN201 - argparse type factory
    """An argparse type: a whole number >= minimum; anything else is a one-line UserError naming the option
    and what was expected (exit 2, as every refused input)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise UserError(f"{option} {text}: expected a whole number") from None
        if v < minimum:
            raise UserError(f"{option} {v}: expected a whole number >= {minimum}")
        return v

    return parse


def add_workers(p: argparse.ArgumentParser, default_text: str, *, minimum: int = 0, what: str = "") -> None:
    """--workers N, spelled, typed and explained the same on every command: worker processes (0 = in this
    process where the command allows it); the default (None) is the command's, said in `default_text`."""
    in_process = "; 0 = in this process" if minimum == 0 else ""
    p.add_argument(
        "--workers", type=int_at_least(minimum, "--workers"), default=None, metavar="N",
        help=f"worker processes{what}{in_process} (default: {default_text})",
    )  # fmt: skip


def add_dask(p: argparse.ArgumentParser) -> None:
    """--dask local|ADDRESS, the same on every command that can use a dask.distributed scheduler."""
    p.add_argument(
        "--dask", metavar="local|ADDRESS", default=None,
        help="run on the dask.distributed scheduler at ADDRESS ('local' starts a LocalCluster of --workers)",
    )  # fmt: skip
