"""The one exception type the CLI prints as a single line instead of a traceback."""


class HarnessError(Exception):
    """Bad input from the user (a file, a key, a value): the message names it and the fix."""

    def __str__(self) -> str:
        """One line whatever a quoted value holds: a newline in a key or value reads \\n."""
        return super().__str__().replace("\r", "\\r").replace("\n", "\\n")
