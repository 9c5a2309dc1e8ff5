"""Exception types shared by the package; the CLI turns them into one-line messages and exit code 2."""


class UserError(Exception):
    """Bad input from a user (file, variable, value): the message is one line naming what and where."""


class BuildError(UserError):
    """A Modelica model could not be turned into an FMU; names the file, line and construct."""
