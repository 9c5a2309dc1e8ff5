"""Exception types shared by the package; the CLI turns them into one-line messages and exit code 2."""

from __future__ import annotations

from collections.abc import Iterable


class UserError(Exception):
    """Bad input from a user (file, variable, value): the message is one line naming what and where."""


class BuildError(UserError):
    """A Modelica model could not be turned into an FMU; names the file, line and construct."""


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """The hint " (did you mean 'x'?)" with the closest of `choices` to a misspelt `name`; "" if none is close."""
    import difflib

    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
