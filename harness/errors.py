"""The one exception type the CLI prints as a single line instead of a traceback."""


class HarnessError(Exception):
    """Bad input from the user (a file, a key, a value): the message names it and the fix."""
