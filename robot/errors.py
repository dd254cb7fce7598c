"""The one exception type the command line turns into a readable one-line error."""


class UserError(ValueError):
    """Bad input or a failed run, explained in one line for the user (exit code 2)."""
